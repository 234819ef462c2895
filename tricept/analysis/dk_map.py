"""``tricept dk-map``: the number of direct-kinematics solutions over a slice of the workspace,
for designers (docs/direct_kinematics.md, section 5, shows the results for the shipped model).

Slice: ``(alpha, beta)`` on an ``n x n`` grid at the home pose's ``r``. The slice is a square
centred on the home pose: its half-width covers the connected region around home where the
pose is within the leg limits (found on a scan of the whole torus at that r) plus a margin, and
is widened, up to pi, until it also reaches the nearest point of the parallel singular set
``det J_p^-1 = 0`` (plus the margin), so that the plots show where the assembly modes meet.

For each grid point ``x_p``: ``q_p = k(x_p)``, every real solution by the C solver
(``th_dk_solve``), the number of them and of those within the limits, ``det J_p^-1(x_p)``, and
the distance (max-norm over ``(alpha, beta, r)``, angles wrapped, rad and m mixed) from the
query pose to the nearest OTHER solution: how close the nearest other assembly mode is (it goes
to zero on the singular set, where two solutions coalesce). The query pose itself must be among
the solutions; a grid point where it is not is listed in the JSON as a solver failure.

A 1D sweep follows the chord of the slice through home towards the nearest singular point:
the number of solutions and the alpha of every solution along it (two branches meet at the
singular set; where the count changes, two other solutions meet and turn complex).

Every number goes to ``dk_map.json`` and the plots to PNG files in the output folder.
"""

from __future__ import annotations

import json
import math
import time
from pathlib import Path
from typing import Callable

import numpy as np

from tricept.errors import InputError
from tricept.io.provenance import json_safe, measured_stamp
from tricept.model import Geometry, Model, load_model, pose
from tricept.native.dk import solve
from tricept.native.harness_lib import HarnessError, load_harness

SCAN = 181  # points per axis of the torus scan that finds the limits region and the singular set
FINE = 241  # points per axis of the vectorised grid behind the contours
SWEEP = 401  # points of the 1D sweep
MARGIN_MIN = 0.15  # rad: the least margin around the limits region and the singular point
MARGIN_REL = 0.25  # margin as a fraction of the limits region's half-width
QUERY_TOL = 1e-6  # the query pose is "found" if a solution is this close (max-norm)
DPI = 100


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def pose_distance(x, y) -> float:
    """Max-norm distance of two x_p = (alpha, beta, r), the angles wrapped (rad and m)."""
    return float(max(abs(_wrap(x[0] - y[0])), abs(_wrap(x[1] - y[1])), abs(x[2] - y[2])))


