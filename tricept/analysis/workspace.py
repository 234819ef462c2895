"""``tricept workspace``: the reachable workspace of the tool point and of the wrist centre
within every limit, the singular sets, the conditioning and manipulability maps, and the number
of real direct-kinematics solutions, for a designer sizing a robot (docs/workspace.md).

Conventions (docs/spec.md, section 2): SI units and radians, base frame;
``x = (alpha, beta, r, q4, q5, q6)``. Every per-pose number comes from one batched C call,
``th_workspace_eval`` (harness/include/th_workspace.h), never from a Python loop over poses:

- ``flags``: bit mask, 1 r outside ``limits.radial_length``, 2 a leg length outside
  ``limits.leg_length``, 4 a wrist angle outside ``limits.wrist``, 8 some quantity undefined
  (written as 0), 16 a Cardan or spherical joint swung beyond ``limits.cardan`` or
  ``limits.spherical`` from its home direction. A pose is *within the limits* when
  ``flags & 23 == 0``.
- ``q1..q3`` leg lengths (m); ``margin`` the smallest distance inside the leg and radial limits
  (m, negative outside).
- ``det_jp_inv`` = det J_p^-1 (m^2; its sign changes across the parallel singular set) and
  ``rcond_jp`` its reciprocal 1-norm condition (that of J_p too: they are inverses).
- ``det_je`` = det J_e (m^2), ``rcond_je`` the reciprocal 1-norm condition of the dimensionless
  ``J_s = diag(I/L, I) J_e diag(1, 1, L, 1, 1, 1)``, ``L = |r + d_w|`` at home (J_e's rows are
  m/s and rad/s, its columns per rad and per m; the controller's switch uses the same figure;
  0 on the wrist singular set ``sin q5 = 0`` and where ``cos beta = 0``), ``w_e = |det J_e|``
  Yoshikawa's manipulability of the square J_e (m^2) and ``w_v = sqrt(det(J_v J_v^T))`` of the
  three linear rows of J_s (dimensionless: of J_e's own rows the determinant would add m^4 and
  m^6 terms).
- ``pex..pez`` the tool point p_e, ``owx..owz`` the wrist centre o_w (m).

Sampling. The (alpha, beta) box is found on a scan of the whole torus at a few r: the bounding
box of the connected region around the home pose where the legs and r are within the limits
at some r, plus two scan steps, clipped to [-pi, pi] (regions of other assembly modes, which
the robot cannot reach from home without leaving the limits, are counted in workspace.json,
not swept); r spans ``limits.radial_length``. The x_p grid is ``resolution`` points per axis
of that box. The wrist grid is ``wrist_resolution`` points per axis over the q4 and q5 limits;
q6 turns the tool about its own axis, which moves neither p_e nor J_e, so it stays at its home
value. Grid points x_p outside the leg or radial limits are not combined with the wrist grid
(no wrist angle brings them back). o_w depends on x_p only.
"""

from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Callable

import numpy as np
from tqdm import tqdm

from tricept.analysis.workspace_eval import (COL, COLUMNS, LEG_OUT,  # noqa: F401 (the columns and flags, re-exported)
                                             OUTSIDE, PASSIVE_OUT, RADIAL_OUT, UNDEFINED, WRIST_OUT, X_COLUMNS,
                                             XP_OUTSIDE, Evaluator, within)
from tricept.analysis.workspace_plot import plot_workspace
from tricept.errors import InputError, RunError
from tricept.io.provenance import json_safe, measured_stamp, write_sidecar
from tricept.model import Model, pose

SCAN = 121  # points per axis of the (alpha, beta) torus scan that finds the box
SCAN_R = 9  # values of r on that scan
MAX_POSES = 10 ** 10  # the most poses one sweep may evaluate (about 1.5 h at 2e6 poses/s)
CHUNK = 1 << 18  # poses per C call in the sweep
SAMPLE = 1_000_000  # poses kept (strided) for the quantiles of rcond_je, w_e, w_v
ELLIPSOID_POSES = 5



