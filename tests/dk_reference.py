"""Independent brute-force reference for the direct kinematics (DK) of the parallel part.

What it solves
--------------
``x_p = (alpha, beta, r)``, ``R_p = R_x(alpha) R_y(beta)``, ``p = R_p [0, 0, r]``; leg ``i`` has
the base point ``a_i`` (base frame) and the platform point ``b_i`` (platform frame), and its
length is ``q_i = || R_p (b_i + r e_z) - a_i ||``. :func:`brute_force_dk` returns every real
``x_p`` it can find with ``k(x_p) = q``, alpha and beta in (-pi, pi], r of either sign.

How it works
------------
1. Bound the search box. ``|p| = |r|`` and ``|R_p b_i| = |b_i|``, so any solution has
   ``|r| <= q_i + |a_i| + |b_i|`` for every leg; ``r_max = 1.02 * min_i(q_i + |a_i| + |b_i|)``
   is therefore a rigorous bound, and the starts fill the whole box
   ``(-pi, pi] x (-pi, pi] x [-r_max, r_max]``, i.e. the full solution set's domain.
2. Starts: ``starts = N`` (default 32768) builds a jittered stratified grid, ``n x n x n`` cells
   with ``n = round(N ** (1/3))`` (32 x 32 x 32 by default: cells of 0.196 rad x 0.196 rad x
   ``2 r_max / 32``, about 0.12 m on the shipped model), one uniformly random start per cell
   (``seed``). An explicit ``(m, 3)`` array of starts is also accepted.
3. Damped Newton, all starts in lock-step as numpy arrays, on the squared equations
   ``g_i = (|l_i|^2 - q_i^2) / 2`` with ``l_i = R_p (b_i + r e_z) - a_i`` (polynomial in r and
   trigonometric in the angles, so nothing blows up at ``l_i = 0``), with the analytic
   Jacobian ``dg_i/dx = l_i . dl_i/dx`` written out below from the formulas above. The 3x3
   systems are solved by the adjugate (Cramer), so a start at a singular Jacobian does not
   stop the batch (it takes a short steepest-descent step instead). Each step is clipped (at
   most 0.5 rad in either angle, at most ``0.2 r_max`` in r) and then backtracked (halving, up
   to 8 times) until the merit ``sum g_i^2`` decreases. A start leaves the active set when it
   has converged, when no backtracked step decreases its merit (stalled), or when its merit
   has not dropped fourfold over 5 iterations (stagnating at a non-zero local minimum of the
   merit, typically the shadow of a pair of complex solutions); at most 60 iterations.
4. Polish: the points whose merit reached 1e-14 get 4 plain Newton steps on the leg residual
   itself ``f_i = |l_i| - q_i``; a point is kept only if ``max_i |f_i| <= 1e-12`` m (``tol``).
5. Angles are wrapped to (-pi, pi]; points are deduplicated with an angle-wrapping distance
   (max-norm, ``dedup_tol = 1e-8``), one representative per solution (the one with the
   smallest residual), and sorted by alpha.

Cost: the default 32768 starts take about 0.6-1.1 s on an idle core (numpy only, single
threaded), about 2 s on a busy machine; 200 000 starts about 5-13 s.

Why it is independent of the code under test
--------------------------------------------
``brute_force_dk`` uses numpy only: it imports nothing from ``tricept`` (not ``tricept.model.pose``,
nor the model loader: it takes plain arrays; the self-check below reads the model files with
``tomllib``), it writes its own residual and Jacobian from the definition of ``k`` above, and
it uses no elimination, resultant or polynomial at all, unlike a solver that reduces the
system to a univariate polynomial. A bug in an elimination (a lost factor, a spurious root, a
missing root, a branch of beta taken wrongly, a real alpha whose beta is complex) cannot be
repeated here.

Limits and coverage
-------------------
A multi-start method can miss a solution whose basin of attraction is smaller than the start
spacing (one cell is 0.196 rad x 0.196 rad x 2 r_max / 32), e.g. one of two solutions that
nearly coincide next to a singular pose; it proves nothing about solutions it does not find.
Coverage was checked on every case of ``tests/dk_cases.json`` (``full_output=True`` also
returns how many starts converged to each solution): every solution is reached from at least
295 of the 32768 default starts (at least 947 in the two near-singular cases, whose two close
solutions are 2e-3 apart), the same solution set comes out of 8 000 starts (seed 2) and of
200 000 starts (seed 1), and the number and the alphas of the solutions agree with the real
roots of the alpha resultant (a separate, elimination-based count used only to cross-check).
The true pose that generated ``q`` is always among the solutions (``python
tests/dk_reference.py`` re-checks all this). A solution reached from only a handful of starts
would be a warning that the grid is too coarse for that case: rerun with more starts.
"""

