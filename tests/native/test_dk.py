"""Every real direct-kinematics solution (th_dk_all, ``tricept dk``) against an independent
brute-force solver (tests/dk_reference.py: multi-start Newton, numpy only, no elimination).

Tolerances: solution sets equal to 1e-9 (max-norm with the angles wrapped), every leg residual
<= 1e-10 m (both the issue's figures). The stored cases (tests/dk_cases.json, the reference's
output) include geometries with 12, 14, 16 and 18 real solutions and two near-singular poses;
fresh random poses are solved by the reference here, in the test, on every run.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from tests.dk_reference import brute_force_dk
from tricept.model import load_model, passive_limit_problems, pose
from tricept.native.dk import solve
from tricept.native.harness_lib import TH_E_NONFINITE, TH_E_PARAM, HarnessError

ROOT = Path(__file__).resolve().parents[2]
CASES = json.loads((ROOT / "tests" / "dk_cases.json").read_text())
MODELS = {"shipped": None, "asymmetric": "tests/models/asymmetric.toml", "irregular": "tests/models/irregular.toml"}
SAME = 1e-9
RESIDUAL = 1e-10


def _model_key(path: str) -> str:
    return next(k for k, v in MODELS.items() if v == path or (v is None and path.endswith("tricept.toml")))


@pytest.fixture(scope="module")
def solvers(request):
    from tests.conftest import harness_of

    cache = {}

    def get(key):
        if key not in cache:
            model = load_model(None if MODELS[key] is None else ROOT / MODELS[key])
            cache[key] = (model, harness_of(model))
        return cache[key]
    return get


def _distance(a, b) -> float:
    return max(abs(math.remainder(a[0] - b[0], 2 * math.pi)), abs(math.remainder(a[1] - b[1], 2 * math.pi)),
               abs(a[2] - b[2]))


def _check_against(model, result, reference, x_true=None):
    ours = [s.x_p for s in result.solutions]
    assert len(ours) == len(reference), (len(ours), len(reference), ours, reference)
    for ref in reference:
        assert min(_distance(ref, x) for x in ours) <= SAME, f"reference solution {ref} missing from {ours}"
    for x in ours:
        assert min(_distance(ref, x) for ref in reference) <= SAME, f"extra solution {x}"
    if x_true is not None:
        assert min(_distance(x_true, x) for x in ours) <= SAME, "the true pose is not among the solutions"
    _check_invariants(model, result)


def _check_invariants(model, result):
    """Residuals (in numpy, not the C), angle ranges, limits flags (legs, r and passive joints),
    order, distinctness."""
    lo, hi = model.limits.leg_length
    legs_in = all(lo <= q <= hi for q in result.q_p)
    seen_outside = False
    for k, s in enumerate(result.solutions):
        a, b, r = s.x_p
        assert np.abs(pose.leg_lengths(model.geometry, s.x_p) - result.q_p).max() <= RESIDUAL
        assert -math.pi < a <= math.pi and -math.pi < b <= math.pi
        assert s.within_limits == (legs_in and model.limits.radial_length[0] <= r <= model.limits.radial_length[1]
                                   and not passive_limit_problems(model, s.x_p))
        assert not (s.within_limits and seen_outside), "a solution within limits after one outside"
        seen_outside |= not s.within_limits
        for other in result.solutions[:k]:
            assert _distance(s.x_p, other.x_p) > 1e-8
    assert result.max_residual <= RESIDUAL and result.tail < 1e-6


@pytest.mark.parametrize("case", CASES, ids=[f"{Path(c['model']).stem}-{c['n_solutions']}"
                                             + ("-near-singular" if c.get("near_singular") else "") for c in CASES])
def test_stored_cases_match_the_reference(solvers, case):
    model, h = solvers(_model_key(case["model"]))
    result = solve(h, case["q"])
    _check_against(model, result, case["solutions"], case["x_p_true"])
    assert len(result.solutions) == case["n_solutions"]


def test_more_than_eight_and_up_to_eighteen_solutions_are_found(solvers):
    """The paper's "eight" is not the class's bound: irregular.toml reaches 18."""
    counts = [c["n_solutions"] for c in CASES if "irregular" in c["model"]]
    assert max(counts) >= 16 and any(n > 8 for n in counts)
    model, h = solvers("irregular")
    best = max((c for c in CASES if "irregular" in c["model"]), key=lambda c: c["n_solutions"])
    assert len(solve(h, best["q"]).solutions) == best["n_solutions"]


@pytest.mark.parametrize("key", list(MODELS))
def test_fresh_random_poses_match_the_reference(solvers, key):
    """Poses the stored cases never saw: the reference solves them here."""
    model, h = solvers(key)
    rng = np.random.default_rng(20261213)
    home = np.array(model.home[:3])
    for _ in range(2):
        x_true = home + np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), 0.0])
        x_true[2] = rng.uniform(*model.limits.radial_length)
        q = pose.leg_lengths(model.geometry, x_true)
        reference = brute_force_dk(np.array(model.geometry.base_joints), np.array(model.geometry.platform_joints), q)
        _check_against(model, solve(h, q), reference, x_true)


def test_symmetric_robot_at_its_home_pose_with_equal_legs(solvers):
    """The home pose of the shipped (symmetric) robot lies on the resultant's spurious set, where
    all three legs' equations coincide: dividing by S^2 alone would lose it."""
    model, h = solvers("shipped")
    x_true = np.array([0.0, 0.0, model.home[2]])
    q = pose.leg_lengths(model.geometry, x_true)
    reference = brute_force_dk(np.array(model.geometry.base_joints), np.array(model.geometry.platform_joints), q)
    _check_against(model, solve(h, q), reference, x_true)


