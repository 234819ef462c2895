"""The plots and numbers of docs/calibration.md, from a simulated laser tracker.

    .venv/bin/python examples/calibration.py --out docs/calibration

1. ``tricept calibration-poses --target-offset 0.03,0.04,0.01 --out poses.csv`` (50 poses).
2. The robot as built: the shipped model with up to 0.5 mm of error on every coordinate of
   a_i and b_i, 0.2 mm on d_w and d_e, 0.5 mm on the leg offsets, 1 mrad on the wrist offsets
   (``tricept.ident.calibration_poses.perturbed_parameters``, seed 26, the end-to-end test's);
   the tracker 3 m away at a random orientation; the reflector 5 cm off the tool axis.
3. The tracker's readings at the poses, 10 um of noise per coordinate, and
   ``tricept calibrate measurements.csv --out calibrated.toml``, as a user runs it.
4. Validation on 200 other poses; the parameters' errors against the truth (in the
   calibration's gauge); the same with 50 random poses instead of the chosen ones.

Writes into OUT: residuals.png, parameters.png, validation.png, spectrum.png and
calibration.json (every number); the files a user would have go to --work.
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from tricept.cli import main as tricept_main  # noqa: E402
from tricept.ident import calibrate as cal  # noqa: E402
from tricept.ident import kinematic as kin  # noqa: E402
from tricept.ident.calibration_poses import (candidate_poses, perturbed_parameters, readings_of,  # noqa: E402
                                             simulate_measurements)
from tricept.io.csvio import read_csv_columns, write_csv  # noqa: E402
from tricept.io.provenance import measured_stamp  # noqa: E402
from tricept.model import load_model  # noqa: E402

SEED, NOISE, TARGET = 26, 10e-6, (0.03, 0.04, 0.01)


def rms(v) -> float:
    return float(np.sqrt(np.mean(np.square(v))))


def calibrate_at(work: Path, name: str, readings, model, truth, rng) -> tuple[cal.Result, dict]:
    m, _ = simulate_measurements(model, truth, readings, NOISE, rng)
    path = work / f"{name}.csv"
    write_csv(path, list(cal.READINGS + cal.POSITION) + ["sigma"], np.column_stack([readings, m, np.full(len(m), NOISE)]))
    out = work / f"{name}.toml"
    assert tricept_main(["calibrate", str(path), "--out", str(out)]) == 0
    result = cal.run_calibrate(path, None, out)  # the same run again, for its objects
    return result, json.loads(out.with_suffix(".meta.json").read_text())


def validate(result: cal.Result, model, truth, x, rng) -> tuple[np.ndarray, np.ndarray]:
    readings = readings_of(model, x)
    m, x_p = simulate_measurements(model, truth, readings, NOISE, rng, x[:, :3])
    after = kin.nominal(result.calibrated, result.after.params.r_i, result.after.params.t_i, result.after.params.target)
    before = kin.nominal(model, result.before.params.r_i, result.before.params.t_i, result.before.params.target)
    e_after = np.linalg.norm(kin.evaluate(result.calibrated, readings, after, x_p).m - m, axis=1)
    e_before = np.linalg.norm(kin.evaluate(model, readings, before, x[:, :3]).m - m, axis=1)
    return e_before, e_after


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=Path("docs/calibration"))
    parser.add_argument("--work", type=Path, default=None)
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    work = args.work or Path(tempfile.mkdtemp(prefix="calibration-"))
    work.mkdir(parents=True, exist_ok=True)
    model = load_model()

    assert tricept_main(["calibration-poses", "--target-offset", ",".join(map(str, TARGET)),
                         "--out", str(work / "poses.csv")]) == 0
    readings = read_csv_columns(work / "poses.csv", cal.READINGS).data
    chosen = json.loads((work / "poses.meta.json").read_text())["poses"]
    rng = np.random.default_rng(SEED)
    truth = perturbed_parameters(model, rng, target=TARGET)
    result, meta = calibrate_at(work, "measurements", readings, model, truth, rng)
    fixed = {n: kin.nominal(model).value(n) for n in result.identifiability.dropped_names}
    gauged = kin.to_gauge(truth, fixed)
    truth_values = {n: gauged.value(n) for n in result.estimates()}
    cal.plot_results(result, args.out, truth_values)

    x_val = candidate_poses(model, np.random.default_rng(SEED + 1), 200)
    e_before, e_after = validate(result, model, truth, x_val, rng)
    random_x = candidate_poses(model, np.random.default_rng(SEED + 2), len(readings))
    result_r, _ = calibrate_at(work, "random", readings_of(model, random_x), model, truth, rng)
    _, e_random = validate(result_r, model, truth, x_val, rng)

    fig, ax = plt.subplots(figsize=(7, 3.5), constrained_layout=True)
    bins = np.geomspace(1, 3000, 60)
    for e, label in ((e_before, "nominal model"), (e_random, "calibrated on 50 random poses"),
                     (e_after, "calibrated on the 50 chosen poses")):
        ax.hist(e * 1e6, bins=bins, alpha=0.6, label=f"{label}: RMS {rms(e) * 1e6:.1f} um")
    ax.axvline(math.sqrt(3) * NOISE * 1e6, color="k", lw=0.8, ls="--", label="noise RMS of a 3-D point")
    ax.set_xscale("log")
    ax.set_xlabel("|measured - predicted| on 200 other poses [um]")
    ax.set_ylabel("poses")
    ax.legend(fontsize=8)
    fig.savefig(args.out / "validation.png", dpi=110)
    plt.close(fig)

    ident = result.identifiability
    order = np.argsort(-ident.residuals)
    fig, ax = plt.subplots(figsize=(8, 3.2), constrained_layout=True)
    ax.bar(range(len(order)), np.maximum(ident.residuals[order], 1e-17),
           color=["C0" if j in ident.kept else "C3" for j in order])
    ax.axhline(kin.KEEP_TOLERANCE, color="k", lw=0.8, ls="--", label="KEEP_TOLERANCE")
    ax.set_yscale("log")
    ax.set_xticks(range(len(order)), [ident.names[j] for j in order], rotation=90, fontsize=7)
    ax.set_ylabel("|R_jj| (unit columns)")
    ax.set_title("What each parameter adds to those before it (red: kept at nominal)")
    ax.legend(fontsize=8)
    fig.savefig(args.out / "spectrum.png", dpi=110)
    plt.close(fig)

    z = {n: (v - truth_values[n]) / s for n, (_, v, s) in result.estimates().items()}
    numbers = {
        "poses": len(readings), "noise_m": NOISE, "identified": len(ident.kept), "kept_nominal": list(ident.dropped_names),
        "fit": {"before_rms_um": rms(result.before.distances) * 1e6,
                "before_max_um": float(result.before.distances.max() * 1e6), "after_rms_um": rms(result.after.distances) * 1e6,
                "after_max_um": float(result.after.distances.max() * 1e6), "chi2_reduced": result.after.chi2_reduced,
                "iterations": result.after.iterations},
        "validation_200": {"nominal_rms_um": rms(e_before) * 1e6, "nominal_max_um": float(e_before.max() * 1e6),
                           "calibrated_rms_um": rms(e_after) * 1e6, "calibrated_max_um": float(e_after.max() * 1e6),
                           "random_poses_rms_um": rms(e_random) * 1e6, "random_poses_max_um": float(e_random.max() * 1e6),
                           "noise_rms_um": math.sqrt(3) * NOISE * 1e6},
        "largest_error_in_sigma": sorted(((n, float(v)) for n, v in z.items()), key=lambda t: -abs(t[1]))[:5],
        "poses_o1": {"chosen": chosen["observability"]["O1"], "random_sets_median": chosen["o1_random_sets_median"],
                     "ratio": chosen["observability"]["O1"] / chosen["o1_random_sets_median"]},
        "observability": ident.indices(), "observability_random": result_r.identifiability.indices(),
        "smallest_kept_residual": float(min(ident.residuals[list(ident.kept)])),
        "largest_dropped_residual": float(max(ident.residuals[list(ident.dropped)])),
        "sigma_um_or_urad": {n: s * 1e6 for n, (_, _, s) in result.estimates().items()},
    }
    (args.out / "calibration.json").write_text(json.dumps({**measured_stamp(), **numbers}, indent=2) + "\n")
    print(json.dumps(numbers["validation_200"], indent=2))
    print(f"work files in {work}")


if __name__ == "__main__":
    main()