from __future__ import annotations

import numpy as np

TWO_PI = 2.0 * np.pi


def wrap(angle):
    """Angle(s) in (-pi, pi]."""
    return np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), TWO_PI)


def _legs(a, b, x, derivs=True):
    """Leg vectors ``l`` (m, 3, 3) and (``derivs``) their derivatives w.r.t. alpha, beta, r,
    each (m, 3, 3)."""
    ca, sa = np.cos(x[:, 0])[:, None], np.sin(x[:, 0])[:, None]
    cb, sb = np.cos(x[:, 1])[:, None], np.sin(x[:, 1])[:, None]
    cx, cy = b[None, :, 0], b[None, :, 1]
    cz = b[None, :, 2] + x[:, 2][:, None]          # c_i = b_i + r e_z, (m, 3)
    # R_x(a) R_y(b) = [[cb, 0, sb], [sa sb, ca, -sa cb], [-ca sb, sa, ca cb]]
    u = cb * cx + sb * cz                          # (R_y c)_x
    w = -sb * cx + cb * cz                         # (R_y c)_z
    px = u
    py = ca * cy - sa * w
    pz = sa * cy + ca * w
    l = np.stack([px - a[None, :, 0], py - a[None, :, 1], pz - a[None, :, 2]], axis=-1)
    if not derivs:
        return l
    zero = np.zeros_like(px)
    d_alpha = np.stack([zero, -pz, py], axis=-1)   # d(R_x v)/d alpha = e_x x (R_x v)
    d_beta = np.stack([w, sa * u, -ca * u], axis=-1)   # R_x d(R_y c)/d beta, d(R_y c) = (w, 0, -u)
    ez = np.stack([np.broadcast_to(sb, px.shape), np.broadcast_to(-sa * cb, px.shape),
                   np.broadcast_to(ca * cb, px.shape)], axis=-1)  # R_p e_z
    return l, d_alpha, d_beta, ez


def _residual(a, b, q2, x):
    l = _legs(a, b, x, derivs=False)
    return 0.5 * (np.einsum("mij,mij->mi", l, l) - q2)


def _jacobian(a, b, q2, x):
    """``g`` (m, 3) and ``dg/dx`` (m, 3, 3)."""
    l, da, db, dr = _legs(a, b, x)
    g = 0.5 * (np.einsum("mij,mij->mi", l, l) - q2)
    jac = np.stack([np.einsum("mij,mij->mi", l, da), np.einsum("mij,mij->mi", l, db),
                    np.einsum("mij,mij->mi", l, dr)], axis=-1)
    return g, jac


def _solve3(jac, rhs):
    """Batched 3x3 solve by the adjugate; returns (x, det)."""
    c0 = np.cross(jac[:, 1], jac[:, 2])
    c1 = np.cross(jac[:, 2], jac[:, 0])
    c2 = np.cross(jac[:, 0], jac[:, 1])
    det = np.einsum("mi,mi->m", jac[:, 0], c0)
    adj_t = np.stack([c0, c1, c2], axis=-1)       # columns: inverse = adj_t / det
    with np.errstate(divide="ignore", invalid="ignore"):
        sol = np.einsum("mij,mj->mi", adj_t, rhs) / det[:, None]
    return sol, det