@dataclass(frozen=True)
class WorkspaceOptions:
    """The sweep's sampling (counts of points per axis) and whether to draw a progress bar."""

    resolution: int = 31  # x_p grid: points per axis of (alpha, beta, r)
    wrist_resolution: int = 24  # wrist grid: points per axis of (q4, q5) within their limits
    map_resolution: int = 121  # points per axis of each 2-D slice drawn as a map
    dk_resolution: int = 7  # direct-kinematics grid: points per axis of (alpha, beta, r)
    progress_bar: bool = True


QUICK = WorkspaceOptions(resolution=9, wrist_resolution=5, map_resolution=25, dk_resolution=3)
# option -> (CLI spelling, least, most, what it counts)
OPTION_LIMITS = {
    "resolution": ("--resolution", 3, 201, "points per axis of the (alpha, beta, r) grid"),
    "wrist_resolution": ("--wrist-resolution", 2, 181, "points per axis of the (q4, q5) wrist grid"),
    "map_resolution": ("--map-resolution", 5, 801, "points per axis of each map"),
    "dk_resolution": ("--dk-resolution", 2, 41, "points per axis of the direct-kinematics grid"),
}


def check_options(opt: WorkspaceOptions) -> WorkspaceOptions:
    """Raise InputError naming the option, its value and its limit for anything out of range."""
    problems = []
    for name, (flag, lo, hi, what) in OPTION_LIMITS.items():
        v = getattr(opt, name)
        if not isinstance(v, int) or isinstance(v, bool):
            problems.append(f"{flag} {v!r}: expected an integer ({what})")
        elif not lo <= v <= hi:
            problems.append(f"{flag} {v}: must be between {lo} and {hi} ({what})")
    if not problems:
        total = opt.resolution ** 3 * opt.wrist_resolution ** 2
        if total > MAX_POSES:
            problems.append(f"--resolution {opt.resolution} with --wrist-resolution {opt.wrist_resolution}: "
                            f"{total:.3g} poses, above the limit {MAX_POSES:.0e} (resolution^3 x wrist-resolution^2)")
    if problems:
        raise InputError(*problems)
    return opt


def options_from(quick: bool = False, **given) -> WorkspaceOptions:
    """The defaults (or the quick ones) with every option given and not None replacing them."""
    base = QUICK if quick else WorkspaceOptions()
    names = {f.name for f in fields(WorkspaceOptions)}
    return check_options(replace(base, **{k: v for k, v in given.items() if v is not None and k in names}))


# ---------------------------------------------------------------- sampling

def poses(x_p: np.ndarray, wrist: np.ndarray) -> np.ndarray:
    """Every combination of the x_p rows (m, 3) with the wrist rows (w, 3): (m * w, 6), x_p slowest."""
    m, w = len(x_p), len(wrist)
    return np.concatenate([np.repeat(x_p, w, axis=0), np.tile(wrist, (m, 1))], axis=1)


def choose_box(ev: Evaluator, model: Model) -> dict:
    """The (alpha, beta) box of the sweep (module docstring): the bounding box of the connected
    region around home, plus two scan steps."""
    from tricept.analysis.dk_map import _component

    home = np.array(model.home, float)
    offs = np.linspace(-math.pi, math.pi, SCAN)
    step = offs[1] - offs[0]
    rlo, rhi = model.limits.radial_length
    aa, bb, rr = np.meshgrid(offs, offs, np.linspace(rlo, rhi, SCAN_R), indexing="ij")
    x_p = np.stack([aa.ravel(), bb.ravel(), rr.ravel()], 1)
    out = ev.eval(poses(x_p, home[None, 3:]))
    ok = ((out[:, COL["flags"]].astype(np.int64) & XP_OUTSIDE) == 0).reshape(aa.shape).any(axis=2)
    start = (int(np.argmin(np.abs(offs - home[0]))), int(np.argmin(np.abs(offs - home[1]))))
    ok[start] = True  # home is within the limits (the model loader checks it)
    region = _component(ok, start)
    a = np.append(offs[np.nonzero(region)[0]], home[0])
    b = np.append(offs[np.nonzero(region)[1]], home[1])
    return {"alpha": [max(-math.pi, float(a.min()) - 2 * step), min(math.pi, float(a.max()) + 2 * step)],
            "beta": [max(-math.pi, float(b.min()) - 2 * step), min(math.pi, float(b.max()) + 2 * step)],
            "r": [float(rlo), float(rhi)], "scan_points": int(len(x_p)), "scan_step": float(step),
            "scan_cells_within": int(ok.sum()), "scan_cells_home_region": int(region.sum()),
            "note": "(alpha, beta) cells of the torus scan within the leg, radial and passive-joint limits at "
                    "some r; the box "
                    "covers the connected region around home; scan_cells_within - scan_cells_home_region cells "
                    "belong to other regions (other assembly modes), not swept"}


