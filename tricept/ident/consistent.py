"""The physically consistent step of ``tricept identify``: standard parameters ``pi`` of every
body with a positive definite pseudo-inertia, closest to an estimate of the base parameters.

Least squares gives the base parameters ``pi_b_hat`` with covariance ``C``; a model file needs
each body's mass, centre of mass and inertia, and they must be physical (spec section 4). This
step solves, over all the standard parameters ``pi`` (the six arm bodies, the piston and the
cylinder)::

    min  (K pi - pi_b_hat)^T C^-1 (K pi - pi_b_hat)  +  LAMBDA * sum_b D(J_b(pi) - E_b, J_b,0 - E_b)
    subject to  J_b(pi) - E_b = L_b L_b^T  for every body b

- ``J = [[S, h], [h^T, m]]``, ``S = tr(I)/2 1 - I`` (``I`` about the body frame's origin, ``h``
  the first moment; ``h = (0, 0, mz)`` for the legs' bodies, in the leg frame) is the body's
  pseudo-inertia (Wensing, Kim, Slotine, IEEE RA-L 3(1), 2018). It is positive semi-definite
  exactly when the body is physical: ``m >= 0`` and ``S_c = S - h h^T / m`` (the second moment
  about the centre of mass) positive semi-definite, which is the inertia about the centre of
  mass ``I_c = tr(S_c) 1 - S_c`` being positive semi-definite with the triangle inequality
  (principal moments ``s_j + s_k``, so ``I_a + I_b - I_c = 2 s_c``).
- ``L_b`` is a log-Cholesky factor (Rucker, Wensing, IEEE RA-L 7(2), 2022): lower triangular
  4x4 with ``exp`` of a free variable on its diagonal, so ``L L^T`` is positive definite for any
  value of the variables and the constraint makes ``J - E`` so: every body that satisfies the
  constraints is physical. The margin ``E_b = diag(eps, eps, eps, 0)`` asks for
  ``S_c >= eps 1``: principal moments at least ``2 eps`` and the triangle inequality with
  ``2 eps`` to spare, so the file written passes the model validator. ``eps`` is MARGIN times
  the trace of the nominal body's ``S_c`` (at least MARGIN_FLOOR kg m^2). The approximate legs'
  point masses (a model without the exact leg keys) are ``m = exp(theta)``.
- ``D(J, J0) = tr(J0^-1 J) - log det(J0^-1 J) - 4`` is the log-determinant (Bregman) divergence
  between pseudo-inertias (Lee, Wensing, Park, IEEE RA-L 5(2), 2020): zero at the nominal body
  ``J_b,0`` of the model file, independent of units and convex in ``J``; with the factor,
  ``log det(J - E) = 2 sum(diagonal variables)``. It picks what the data cannot see (the
  cylinders' masses, the split of the legs' summed inertia between piston and cylinder, a
  body's inertia across the axis it turns about, ...) from the nominal model. LAMBDA = 1: one
  unit of divergence weighs as much as one unit of the data term, a chi-square with ``n_b``
  degrees of freedom (the estimate's own error from the truth is about ``sqrt(n_b)`` in this
  distance), so the data decide wherever they know a combination to better than about a sigma
  and the nominal model only where they do not. :class:`Consistent` reports how far ``K pi``
  lands from ``pi_b_hat`` in sigmas.
- Conditioning. ``C^-1`` comes as a factor ``F`` (``F^T F = C^-1``, from the weighted
  regressor). The variables are ``y`` with ``pi = anchor + T y``, ``T = [V S^-1, N]`` from the
  SVD ``F K = U S V^T`` (``N`` an orthonormal basis of its null space), so that the data term is
  ``||y_1..n_b - c||^2`` whatever the sigmas, plus the factors' variables. Sigmas below
  SIGMA_FLOOR of their parameter's size (noise-free simulated data) are raised to it, and where
  some sigma is below 1e-2, 1e-4, ... of its size the problem is first solved with the sigmas
  floored there, each solution the next one's start (a continuation).
- CasADi's ``nlpsol`` with IPOPT solves it from the nominal model (where every constraint
  holds); the answer is checked once more (eigenvalues of ``S_c``) before it is written.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

from tricept.derive import parameters as params
from tricept.errors import RunError
from tricept.model import Body, Model

LAMBDA = 1.0  # one unit of divergence weighs as much as one unit of the chi-square data term
MARGIN = 1e-6  # eps / tr(S_c of the nominal body)
MARGIN_FLOOR = 1e-9  # kg m^2
SIGMA_FLOOR = 1e-8  # relative: sigma_i >= SIGMA_FLOOR * max(|pi_b_hat_i|, 1e-6 max |pi_b_hat|) in the data term
IPOPT_OPTIONS = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.max_iter": 1000,
                 "ipopt.tol": 1e-10, "ipopt.acceptable_tol": 1e-2, "ipopt.acceptable_iter": 5,
                 "ipopt.acceptable_obj_change_tol": 1e-12, "show_eval_warnings": False}
GOOD_STATUS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")  # IPOPT statuses of a converged solve


@dataclass(frozen=True)
class Consistent:
    """The result: bodies of the model file, their standard parameters and what they mean for
    the base parameters."""

    bodies: dict[str, Body]  # the six arm bodies
    piston: tuple[float, float, tuple[float, ...]]  # (mass, com along the leg, inertia about the com);
    cylinder: tuple[float, float, tuple[float, ...]]  # com 0 and inertia zeros for an approximate model
    pi: np.ndarray  # the standard parameters
    k_pi: np.ndarray  # K pi: the base parameters of the consistent model
    z: np.ndarray  # (K pi - pi_b_hat) / sigma, per base parameter
    mahalanobis: float  # sqrt((K pi - pi_b_hat)^T C^-1 (K pi - pi_b_hat)), with the covariance of the estimate
    divergence: float  # sum of D(J_b - E_b, J_b,0 - E_b)
    min_margin: float  # smallest eigenvalue of S_c - eps 1 over the bodies, relative to eps (>= 0)
    status: str  # IPOPT's return status
    iterations: int
    lam: float


def pseudo_inertia(m, h, inertia_origin):
    """``J = [[tr(I)/2 1 - I, h], [h^T, m]]`` (numpy or CasADi SX)."""
    symbolic = isinstance(m, (ca.SX, ca.MX))
    eye = ca.SX.eye(3) if symbolic else np.eye(3)
    s = 0.5 * (inertia_origin[0, 0] + inertia_origin[1, 1] + inertia_origin[2, 2]) * eye - inertia_origin
    if not symbolic:
        return np.block([[s, np.reshape(h, (3, 1))], [np.reshape(h, (1, 3)), np.array([[m]])]])
    return ca.vertcat(ca.horzcat(s, h), ca.horzcat(h.T, m))


def body_blocks(model: Model) -> list[tuple[str, int, int]]:
    """(body, first index in pi, kind): kind 10 an arm body, 8 an exact leg body (``m, mz`` and
    six inertias), 1 a point mass (the approximate legs)."""
    out, at = [], 0
    for b in params.ARM_BODIES:
        out.append((b, at, 10))
        at += 10
    kind = 1 if model.legs.exact is None else 8
    for b in ("piston", "cylinder"):
        out.append((b, at, kind))
        at += kind
    return out


def _ten(v, kind: int):
    """A body's entries of pi as the ten of BODY_PARAMETERS (leg bodies: h = (0, 0, mz))."""
    if kind == 10:
        return v
    if isinstance(v, np.ndarray):
        return np.concatenate([v[:1], [0.0, 0.0], v[1:]])
    return ca.vertcat(v[0], 0, 0, v[1:])


