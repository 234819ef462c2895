"""The passive-joint limits ``limits.cardan`` and ``limits.spherical`` (spec section 4): validated,
and part of every "within limits" decision, in Python (limit_problems, sampling) and in the C
harness (th_dk_all's flags and ``tricept dk``, th_workspace_eval, the CLDK's start from the leg
lengths), for any model: every pose is derived from the model's home and limits. The C side's
own checks are harness/tests/test_dk.c (test_passive_limits) and test_workspace.c."""

from __future__ import annotations

import ctypes as C
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import ROOT, harness_of
from tricept.errors import ModelError
from tricept.model import SHIPPED_MODEL, limit_problems, load_model, passive_limit_problems, pose
from tricept.model.sampling import random_configurations
from tricept.model.validate import ValidationError

SHIPPED_TEXT = SHIPPED_MODEL.read_text()
# Limits given to the test models that have none (rad): tight enough that the turned-over
# assembly modes break them, loose enough for their homes' neighbourhoods.
TEST_CARDAN, TEST_SPHERICAL = 0.8, 0.6
PASSIVE_LINE = re.compile(r"^leg ([123]) (Cardan|spherical-joint) swing \S+ rad above limits\.(cardan|spherical) ")


def _with_limits(text: str, cardan: float | None, spherical: float | None) -> str:
    """``text`` with its passive limits replaced by these (None: none)."""
    text = re.sub(r"^(cardan|spherical) = .*\n", "", text, flags=re.MULTILINE)
    extra = "".join(f"{k} = {v!r}\n" for k, v in (("cardan", cardan), ("spherical", spherical)) if v is not None)
    out, n = re.subn(r"^(wrist = .*\n)", lambda m: m.group(1) + extra, text, count=1, flags=re.MULTILINE)
    assert n == 1
    return out


def _model_file(tmp_path_factory, name: str) -> Path:
    """The shipped model, or a test model with TEST_CARDAN and TEST_SPHERICAL added."""
    if name == "shipped":
        return SHIPPED_MODEL
    path = tmp_path_factory.mktemp(f"passive-{name}") / f"{name}.toml"
    path.write_text(_with_limits((ROOT / "tests" / "models" / f"{name}.toml").read_text(), TEST_CARDAN,
                                 TEST_SPHERICAL))
    return path


@pytest.fixture(scope="module", params=["shipped", "asymmetric", "irregular"])
def limited(request, tmp_path_factory):
    """A model with passive limits (the asymmetric one's home is tilted: its home directions are
    not the legs' symmetric ones)."""
    model = load_model(_model_file(tmp_path_factory, request.param))
    assert model.limits.cardan is not None and model.limits.spherical is not None
    return model


@pytest.fixture(scope="module", params=["shipped", "asymmetric"])
def limited_harness(request, tmp_path_factory):
    model = load_model(_model_file(tmp_path_factory, request.param))
    return model, harness_of(model)


# ---------------------------------------------------------------- validation


@pytest.mark.parametrize("key,value,phrase", [
    ("cardan", "0.0", "(0, pi]"), ("cardan", "-0.3", "(0, pi]"), ("spherical", "3.2", "(0, pi]"),
    ("spherical", "nan", "finite"), ("cardan", "inf", "finite"), ("cardan", "'0.7'", "expected a number"),
    ("spherical", "true", "expected a number")])
def test_bad_passive_limits_are_refused_naming_the_key(tmp_path, key, value, phrase):
    text, n = re.subn(rf"^{key} = .*$", f"{key} = {value}", SHIPPED_TEXT, count=1, flags=re.MULTILINE)
    assert n == 1
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ModelError) as exc:
        load_model(path)
    lines = str(exc.value).splitlines()
    assert any(f"limits.{key}" in line and phrase in line for line in lines), lines


