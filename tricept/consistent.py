"""The physically consistent step of ``tricept identify``: standard parameters ``pi`` of every
body whose pseudo-inertia is positive definite, closest to an estimate of the base parameters.

Least squares gives the base parameters ``pi_b_hat`` with covariance ``C``; a model file needs
each body's mass, centre of mass and inertia, and they must be physical (spec section 4). This
step solves (CasADi ``nlpsol``, IPOPT)::

    min over theta   (K pi(theta) - pi_b_hat)^T C^-1 (K pi(theta) - pi_b_hat)
                     + LAMBDA * sum over bodies D(J_b(theta), J_b,nominal)

- ``pi(theta)`` is a parametrisation in which every body is physical by construction
  (Wensing, Kim, Slotine, IEEE RA-L 3(1), 2018; Rucker, Wensing, IEEE RA-L 7(2), 2022). The
  pseudo-inertia ``J = [[S, h], [h^T, m]]``, ``S = tr(I)/2 1 - I`` (``I`` about the frame origin,
  ``h`` the first moment), is written ``J = U U^T`` with ``U = [[L, sqrt(m) c], [0, sqrt(m)]]``:
  ``m = exp(a)``, ``c`` the centre of mass, ``L`` lower triangular with an exponentiated diagonal,
  so that the second moment about the centre of mass is ``S_c = L L^T + eps 1``. ``J`` is then
  positive definite, and the inertia about the centre of mass ``I_c = tr(S_c) 1 - S_c`` has
  principal moments ``s_j + s_k`` (``s`` the eigenvalues of ``S_c``): positive, and
  ``I_a + I_b - I_c = 2 s_c >= 2 eps``, the triangle inequality with a margin. ``eps`` is
  MARGIN times the trace of the nominal body's ``S_c`` (at least MARGIN_FLOOR kg m^2), so the
  written file passes the model validator with room to spare. Arm bodies: ten numbers each
  (``a, c, L``), as many as their standard parameters. The exact legs' piston and cylinder
  (centre of mass on the leg axis, spec 3b): ``a, c_z, L``, eight. The approximate legs' point
  masses: ``a`` alone.
- ``D(J, J0) = tr(J0^-1 J) - log det(J0^-1 J) - 4`` is the log-determinant (Bregman) divergence
  between pseudo-inertias (Lee, Wensing, Park, IEEE RA-L 5(2), 2020): zero at the nominal body,
  independent of units, and it picks what the data cannot see (the cylinders' masses, the split
  of the legs' summed inertia between piston and cylinder, a body's inertia across the axis it
  turns about, ...) from the nominal model file. LAMBDA is small, so that wherever the data
  speak, they decide: the report gives how far ``K pi`` lands from ``pi_b_hat`` in sigmas.
- ``C^-1`` comes as a factor ``F`` (``F^T F = C^-1``, from the weighted regressor). Estimates
  whose sigmas are below SIGMA_FLOOR of their size (noise-free simulated data) have the
  covariance raised to that floor: the data term keeps a condition IPOPT can handle.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from tricept.derive import parameters as params
from tricept.errors import RunError
from tricept.model import Body, Model

LAMBDA = 1e-2
MARGIN = 1e-6  # eps / tr(S_c of the nominal body)
MARGIN_FLOOR = 1e-9  # kg m^2
SIGMA_FLOOR = 1e-9  # relative: sigma_i >= SIGMA_FLOOR * max(|pi_b_hat_i|, 1e-6 max |pi_b_hat|) in the data term
IPOPT_OPTIONS = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.max_iter": 3000,
                 "ipopt.tol": 1e-12, "ipopt.acceptable_tol": 1e-9}


@dataclass(frozen=True)
class Consistent:
    """The result: bodies of the model file, their standard parameters and what they mean for
    the base parameters."""

    bodies: dict[str, Body]  # the six arm bodies
    piston: tuple[float, float, tuple[float, ...]]  # (mass, com along the leg, inertia about com); com, inertia
    cylinder: tuple[float, float, tuple[float, ...]]  # are 0 and zeros for an approximate model
    pi: np.ndarray  # standard parameters
    k_pi: np.ndarray  # K pi: the base parameters of the consistent model
    z: np.ndarray  # (K pi - pi_b_hat) / sigma, per base parameter
    mahalanobis: float  # sqrt((K pi - pi_b_hat)^T C^-1 (K pi - pi_b_hat)), with the raw C
    divergence: float  # sum of D(J_b, J_b,nominal)
    status: str  # IPOPT's return status
    lam: float


def pseudo_inertia(m, h, inertia_origin):
    """``J = [[tr(I)/2 1 - I, h], [h^T, m]]`` (numpy or CasADi)."""
    lib = ca if isinstance(m, (ca.SX, ca.MX)) else np
    s = 0.5 * (inertia_origin[0, 0] + inertia_origin[1, 1] + inertia_origin[2, 2]) * lib.eye(3) - inertia_origin
    if lib is np:
        return np.block([[s, np.reshape(h, (3, 1))], [np.reshape(h, (1, 3)), np.array([[m]])]])
    return ca.vertcat(ca.horzcat(s, h), ca.horzcat(h.T, m))


def _body_blocks(model: Model) -> list[tuple[str, int, int]]:
    """(body, first index in pi, kind) with kind 10 (arm body), 8 (exact leg body), 1 (point mass)."""
    out, at = [], 0
    for b in params.ARM_BODIES:
        out.append((b, at, 10))
        at += 10
    kind = 1 if model.legs.exact is None else 8
    for b in ("piston", "cylinder"):
        out.append((b, at, kind))
        at += kind
    return out


def _nominal_moments(v: np.ndarray, kind: int) -> tuple[float, np.ndarray, np.ndarray]:
    """(m, c, S_c) of a body's standard parameters."""
    if kind == 1:
        return float(v[0]), np.zeros(3), np.zeros((3, 3))
    if kind == 8:
        v = np.concatenate([v[:1], [0.0, 0.0], v[1:]])
    m, h, i = params.from_vector(v)
    m = float(m)
    c = h / m if m > 0 else np.zeros(3)
    i_c = i - params.point_inertia(m, c)
    s_c = 0.5 * np.trace(i_c) * np.eye(3) - i_c
    return m, c, s_c


