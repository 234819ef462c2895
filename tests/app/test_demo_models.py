"""``tricept demo`` works for any valid model (issue 23): a property test over drawn models.

Models are drawn from a seeded numpy RNG (the seed is printed; set TRICEPT_DEMO_MODELS_SEED to
replay one run): random base and platform joint circles with perturbed angles, radii and heights,
physical masses and inertias, limits (sometimes with the passive-joint limits), gravity standing,
hanging or tilted, with or without ``home`` (sometimes a home on the wrist's singular set q5 = 0)
and with or without the exact leg keys. Each is written as TOML text and loaded through
``parse_model``: a draw that the loader refuses is counted with its reason and another is drawn,
until N_MODELS valid ones are placed. For each: the demo's placement keeps its margins, and the
placed push task runs through the C harness's closed loop (an unoptimised build of the harness
library: the same C, compiled fastest). tests/app/test_demo_models_whole.py runs the whole demo, with its
build, on N_WHOLE of the same draws (a separate module, so pytest-xdist runs the two at once).
"""

from __future__ import annotations

import functools
import math
import os
import subprocess
import sys
import time
import tomllib
import zlib
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import ASYMMETRIC, push_forces
from tricept.codegen.generate import generate
from tricept.codegen.tree import write_tree
from tricept.errors import InputError
from tricept.io import placement
from tricept.io.trajectory import demo_motion
from tricept.model import limit_problems, load_model, parse_model, pose
from tricept.model.validate import ValidationError
from tricept.native.build import build_harness
from tricept.native.harness_lib import _open
from tricept.native.sim_run import run_simulation

N_MODELS = int(os.environ.get("TRICEPT_DEMO_MODELS", 20))  # valid, placed models per run
N_WHOLE = 2  # of them, run through the whole demo with its build (tests/app/test_demo_models_whole.py)
MAX_DRAWS = 100  # give up (and fail) if this many draws give fewer than N_MODELS placed models
BODY_MASS = {"gimbal": (2, 8), "sleeve": (8, 25), "platform": (10, 30), "wrist1": (3, 12), "wrist2": (2, 8),
             "wrist3": (1, 6)}


def _fmt(v) -> str:
    return "[" + ", ".join(repr(float(x)) for x in v) + "]"


def _rotation(rng) -> np.ndarray:
    q = rng.normal(size=4)
    return pose.quat_to_rot(q / np.linalg.norm(q))


def _inertia(rng, lo: float, hi: float) -> list[float]:
    """A physical inertia tensor: the second moments (a, b, c) of a mass distribution about its
    principal axes give principal moments (b + c, a + c, a + b), which meet the triangle
    inequality; turned by a random rotation."""
    a, b, c = rng.uniform(lo, hi, 3)
    rot = _rotation(rng)
    m = rot @ np.diag([b + c, a + c, a + b]) @ rot.T
    return [m[0, 0], m[1, 1], m[2, 2], m[0, 1], m[0, 2], m[1, 2]]


def _circle(rng, radius: float, height: float, spread_deg: float) -> np.ndarray:
    angles = np.radians([90.0, 210.0, 330.0] + rng.uniform(-spread_deg, spread_deg, 3))
    radii = radius * rng.uniform(0.9, 1.1, 3)
    return np.column_stack([radii * np.cos(angles), radii * np.sin(angles), rng.uniform(-height, height, 3)])