def kinematics_grid(geom: Geometry, alpha, beta, r) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised ``q_p = k(x_p)`` (shape (..., 3)) and ``det J_p^-1`` (shape (...)) over broadcast
    arrays alpha, beta, r: the same formulas as :func:`tricept.model.pose.leg_lengths` and
    :func:`tricept.model.pose.jac_p_inv` (the tests compare them)."""
    a, b, r = np.broadcast_arrays(np.asarray(alpha, float), np.asarray(beta, float), np.asarray(r, float))
    ca, sa, cb, sb = np.cos(a), np.sin(a), np.cos(b), np.sin(b)
    z = np.zeros_like(a)
    rp = np.stack([np.stack([cb, z, sb], -1), np.stack([sa * sb, ca, -sa * cb], -1),
                   np.stack([-ca * sb, sa, ca * cb], -1)], -2)
    ra = np.stack([np.stack([z, z, z], -1), np.stack([ca * sb, -sa, -ca * cb], -1),
                   np.stack([sa * sb, ca, -sa * cb], -1)], -2)
    rb = np.stack([np.stack([-sb, z, cb], -1), np.stack([sa * cb, z, sa * sb], -1),
                   np.stack([-ca * cb, z, -ca * sb], -1)], -2)
    q = np.empty(a.shape + (3,))
    jac = np.empty(a.shape + (3, 3))
    for i in range(3):
        v = np.stack([z + geom.platform_joints[i][0], z + geom.platform_joints[i][1],
                      r + geom.platform_joints[i][2]], -1)
        lv = np.einsum("...mk,...k->...m", rp, v) - np.array(geom.base_joints[i])
        qi = np.linalg.norm(lv, axis=-1)
        q[..., i] = qi
        jac[..., i, 0] = np.einsum("...m,...m->...", lv, np.einsum("...mk,...k->...m", ra, v)) / qi
        jac[..., i, 1] = np.einsum("...m,...m->...", lv, np.einsum("...mk,...k->...m", rb, v)) / qi
        jac[..., i, 2] = np.einsum("...m,...m->...", lv, rp[..., :, 2]) / qi
    return q, np.linalg.det(jac)


def limits_margin(model: Model, q: np.ndarray, r) -> np.ndarray:
    """Smallest distance (m) to a leg or radial limit: >= 0 exactly where x_p is within them."""
    lo, hi = model.limits.leg_length
    rlo, rhi = model.limits.radial_length
    m = np.minimum(q - lo, hi - q).min(axis=-1)
    r = np.broadcast_to(np.asarray(r, float), m.shape)
    return np.minimum(m, np.minimum(r - rlo, rhi - r))


def passive_margin(model: Model, alpha, beta, r) -> np.ndarray:
    """Smallest amount (rad) by which every passive joint's swing from home stays below
    ``limits.cardan`` and ``limits.spherical`` (inf without them): >= 0 exactly where x_p's passive
    joints are within their limits (spec section 4)."""
    lim = model.limits
    cardan, spherical = pose.passive_angles_grid(model.geometry, model.home[:3], alpha, beta, r)
    out = np.full(cardan.shape[:-1], np.inf)
    for bound, angles in ((lim.cardan, cardan), (lim.spherical, spherical)):
        if bound is not None:
            out = np.minimum(out, np.where(np.isnan(angles), -np.inf, bound - angles).min(axis=-1))
    return out


def _component(mask: np.ndarray, start: tuple[int, int]) -> np.ndarray:
    """The 4-connected component of ``mask`` containing ``start`` (no wrap-around)."""
    out = np.zeros_like(mask)
    if not mask[start]:
        return out
    stack = [start]
    out[start] = True
    ni, nj = mask.shape
    while stack:
        i, j = stack.pop()
        for di, dj in ((1, 0), (-1, 0), (0, 1), (0, -1)):
            k, l = i + di, j + dj
            if 0 <= k < ni and 0 <= l < nj and mask[k, l] and not out[k, l]:
                out[k, l] = True
                stack.append((k, l))
    return out


def choose_slice(model: Model) -> dict:
    """The slice's half-width about the home (alpha, beta) (module docstring), and the nearest
    singular point found on the scan (None if the scan saw no sign change of det J_p^-1)."""
    a0, b0, r0 = model.home[:3]
    offs = np.linspace(-np.pi, np.pi, SCAN)
    step = offs[1] - offs[0]
    db, da = np.meshgrid(offs, offs, indexing="ij")  # [beta index, alpha index]
    q, det = kinematics_grid(model.geometry, a0 + da, b0 + db, r0)
    inside = _component(limits_margin(model, q, r0) >= 0, (SCAN // 2, SCAN // 2))
    if inside.any():
        extent = float(max(np.abs(da[inside]).max(), np.abs(db[inside]).max())) + step
    else:  # the home pose is on the boundary of the limits: a small slice about it
        extent = step
    margin = max(MARGIN_MIN, MARGIN_REL * extent)
    half = extent + margin
    # sign changes of det between scan neighbours: the singular set, located at the midpoint
    sing = []
    for axis in (0, 1):
        s = np.sign(det)
        change = (s != np.roll(s, -1, axis=axis))
        if axis == 0:
            change[-1, :] = False
        else:
            change[:, -1] = False
        ii, jj = np.nonzero(change)
        ii2, jj2 = (ii + (axis == 0), jj + (axis == 1))
        sing += list(zip((da[ii, jj] + da[ii2, jj2]) / 2, (db[ii, jj] + db[ii2, jj2]) / 2))
    nearest = None
    if sing:
        pts = np.array(sing)
        k = int(np.argmin(np.abs(pts).max(axis=1)))
        nearest = (float(pts[k, 0]), float(pts[k, 1]))
        half = max(half, float(np.abs(pts[k]).max()) + margin)
    half = min(half, math.pi)
    return {"half_width": float(half), "limits_extent": float(extent), "margin": float(margin),
            "nearest_singular_offset": nearest}


def _sweep_line(half: float, direction: np.ndarray) -> tuple[np.ndarray, float]:
    """Parameters s (rad, signed distance from home along the unit ``direction``) of the chord
    of the square slice through home."""
    with np.errstate(divide="ignore"):
        lim = np.where(np.abs(direction) > 1e-12, half / np.abs(direction), np.inf)
    s_max = float(lim.min())
    return np.linspace(-s_max, s_max, SWEEP), s_max


def _home_choice(sols, flags, home) -> int:
    """Index of the solution th_cldk_init_from_legs starts from without a hint: of those within
    the limits, the nearest the home pose (Euclidean over (alpha, beta, r), angles wrapped); -1
    if none is within."""
    best, best_d = -1, math.inf
    for k, (x, f) in enumerate(zip(sols, flags)):
        if f:
            d = math.hypot(_wrap(x[0] - home[0]), _wrap(x[1] - home[1]), x[2] - home[2])
            if d < best_d:
                best, best_d = k, d
    return best


def _solve_point(h, x: np.ndarray, q: np.ndarray, home) -> dict:
    t0 = time.thread_time_ns()
    try:
        res = solve(h, q)
    except HarnessError as exc:
        return {"error": str(exc), "ns": time.thread_time_ns() - t0}
    ns = time.thread_time_ns() - t0
    sols = [s.x_p for s in res.solutions]
    flags = [s.within_limits for s in res.solutions]
    d = [pose_distance(x, s) for s in sols]
    k = int(np.argmin(d)) if d else -1
    found = bool(d) and d[k] <= QUERY_TOL
    others = [v for j, v in enumerate(d) if j != k] if found else d
    others_in = [v for j, v in enumerate(d) if (j != k or not found) and flags[j]]
    return {"n": len(sols), "within": int(sum(flags)), "found": found, "query_distance": d[k] if d else math.inf,
            "query_flag": flags[k] if found else None, "nearest_other": min(others) if others else math.inf,
            "nearest_other_within": min(others_in) if others_in else math.inf, "solutions": sols, "flags": flags,
            "ns": ns, "tail": res.tail, "max_residual": res.max_residual,
            "home_rule_picks_query": found and _home_choice(sols, flags, home) == k}


def _stats(values) -> dict | None:
    v = np.asarray([x for x in values if np.isfinite(x)], float)
    if not len(v):
        return None
    return {"min": float(v.min()), "median": float(np.median(v)), "max": float(v.max())}


def _hist(values) -> dict:
    keys, counts = np.unique(np.asarray(values, int), return_counts=True)
    return {str(int(k)): int(c) for k, c in zip(keys, counts)}


def _sig(values, digits: int = 6):
    """Nested lists of ``values`` rounded to ``digits`` significant digits (NaN, inf kept): the
    JSON's large arrays, to keep the file small."""
    return np.vectorize(lambda v: float(f"{v:.{digits}g}") if np.isfinite(v) else v, otypes=[float])(
        np.asarray(values, float)).tolist()


