"""Every real solution of the direct kinematics, from the C harness's solver (``th_dk.h``).

The class's direct kinematics reduces to a univariate polynomial of degree 28 (Innocenti and
Wenger, ASME J. Mech. Des. 128(1), 2006), so leg lengths ``q_p`` have up to 28 real solutions
``x_p = (alpha, beta, r)``; ``docs/direct_kinematics.md`` has the method and its pitfalls.

>>> from tricept.native.harness_lib import load_harness
>>> h = load_harness(tricept.load_model())            # doctest: +SKIP
>>> result = solve(h, [0.93, 0.79, 0.94])              # doctest: +SKIP
>>> [s.x_p for s in result.solutions if s.within_limits]  # doctest: +SKIP
"""

from __future__ import annotations

import ctypes as C
import math
from dataclasses import dataclass

import numpy as np

from tricept.errors import InputError
from tricept.native.harness_lib import TH_DK_MAX_SOLUTIONS, DkInfo, Harness


@dataclass(frozen=True)
class DkSolution:
    """One solution: ``x_p`` (rad, rad, m; alpha and beta in (-pi, pi], r of either sign) and
    whether it is within the model's limits (r within ``radial_length``, every leg length within
    ``leg_length``, every passive joint within ``cardan`` and ``spherical`` where given: the
    turned-over assembly modes are not)."""

    x_p: tuple[float, float, float]
    within_limits: bool


@dataclass(frozen=True)
class DkResult:
    """Every distinct real solution for ``q_p``, those within limits first (each group sorted by
    alpha, beta, r), and what the solver did (``th_dk_info``)."""

    q_p: tuple[float, float, float]
    solutions: tuple[DkSolution, ...]
    n_roots: int  # roots of the polynomial in e^{i alpha} (28 unless its degree drops)
    n_candidates: int  # (alpha, beta) candidates polished by Newton's method
    iterations: int  # Aberth-Ehrlich iterations
    tail: float  # relative size of the sampled polynomial above degree 14 (its error)
    max_residual: float  # largest |k(x_p) - q_p| over the solutions, m

    @property
    def within_limits(self) -> tuple[DkSolution, ...]:
        return tuple(s for s in self.solutions if s.within_limits)

    def nearest_within(self, ref) -> np.ndarray | None:
        """``x_p`` of the solution within the limits nearest ``ref`` (alpha, beta, r), Euclidean
        with the angles wrapped (as th_dk_nearest judges it), or None if none is within."""
        ref = np.asarray(ref, float)

        def distance(s: DkSolution) -> float:
            d = np.array(s.x_p) - ref
            d[:2] = (d[:2] + np.pi) % (2 * np.pi) - np.pi
            return float(np.linalg.norm(d))

        inside = self.within_limits
        return np.array(min(inside, key=distance).x_p) if inside else None

    def as_json(self) -> dict:
        """The spec's ``tricept dk --json`` object (section 6)."""
        return {"solutions": [{"x_p": list(s.x_p), "within_limits": s.within_limits} for s in self.solutions]}


def solve(h: Harness, q_p) -> DkResult:
    """Every real direct-kinematics solution for leg lengths ``q_p`` (m), by ``th_dk_solve``.
    Raises :class:`tricept.native.harness_lib.HarnessError` for a non-positive or non-finite length."""
    q = (C.c_double * 3)(*[float(v) for v in q_p])
    x = (C.c_double * (3 * TH_DK_MAX_SOLUTIONS))()
    within = (C.c_int * TH_DK_MAX_SOLUTIONS)()
    n = C.c_int()
    info = DkInfo()
    h.check(h.lib.th_dk_solve(q, x, within, TH_DK_MAX_SOLUTIONS, C.byref(n), C.byref(info)),
            f"direct kinematics of q_p = ({', '.join(f'{v:.6g}' for v in q)})")
    sols = tuple(DkSolution((x[3 * k], x[3 * k + 1], x[3 * k + 2]), bool(within[k])) for k in range(n.value))
    return DkResult(tuple(q), sols, info.n_roots, info.n_candidates, info.iterations, info.tail, info.max_residual)


def parse_leg_lengths(text: str) -> np.ndarray:
    """``Q1,Q2,Q3`` as three finite positive lengths (m); InputError naming what is wrong."""
    parts = [p.strip() for p in text.strip().split(",")]
    if len(parts) != 3:
        raise InputError(f"Q1,Q2,Q3: expected 3 comma-separated leg lengths in m, got {len(parts)} in {text.strip()!r}")
    values = []
    for i, part in enumerate(parts):
        try:
            v = float(part)
        except ValueError:
            raise InputError(f"Q{i + 1}: expected a number (m), got {part!r}") from None
        if not math.isfinite(v):
            raise InputError(f"Q{i + 1}: must be finite, got {part!r}")
        if not v > 0:
            raise InputError(f"Q{i + 1}: must be positive (a leg length, m), got {part!r}")
        values.append(v)
    return np.array(values)


def format_table(result: DkResult, model_name: str, leg_limits: tuple[float, float]) -> str:
    """The human-readable form of ``tricept dk``."""
    q = ", ".join(f"{v:.6g}" for v in result.q_p)
    n, inside = len(result.solutions), len(result.within_limits)
    head = (f"{n} real solution{'s' if n != 1 else ''} for q_p = ({q}) m on model '{model_name}', "
            f"{inside} within the limits")
    outside = [i + 1 for i, v in enumerate(result.q_p) if not leg_limits[0] <= v <= leg_limits[1]]
    if outside:
        head += (f" (leg{'s' if len(outside) > 1 else ''} {', '.join(map(str, outside))} outside "
                 f"[{leg_limits[0]:g}, {leg_limits[1]:g}] m)")
    if not n:
        return head + ": no pose reaches these leg lengths"
    lines = [head + ":", f"  {'#':>2}  {'alpha [rad]':>17}  {'beta [rad]':>17}  {'r [m]':>17}  within limits"]
    for k, s in enumerate(result.solutions):
        a, b, r = s.x_p
        lines.append(f"  {k + 1:>2}  {a:>17.12f}  {b:>17.12f}  {r:>17.12f}  {'yes' if s.within_limits else 'no'}")
    lines.append(f"  largest leg residual {result.max_residual:.1e} m")
    return "\n".join(lines)