def test_symmetric_robot_on_its_symmetry_plane_beta_zero(solvers):
    """Poses with beta = 0 up to rounding (-eps, 0, +eps: numerically the plane through the shipped
    robot's symmetry, where legs 2 and 3 are equally long or one ulp apart), alpha and r spread
    over the limits. Legs 2 and 3 one ulp apart made the pair (2, 3)'s spurious factor S
    nearly constant and ~1e-31 of its scale, so the pair scored best while its quotient was
    rounding noise, and th_dk_all failed with TH_E_DIVERGED (46 of `tricept workspace`'s 343
    solves). Every solution must be there, as the reference finds them."""
    model, h = solvers("shipped")
    a, b = np.array(model.geometry.base_joints), np.array(model.geometry.platform_joints)
    lo, hi = model.limits.radial_length
    swing = model.limits.cardan if model.limits.cardan is not None else 0.5
    eps = np.finfo(float).eps
    ulp_apart = 0
    for k, (alpha, r) in enumerate([(al, rr) for al in np.linspace(-swing, swing, 3) for rr in np.linspace(lo, hi, 3)]):
        beta = (-eps, 0.0, eps)[k % 3]
        x_true = np.array([alpha, beta, r])
        q = pose.leg_lengths(model.geometry, x_true)
        ulp_apart += 0 < abs(q[1] - q[2]) <= 4 * eps
        _check_against(model, solve(h, q), brute_force_dk(a, b, q), x_true)
    assert ulp_apart >= 2, "the poses no longer give legs 2 and 3 an ulp apart: the test lost its point"


def test_unreachable_leg_lengths_give_an_empty_set(solvers):
    """The platform keeps |b_1 - b_2|: legs 1 and 2 shorter than a quarter of the difference
    of |a_1 - a_2| and |b_1 - b_2| each cannot both be met."""
    for key in MODELS:
        model, h = solvers(key)
        a, b = np.array(model.geometry.base_joints), np.array(model.geometry.platform_joints)
        gap = abs(np.linalg.norm(a[0] - a[1]) - np.linalg.norm(b[0] - b[1]))
        q = [gap / 4, gap / 4, 1.0]
        assert solve(h, q).solutions == ()
        assert len(brute_force_dk(a, b, np.array(q))) == 0


def test_bad_leg_lengths_are_refused(solvers):
    _, h = solvers("shipped")
    for q, status in (([1.0, 0.0, 1.0], TH_E_PARAM), ([1.0, -1.0, 1.0], TH_E_PARAM),
                      ([1.0, float("nan"), 1.0], TH_E_NONFINITE), ([float("inf"), 1.0, 1.0], TH_E_NONFINITE)):
        with pytest.raises(HarnessError) as exc:
            solve(h, q)
        assert exc.value.status == status


def _cli(args: list[str]):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "tricept.cli", *args], capture_output=True, text=True, cwd=ROOT)