def draw_model(rng, index: int) -> tuple[str, dict]:
    """(TOML text of a drawn model, what was drawn)."""
    base = _circle(rng, rng.uniform(0.35, 0.55), 0.04, 10.0)
    plat = _circle(rng, rng.uniform(0.12, 0.22), 0.02, 10.0)
    d_w, d_e = rng.uniform(0.1, 0.3), rng.uniform(0.05, 0.25)
    r_lo = rng.uniform(0.5, 0.7)
    r_hi = r_lo + rng.uniform(0.35, 0.6)
    geom = type("G", (), {"base_joints": base, "platform_joints": plat, "wrist_offset": d_w, "tool_offset": d_e})
    legs = np.array([pose.leg_lengths(geom, (a, b, r)) for a in (-0.15, 0.0, 0.15) for b in (-0.15, 0.0, 0.15)
                     for r in np.linspace(r_lo, r_hi, 5)])
    q_lo, q_hi = legs.min() - rng.uniform(0.0, 0.05), legs.max() + rng.uniform(0.0, 0.05)
    if rng.random() < 0.3:  # limits that bind inside the radial stroke
        span = q_hi - q_lo
        q_lo, q_hi = q_lo + rng.uniform(0, 0.15) * span, q_hi - rng.uniform(0, 0.15) * span
    w4 = (-rng.uniform(1.5, 3.1), rng.uniform(1.5, 3.1))
    w5 = (-rng.uniform(0.8, 2.2), rng.uniform(0.8, 2.2)) if rng.random() < 0.8 else \
        (rng.uniform(0.05, 0.3), rng.uniform(1.5, 2.2))
    w6 = (-rng.uniform(1.5, 3.1), rng.uniform(1.5, 3.1))
    gravity_kind = rng.choice(["standing", "hanging", "tilted"])
    gravity = {"standing": np.array([0.0, 0.0, -9.81]), "hanging": np.array([0.0, 0.0, 9.81])}.get(str(gravity_kind))
    if gravity is None:
        g = rng.normal(size=3)
        gravity = 9.81 * g / np.linalg.norm(g)
    home_kind = rng.choice(["none", "given", "singular"], p=[0.4, 0.35, 0.25])
    if home_kind == "singular" and not w5[0] <= 0.0 <= w5[1]:
        home_kind = "given"
    r_home = rng.uniform(r_lo + 0.1 * (r_hi - r_lo), r_hi - 0.1 * (r_hi - r_lo))
    home = None
    if home_kind != "none":
        q5 = 0.0 if home_kind == "singular" else float(np.clip(rng.choice([-1, 1]) * rng.uniform(0.3, 1.2), *w5))
        home = [rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), r_home, float(np.clip(rng.uniform(-1, 1), *w4)),
                q5, float(np.clip(rng.uniform(-1, 1), *w6))]
    exact = rng.random() < 0.35  # the exact model's functions take about twice as long to derive and build
    passive = rng.random() < 0.3
    lines = [f'name = "m{index}"', f"gravity = {_fmt(gravity)}"]
    if home is not None:
        lines.append(f"home = {_fmt(home)}")
    lines += ["", "[geometry]", f"base_joints = [{', '.join(_fmt(a) for a in base)}]",
              f"platform_joints = [{', '.join(_fmt(b) for b in plat)}]", f"wrist_offset = {d_w!r}",
              f"tool_offset = {d_e!r}", "", "[limits]", f"leg_length = {_fmt((q_lo, q_hi))}",
              f"radial_length = {_fmt((r_lo, r_hi))}", f"wrist = [{_fmt(w4)}, {_fmt(w5)}, {_fmt(w6)}]"]
    if passive:
        lines += [f"cardan = {rng.uniform(0.5, 1.0)!r}", f"spherical = {rng.uniform(0.6, 1.2)!r}"]
    for name, (lo, hi) in BODY_MASS.items():
        com = rng.uniform(-0.03, 0.03, 3)
        if name == "platform":
            com[2] = rng.uniform(-0.4, 0.0)
        lines += ["", f"[bodies.{name}]", f"mass = {rng.uniform(lo, hi)!r}", f"com = {_fmt(com)}",
                  f"inertia = {_fmt(_inertia(rng, 0.002, 0.3))}"]
    lines += ["", "[legs]", f"piston_mass = {rng.uniform(0.5, 4.0)!r}", f"cylinder_mass = {rng.uniform(2.0, 12.0)!r}"]
    if exact:
        # Each Cardan axis 50-90 deg from its leg's axis at home (the file needs 30 deg), either sign.
        x_home = home or [0.0, 0.0, 0.5 * (r_lo + r_hi)]
        axes = []
        for lv in pose.leg_vectors(geom, x_home[:3]):
            u = lv / np.linalg.norm(lv)
            v = np.cross(u, rng.normal(size=3))
            v /= np.linalg.norm(v)
            theta = math.radians(rng.uniform(50.0, 90.0))
            c = rng.choice([-1.0, 1.0]) * (math.cos(theta) * u + math.sin(theta) * v)
            axes.append(c / np.linalg.norm(c))
        lines += [f"cardan_axes = [{', '.join(_fmt(c) for c in axes)}]",
                  f"cylinder_com = {rng.uniform(0.1, 0.4)!r}", f"cylinder_inertia = {_fmt(_inertia(rng, 0.001, 0.1))}",
                  f"piston_com = {-rng.uniform(0.1, 0.4)!r}", f"piston_inertia = {_fmt(_inertia(rng, 0.0005, 0.05))}"]
    kinds = {"gravity": str(gravity_kind), "home": str(home_kind), "exact": exact, "passive": passive}
    return "\n".join(lines) + "\n", kinds