def test_pi_and_absent_limits_are_accepted_and_absent_means_no_limit(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text(_with_limits(SHIPPED_TEXT, math.pi, None))
    model = load_model(path)
    assert model.limits.cardan == math.pi and model.limits.spherical is None
    path.write_text(_with_limits(SHIPPED_TEXT, None, None))
    model = load_model(path)
    assert model.limits.cardan is None and model.limits.spherical is None
    # the platform turned over about x at the home r: legs far from home, still no passive line
    turned = [math.pi, 0.0, model.home[2], *model.home[3:]]
    assert passive_limit_problems(model, turned) == []
    assert not any(PASSIVE_LINE.match(p) for p in limit_problems(model, turned))


def test_home_is_within_its_passive_limits(limited):
    assert passive_limit_problems(limited, limited.home) == []
    cardan, spherical = pose.passive_angles(limited.geometry, limited.home[:3], limited.home[:3])
    assert np.all(cardan <= 1e-7) and np.all(spherical <= 1e-7)


# ---------------------------------------------------------------- Python decisions


def _crossing(model, direction) -> tuple[np.ndarray, np.ndarray] | None:
    """(just inside, just past) the first passive limit met from home along ``direction`` in
    x_p, by bisection to 1e-12; None if none is met within a turn."""
    home = np.array(model.home, float)

    def at(t):
        x = home.copy()
        x[:3] += t * np.asarray(direction, float)
        return x

    ts = np.arange(0.01, 3.2, 0.01)
    past = next((t for t in ts if passive_limit_problems(model, at(t))), None)
    if past is None:
        return None
    lo, hi = past - 0.01, past
    while hi - lo > 1e-12:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if passive_limit_problems(model, at(mid)) else (mid, hi)
    return at(lo), at(hi)


DIRECTIONS = [(1, 0.3, 0), (-0.3, 1, 0), (-1, -0.2, 0), (0.2, -1, 0)]


def test_just_past_a_passive_limit_is_refused_naming_the_leg_and_the_joint(limited):
    from tricept.model import check_within_limits

    crossed = 0
    for d in DIRECTIONS:
        found = _crossing(limited, d)
        if found is None:
            continue
        crossed += 1
        inside, past = found
        assert passive_limit_problems(limited, inside) == []
        cardan, spherical = pose.passive_angles(limited.geometry, limited.home[:3], past[:3])
        broken = {(i + 1, "Cardan") for i in range(3) if cardan[i] > limited.limits.cardan} | \
            {(i + 1, "spherical-joint") for i in range(3) if spherical[i] > limited.limits.spherical}
        assert broken
        with pytest.raises(ValidationError) as exc:
            check_within_limits(limited, past, "initial.x")
        named = set()
        for line in exc.value.problems:
            m = PASSIVE_LINE.match(line.removeprefix("initial.x: "))
            if m:
                named.add((int(m.group(1)), m.group(2)))
                by = float(re.search(r"\(by (\S+) rad\)", line).group(1))
                assert 0 <= by < 1e-6, line
        assert named == broken, (exc.value.problems, broken)
    assert crossed >= 1, "no direction from home reaches a passive limit"


def test_sampled_configurations_respect_the_passive_limits(limited):
    rng = np.random.default_rng(7)
    xs = random_configurations(limited, 60, rng)
    assert all(limit_problems(limited, x) == [] for x in xs)
    margin = 0.05
    for x in random_configurations(limited, 30, rng, margin=margin):
        cardan, spherical = pose.passive_angles(limited.geometry, limited.home[:3], x[:3])
        assert cardan.max() <= limited.limits.cardan - margin
        assert spherical.max() <= limited.limits.spherical - margin


# ---------------------------------------------------------------- the harness


def _legs_and_r_within(model, x_p, q) -> bool:
    lo, hi = model.limits.leg_length
    rlo, rhi = model.limits.radial_length
    return all(lo <= v <= hi for v in q) and rlo <= x_p[2] <= rhi


def test_dk_flags_turned_over_assembly_modes_as_outside(limited_harness):
    """At the home pose's leg lengths: th_dk_all's flag is the Python rule (legs, r and the
    passive joints); the home pose is flagged within; the solutions that the legs and r alone
    would admit but the passive joints do not (the platform turned over) are flagged outside."""
    from tricept.native.dk import solve

    model, h = limited_harness
    q = pose.leg_lengths(model.geometry, model.home[:3])
    result = solve(h, q)
    for s in result.solutions:
        assert s.within_limits == (limit_problems(model, [*s.x_p, *model.home[3:]]) == []), s
    home = [s for s in result.solutions if np.max(np.abs(np.array(s.x_p) - model.home[:3])) < 1e-9]
    assert len(home) == 1 and home[0].within_limits
    turned = [s for s in result.solutions if _legs_and_r_within(model, s.x_p, q) and not s.within_limits]
    assert turned, "no solution at the home legs is ruled out by the passive limits alone"
    for s in turned:
        assert any(PASSIVE_LINE.match(p) for p in limit_problems(model, [*s.x_p, *model.home[3:]]))


def test_cli_dk_lists_turned_over_modes_as_outside_limits():
    """``tricept dk --json`` on the shipped model (which has passive limits) at its home legs."""
    model = load_model()
    q = pose.leg_lengths(model.geometry, model.home[:3])
    proc = subprocess.run([sys.executable, "-m", "tricept.cli", "dk", ",".join(repr(float(v)) for v in q), "--json"],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    sols = json.loads(proc.stdout)["solutions"]
    for s in sols:
        assert s["within_limits"] == (limit_problems(model, [*s["x_p"], *model.home[3:]]) == [])
    assert any(_legs_and_r_within(model, s["x_p"], q) and not s["within_limits"] for s in sols)


def test_cldk_start_from_legs_picks_the_solution_within_the_passive_limits(limited_harness):
    """Hinted at a turned-over solution (legs and r within limits, a passive joint not), the
    CLDK's start from the legs takes a solution within every limit, not the hint."""
    from tricept.native.cldk_run import cldk_options
    from tricept.native.dk import solve
    from tricept.native.harness_lib import CldkState

    model, h = limited_harness
    q = pose.leg_lengths(model.geometry, model.home[:3])
    result = solve(h, q)
    turned = [s for s in result.solutions if _legs_and_r_within(model, s.x_p, q) and not s.within_limits]
    assert turned
    opt = cldk_options(h, "transpose", 1e-3)
    qc = (C.c_double * 3)(*q)
    for s in turned:
        state, n_within = CldkState(), C.c_int(-1)
        hint = (C.c_double * 3)(*s.x_p)
        st = h.lib.th_cldk_init_from_legs(C.byref(state), C.byref(opt), qc, hint, C.byref(n_within))
        assert st == 0, h.describe(st)
        start = np.array(state.x_p[:3])
        assert n_within.value == len(result.within_limits)
        assert limit_problems(model, [*start, *model.home[3:]]) == []
        assert np.max(np.abs(start - np.array(s.x_p))) > 1e-3


def test_workspace_flags_the_passive_joints(limited_harness):
    from tricept.analysis.workspace import COL, PASSIVE_OUT, Evaluator, within

    model, h = limited_harness
    rng = np.random.default_rng(3)
    home = np.array(model.home, float)
    x = np.tile(home, (400, 1))
    x[:, :2] += rng.uniform(-1.2, 1.2, (400, 2))
    x[:, 2] = rng.uniform(*model.limits.radial_length, 400)
    out = Evaluator(h).eval(x)
    flags = out[:, COL["flags"]].astype(np.int64)
    passive = np.array([bool(passive_limit_problems(model, xk)) for xk in x])
    assert passive.any() and not passive.all()
    assert np.array_equal((flags & PASSIVE_OUT) != 0, passive)
    assert np.array_equal(within(out), np.array([limit_problems(model, xk) == [] for xk in x]))


def test_a_run_time_range_failure_names_the_leg_and_the_joint(limited):
    """The harness's range check returns TH_E_RANGE; the Python caller's message says which leg
    and which passive joint it was (tricept.native.cldk_run.failure_detail)."""
    from tricept.native.cldk_run import failure_detail
    from tricept.native.harness_lib import TH_E_RANGE

    inside, past = _crossing(limited, DIRECTIONS[0])
    detail = failure_detail(limited, TH_E_RANGE, past)
    assert re.search(r"leg [123] (Cardan|spherical-joint) swing \S+ rad above limits\.(cardan|spherical)", detail), \
        detail