def wrist_grid(model: Model, n: int) -> np.ndarray:
    """(n * n, 3): q4, q5 on n points each over their limits (q4 slowest), q6 at home."""
    (l4, h4), (l5, h5), _ = model.limits.wrist
    g4, g5 = np.meshgrid(np.linspace(l4, h4, n), np.linspace(l5, h5, n), indexing="ij")
    return np.stack([g4.ravel(), g5.ravel(), np.full(g4.size, model.home[5])], 1)


def _slice_poses(model: Model, box: dict, n: int) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The maps' slices through the home pose: name -> (u values, v values, poses (n*n, 6), v slowest)."""
    home = np.array(model.home, float)
    rlo, rhi = box["r"]
    pad = 0.05 * (rhi - rlo)
    ranges = {"alpha": box["alpha"], "beta": box["beta"], "r": [rlo - pad, rhi + pad],
              "q4": [-math.pi, math.pi], "q5": [-math.pi, math.pi]}
    index = {"alpha": 0, "beta": 1, "r": 2, "q4": 3, "q5": 4}
    out = {}
    for u, v in (("alpha", "beta"), ("alpha", "r"), ("beta", "r"), ("q4", "q5")):
        uu, vv = np.linspace(*ranges[u], n), np.linspace(*ranges[v], n)
        gv, gu = np.meshgrid(vv, uu, indexing="ij")
        x = np.tile(home, (n * n, 1))
        x[:, index[u]], x[:, index[v]] = gu.ravel(), gv.ravel()
        out[f"{u}_{v}"] = (uu, vv, x)
    return out


# ---------------------------------------------------------------- summaries

def _stats(v) -> dict | None:
    v = np.asarray(v, float)
    if not len(v):
        return None
    return {"min": float(v.min()), "p10": float(np.percentile(v, 10)), "median": float(np.median(v)),
            "max": float(v.max()), "n": int(len(v))}


class _Voxels:
    """An occupancy histogram on a fixed 3-D grid: counts per voxel."""

    def __init__(self, lo, hi, n: int):
        self.lo, self.n = np.asarray(lo, float), n
        self.size = np.maximum((np.asarray(hi, float) - self.lo) / n, 1e-12)
        self.counts = np.zeros(n ** 3, np.int64)

    def add(self, p: np.ndarray) -> None:
        if len(p):
            i = np.clip(((p - self.lo) / self.size).astype(np.int64), 0, self.n - 1)
            self.counts += np.bincount((i[:, 0] * self.n + i[:, 1]) * self.n + i[:, 2], minlength=self.n ** 3)

    def grid(self) -> np.ndarray:
        return self.counts.reshape(self.n, self.n, self.n)

    def volume(self) -> float:
        return float(np.count_nonzero(self.counts) * np.prod(self.size))

    def centres(self) -> list[np.ndarray]:
        return [self.lo[k] + (np.arange(self.n) + 0.5) * self.size[k] for k in range(3)]

    def describe(self) -> dict:
        return {"lower": self.lo.tolist(), "voxel_size": self.size.tolist(), "per_axis": self.n,
                "occupied": int(np.count_nonzero(self.counts)), "volume_m3": self.volume()}


def _progress_bar(total: int, desc: str, enabled: bool):
    return tqdm(total=total, desc=f"[tricept] {desc}", unit=" poses" if "pose" in desc else "", unit_scale=True,
                file=sys.stderr, disable=not enabled, leave=False, mininterval=0.5)


def wrist_singular_q5(model: Model) -> list[float]:
    """The values k pi of q5 (the wrist singular set sin q5 = 0) within limits.wrist[1]."""
    lo, hi = model.limits.wrist[1]
    return [k * math.pi for k in range(math.ceil(lo / math.pi), math.floor(hi / math.pi) + 1)]