def _lower(entries) -> list:
    """Six numbers -> L (lower triangular, exp on the diagonal): l11, l21, l22, l31, l32, l33."""
    return [[entries[0], 0, 0], [entries[1], entries[2], 0], [entries[3], entries[4], entries[5]]]


def _initial(s_c: np.ndarray, eps: float) -> np.ndarray:
    """Six numbers of L with L L^T = S_c - eps 1 (or the nearest positive definite)."""
    w, v = np.linalg.eigh(0.5 * (s_c + s_c.T))
    floor = max(eps, 1e-6 * max(w.max(), 0.0), MARGIN_FLOOR)
    s = (v * np.maximum(w - eps, floor)) @ v.T
    chol = np.linalg.cholesky(s)
    return np.array([np.log(chol[0, 0]), chol[1, 0], np.log(chol[1, 1]), chol[2, 0], chol[2, 1], np.log(chol[2, 2])])


def consistent_parameters(model: Model, base, pi_b_hat: np.ndarray, info_factor: np.ndarray,
                          sigma: np.ndarray, lam: float = LAMBDA) -> Consistent:
    """The consistent standard parameters (module notes). ``base`` is
    :func:`tricept.derive.regressor.base_parameters` of ``model`` (the nominal model, whose
    bodies the regulariser pulls towards); ``info_factor`` is ``F`` with ``F^T F = C^-1`` and
    ``sigma`` the standard deviations of ``pi_b_hat``."""
    pi_nom = params.standard_values(model)
    pi_b_hat = np.asarray(pi_b_hat, float)
    sigma = np.asarray(sigma, float)
    scale = np.maximum(np.abs(pi_b_hat), 1e-6 * np.abs(pi_b_hat).max())
    floor = SIGMA_FLOOR * scale
    f = np.asarray(info_factor, float)
    if np.any(sigma < floor):
        # C + diag(floor^2): its inverse factor from the information form.
        cov = np.linalg.pinv(f.T @ f) + np.diag(floor ** 2)
        f = np.linalg.cholesky(np.linalg.inv(cov)).T

    theta_parts, x0_parts, pi_parts, div_terms, unpack = [], [], [], [], []
    for name, at, kind in _body_blocks(model):
        m0, c0, s0 = _nominal_moments(pi_nom[at:at + kind], kind)
        if kind == 1:
            th = ca.SX.sym(f"{name}_a")
            theta_parts.append(th)
            x0_parts.append([np.log(max(m0, 1e-6))])
            mass = ca.exp(th)
            pi_parts.append(mass)
            div_terms.append(mass / max(m0, 1e-6) - ca.log(mass / max(m0, 1e-6)) - 1.0)
            unpack.append((name, kind, None, None, None))
            continue
        eps = max(MARGIN * float(np.trace(s0)), MARGIN_FLOOR)
        n_c = 3 if kind == 10 else 1
        th = ca.SX.sym(name, 1 + n_c + 6)
        theta_parts.append(th)
        x0_parts.append(np.concatenate([[np.log(max(m0, 1e-6))], c0[:n_c] if kind == 10 else c0[2:], _initial(s0, eps)]))
        mass = ca.exp(th[0])
        com = th[1:4] if kind == 10 else ca.vertcat(0, 0, th[1])
        e = th[1 + n_c:]
        lo = _lower([e[0], e[1], e[2], e[3], e[4], e[5]])
        lmat = ca.SX.zeros(3, 3)
        for r in range(3):
            for c in range(r + 1):
                lmat[r, c] = ca.exp(lo[r][c]) if r == c else lo[r][c]
        s_c = ca.mtimes(lmat, lmat.T) + eps * ca.SX.eye(3)
        i_c = ca.trace(s_c) * ca.SX.eye(3) - s_c
        i_o = i_c + mass * (ca.dot(com, com) * ca.SX.eye(3) - ca.mtimes(com, com.T))
        h = mass * com
        entries = [i_o[r, c] for r, c in params.INERTIA_ENTRIES]
        if kind == 10:
            pi_parts.append(ca.vertcat(mass, h, *entries))
        else:
            pi_parts.append(ca.vertcat(mass, h[2], *entries))
        j = pseudo_inertia(mass, h, i_o)
        j0 = _nominal_pseudo(m0, c0, s0)
        j0_inv = np.linalg.inv(j0)
        log_det_j = ca.log(mass) + ca.log(ca.det(s_c))
        div_terms.append(ca.trace(ca.mtimes(ca.DM(j0_inv), j)) - log_det_j + np.linalg.slogdet(j0)[1] - 4.0)
        unpack.append((name, kind, mass, com, i_c))

    theta = ca.vertcat(*theta_parts)
    x0 = np.concatenate([np.ravel(p) for p in x0_parts])
    pi = ca.vertcat(*pi_parts)
    residual = ca.mtimes(ca.DM(f), ca.mtimes(ca.DM(base.matrix), pi) - ca.DM(pi_b_hat))
    divergence = ca.sum1(ca.vertcat(*div_terms))
    data = ca.sumsqr(residual)
    # Scale so that the objective starts near 1: IPOPT's tolerances are then relative.
    scale_obj = 1.0 / max(1.0, float(ca.Function("d", [theta], [data + lam * divergence])(x0)))
    solver = ca.nlpsol("consistent", "ipopt", {"x": theta, "f": scale_obj * (data + lam * divergence)}, IPOPT_OPTIONS)
    sol = solver(x0=x0)
    status = solver.stats().get("return_status", "unknown")
    x = np.array(sol["x"]).ravel()
    if not np.all(np.isfinite(x)):
        raise RunError(f"the physically consistent step failed: IPOPT returned {status} with non-finite parameters")
    evaluate = ca.Function("e", [theta], [pi, divergence] + [ca.vertcat(ca.vec(u[2]), u[3], ca.vec(u[4]))
                                                          for u in unpack if u[2] is not None])
    outs = evaluate(x)
    pi_val = np.array(outs[0]).ravel()
    div_val = float(outs[1])
    bodies, legs = {}, {}
    k = 2
    for name, kind, *_ in unpack:
        if kind == 1:
            at = dict((b, a) for b, a, _ in _body_blocks(model))[name]
            legs[name] = (float(pi_val[at]), 0.0, (0.0,) * 6)
            continue
        v = np.array(outs[k]).ravel()
        k += 1
        mass, com, i_c = float(v[0]), v[1:4], v[4:].reshape(3, 3)
        six = (i_c[0, 0], i_c[1, 1], i_c[2, 2], i_c[0, 1], i_c[0, 2], i_c[1, 2])
        six = tuple(float(s) for s in six)
        if kind == 10:
            bodies[name] = Body(mass, (float(com[0]), float(com[1]), float(com[2])), six)  # type: ignore[arg-type]
        else:
            legs[name] = (mass, float(com[2]), six)
    k_pi = base.matrix @ pi_val
    diff = k_pi - pi_b_hat
    maha = float(np.linalg.norm(np.asarray(info_factor, float) @ diff))
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(sigma > 0, diff / np.where(sigma > 0, sigma, 1.0), np.where(diff == 0, 0.0, np.inf))
    return Consistent(bodies, legs["piston"], legs["cylinder"], pi_val, k_pi, z, maha, div_val, str(status), lam)


def _nominal_pseudo(m0: float, c0: np.ndarray, s0: np.ndarray) -> np.ndarray:
    """The nominal body's pseudo-inertia, nudged to positive definite if it is not (a body of
    zero mass or a point mass in the nominal file)."""
    m0 = max(m0, 1e-6)
    j0 = np.block([[s0 + m0 * np.outer(c0, c0), m0 * c0[:, None]], [m0 * c0[None, :], np.array([[m0]])]])
    w = np.linalg.eigvalsh(j0)
    if w[0] <= 1e-9 * w[-1]:
        j0 = j0 + 1e-9 * w[-1] * np.eye(4)
    return j0