def _check_placement(model, placed) -> None:
    """The start, the path and the rest pose keep the margins; the CLDK motion about the start
    and its initial estimate are within the limits; the surface is across the path."""
    start = np.array(placed.start)
    assert placement.margin_problems(model, start) == []
    if tuple(start) != tuple(model.home):
        assert placed.note and "cannot start the demo" in placed.note
    sc = placed.scenario
    assert sc.x0 == placed.start
    (plane,) = sc.planes
    n = np.array(plane.normal)
    p0, _ = pose.tool_pose(model.geometry, start)
    assert np.dot(p0 - np.array(plane.point), n) > 0  # the tool starts in free space
    depth = float(np.dot(np.array(plane.point) - np.array(sc.target_position), n))
    assert depth > 0  # the target lies past the surface
    rest = np.array(sc.target_position) + depth * n
    xs = placement.path_configurations(model, start, sc.target_position, sc.target_orientation, rest)
    assert placement.path_problems(model, xs) == []
    _, x, _ = demo_motion(model, duration=6.0, dt=1e-2, centre=start)
    assert all(not limit_problems(model, xi) for xi in x)


def _closed_loop(model, placed, folder: Path) -> dict:
    """The placed push task through the harness's C closed loop (an unoptimised build of the
    library: CMake's build type None, -O0 without debug information)."""
    generated = generate(model)
    write_tree(generated.files, folder / "generated_c")
    build = build_harness(model, folder / "generated_c", folder / "build", build_type="None",
                          target="tricept_harness")
    harness = _open(build / "libtricept_harness.so", model, generated.functions)
    columns, rows = run_simulation(harness, placed.scenario)
    return {n: rows[:, i] for i, n in enumerate(columns)}


def _check_run(model, sc, c: dict) -> None:
    """The run kept the margins of its placement: the controller never damped (rcond(J_e) stayed
    above the controller's threshold), the robot stayed within every limit and off the wrist's
    singular set, and the contact settled at the springs-in-series force."""
    x = np.column_stack([c[k] for k in ("alpha", "beta", "r", "q4", "q5", "q6")])
    assert np.all(np.isfinite(x))
    assert not np.any(c["damped"]), f"{model.name}: the controller damped {int(np.sum(c['damped']))} cycles"
    outside = [(float(t), limit_problems(model, xi)) for t, xi in zip(c["t"][::10], x[::10]) if limit_problems(model, xi)]
    assert not outside, f"{model.name}: outside the limits at t = {outside[0][0]} s: {outside[0][1]}"
    assert np.abs(np.sin(x[:, 4])).min() > placement.WRIST_MIN_SIN / 2, f"{model.name}: near the wrist's singular set"
    force, expected = push_forces(c, sc)
    assert force == pytest.approx(expected, rel=1e-3)


def session_seed() -> int:
    """The seed of this test session's draws, the same in every pytest-xdist worker (so the
    whole-demo module, tests/app/test_demo_models_whole.py, draws the same models):
    $TRICEPT_DEMO_MODELS_SEED, else one drawn per test run."""
    if "TRICEPT_DEMO_MODELS_SEED" in os.environ:
        return int(os.environ["TRICEPT_DEMO_MODELS_SEED"])
    run = os.environ.get("PYTEST_XDIST_TESTRUNUID")
    return zlib.crc32(run.encode()) if run else _PROCESS_SEED


_PROCESS_SEED = time.time_ns() % 2 ** 32


@functools.lru_cache(maxsize=4)
def placed_models(seed: int, n: int) -> list[tuple[int, str, object, object, dict]]:
    """The first ``n`` drawn models that the loader accepts and the demo places, as (index,
    TOML text, Model, placement.Placement, what was drawn), each placement checked; prints what was
    refused and why. Drawn once per process for each (seed, n): callers must not change them."""
    rng = np.random.default_rng(seed)
    refused, no_room, kinds = Counter(), [], Counter()
    out = []
    t0 = time.perf_counter()
    index = 0
    for index in range(MAX_DRAWS):
        if len(out) == n:
            break
        text, drawn = draw_model(rng, index)
        try:
            model = parse_model(tomllib.loads(text))
        except ValidationError as exc:
            refused[exc.problems[0].split(":")[0]] += 1
            continue
        try:
            placed = placement.place_demo(model)
        except InputError as exc:
            assert f"model '{model.name}': no room for the demo's push task" in str(exc)
            no_room.append(str(exc))
            continue
        _check_placement(model, placed)
        out.append((index, text, model, placed, drawn))
        kinds.update(f"{k}={v}" for k, v in drawn.items())
    print(f"seed {seed}: drew {index} models, {len(out)} placed, refused by the loader {dict(refused)}, "
          f"no room for the task {len(no_room)} ({time.perf_counter() - t0:.2f} s)")
    print(f"placed: {dict(sorted(kinds.items()))}")
    for line in no_room:
        print(f"  no room: {line}")
    assert len(out) == n, f"only {len(out)} of {MAX_DRAWS} draws placed"
    assert len(no_room) <= n // 4, "the demo leaves no room on too many drawn models"
    return out