def _pseudo_of(v, kind: int):
    m, h, i = params.from_vector(_ten(v, kind)) if isinstance(v, np.ndarray) else _sym_from_vector(_ten(v, kind))
    return pseudo_inertia(m, h, i)


def _sym_from_vector(v):
    i = ca.SX.zeros(3, 3)
    for k, (r, c) in enumerate(params.INERTIA_ENTRIES):
        i[r, c] = v[4 + k]
        i[c, r] = v[4 + k]
    return v[0], v[1:4], i


def _from_pseudo(j: np.ndarray, kind: int) -> np.ndarray:
    """A pseudo-inertia -> the body's entries of pi."""
    s, h, m = j[:3, :3], j[:3, 3], j[3, 3]
    v = params.to_vector(m, h, np.trace(s) * np.eye(3) - s)
    return v if kind == 10 else np.concatenate([v[:1], v[3:]])


def _margin(s_c: np.ndarray) -> float:
    return max(MARGIN * float(np.trace(s_c)), MARGIN_FLOOR)


def _nominal(v: np.ndarray, kind: int) -> tuple[np.ndarray, float]:
    """The nominal body's pseudo-inertia, raised where needed so that ``J0 - E`` is positive
    definite (a point mass or a massless body in the nominal file), and its margin ``eps``."""
    j0 = _pseudo_of(v, kind)
    m0 = max(float(j0[3, 3]), 1e-6)
    h0 = j0[:3, 3]
    s_c = j0[:3, :3] - np.outer(h0, h0) / m0
    eps = _margin(s_c)
    w, q = np.linalg.eigh(0.5 * (s_c + s_c.T))
    s_c = (q * np.maximum(w, 2.0 * eps)) @ q.T
    j0 = np.block([[s_c + np.outer(h0, h0) / m0, h0[:, None]], [h0[None, :], np.array([[m0]])]])
    return j0, eps