def _newton_phase(a, b, q2, x, r_max, iters, check_every=5, min_gain=0.25):
    """Damped Newton with step clipping and backtracking; returns the final points and merit.

    A start leaves the active set when it has converged (merit below 1e-26), when no
    backtracked step decreases its merit (stalled), or when its merit has not dropped by a
    factor ``1 / min_gain`` over ``check_every`` iterations (stagnating near a non-zero local
    minimum of the merit, typically the shadow of a complex solution)."""
    x = x.copy()
    merit = np.full(len(x), np.inf)
    active = np.arange(len(x))
    checkpoint = np.full(len(x), np.inf)
    max_step = np.array([0.5, 0.5, 0.2 * r_max])
    for it in range(iters):
        if active.size == 0:
            break
        xa = x[active]
        g, jac = _jacobian(a, b, q2, xa)
        phi = np.einsum("mi,mi->m", g, g)
        merit[active] = phi
        done = phi < 1e-26
        slow = np.zeros_like(done)
        if it and it % check_every == 0:
            slow = ~done & (phi > 1e-20) & (phi > min_gain * checkpoint[active])
            checkpoint[active] = phi
        go = ~done & ~slow
        active, xa, g, jac, phi = active[go], xa[go], g[go], jac[go], phi[go]
        if active.size == 0:
            break
        step, det = _solve3(jac, -g)
        bad = ~np.all(np.isfinite(step), axis=1) | (np.abs(det) < 1e-300)
        if np.any(bad):   # singular Jacobian: steepest descent on the merit instead
            grad = np.einsum("mji,mj->mi", jac[bad], g[bad])
            step[bad] = -grad / (np.linalg.norm(grad, axis=1, keepdims=True) + 1e-300) * 0.1
        scale = np.min(np.minimum(1.0, max_step / (np.abs(step) + 1e-300)), axis=1)
        step *= scale[:, None]
        t = np.ones(len(xa))
        accepted = np.zeros(len(xa), dtype=bool)
        trial = xa.copy()
        for _ in range(9):
            todo = ~accepted
            if not np.any(todo):
                break
            cand = xa[todo] + t[todo, None] * step[todo]
            gc = _residual(a, b, q2, cand)
            ok = np.einsum("mi,mi->m", gc, gc) < phi[todo]
            idx = np.flatnonzero(todo)
            trial[idx[ok]] = cand[ok]
            accepted[idx[ok]] = True
            t[idx[~ok]] *= 0.5
        x[active[accepted]] = trial[accepted]
        active = active[accepted]                  # the others stalled
    else:
        if active.size:
            merit[active] = np.einsum("mi,mi->m", *(2 * [_residual(a, b, q2, x[active])]))
    return x, merit


def _polish(a, b, q, x, iters=4):
    """Plain Newton on ``f_i = |l_i| - q_i``; returns points and ``max_i |f_i|``."""
    for _ in range(iters):
        l, da, db, dr = _legs(a, b, x)
        n = np.linalg.norm(l, axis=-1)
        f = n - q[None, :]
        u = l / n[..., None]
        jac = np.stack([np.einsum("mij,mij->mi", u, da), np.einsum("mij,mij->mi", u, db),
                        np.einsum("mij,mij->mi", u, dr)], axis=-1)
        step, _ = _solve3(jac, -f)
        step = np.where(np.isfinite(step), step, 0.0)
        x = x + step
    l = _legs(a, b, x, derivs=False)
    res = np.max(np.abs(np.linalg.norm(l, axis=-1) - q[None, :]), axis=1)
    return x, res


def _distance(x, y):
    """Max-norm distance with angle wrapping, between rows of x (m, 3) and one point y (3,)."""
    d = np.abs(x - y)
    d[:, :2] = np.abs(wrap(d[:, :2]))
    return np.max(d, axis=1)


def start_grid(n_total: int, r_max: float, seed: int = 0) -> np.ndarray:
    """Jittered stratified starts: ``n^3`` cells over (-pi, pi]^2 x [-r_max, r_max], one random
    start in each, ``n = round(n_total ** (1/3))``."""
    n = max(2, int(round(n_total ** (1.0 / 3.0))))
    rng = np.random.default_rng(seed)
    idx = np.stack(np.meshgrid(np.arange(n), np.arange(n), np.arange(n), indexing="ij"), -1).reshape(-1, 3)
    u = (idx + rng.random(idx.shape)) / n
    lo = np.array([-np.pi, -np.pi, -r_max])
    hi = np.array([np.pi, np.pi, r_max])
    return lo + u * (hi - lo)