def dumps(value, level: int = 0) -> str:
    """JSON like ``json.dumps(indent=1)``, but a list of scalars (a row of the grid, one
    solution) on one line."""
    pad, inner = " " * level, " " * (level + 1)
    if isinstance(value, dict):
        if not value:
            return "{}"
        items = [f"{inner}{json.dumps(k)}: {dumps(v, level + 1)}" for k, v in value.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    if isinstance(value, list):
        if all(not isinstance(v, (list, dict)) for v in value):
            return "[" + ", ".join(json.dumps(v) for v in value) + "]"
        return "[\n" + ",\n".join(inner + dumps(v, level + 1) for v in value) + "\n" + pad + "]"
    return json.dumps(value)


def run_dk_map(model_path: str | None, out: Path, n: int = 61, progress: Callable[[str], None] = lambda m: None) -> dict:
    """The map (module docstring) of the model file ``model_path`` (None: the shipped model) on an
    n x n grid: PNG plots and ``dk_map.json`` written into ``out``; returns the JSON's dict."""
    t_start = time.perf_counter()
    if n < 3:
        raise InputError(f"n = {n}: must be at least 3")
    model = load_model(model_path)
    out = Path(out)
    h = load_harness(model, progress)
    geom = model.geometry
    a0, b0, r0 = (float(v) for v in model.home[:3])

    sl = choose_slice(model)
    half = sl["half_width"]
    alphas = a0 + np.linspace(-half, half, n)
    betas = b0 + np.linspace(-half, half, n)
    progress(f"dk-map of model '{model.name}': {n}x{n} grid, alpha in [{alphas[0]:.3f}, {alphas[-1]:.3f}], "
             f"beta in [{betas[0]:.3f}, {betas[-1]:.3f}] rad, r = {r0:g} m")

    bb, aa = np.meshgrid(betas, alphas, indexing="ij")  # [beta index, alpha index]
    q_grid, det_grid = kinematics_grid(geom, aa, bb, r0)
    passive_grid = passive_margin(model, aa, bb, r0)
    inside_grid = (limits_margin(model, q_grid, r0) >= 0) & (passive_grid >= 0)

    shape = (n, n)
    n_real = np.full(shape, -1, int)
    n_within = np.full(shape, -1, int)
    nearest = np.full(shape, np.nan)
    nearest_within = np.full(shape, np.nan)
    picks = np.zeros(shape, bool)
    times, failures, not_found, flag_mismatch = [], [], [], []
    worst_tail = worst_residual = 0.0
    total, done, next_report = n * n, 0, 0.1
    for i in range(n):
        for j in range(n):
            x = np.array([aa[i, j], bb[i, j], r0])
            pt = _solve_point(h, x, q_grid[i, j], model.home)
            times.append(pt["ns"])
            where = {"i_beta": i, "j_alpha": j, "x_p": x.tolist(), "q_p": q_grid[i, j].tolist()}
            if "error" in pt:
                failures.append({**where, "error": pt["error"]})
            else:
                n_real[i, j], n_within[i, j] = pt["n"], pt["within"]
                nearest[i, j], nearest_within[i, j] = pt["nearest_other"], pt["nearest_other_within"]
                picks[i, j] = pt["home_rule_picks_query"]
                worst_tail, worst_residual = max(worst_tail, pt["tail"]), max(worst_residual, pt["max_residual"])
                if not pt["found"]:
                    not_found.append({**where, "nearest_solution_distance": pt["query_distance"],
                                      "n_solutions": pt["n"], "solutions": [list(s) for s in pt["solutions"]]})
                elif pt["query_flag"] != bool(inside_grid[i, j]) and abs(limits_margin(model, q_grid[i, j], r0)) > 1e-12 \
                        and abs(passive_grid[i, j]) > 1e-9:
                    flag_mismatch.append({**where, "solver_within": pt["query_flag"],
                                          "python_within": bool(inside_grid[i, j])})
            done += 1
            if done >= next_report * total or done == total:
                progress(f"  {done}/{total} grid points ({100 * done // total}%)")
                next_report += 0.1

    ok = n_real >= 0
    ins = inside_grid & ok
    # the home pose's grid point, if on the grid
    home_index = None
    ja, ib = int(np.argmin(np.abs(alphas - a0))), int(np.argmin(np.abs(betas - b0)))
    if abs(alphas[ja] - a0) < 1e-12 and abs(betas[ib] - b0) < 1e-12:
        home_index = {"i_beta": ib, "j_alpha": ja, "n_real": int(n_real[ib, ja]), "n_within": int(n_within[ib, ja])}

    # 1D sweep: the chord through home towards the nearest singular point (else along alpha)
    off = sl["nearest_singular_offset"]
    direction = np.array(off if off is not None and np.hypot(*off) > 0 else (1.0, 0.0))
    direction = direction / np.linalg.norm(direction)
    s_vals, s_max = _sweep_line(half, direction)
    sw_a, sw_b = a0 + s_vals * direction[0], b0 + s_vals * direction[1]
    sw_q, sw_det = kinematics_grid(geom, sw_a, sw_b, r0)
    sw_inside = (limits_margin(model, sw_q, r0) >= 0) & (passive_margin(model, sw_a, sw_b, r0) >= 0)
    sweep_points = []
    for k in range(SWEEP):
        x = np.array([sw_a[k], sw_b[k], r0])
        pt = _solve_point(h, x, sw_q[k], model.home)
        if "error" in pt:
            failures.append({"sweep_s": float(s_vals[k]), "x_p": x.tolist(), "q_p": sw_q[k].tolist(),
                             "error": pt["error"]})
            sweep_points.append(None)
            continue
        if not pt["found"]:
            not_found.append({"sweep_s": float(s_vals[k]), "x_p": x.tolist(), "q_p": sw_q[k].tolist(),
                              "nearest_solution_distance": pt["query_distance"], "n_solutions": pt["n"],
                              "solutions": [list(s) for s in pt["solutions"]]})
        sweep_points.append(pt)
    sw_n = [p["n"] if p else None for p in sweep_points]
    changes = [{"s": float((s_vals[k] + s_vals[k + 1]) / 2), "from": sw_n[k], "to": sw_n[k + 1]}
               for k in range(SWEEP - 1) if sw_n[k] is not None and sw_n[k + 1] is not None and sw_n[k] != sw_n[k + 1]]
    sw_sign = np.sign(sw_det)
    singular_s = [float(s_vals[k] - sw_det[k] * (s_vals[k + 1] - s_vals[k]) / (sw_det[k + 1] - sw_det[k]))
                  for k in range(SWEEP - 1) if sw_sign[k] != sw_sign[k + 1]]
    sweep = {"direction": direction.tolist(), "s_range": [-s_max, s_max], "n_points": SWEEP,
             "s": s_vals.tolist(), "n_real": sw_n, "n_within": [p["within"] if p else None for p in sweep_points],
             "det_J_p_inv": _sig(sw_det), "x_p_within_limits": sw_inside.tolist(),
             "nearest_other": [float(f"{p['nearest_other']:.6g}") if p else None for p in sweep_points],
             "solutions": [[[*_sig(x, 10), bool(f)] for x, f in zip(p["solutions"], p["flags"])] if p else None
                           for p in sweep_points],
             "count_changes": changes, "singular_s": singular_s,
             "nearest_other_stats": _stats([p["nearest_other"] for p in sweep_points if p])}

    ns = np.array(times, float)
    result = {
        "model": {"name": model.name, "sha256": model.sha256,
                  "file": str(model_path) if model_path else "tricept/models/tricept.toml"},
        "slice": {"r": r0, "home_alpha_beta": [a0, b0], "n": n, **sl,
                  "alpha": alphas.tolist(), "beta": betas.tolist(),
                  "layout": "2D arrays are [beta index][alpha index]"},
        "grid": {"n_real": n_real.tolist(), "n_within": n_within.tolist(), "x_p_within_limits": inside_grid.tolist(),
                 "det_J_p_inv": _sig(det_grid), "nearest_other": _sig(nearest),
                 "nearest_other_within": _sig(nearest_within), "home_rule_picks_query": picks.tolist()},
        "histogram_n_real": _hist(n_real[ok]),
        "histogram_n_within": _hist(n_within[ok]),
        "histogram_n_real_within_region": _hist(n_real[ins]),
        "histogram_n_within_within_region": _hist(n_within[ins]),
        "max_n_real": int(n_real[ok].max()) if ok.any() else None,
        "min_n_real": int(n_real[ok].min()) if ok.any() else None,
        "within_region": {
            "grid_points": int(ins.sum()),
            "n_real": _stats(n_real[ins]), "n_within": _stats(n_within[ins]),
            "nearest_other": _stats(nearest[ins]), "nearest_other_within": _stats(nearest_within[ins]),
            "abs_det_J_p_inv": _stats(np.abs(det_grid[ins])),
            "home_rule_picks_query": int(picks[ins].sum()),
            "det_sign_changes": bool(ins.any() and np.sign(det_grid[ins]).min() != np.sign(det_grid[ins]).max()),
        },
        "home": home_index,
        "sweep": sweep,
        "timing_us": {"per_solve_median": float(np.median(ns) / 1e3), "per_solve_p90": float(np.percentile(ns, 90) / 1e3),
                      "per_solve_max": float(ns.max() / 1e3), "solves": int(len(ns)),
                      "clock": "time.thread_time_ns around each tricept.native.dk.solve call (ctypes included)"},
        "solver": {"failures": failures, "query_not_found": not_found, "within_flag_mismatch": flag_mismatch,
                   "max_tail": worst_tail, "max_residual": worst_residual, "query_tolerance": QUERY_TOL},
    }
    out.mkdir(parents=True, exist_ok=True)
    progress("plots")
    paths = _plots(model, result, out)
    result["files"] = [p.name for p in paths] + ["dk_map.json"]
    result["wall_time_s"] = time.perf_counter() - t_start
    result = json_safe({**measured_stamp(), **result})
    (out / "dk_map.json").write_text(dumps(result) + "\n", encoding="utf-8")
    if not_found or failures:
        progress(f"solver problems: {len(not_found)} point(s) where the query pose was not among the solutions, "
                 f"{len(failures)} failed solve(s) (dk_map.json, solver)")
    return result


# ---------------------------------------------------------------- plots

def _plots(model: Model, result: dict, out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import patheffects
    from matplotlib.colors import BoundaryNorm, ListedColormap, LogNorm
    from matplotlib.lines import Line2D

    from tricept.analysis.plot import save_figure

    def save(fig, name: str) -> Path:
        return save_figure(fig, out / name, DPI)

    sl, grid = result["slice"], result["grid"]
    alphas, betas, r0 = np.array(sl["alpha"]), np.array(sl["beta"]), sl["r"]
    a0, b0 = sl["home_alpha_beta"]
    # fine grids for the contours
    fa = np.linspace(alphas[0], alphas[-1], FINE)
    fb = np.linspace(betas[0], betas[-1], FINE)
    fbb, faa = np.meshgrid(fb, fa, indexing="ij")
    fq, fdet = kinematics_grid(model.geometry, faa, fbb, r0)
    # only the sign is drawn (the limits' outline): the leg and radial margin (m) and the passive
    # one (rad) can share the array
    fmargin = np.minimum(limits_margin(model, fq, r0), passive_margin(model, faa, fbb, r0))
    outline = patheffects.withStroke(linewidth=3, foreground="black")
    sw = result["sweep"]
    direction, s_lim = np.array(sw["direction"]), sw["s_range"]
    where = f"model '{model.name}', r = {r0:g} m"
    legend = [Line2D([], [], color="red", lw=1.5, label="det J_p^-1 = 0 (parallel singular set)"),
              Line2D([], [], color="white", lw=1.5, ls="--", path_effects=[outline],
                     label="x_p within the limits (inside)"),
              Line2D([], [], color="k", lw=1, ls=":", label="sweep line (plot d)"),
              Line2D([], [], color="k", marker="*", ls="", label="home pose")]

    def overlay(ax):
        if fdet.min() < 0 < fdet.max():
            ax.contour(fa, fb, fdet, levels=[0], colors="red", linewidths=1.5)
        if fmargin.min() < 0 < fmargin.max():
            cs = ax.contour(fa, fb, fmargin, levels=[0], colors="white", linewidths=1.5, linestyles="--")
            cs.set(path_effects=[outline])
        ax.plot([a0 + s_lim[0] * direction[0], a0 + s_lim[1] * direction[0]],
                [b0 + s_lim[0] * direction[1], b0 + s_lim[1] * direction[1]], "k:", lw=1)
        ax.plot([a0], [b0], "k*", ms=10)
        ax.set_xlabel("alpha [rad]")
        ax.set_ylabel("beta [rad]")
        ax.set_xlim(alphas[0], alphas[-1])
        ax.set_ylim(betas[0], betas[-1])
        ax.set_aspect("equal")

    def count_map(values: np.ndarray, name: str, title: str) -> Path:
        m = np.ma.masked_less(values, 0)  # a failed solve is -1: blank
        vals = sorted(set(int(v) for v in m.compressed())) or [0]
        cmap = ListedColormap(plt.get_cmap("viridis")(np.linspace(0, 1, len(vals))))
        # one colour per value seen: each value drawn as its index
        idx = np.ma.array(np.searchsorted(vals, m.filled(vals[0])), mask=np.ma.getmaskarray(m))
        norm = BoundaryNorm(np.arange(len(vals) + 1) - 0.5, len(vals))
        fig, ax = plt.subplots(figsize=(6.4, 5.4))
        im = ax.pcolormesh(alphas, betas, idx, shading="nearest", cmap=cmap, norm=norm)
        cb = fig.colorbar(im, ax=ax, ticks=np.arange(len(vals)), label="number of solutions")
        cb.ax.set_yticklabels([str(v) for v in vals])
        overlay(ax)
        ax.set_title(title + f"\n{where}; blank: the solver failed", fontsize=9)
        ax.legend(handles=legend, fontsize=7, loc="lower left", framealpha=0.85, facecolor="0.85")
        return save(fig, name)

    paths = [
        count_map(np.array(grid["n_real"]), "a_real_solutions.png",
                  "a. Number of real direct-kinematics solutions of q_p = k(x_p)"),
        count_map(np.array(grid["n_within"]), "b_solutions_within_limits.png",
                  "b. Number of those within the limits (r, legs, passive joints)"),
    ]

    # c. distance to the nearest other solution
    d = np.array([[np.nan if v is None else v for v in row] for row in grid["nearest_other"]], float)
    fig, ax = plt.subplots(figsize=(6.4, 5.4))
    finite = d[np.isfinite(d) & (d > 0)]
    lo = max(float(finite.min()), 1e-10) if len(finite) else 1e-6
    hi = float(finite.max()) if len(finite) else 1.0
    im = ax.pcolormesh(alphas, betas, np.ma.masked_invalid(np.maximum(d, lo)), shading="nearest", cmap="magma",
                       norm=LogNorm(vmin=lo, vmax=max(hi, lo * 10)))
    fig.colorbar(im, ax=ax, label="distance to the nearest other solution (max-norm, rad and m)")
    overlay(ax)
    ax.set_title("c. How close the nearest other assembly mode is\n" + where + "; blank: no other solution",
                 fontsize=9)
    ax.legend(handles=legend, fontsize=7, loc="lower left", framealpha=0.85, facecolor="0.85")
    paths.append(save(fig, "c_nearest_other_solution.png"))

    # d. the sweep
    s = np.array(sw["s"])
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 8.5), gridspec_kw={"height_ratios": [1, 2, 1]})
    n_real = np.array([np.nan if v is None else v for v in sw["n_real"]], float)
    n_in = np.array([np.nan if v is None else v for v in sw["n_within"]], float)
    axes[0].step(s, n_real, where="mid", label="real solutions")
    axes[0].step(s, n_in, where="mid", label="within the limits")
    axes[0].set_ylabel("number of solutions")
    axes[0].legend(fontsize=8)
    pts = [(ss, x[0], x[3]) for ss, row in zip(s, sw["solutions"]) if row for x in row]
    if pts:
        ps, pa, pw = (np.array(v, float) for v in zip(*pts))
        pw = pw.astype(bool)
        axes[1].plot(ps[~pw], pa[~pw], ".", color="tab:gray", ms=2)
        axes[1].plot(ps[pw], pa[pw], ".", color="tab:blue", ms=2)
    q_alpha = a0 + s * direction[0]
    axes[1].plot(s, _wrap(q_alpha), "-", color="tab:orange", lw=0.8, label="the query pose's alpha")
    axes[1].plot([], [], ".", color="tab:blue", label="solution within the limits")
    axes[1].plot([], [], ".", color="tab:gray", label="solution outside the limits")
    axes[1].set_ylabel("alpha of every solution [rad]")
    axes[1].set_ylim(-math.pi - 0.1, math.pi + 0.1)
    axes[1].legend(fontsize=7, loc="upper right", framealpha=0.8)
    axes[2].plot(s, sw["det_J_p_inv"], color="tab:red")
    axes[2].axhline(0, color="k", lw=0.8)
    axes[2].set_ylabel("det J_p^-1 at the query [m^2]")
    axes[2].set_xlabel(f"s [rad]: x_p = home + s ({direction[0]:.3f}, {direction[1]:.3f}, 0), r = {r0:g} m")
    inside = np.array(sw["x_p_within_limits"], bool)
    for ax in axes:
        for ss in sw["singular_s"]:
            ax.axvline(ss, color="red", ls="--", lw=0.8)
        for ch in sw["count_changes"]:
            ax.axvline(ch["s"], color="k", ls=":", lw=0.8)
        if inside.any():
            ax.axvspan(s[inside].min(), s[inside].max(), color="green", alpha=0.07)
        ax.grid(True)
    axes[0].set_title(f"d. Sweep through the home pose, {where}\nred dashed: det J_p^-1 = 0 at the query; "
                      "dotted: the count changes; green: query within the limits", fontsize=9)
    paths.append(save(fig, "d_sweep.png"))
    return paths