def ellipsoids(ev: Evaluator, x: np.ndarray) -> list[dict]:
    """Velocity and force ellipsoids of the tool point's translation at poses ``x`` (n, 6).

    Joint rates and actuator efforts are made commensurate by the task length ``L = |r + d_w|``
    at home (:func:`tricept.model.pose.task_length`): a wrist rate counts as ``L qdot_w`` (m/s)
    and a wrist torque as ``tau_w / L`` (N), beside the legs' m/s and N. ``v_e = J_v J s`` with ``J = blockdiag(J_p,
    I_3 / L)`` maps those rates ``s`` (m/s) to the tool point's velocity; the unit ball of ``s``
    maps to the velocity ellipsoid ``v^T (M)^-1 v <= 1``, ``M = J_v J J^T J_v^T``, semi-axes
    ``sigma_i`` (dimensionless: m/s per m/s) along the eigenvectors of M. The unit ball of the
    efforts balances the force ellipsoid ``f^T M f <= 1``: the same axes, semi-axes
    ``1 / sigma_i`` (N per N). A pose where J_p^-1 is singular (rcond below 1e-12) gets no
    ellipsoid (``None``)."""
    jpi, je = ev.jacobians(x)
    length = pose.task_length(ev.harness.model)
    res = []
    for k in range(len(x)):
        try:
            if np.linalg.cond(jpi[k], 1) > 1e12:
                raise np.linalg.LinAlgError
            jp = np.linalg.inv(jpi[k])
        except np.linalg.LinAlgError:
            res.append(None)
            continue
        jq = je[k][:3] @ np.block([[jp, np.zeros((3, 3))], [np.zeros((3, 3)), np.eye(3) / length]])
        m = jq @ jq.T
        w, u = np.linalg.eigh(m)
        order = np.argsort(w)[::-1]
        w, u = np.maximum(w[order], 0.0), u[:, order]
        res.append({"x": x[k].tolist(), "M": m.tolist(), "sigma": np.sqrt(w).tolist(), "axes": u.T.tolist()})
    return res


# ---------------------------------------------------------------- the command

def _write(path: Path, header, rows: np.ndarray, model: Model, options: WorkspaceOptions, what: str) -> Path:
    from tricept.io.csvio import write_csv

    write_csv(path, list(header), rows)
    write_sidecar(path, model, options=asdict(options), contents=what,
                  flags="1 r outside limits.radial_length, 2 a leg outside limits.leg_length, 4 a wrist angle "
                        "outside limits.wrist, 8 a quantity undefined (written as 0), 16 a passive joint beyond "
                        "limits.cardan or limits.spherical; within: flags & 23 == 0")
    return path


def _ellipsoid_poses(ev: Evaluator, model: Model, box: dict) -> np.ndarray:
    """The home pose and up to four tilts of it (alpha, beta by a third of the box's half-width),
    each halved until it is within the limits."""
    home = np.array(model.home, float)
    da = (box["alpha"][1] - box["alpha"][0]) / 6
    db = (box["beta"][1] - box["beta"][0]) / 6
    chosen = [home]
    for d in ((da, 0), (-da, 0), (0, db), (0, -db)):
        for scale in 0.5 ** np.arange(8):
            x = home.copy()
            x[0] += scale * d[0]
            x[1] += scale * d[1]
            if within(ev.eval(x[None]))[0]:
                chosen.append(x)
                break
    return np.array(chosen[:ELLIPSOID_POSES])