def brute_force_dk(base_joints, platform_joints, q, starts=32768, seed=0, tol=1e-12,
                   dedup_tol=1e-8, iters=60, full_output=False):
    """Every real DK solution found by dense multi-start Newton, rows ``(alpha, beta, r)``
    sorted by alpha.

    ``starts``: a total count for :func:`start_grid` or an explicit ``(m, 3)`` array.
    With ``full_output=True`` returns ``(solutions, hits, residuals)``: how many starts
    converged to each solution and each solution's ``max_i | |l_i| - q_i |``.
    """
    a = np.asarray(base_joints, dtype=float).reshape(3, 3)
    b = np.asarray(platform_joints, dtype=float).reshape(3, 3)
    q = np.asarray(q, dtype=float).reshape(3)
    q2 = q * q
    r_max = 1.02 * float(np.min(q + np.linalg.norm(a, axis=1) + np.linalg.norm(b, axis=1)))
    if np.isscalar(starts) or np.ndim(starts) == 0:
        x0 = start_grid(int(starts), r_max, seed)
    else:
        x0 = np.asarray(starts, dtype=float).reshape(-1, 3)
    x, merit = _newton_phase(a, b, q2, x0, r_max, iters)
    cand = x[merit < 1e-14]                       # |g| < 1e-7: inside Newton's quadratic basin
    if len(cand):
        cand, res = _polish(a, b, q, cand)
        good = np.isfinite(res) & (res <= tol)
        cand, res = cand[good], res[good]
    else:
        res = np.zeros(0)
    cand[:, :2] = wrap(cand[:, :2])
    # Deduplicate: bucket by rounding (cheap), then merge buckets' representatives properly.
    order = np.argsort(res, kind="stable")
    cand, res = cand[order], res[order]
    sols, hits, sres = [], [], []
    if len(cand):
        keys = np.round(cand / 1e-9).astype(np.int64)   # a bucket spans < dedup_tol
        _, first, counts = np.unique(keys, axis=0, return_index=True, return_counts=True)
        for i in np.argsort(first):
            y = cand[first[i]]
            if sols:
                d = _distance(np.array(sols), y)
                j = int(np.argmin(d))
                if d[j] <= dedup_tol:
                    hits[j] += int(counts[i])
                    continue
            sols.append(y.copy())
            hits.append(int(counts[i]))
            sres.append(float(res[first[i]]))
    sols = np.array(sols, dtype=float).reshape(-1, 3)
    order = np.argsort(sols[:, 0], kind="stable")
    sols, hits, sres = sols[order], np.array(hits, dtype=int)[order], np.array(sres)[order]
    if full_output:
        return sols, hits, sres
    return sols


def leg_lengths(base_joints, platform_joints, x_p) -> np.ndarray:
    """``k(x_p)`` from the same independent formulas (for building test cases)."""
    a = np.asarray(base_joints, dtype=float).reshape(3, 3)
    b = np.asarray(platform_joints, dtype=float).reshape(3, 3)
    l = _legs(a, b, np.asarray(x_p, dtype=float).reshape(1, 3), derivs=False)[0]
    return np.linalg.norm(l, axis=1)


def contains(solutions, x_p, tol: float = 1e-8) -> bool:
    """Whether ``x_p`` (angles wrapped) is one of ``solutions``."""
    sols = np.asarray(solutions, dtype=float).reshape(-1, 3)
    if not len(sols):
        return False
    y = np.array(x_p, dtype=float)
    y[:2] = wrap(y[:2])
    return bool(np.min(_distance(sols, y)) <= tol)


def _self_check(cases_path=None) -> int:
    """Re-solve every case of ``tests/dk_cases.json`` (model files read with ``tomllib``)."""
    import json
    import time
    import tomllib
    from pathlib import Path

    root = Path(__file__).resolve().parent.parent
    cases = json.loads(Path(cases_path or root / "tests" / "dk_cases.json").read_text())
    failures = 0
    for k, case in enumerate(cases):
        with open(root / case["model"], "rb") as fh:
            geometry = tomllib.load(fh)["geometry"]
        a, b = geometry["base_joints"], geometry["platform_joints"]
        q = np.array(case["q"])
        t0 = time.perf_counter()
        sols, hits, res = brute_force_dk(a, b, q, full_output=True)
        dt = time.perf_counter() - t0
        ref = np.array(case["solutions"])
        ok = (len(sols) == case["n_solutions"] == len(ref) and contains(sols, case["x_p_true"])
              and np.max(np.abs(leg_lengths(a, b, case["x_p_true"]) - q)) <= 1e-12
              and all(contains(sols, x, 1e-9) for x in ref))
        failures += not ok
        print(f"case {k:2d} {case['model']:30s} n={len(sols):2d} min hits {hits.min():5d} "
              f"max residual {res.max():.1e} m  {dt:.2f} s  {'ok' if ok else 'MISMATCH'}")
    return failures


if __name__ == "__main__":
    raise SystemExit(1 if _self_check() else 0)