def test_the_demo_is_placed_and_runs_closed_loop_on_drawn_models(tmp_path):
    seed = session_seed()
    print(f"\nTRICEPT_DEMO_MODELS_SEED={seed}")
    t0 = time.perf_counter()
    for index, _, model, placed, drawn in placed_models(seed, N_MODELS):
        t = time.perf_counter()
        folder = tmp_path / f"m{index}"
        folder.mkdir()
        _check_run(model, placed.scenario, _closed_loop(model, placed, folder))
        print(f"  closed loop {time.perf_counter() - t:5.2f} s {drawn}")
    print(f"total {time.perf_counter() - t0:.1f} s")


def _asymmetric_hanging(home: str | None) -> str:
    """The asymmetric test model hanging (gravity +z), with ``home`` (TOML text) or without."""
    text = ASYMMETRIC.read_text().replace("gravity = [0.4, -0.7, -9.7]", "gravity = [0.4, -0.7, 9.7]")
    lines = [line for line in text.splitlines() if not line.startswith("home =")]
    return "\n".join(([f"home = {home}"] if home else []) + lines) + "\n"


def test_the_issue_case_hanging_asymmetric_without_home_starts_at_home():
    """Issue 23's failing case: without home the default home has q5 = 0.5 rad, which keeps the
    margins, so the demo starts there and says nothing."""
    model = parse_model(tomllib.loads(_asymmetric_hanging(None)))
    assert model.home[4] == 0.5
    placed = placement.place_demo(model)
    assert placed.start == model.home and placed.note == ""
    _check_placement(model, placed)


def test_a_home_on_the_wrist_singular_set_starts_nearby_and_says_so():
    model = parse_model(tomllib.loads(_asymmetric_hanging("[0.05, -0.04, 0.8, 0.3, 0.0, -0.2]")))
    placed = placement.place_demo(model)
    assert placed.start != model.home
    assert "|sin q5| = 0 below WRIST_MIN_SIN" in placed.note and "starting from the nearby pose" in placed.note
    # q5 moved off zero (to the default home's value), nothing else.
    assert placed.start[4] == 0.5 and placed.start[:4] == model.home[:4] and placed.start[5] == model.home[5]
    _check_placement(model, placed)
    assert placement.place_demo(model) == placed  # deterministic


def test_a_home_near_the_parallel_singular_set_starts_nearby_and_says_so(monkeypatch):
    """A home whose rcond(J_p^-1) is below the margin (a tilted home, the margin raised just above
    its value): the start moves (r, alpha, beta stepped) to a pose that keeps it."""
    model = parse_model(tomllib.loads(_asymmetric_hanging("[0.2, -0.2, 0.8, 0.3, 0.7, -0.2]")))
    home_rcond = pose.rcond(pose.jac_p_inv(model.geometry, model.home[:3]))
    monkeypatch.setattr(placement, "PARALLEL_MIN_RCOND", home_rcond * 1.005)
    placed = placement.place_demo(model)
    assert "rcond(J_p^-1)" in placed.note and "near the parallel singular set" in placed.note
    assert pose.rcond(pose.jac_p_inv(model.geometry, placed.start[:3])) >= home_rcond * 1.005
    assert placed.start[3:] == model.home[3:]
    _check_placement(model, placed)


def test_a_model_without_room_for_the_task_is_refused_up_front(tmp_path):
    """q5 limited to [-0.1, 0.1] keeps the wrist within |sin q5| < WRIST_MIN_SIN everywhere: the
    demo says why before deriving or building anything, exits 2 and writes nothing."""
    text = ASYMMETRIC.read_text().replace("[-1.9, 2.1]", "[-0.1, 0.1]").replace(
        "home = [0.05, -0.04, 0.8, 0.3, 0.7, -0.2]", "home = [0.05, -0.04, 0.8, 0.3, 0.05, -0.2]")
    path = tmp_path / "narrow.toml"
    path.write_text(text)
    load_model(path)  # a valid model
    proc = subprocess.run([sys.executable, "-m", "tricept.cli", "demo", "--model", str(path), "--out",
                           str(tmp_path / "out")], capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "model 'asym': no room for the demo's push task" in proc.stderr and "WRIST_MIN_SIN" in proc.stderr
    assert "Traceback" not in proc.stderr and "deriving" not in proc.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["narrow.toml"]