_BODY_FUNCTIONS: dict[int, ca.Function] = {}


def _body_function(kind: int) -> ca.Function:
    """``(v, theta, A, eps) -> (J(v) - E - L L^T (10 entries), tr(A (J(v) - E)) - log det(L L^T))``
    for a body of ``kind``: ``theta`` is the log-Cholesky factor ``L`` (4x4 lower triangular,
    ``exp`` of ``theta`` on its diagonal; Rucker and Wensing 2022), ``A = (J0 - E)^-1``."""
    if kind not in _BODY_FUNCTIONS:
        v, theta, a, eps = ca.SX.sym("v", kind), ca.SX.sym("theta", 10), ca.SX.sym("a", 4, 4), ca.SX.sym("eps")
        j = _pseudo_of(v, kind) - ca.diag(ca.vertcat(eps, eps, eps, 0))
        lmat = ca.SX.zeros(4, 4)
        k = 0
        for r in range(4):
            for c in range(r + 1):
                lmat[r, c] = ca.exp(theta[k]) if r == c else theta[k]
                k += 1
        gap = j - ca.mtimes(lmat, lmat.T)
        residual = ca.vertcat(*[gap[r, c] for r in range(4) for c in range(r + 1)])
        log_det = 2 * ca.sum1(ca.vertcat(*[theta[(r * (r + 1)) // 2 + r] for r in range(4)]))
        _BODY_FUNCTIONS[kind] = ca.Function(f"body{kind}", [v, theta, a, eps],
                                            [residual, ca.trace(ca.mtimes(a, j)) - log_det])
    return _BODY_FUNCTIONS[kind]


def _log_cholesky(j: np.ndarray) -> np.ndarray:
    chol = np.linalg.cholesky(j)
    return np.array([np.log(chol[r, c]) if r == c else chol[r, c] for r in range(4) for c in range(r + 1)])


def floor_levels(sigma: np.ndarray, scale: np.ndarray) -> list[float]:
    """The relative floors on the sigmas of the continuation (module notes): 1e-2, 1e-4, ...
    where some sigma is below the floor, then SIGMA_FLOOR."""
    levels = [10.0 ** -k for k in range(2, 20, 2) if 10.0 ** -k > SIGMA_FLOOR * (1 + 1e-9)]
    return [fl for fl in levels if np.any(sigma < fl * scale)] + [SIGMA_FLOOR]


def _floored_factor(f: np.ndarray, sigma: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """``F`` of the covariance with each variance at least ``floor^2`` (C + diag(floor^2) where
    some sigma is below it)."""
    if not np.any(sigma < floor):
        return f
    cov = np.linalg.pinv(f.T @ f) + np.diag(floor ** 2)
    return np.linalg.cholesky(np.linalg.inv(cov)).T


def consistent_parameters(model: Model, base, pi_b_hat: np.ndarray, info_factor: np.ndarray,
                          sigma: np.ndarray, lam: float = LAMBDA) -> Consistent:
    """The consistent standard parameters (module notes). ``model`` is the nominal model (its
    bodies are what the regulariser pulls towards), ``base`` its
    :func:`tricept.derive.regressor.base_parameters`; ``info_factor`` is ``F`` with
    ``F^T F = C^-1`` and ``sigma`` the standard deviations of ``pi_b_hat``."""
    pi_nom = params.standard_values(model)
    pi_b_hat = np.asarray(pi_b_hat, float)
    sigma = np.asarray(sigma, float)
    f_raw = np.asarray(info_factor, float)
    n_p, n_b = len(pi_nom), len(pi_b_hat)
    scale = np.maximum(np.abs(pi_b_hat), 1e-6 * np.abs(pi_b_hat).max())
    # pi = anchor + T y with T = [V S^-1, N] from G = F K = U S V^T (N: an orthonormal basis of
    # its null space): the data term is ||y_1..n_b - c||^2, perfectly conditioned whatever the
    # sigmas. T, the anchor and c are parameters of the NLP, one solver for every level.
    y, t_p, anchor_p = ca.MX.sym("y", n_p), ca.MX.sym("T", n_p, n_p), ca.MX.sym("anchor", n_p)
    c_p, scale_p = ca.MX.sym("c", n_b), ca.MX.sym("scale")
    x = anchor_p + ca.mtimes(t_p, y)
    start = pi_nom.copy()
    thetas, theta0, residuals, divergence, margins, const = [], [], [], [], [], 0.0
    for name, at, kind in body_blocks(model):
        if kind == 1:  # a point mass: m = exp(theta), D = m / m0 - log(m / m0) - 1
            m0 = max(float(pi_nom[at]), 1e-6)
            start[at] = m0
            th = ca.MX.sym(f"theta_{name}")
            thetas.append(th)
            theta0.append(np.array([math.log(m0)]))
            residuals.append(x[at] - ca.exp(th))
            divergence.append(ca.exp(th) / m0 - (th - math.log(m0)) - 1.0)
            margins.append(None)
            continue
        j0, eps = _nominal(pi_nom[at:at + kind], kind)
        start[at:at + kind] = _from_pseudo(j0, kind)
        j0e = j0 - np.diag([eps, eps, eps, 0.0])
        th = ca.MX.sym(f"theta_{name}", 10)
        res, div_b = _body_function(kind)(x[at:at + kind], th, ca.DM(np.linalg.inv(j0e)), eps)
        thetas.append(th)
        theta0.append(_log_cholesky(j0e))
        residuals.append(res)
        divergence.append(div_b)
        margins.append(eps)
        const += float(np.linalg.slogdet(j0e)[1]) - 4.0
    div = ca.sum1(ca.vertcat(*divergence)) + const
    objective = ca.sumsqr(y[:n_b] - c_p) + lam * div
    variables = ca.vertcat(y, *thetas)
    params_ = [t_p, anchor_p, c_p]
    objective_f = ca.Function("objective", [variables] + params_, [objective])
    div_f = ca.Function("divergence", [variables] + params_, [div])
    solver = ca.nlpsol("tricept_consistent", "ipopt",
                       {"x": variables, "f": scale_p * objective, "g": ca.vertcat(*residuals),
                        "p": ca.vertcat(ca.vec(t_p), anchor_p, c_p, scale_p)}, IPOPT_OPTIONS)
    n_g = int(solver.size_in("lbg")[0])
    point, z = start, np.concatenate([np.zeros(n_p)] + theta0)
    iterations, status = 0, "not run"
    for level in floor_levels(sigma, scale):
        f = _floored_factor(f_raw, sigma, level * scale)
        g = f @ base.matrix
        u, sv, vt = np.linalg.svd(g)
        t = np.column_stack([vt[:n_b].T / sv, vt[n_b:].T])
        c = u.T @ (f @ pi_b_hat - g @ point)
        z = np.concatenate([np.zeros(n_p), z[n_p:]])
        scale_obj = 1.0 / max(1.0, float(objective_f(z, t, point, c)))
        sol = solver(x0=z, lbg=np.zeros(n_g), ubg=np.zeros(n_g),
                     p=np.concatenate([t.ravel(order="F"), point, c, [scale_obj]]))
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        iterations += int(stats.get("iter_count", 0))
        zs = np.array(sol["x"]).ravel()
        if not np.all(np.isfinite(zs)):
            raise RunError(f"the physically consistent step failed: IPOPT returned {status} with non-finite "
                           "parameters")
        z, point = zs, point + t @ zs[:n_p]
    p = point
    div_val = float(div_f(np.concatenate([np.zeros(n_p), z[n_p:]]), np.eye(n_p), p, np.zeros(n_b)))

    bodies, legs, worst = {}, {}, np.inf
    for (name, at, kind), eps in zip(body_blocks(model), margins):
        v = p[at:at + kind]
        if kind == 1:
            if not v[0] > 0:
                raise RunError(f"the physically consistent step failed: {name} mass {v[0]:.6g} (IPOPT {status})")
            legs[name] = (float(v[0]), 0.0, (0.0,) * 6)
            continue
        j = _pseudo_of(v, kind)
        m, h = float(j[3, 3]), j[:3, 3]
        s_c = j[:3, :3] - np.outer(h, h) / m if m > 0 else -np.eye(3)
        low = float(np.linalg.eigvalsh(s_c).min())
        worst = min(worst, (low - eps) / eps)
        if not (m > 0 and low > 0.5 * eps):
            raise RunError(f"the physically consistent step failed: body {name} is not physical (mass {m:.6g} kg, "
                           f"smallest second moment about its centre of mass {low:.3g} kg m^2; IPOPT {status})")
        com = h / m
        i_c = np.trace(s_c) * np.eye(3) - s_c
        six = tuple(float(x) for x in (i_c[0, 0], i_c[1, 1], i_c[2, 2], i_c[0, 1], i_c[0, 2], i_c[1, 2]))
        if kind == 10:
            bodies[name] = Body(m, (float(com[0]), float(com[1]), float(com[2])), six)  # type: ignore[arg-type]
        else:
            legs[name] = (m, float(com[2]), six)
    k_pi = base.matrix @ p
    diff = k_pi - pi_b_hat
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(sigma > 0, diff / np.where(sigma > 0, sigma, 1.0), np.where(diff == 0, 0.0, np.inf))
    return Consistent(bodies, legs["piston"], legs["cylinder"], p, k_pi, z, float(np.linalg.norm(f_raw @ diff)),
                      div_val, float(worst), status, iterations, lam)
