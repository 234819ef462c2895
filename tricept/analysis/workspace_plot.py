"""PNG plots of ``tricept workspace`` (matplotlib, no display); the numbers come from
:mod:`tricept.analysis.workspace`. Conventions there and in docs/workspace.md: SI units, radians, base
frame; a map is a slice through the home pose."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LogNorm  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Ellipse  # noqa: E402

from tricept.analysis.plot import save_figure  # noqa: E402
from tricept.analysis.workspace_eval import COL  # noqa: E402
from tricept.model import Model  # noqa: E402

DPI = 90
AXES = ("x", "y", "z")
PLANES = (("x", "z"), ("y", "z"), ("x", "y"))
LABEL = {"alpha": "alpha [rad]", "beta": "beta [rad]", "r": "r [m]", "q4": "q4 [rad]", "q5": "q5 [rad]"}


def _projections(fig, axes, vox, title: str):
    grid = vox.grid()
    centres = vox.centres()
    for ax, (u, v) in zip(axes, PLANES):
        iu, iv = AXES.index(u), AXES.index(v)
        other = 3 - iu - iv
        h = grid.sum(axis=other)  # axes of h: the remaining two in order
        if iu > iv:
            h = h.T
        m = np.ma.masked_equal(h.T, 0)  # rows: v
        im = ax.pcolormesh(centres[iu], centres[iv], m, shading="nearest", cmap="viridis",
                           norm=LogNorm(vmin=1, vmax=max(2, int(h.max()))))
        ax.set_xlabel(f"{u} [m]")
        ax.set_ylabel(f"{v} [m]")
        ax.set_aspect("equal")
        ax.set_title(f"{title}: {u}{v} projection", fontsize=9)
        fig.colorbar(im, ax=ax, label="samples (summed along the normal)", shrink=0.8)


def _slice_grid(slices, slice_out, name, column):
    uu, vv, _ = slices[name]
    return uu, vv, slice_out[name][:, COL[column]].reshape(len(vv), len(uu))


def _overlay(ax, model: Model, slices, slice_out, name):
    uu, vv, x = slices[name]
    o = slice_out[name]
    shape = (len(vv), len(uu))
    if name == "q4_q5":
        (l4, h4), (l5, h5), _ = model.limits.wrist
        ax.plot([l4, h4, h4, l4, l4], [l5, l5, h5, h5, l5], "w--", lw=1.2)
        for k in range(-1, 2):
            if vv[0] <= k * math.pi <= vv[-1]:
                ax.axhline(k * math.pi, color="red", lw=1.5)
        ax.plot([model.home[3]], [model.home[4]], "k*", ms=9)
    else:
        det = o[:, COL["det_jp_inv"]].reshape(shape)
        if det.min() < 0 < det.max():
            ax.contour(uu, vv, det, levels=[0], colors="red", linewidths=1.5)
        margin = o[:, COL["margin"]].reshape(shape)
        if margin.min() < 0 < margin.max():
            ax.contour(uu, vv, margin, levels=[0], colors="white", linewidths=1.2, linestyles="--")
        u, v = name.split("_")
        idx = {"alpha": 0, "beta": 1, "r": 2}
        ax.plot([model.home[idx[u]]], [model.home[idx[v]]], "k*", ms=9)
    u, v = name.split("_")
    ax.set_xlabel(LABEL[u])
    ax.set_ylabel(LABEL[v])


def _maps(model, slices, slice_out, column: str, title: str, path: Path, log: bool) -> Path:
    fig, axes = plt.subplots(2, 2, figsize=(10, 8.4))
    legend = [Line2D([], [], color="red", lw=1.5, label="det J_p^-1 = 0 / sin q5 = 0"),
              Line2D([], [], color="white", lw=1.2, ls="--", label="limits boundary"),
              Line2D([], [], color="k", marker="*", ls="", label="home pose")]
    for ax, name in zip(axes.ravel(), ("alpha_beta", "alpha_r", "beta_r", "q4_q5")):
        uu, vv, val = _slice_grid(slices, slice_out, name, column)
        pos = val[val > 0]
        if log and len(pos):
            norm = LogNorm(vmin=max(float(pos.min()), float(pos.max()) * 1e-6), vmax=float(pos.max()))
            im = ax.pcolormesh(uu, vv, np.ma.masked_less_equal(val, 0), shading="nearest", cmap="magma", norm=norm)
        else:
            im = ax.pcolormesh(uu, vv, val, shading="nearest", cmap="magma")
        ax.set_facecolor("0.3")
        fig.colorbar(im, ax=ax, shrink=0.85)
        _overlay(ax, model, slices, slice_out, name)
        fixed = {"alpha_beta": f"r = {model.home[2]:g} m", "alpha_r": f"beta = {model.home[1]:g}",
                 "beta_r": f"alpha = {model.home[0]:g}", "q4_q5": "x_p at home"}[name]
        ax.set_title(f"{fixed}, the rest at home", fontsize=9)
    axes[0, 0].legend(handles=legend, fontsize=7, loc="lower left", framealpha=0.85, facecolor="0.85")
    fig.suptitle(f"{title}\nmodel '{model.name}'; grey: 0 (singular)", fontsize=10)
    return save_figure(fig, path, DPI)


def plot_workspace(model: Model, out: Path, *, box, slices, slice_out, pe_vox, ow_vox, dk, ells, ell_out) -> list[Path]:
    paths = []
    fig, axes = plt.subplots(2, 3, figsize=(14, 8.6))
    _projections(fig, axes[0], pe_vox, "tool point p_e")
    _projections(fig, axes[1], ow_vox, "wrist centre o_w")
    fig.suptitle(f"a. Reachable workspace within every limit (legs, r, wrist), model '{model.name}'", fontsize=10)
    paths.append(save_figure(fig, out / "a_reachable_workspace.png", DPI))

    paths.append(_maps(model, slices, slice_out, "rcond_jp", "b. Reciprocal condition number of J_p^-1 (= of J_p)",
                       out / "b_rcond_jp.png", log=True))
    paths.append(_maps(model, slices, slice_out, "rcond_je", "c. Reciprocal condition number of J_e",
                       out / "c_rcond_je.png", log=True))
    paths.append(_maps(model, slices, slice_out, "w_e", "d. Manipulability w = |det J_e| [m^2]",
                       out / "d_manipulability.png", log=True))

    # e. ellipsoids over the tool point's reachable set
    fig, axes = plt.subplots(1, 2, figsize=(12, 5.6))
    grid, centres = pe_vox.grid(), pe_vox.centres()
    valid = [(k, e) for k, e in enumerate(ells) if e is not None]
    sig = [s for _, e in valid for s in e["sigma"] if s > 0]
    extent = float(np.max(pe_vox.size) * pe_vox.n)
    vscale = 0.12 * extent / max(sig) if sig else 1.0
    fscale = 0.12 * extent * min(sig) if sig else 1.0
    for ax, (u, v) in zip(axes, PLANES[:2]):
        iu, iv = AXES.index(u), AXES.index(v)
        h = grid.sum(axis=3 - iu - iv)
        ax.pcolormesh(centres[iu], centres[iv], np.ma.masked_equal(h.T, 0), shading="nearest", cmap="Greys",
                      norm=LogNorm(vmin=1, vmax=max(2, int(h.max()))), alpha=0.5)
        for k, e in valid:
            m = np.array(e["M"])
            c = ell_out[k, [COL["pex"] + iu, COL["pex"] + iv]]
            sub = m[np.ix_([iu, iv], [iu, iv])]
            fsub = np.linalg.inv(m)[np.ix_([iu, iv], [iu, iv])]
            for mat, scale, colour in ((sub, vscale, "tab:blue"), (fsub, fscale, "tab:red")):
                wv, uv = np.linalg.eigh(mat)
                ang = math.degrees(math.atan2(uv[1, -1], uv[0, -1]))
                ax.add_patch(Ellipse(c, 2 * scale * math.sqrt(max(wv[-1], 0)), 2 * scale * math.sqrt(max(wv[0], 0)),
                                     angle=ang, fill=False, color=colour, lw=1.5))
            ax.plot(*c, "k.", ms=4)
        ax.set_xlabel(f"{u} [m]")
        ax.set_ylabel(f"{v} [m]")
        ax.set_aspect("equal")
        ax.set_title(f"{u}{v} projection", fontsize=9)
    axes[0].legend(handles=[Line2D([], [], color="tab:blue", label=f"velocity, 1 (m/s per m/s) drawn as {vscale:.3g} m"),
                            Line2D([], [], color="tab:red", label=f"force, 1 (N per N) drawn as {fscale:.3g} m")],
                   fontsize=7, loc="lower left")
    fig.suptitle("e. Tool-point velocity and force ellipsoids (projections) for unit joint rates / actuator efforts "
                 "(wrist rate x L, wrist torque / L, L = |r + d_w| at home), "
                 f"M = J_v J J^T J_v^T; grey: reachable p_e; model '{model.name}'", fontsize=9)
    paths.append(save_figure(fig, out / "e_ellipsoids.png", DPI))

    # f. direct-kinematics solution counts on the coarse grid, at three r
    da, db, dr, rows, inside = dk
    n = len(da)
    n_real = rows[:, 0].reshape(n, n, n)
    n_in = rows[:, 1].reshape(n, n, n)
    ins = inside.reshape(n, n, n)
    ks = sorted({0, n // 2, n - 1})
    fig, axes = plt.subplots(2, len(ks), figsize=(4.4 * len(ks), 7.6), squeeze=False)
    vmax = max(1.0, float(n_real.max()))
    for j, k in enumerate(ks):
        for i, (vals, what) in enumerate(((n_real, "real solutions"), (n_in, "solutions within the limits"))):
            ax = axes[i, j]
            im = ax.pcolormesh(da, db, np.ma.masked_less(vals[:, :, k].T, 0), shading="nearest", cmap="viridis",
                               vmin=0, vmax=vmax)
            if ins[:, :, k].any() and not ins[:, :, k].all():
                ax.contour(da, db, ins[:, :, k].T.astype(float), levels=[0.5], colors="white", linestyles="--")
            for a_i, a in enumerate(da):
                for b_i, b in enumerate(db):
                    if n <= 15 and vals[a_i, b_i, k] >= 0:
                        ax.text(a, b, str(int(vals[a_i, b_i, k])), ha="center", va="center", fontsize=7, color="w")
            ax.set_title(f"{what}, r = {dr[k]:.3g} m", fontsize=9)
            ax.set_xlabel(LABEL["alpha"])
            ax.set_ylabel(LABEL["beta"])
            fig.colorbar(im, ax=ax, shrink=0.85)
    fig.suptitle(f"f. Number of real direct-kinematics solutions of q_p = k(x_p) (th_dk_solve), model '{model.name}'"
                 "\nwhite dashed: x_p within the leg and radial limits; blank: the solver failed", fontsize=9)
    paths.append(save_figure(fig, out / "f_dk_solutions.png", DPI))
    return paths