def run_workspace(model_path: str | None, out: Path, options: WorkspaceOptions,
                  progress: Callable[[str], None] = lambda m: None) -> dict:
    """Run the whole study into ``out`` (PNG plots, CSV files with sidecars, workspace.json);
    returns the summary written to workspace.json."""
    from tricept.analysis.dk_map import _solve_point
    from tricept.model import load_model
    from tricept.native.harness_lib import load_harness

    check_options(options)
    t_start = time.perf_counter()
    model = load_model(model_path)
    harness = load_harness(model, progress)
    ev = Evaluator(harness)
    home = np.array(model.home, float)
    n, w = options.resolution, options.wrist_resolution

    progress("scanning (alpha, beta) for the box of the sweep")
    box = choose_box(ev, model)
    alphas, betas, rs = (np.linspace(*box[k], n) for k in ("alpha", "beta", "r"))
    ga, gb, gr = np.meshgrid(alphas, betas, rs, indexing="ij")
    x_p = np.stack([ga.ravel(), gb.ravel(), gr.ravel()], 1)
    grid_out = ev.eval(poses(x_p, home[None, 3:]))
    xp_ok = (grid_out[:, COL["flags"]].astype(np.int64) & XP_OUTSIDE) == 0
    if not xp_ok.any():
        raise RunError("no point of the (alpha, beta, r) grid is within the leg, radial and passive-joint limits: "
                       "raise "
                       f"--resolution (now {n})")
    ow = grid_out[xp_ok][:, COL["owx"]:COL["owz"] + 1]
    n_vox = max(8, (2 * n) // 3)
    d_e = abs(model.geometry.tool_offset)
    ow_vox = _Voxels(ow.min(0) - 1e-9, ow.max(0) + 1e-9, n_vox)
    ow_vox.add(ow)
    pe_vox = _Voxels(ow.min(0) - d_e - 1e-9, ow.max(0) + d_e + 1e-9, n_vox)

    # the sweep: every x_p within the leg and radial limits with every wrist sample
    wrist = wrist_grid(model, w)
    idx = np.flatnonzero(xp_ok)
    per = max(1, CHUNK // len(wrist))
    total = len(idx) * len(wrist)
    stride = max(1, total // SAMPLE)
    agg = {k: np.zeros(len(x_p)) for k in ("rcond_je_min", "rcond_je_max", "w_e_min", "w_e_max")}
    count = np.zeros(len(x_p), np.int64)
    kept = {k: [] for k in ("rcond_je", "w_e", "w_v")}
    pe_lo, pe_hi = np.full(3, np.inf), np.full(3, -np.inf)
    thread_s, evaluated, n_within, undefined = 0.0, 0, 0, 0
    progress(f"sweeping {total:,} poses ({len(idx):,} x_p within the leg, radial and passive-joint limits x "
             f"{len(wrist)} wrist samples)")
    bar = _progress_bar(total, "sweep, poses", options.progress_bar)
    buf = np.empty((per * len(wrist), len(COLUMNS)))
    try:
        for start in range(0, len(idx), per):
            block = idx[start:start + per]
            x = poses(x_p[block], wrist)
            t0 = time.thread_time()
            o = ev.eval(x, buf[:len(x)])
            thread_s += time.thread_time() - t0
            evaluated += len(x)
            ok = within(o)
            undefined += int(np.count_nonzero(o[:, COL["flags"]].astype(np.int64) & UNDEFINED))
            n_within += int(ok.sum())
            okm = ok.reshape(len(block), len(wrist))
            count[block] = okm.sum(1)
            for name in ("rcond_je", "w_e"):
                v = o[:, COL[name]].reshape(len(block), len(wrist))
                agg[f"{name}_min"][block] = np.where(okm, v, np.inf).min(1)
                agg[f"{name}_max"][block] = np.where(okm, v, -np.inf).max(1)
            pe = o[ok][:, COL["pex"]:COL["pez"] + 1]
            pe_vox.add(pe)
            if len(pe):
                pe_lo, pe_hi = np.minimum(pe_lo, pe.min(0)), np.maximum(pe_hi, pe.max(0))
            sel = np.flatnonzero(ok)
            sel = sel[(sel + start * len(wrist)) % stride == 0]
            for name in kept:
                kept[name].append(o[sel, COL[name]].copy())
            bar.update(len(x))
    finally:
        bar.close()
    for k in agg:  # an x_p with no wrist sample within the limits: 0, and its count says so
        agg[k][count == 0] = 0.0
    kept = {k: np.concatenate(v) if v else np.zeros(0) for k, v in kept.items()}

    # maps
    progress("evaluating the maps")
    slices = _slice_poses(model, box, options.map_resolution)
    slice_out = {name: ev.eval(x) for name, (_, _, x) in slices.items()}

    # direct kinematics on the coarse grid
    dn = options.dk_resolution
    da, db, dr = (np.linspace(*box[k], dn) for k in ("alpha", "beta", "r"))
    dga, dgb, dgr = np.meshgrid(da, db, dr, indexing="ij")
    dk_x = np.stack([dga.ravel(), dgb.ravel(), dgr.ravel()], 1)
    dk_out = ev.eval(poses(dk_x, home[None, 3:]))
    dk_rows, failures, not_found = [], [], []
    bar = _progress_bar(len(dk_x), "direct kinematics, solves", options.progress_bar)
    try:
        for k in range(len(dk_x)):
            q = dk_out[k, COL["q1"]:COL["q3"] + 1]
            res = _solve_point(harness, dk_x[k], q, model.home)
            if "error" in res:
                failures.append({"x_p": dk_x[k].tolist(), "error": res["error"]})
                dk_rows.append([-1, -1, 0, res["ns"] / 1e3])
            else:
                if not res["found"]:
                    not_found.append(dk_x[k].tolist())
                dk_rows.append([res["n"], res["within"], int(res["found"]), res["ns"] / 1e3])
            bar.update(1)
    finally:
        bar.close()
    dk_rows = np.array(dk_rows, float)
    dk_in = (dk_out[:, COL["flags"]].astype(np.int64) & XP_OUTSIDE) == 0

    # ellipsoids
    ell_x = _ellipsoid_poses(ev, model, box)
    ells = ellipsoids(ev, ell_x)
    ell_out = ev.eval(ell_x)

    # files
    out.mkdir(parents=True, exist_ok=True)
    progress("writing the CSV files and the plots")
    files: list[Path] = []
    grid_rows = np.column_stack([x_p, grid_out[:, COL["q1"]:COL["q3"] + 1], grid_out[:, COL["margin"]], xp_ok,
                                 grid_out[:, COL["det_jp_inv"]], grid_out[:, COL["rcond_jp"]],
                                 grid_out[:, COL["owx"]:COL["owz"] + 1], count,
                                 *(agg[k] for k in ("rcond_je_min", "rcond_je_max", "w_e_min", "w_e_max"))])
    files.append(_write(out / "workspace_grid.csv",
                        ["alpha", "beta", "r", "q1", "q2", "q3", "margin", "x_p_within", "det_jp_inv", "rcond_jp",
                         "owx", "owy", "owz", "wrist_within", "rcond_je_min", "rcond_je_max", "w_e_min", "w_e_max"],
                        grid_rows, model, options,
                        "the (alpha, beta, r) grid (alpha slowest, r fastest); x_p_within: legs, r and passive "
                        "joints within their "
                        "limits; wrist_within: how many wrist samples (q4, q5 grid within limits, q6 at home) give a "
                        "pose within every limit, and over those the min and max of rcond_je and w_e (0 where none)"))
    for name, (_, _, x) in slices.items():
        files.append(_write(out / f"workspace_slice_{name}.csv", [*X_COLUMNS, *COLUMNS],
                            np.column_stack([x, slice_out[name]]), model, options,
                            f"the map through the home pose over ({name.replace('_', ', ')}), the first varying "
                            "fastest; columns as th_workspace_eval (docs/workspace.md)"))
    files.append(_write(out / "workspace_dk.csv",
                        ["alpha", "beta", "r", "q1", "q2", "q3", "x_p_within", "n_real", "n_within", "query_found",
                         "solve_us"],
                        np.column_stack([dk_x, dk_out[:, COL["q1"]:COL["q3"] + 1], dk_in, dk_rows]), model, options,
                        "number of real direct-kinematics solutions (th_dk_solve) of q_p = k(x_p) on the coarse grid "
                        "(alpha slowest); n_within: of them within the limits; -1: the solver failed"))
    ell_rows = []
    for k, e in enumerate(ells):
        if e is None:
            continue
        ell_rows.append([k, *e["x"], *ell_out[k, COL["pex"]:COL["pez"] + 1], *e["sigma"],
                         *np.ravel(e["axes"]), *(1 / s if s > 0 else 0.0 for s in e["sigma"])])
    ell_header = ["pose", *X_COLUMNS, "pex", "pey", "pez", "sigma1", "sigma2", "sigma3",
                  *(f"axis{i}_{c}" for i in (1, 2, 3) for c in "xyz"), "force1", "force2", "force3"]
    files.append(_write(out / "workspace_ellipsoids.csv", ell_header,
                        np.array(ell_rows, float).reshape(-1, len(ell_header)), model, options,
                        "velocity ellipsoid of the tool point (semi-axes sigma_i, m/s per m/s of joint rate, "
                        "a wrist rate counted as L qdot, along axis_i) and force ellipsoid (semi-axes force_i = "
                        "1 / sigma_i, N per N of actuator effort, a wrist torque counted as tau / L, same axes); "
                        f"M = J_v J J^T J_v^T, J = blockdiag(J_p, I / L), L = |r + d_w| at home = "
                        f"{pose.task_length(model):.6g} m"))
    vox_rows = []
    for point, vox in ((0, pe_vox), (1, ow_vox)):
        cx, cy, cz = np.meshgrid(*vox.centres(), indexing="ij")
        occ = vox.counts > 0
        vox_rows.append(np.column_stack([np.full(occ.sum(), point), cx.ravel()[occ], cy.ravel()[occ],
                                         cz.ravel()[occ], vox.counts[occ]]))
    files.append(_write(out / "workspace_voxels.csv", ["point", "x", "y", "z", "count"], np.concatenate(vox_rows),
                        model, options, "occupied voxels of the reachable sets: point 0 the tool point p_e, 1 the "
                        "wrist centre o_w; x, y, z the voxel centre (m), count the samples in it"))

    # the summary
    in_grid = grid_out[xp_ok]
    det = grid_out[:, COL["det_jp_inv"]].reshape(n, n, n)
    okg = xp_ok.reshape(n, n, n)
    sign_pairs = 0
    for axis in range(3):
        s = np.sign(det)
        a, b = [slice(None)] * 3, [slice(None)] * 3
        a[axis], b[axis] = slice(0, -1), slice(1, None)
        sign_pairs += int(np.count_nonzero((s[tuple(a)] != s[tuple(b)]) & okg[tuple(a)] & okg[tuple(b)]))
    dalpha, dbeta, dr_ = (np.ptp(v) / max(len(v) - 1, 1) for v in (alphas, betas, rs))
    injective = max(abs(box["beta"][0]), abs(box["beta"][1])) < math.pi / 2
    cell = ((x_p[:, 2] + model.geometry.wrist_offset) ** 2 * np.abs(np.cos(x_p[:, 1])) * dalpha * dbeta * dr_)
    ok_dk = dk_rows[:, 0] >= 0
    summary = {
        "model": {"name": model.name, "sha256": model.sha256,
                  "file": str(model_path) if model_path else "tricept/models/tricept.toml"},
        "options": asdict(options),
        "box": box,
        "grid": {"alpha": [float(alphas[0]), float(alphas[-1]), n], "beta": [float(betas[0]), float(betas[-1]), n],
                 "r": [float(rs[0]), float(rs[-1]), n], "x_p_points": int(len(x_p)),
                 "x_p_within_legs_and_r": int(xp_ok.sum()),
                 "wrist": {"q4": [*model.limits.wrist[0], w], "q5": [*model.limits.wrist[1], w],
                           "q6": float(model.home[5]), "samples": int(len(wrist))}},
        "sweep": {"poses": int(evaluated), "within_limits": int(n_within), "undefined": int(undefined),
                  "thread_cpu_s": thread_s, "poses_per_s": evaluated / thread_s if thread_s > 0 else None,
                  "quantile_sample_stride": int(stride)},
        "tool_point": {"extent_min": pe_lo.tolist(), "extent_max": pe_hi.tolist(),
                       "voxels": pe_vox.describe()},
        "wrist_centre": {"extent_min": ow.min(0).tolist(), "extent_max": ow.max(0).tolist(),
                         "voxels": ow_vox.describe(),
                         "volume_integral_m3": float(cell[xp_ok].sum()) if injective else None,
                         "volume_integral_note": "sum of (r + d_w)^2 |cos beta| dalpha dbeta dr over the grid "
                                                 "points within the limits (o_w is spherical coordinates)"
                                                 if injective else "not computed: the box reaches |beta| >= pi/2, "
                                                 "where o_w(x_p) is not one-to-one"},
        "rcond_jp": _stats(in_grid[:, COL["rcond_jp"]]),
        "abs_det_jp_inv": _stats(np.abs(in_grid[:, COL["det_jp_inv"]])),
        "rcond_je": _stats(kept["rcond_je"]), "w_e": _stats(kept["w_e"]), "w_v": _stats(kept["w_v"]),
        "parallel_singular_set": {
            "det_sign_changes_within_limits": sign_pairs,
            "note": "grid neighbours, both within the leg, radial and passive-joint limits, where det J_p^-1 "
                    "changes sign"},
        "wrist_singular_set": {"q5_values_within_limits": wrist_singular_q5(model),
                               "note": "sin q5 = 0 where q5 = k pi within limits.wrist[1]; J_e is singular there"},
        "direct_kinematics": {
            "grid": [dn, dn, dn], "solves": int(len(dk_x)), "failures": failures, "query_not_found": not_found,
            "n_real": _stats(dk_rows[ok_dk, 0]), "n_real_within_region": _stats(dk_rows[ok_dk & dk_in, 0]),
            "n_within_within_region": _stats(dk_rows[ok_dk & dk_in, 1]),
            "histogram_n_real": {str(int(v)): int(c) for v, c in zip(*np.unique(dk_rows[ok_dk, 0], return_counts=True))},
            "solve_us_median": float(np.median(dk_rows[:, 3]))},
        "ellipsoids": [e for e in ells if e is not None],
        # the length L that makes J_e (rcond_je, w_v) and the ellipsoids' joint efforts commensurate
        "task_length_m": pose.task_length(model),
    }
    plots = plot_workspace(model, out, box=box, slices=slices, slice_out=slice_out, pe_vox=pe_vox, ow_vox=ow_vox,
                           dk=(da, db, dr, dk_rows, dk_in), ells=ells, ell_out=ell_out)
    summary["files"] = sorted([p.name for p in files] + [p.name for p in plots] + ["workspace.json"])
    summary["wall_time_s"] = time.perf_counter() - t_start
    summary.update(measured_stamp())
    (out / "workspace.json").write_text(json.dumps(json_safe(summary), indent=1, sort_keys=True) + "\n", encoding="utf-8")
    return summary


# ---------------------------------------------------------------- tricept bench

def bench_throughput(model: Model, repeats: int = 7, poses_per_repeat: int = 400_000, seed: int = 0) -> dict:
    """The sweep's per-pose evaluation (th_workspace_eval) in poses per second of thread CPU time:
    ``repeats`` calls of ``poses_per_repeat`` random poses (x_p about home, r and the wrist within
    their limits), each timed with time.thread_time around the one ctypes call; the median and
    the spread (min, max) over the repeats."""
    from tricept.native.harness_lib import load_harness

    ev = Evaluator(load_harness(model))
    rng = np.random.default_rng(seed)
    home = np.array(model.home, float)
    lo = np.array([home[0] - 0.5, home[1] - 0.5, model.limits.radial_length[0], *(w[0] for w in model.limits.wrist)])
    hi = np.array([home[0] + 0.5, home[1] + 0.5, model.limits.radial_length[1], *(w[1] for w in model.limits.wrist)])
    x = lo + (hi - lo) * rng.random((poses_per_repeat, 6))
    out = np.empty((poses_per_repeat, len(COLUMNS)))
    ev.eval(x[:1000], out[:1000])  # warm up
    rates = []
    for _ in range(repeats):
        t0 = time.thread_time()
        ev.eval(x, out)
        dt = time.thread_time() - t0
        rates.append(poses_per_repeat / dt if dt > 0 else math.inf)
    rates_a = np.array(rates)
    med = float(np.median(rates_a))
    return {"poses_per_s_median": med, "poses_per_s_min": float(rates_a.min()), "poses_per_s_max": float(rates_a.max()),
            "spread_rel": float((rates_a.max() - rates_a.min()) / med), "repeats": repeats,
            "poses_per_repeat": poses_per_repeat, "ns_per_pose_median": 1e9 / med,
            "clock": "time.thread_time around one th_workspace_eval call of poses_per_repeat poses (ctypes included)",
            "within_limits_fraction": float(within(out).mean())}