def test_cli_json_is_the_spec_object_and_matches_the_solver(solvers):
    model, h = solvers("asymmetric")
    x_true = np.array([0.12, -0.08, np.mean(model.limits.radial_length)])
    q = pose.leg_lengths(model.geometry, x_true)
    proc = _cli(["dk", ",".join(repr(float(v)) for v in q), "--model", MODELS["asymmetric"], "--json"])
    assert proc.returncode == 0, proc.stderr
    data = json.loads(proc.stdout)
    assert list(data) == ["solutions"]
    assert all(set(s) == {"x_p", "within_limits"} and len(s["x_p"]) == 3 and isinstance(s["within_limits"], bool)
               for s in data["solutions"])
    assert [tuple(s["x_p"]) for s in data["solutions"]] == [s.x_p for s in solve(h, q).solutions]
    assert data["solutions"][0]["within_limits"]
    table = _cli(["dk", ",".join(repr(float(v)) for v in q), "--model", MODELS["asymmetric"]])
    assert table.returncode == 0 and f"{len(data['solutions'])} real solutions" in table.stdout
    assert table.stdout.count(" yes") == sum(s["within_limits"] for s in data["solutions"])


def test_cli_unreachable_legs_give_an_empty_list_and_status_0():
    proc = _cli(["dk", "0.001,0.001,1.0", "--json"])
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout) == {"solutions": []}


@pytest.mark.parametrize("text", ["1.0,1.0", "1,1,1,1", "0,1,1", "-1,1,1", "1,nan,1", "1,inf,1", "one,1,1", ""])
def test_cli_bad_leg_lengths_exit_2_with_one_line(text):
    proc = _cli(["dk", text])
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("tricept dk: error: ") and proc.stdout == "", proc.stderr


def test_cldk_without_x0_starts_from_the_legs(tmp_path):
    """A trajectory resting at a pose far from home: started from its leg lengths the estimate
    is exact from the first row; started at home (--x0) it is not."""
    from tricept.io.csvio import write_csv
    from tricept.io.trajectory import HEADER, joint_trajectory

    model = load_model(None)
    x = np.array([0.25, -0.2, model.home[2] + 0.08, *model.home[3:]])
    t = np.arange(200) * 1e-3
    traj = tmp_path / "rest.csv"
    write_csv(traj, HEADER, joint_trajectory(model, t, np.tile(x, (len(t), 1)), np.zeros((len(t), 6))))
    for x0, first_error in ((None, 1e-12), (",".join(map(str, model.home)), None)):
        out = tmp_path / "out.csv"
        proc = _cli(["cldk", "--trajectory", str(traj), "--variant", "inverse", "--out", str(out)]
                    + (["--x0", x0] if x0 else []))
        assert proc.returncode == 0, proc.stderr
        rows = np.loadtxt(out, delimiter=",", skiprows=1)
        err = np.abs(rows[0, 1:4] - x[:3]).max()
        if first_error is not None:
            assert err <= first_error
        else:
            assert err > 0.05


def test_transpose_default_gain_tracks_a_hold_out_trajectory(solvers):
    """The transpose variant's default gain (half the stability bound from lambda_max of
    J_p^-1 J_p^-T, re-evaluated along the way) on a trajectory its choice never saw: a
    different motion from the demo's, on two models. The issue's bar: 2e-2; the old Frobenius
    gain 0.5 / (dt ||J_p^-1||_F^2) must do worse."""
    from tricept.io.trajectory import joint_trajectory
    from tricept.native.cldk_run import run_cldk

    for key in ("shipped", "asymmetric"):
        model, h = solvers(key)
        dt, t = 1e-3, np.arange(0, 4.0, 1e-3)
        home = np.array(model.home)
        amp = np.array([0.15, 0.12, 0.04 * (model.limits.radial_length[1] - model.limits.radial_length[0]),
                        0.3, 0.2, 0.3])
        w = 2 * np.pi * np.array([0.37, 0.53, 0.29, 0.41, 0.31, 0.23])
        x = home + amp * np.sin(np.outer(t, w))
        xdot = amp * w * np.cos(np.outer(t, w))
        traj = joint_trajectory(model, t, x, xdot)
        rows = run_cldk(h, traj, dt, "transpose", x[0])
        err = np.abs(rows[:, 1:4] - x[:, :3]).max()
        jinv = pose.jac_p_inv(model.geometry, x[0, :3])
        old = run_cldk(h, traj, dt, "transpose", x[0], 0.5 / (dt * np.sum(jinv ** 2)))
        err_old = np.abs(old[:, 1:4] - x[:, :3]).max()
        assert err <= 2e-2 and err < 0.75 * err_old, (key, err, err_old)
