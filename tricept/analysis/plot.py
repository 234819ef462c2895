"""``tricept plot``: PNG figures of a simulation or CLDK result CSV (matplotlib, no display)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tricept.errors import InputError  # noqa: E402
from tricept.io.csvio import read_numeric_csv  # noqa: E402

SIM_REQUIRED = ["t", "px", "py", "pz", "qw", "qx", "qy", "qz", "fx", "fy", "fz", "mux", "muy", "muz",
                "tau1", "tau2", "tau3", "tau4", "tau5", "tau6"]
CLDK_REQUIRED = ["t", "alpha", "beta", "r", "e1", "e2", "e3"]


def save_figure(fig, path: Path, dpi: int = 110) -> Path:
    """Lay out, write as PNG and close ``fig``; returns ``path``."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path


def orientation_error(c: dict, quat_cols: list[str], ref_cols: list[str]) -> np.ndarray:
    """Per row, the angle (rad) of the rotation between the quaternion columns ``quat_cols`` and
    ``ref_cols`` of ``c`` (scalar first)."""
    q, r = np.column_stack([c[k] for k in quat_cols]), np.column_stack([c[k] for k in ref_cols])
    dot = np.abs(np.sum(q * r, axis=1))
    # The angle from the vector part of r^-1 q is accurate near zero, unlike acos of the dot.
    vec = r[:, :1] * q[:, 1:] - q[:, :1] * r[:, 1:] - np.cross(r[:, 1:], q[:, 1:])
    return 2 * np.arctan2(np.linalg.norm(vec, axis=1), dot)


def plot_simulation(c: dict, out: Path, stem: str) -> list[Path]:
    t = c["t"]
    paths = []
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 7))
    for ax, k in zip(axes, "xyz"):
        ax.plot(t, c[f"p{k}"], label="tool")
        if f"pd{k}" in c:
            ax.plot(t, c[f"pd{k}"], "--", label="desired")
        if f"pc{k}" in c:
            ax.plot(t, c[f"pc{k}"], ":", label="compliant frame")
        ax.set_ylabel(f"p{k} [m]")
        ax.grid(True)
    axes[0].legend(loc="best")
    axes[0].set_title("Tool position")
    axes[-1].set_xlabel("t [s]")
    paths.append(save_figure(fig, out / f"{stem}_position.png"))

    if "qdw" in c:
        fig, ax = plt.subplots(figsize=(8, 3.5))
        ax.semilogy(t, np.maximum(orientation_error(c, ["qw", "qx", "qy", "qz"], ["qdw", "qdx", "qdy", "qdz"]),
                                  1e-16))
        ax.set_title("Orientation error, tool vs desired")
        ax.set_ylabel("angle [rad]")
        ax.set_xlabel("t [s]")
        ax.grid(True)
        paths.append(save_figure(fig, out / f"{stem}_orientation_error.png"))

    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for k in ("fx", "fy", "fz"):
        axes[0].plot(t, c[k], label=k)
    axes[0].set_ylabel("force [N]")
    axes[0].set_title("Contact wrench h (exerted by the tool)")
    for k in ("mux", "muy", "muz"):
        axes[1].plot(t, c[k], label=k)
    axes[1].set_ylabel("moment [N m]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True)
        ax.legend(loc="best")
    paths.append(save_figure(fig, out / f"{stem}_contact_force.png"))

    fig, axes = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    for i in (1, 2, 3):
        axes[0].plot(t, c[f"tau{i}"], label=f"tau{i}")
    axes[0].set_ylabel("leg force [N]")
    axes[0].set_title("Actuator forces")
    for i in (4, 5, 6):
        axes[1].plot(t, c[f"tau{i}"], label=f"tau{i}")
    axes[1].set_ylabel("wrist torque [N m]")
    axes[1].set_xlabel("t [s]")
    for ax in axes:
        ax.grid(True)
        ax.legend(loc="best")
    paths.append(save_figure(fig, out / f"{stem}_actuator_forces.png"))

    if "cldk_e1" in c:
        paths.append(_plot_cldk_error(t, [c["cldk_e1"], c["cldk_e2"], c["cldk_e3"]], out / f"{stem}_cldk_error.png"))
    return paths


def _plot_cldk_error(t, errors, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for i, e in enumerate(errors, start=1):
        ax.semilogy(t, np.maximum(np.abs(e), 1e-16), label=f"|e{i}|")
    ax.set_title("CLDK leg-length error e = q_pd - k(x_p)")
    ax.set_ylabel("[m]")
    ax.set_xlabel("t [s]")
    ax.grid(True)
    ax.legend(loc="best")
    return save_figure(fig, path)


def plot_cldk(c: dict, out: Path, stem: str) -> list[Path]:
    paths = [_plot_cldk_error(c["t"], [c["e1"], c["e2"], c["e3"]], out / f"{stem}_cldk_error.png")]
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(8, 6))
    for ax, k, unit in zip(axes, ("alpha", "beta", "r"), ("rad", "rad", "m")):
        ax.plot(c["t"], c[k])
        ax.set_ylabel(f"{k} [{unit}]")
        ax.grid(True)
    axes[0].set_title("CLDK estimate of x_p")
    axes[-1].set_xlabel("t [s]")
    paths.append(save_figure(fig, out / f"{stem}_cldk_estimate.png"))
    return paths


def plot_result(csv: Path, out: Path) -> list[Path]:
    """Plots for a simulation CSV or a CLDK CSV, recognised by their columns."""
    names, data = read_numeric_csv(csv)
    c = {n: data[:, i] for i, n in enumerate(names)}
    out.mkdir(parents=True, exist_ok=True)
    if all(k in c for k in SIM_REQUIRED):
        return plot_simulation(c, out, csv.stem)
    if all(k in c for k in CLDK_REQUIRED):
        return plot_cldk(c, out, csv.stem)
    raise InputError(f"{csv}: neither a simulation result (needs {','.join(SIM_REQUIRED)}) "
                     f"nor a CLDK result (needs {','.join(CLDK_REQUIRED)})")
