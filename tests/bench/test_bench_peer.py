"""The Pinocchio-on-CasADi peer of `tricept bench`: its correctness check fails loudly on a wrong
peer, and (where the pin wheel and CasADi's C++ headers are installed) the peer built by the
bench agrees with our functions and is reported. Timings are reported, never asserted."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from tests.conftest import ROOT
from tricept.bench.host import (BenchError, _casadi_dev, _cmeel_prefix, _states, check_peer, format_markdown,
                                format_table)
from tricept.codegen.table import build_named


def _dump(functions, states, perturb=None) -> str:
    lines = []
    for i, s in enumerate(states):
        tau = np.array(functions["inverse_dynamics"](s[:6], s[6:12], s[12:18])).ravel(order="F")
        b = np.array(functions["mass_matrix"](s[:6])).ravel(order="F")
        if perturb is not None and i == perturb[0]:
            v = tau if perturb[1] == "rnea" else b
            v[perturb[2]] += perturb[3] * max(1.0, float(np.max(np.abs(v))))
        lines.append("rnea " + " ".join(repr(float(v)) for v in tau))
        lines.append("crba " + " ".join(repr(float(v)) for v in b))
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def shipped(shipped_model):
    functions = build_named(shipped_model)
    return functions, _states(shipped_model, functions)[:16]


def test_the_check_accepts_our_own_outputs(shipped):
    functions, states = shipped
    errors = check_peer(_dump(functions, states), states, functions)
    assert set(errors) == {"pincg_rnea", "pincg_crba"} and max(errors.values()) == 0


@pytest.mark.parametrize("which", ["rnea", "crba"])
def test_the_check_fails_loudly_on_a_wrong_peer(shipped, which):
    functions, states = shipped
    with pytest.raises(BenchError, match=rf"pincg_{which} disagrees with .* at pool state 3, entry 2"):
        check_peer(_dump(functions, states, (3, which, 2, 1e-8)), states, functions)
    # Round-off is not a disagreement.
    assert check_peer(_dump(functions, states, (3, which, 2, 1e-14)), states, functions)[f"pincg_{which}"] <= 1e-13


def test_the_check_fails_on_an_incomplete_dump(shipped):
    functions, states = shipped
    dump = _dump(functions, states).splitlines()
    with pytest.raises(BenchError, match="expected 16 states"):
        check_peer("\n".join(dump[:-2]), states, functions)


_HAVE_PEER = _cmeel_prefix() is not None and _casadi_dev() is not None and \
    (_cmeel_prefix() / "include" / "pinocchio" / "autodiff" / "casadi.hpp").is_file()


@pytest.mark.skipif(not _HAVE_PEER, reason="needs the pin wheel (Pinocchio's casadi support) and CasADi's C++ headers")
@pytest.mark.skipif(os.environ.get("TRICEPT_FULL_BENCH") != "1",
                    reason="the full bench with the Pinocchio-on-CasADi peer compiles Pinocchio's templates twice "
                           "(4-8 min on 2 cores): set TRICEPT_FULL_BENCH=1 to run it; the peer check itself is "
                           "tested above")
def test_bench_reports_the_peer_pairs_and_ratios():
    # The compiled generator and Pinocchio object are cached in build/, shared across runs.
    work = ROOT / "build" / "test_bench_peer" / "work"
    out = work.parent / "bench.json"
    proc = subprocess.run([sys.executable, "-m", "tricept.cli", "bench", "--json", str(out), "--work", str(work)],
                          capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(out.read_text())
    assert set(result["pincg"]["ns"]) == {"pincg_rnea", "pincg_crba"}
    assert max(result["pincg"]["max_rel_error"].values()) <= 1e-10
    assert {(p["ours"], p["pinocchio"]) for p in result["pairs"]} >= {("inverse_dynamics", "pincg_rnea"),
                                                                      ("mass_matrix", "pincg_crba")}
    for name in ("pincg_rnea / inverse_dynamics", "pincg_crba / mass_matrix"):
        assert result["ratios"][name] > 0
        assert name in format_table(result)
        assert f"| {name} | " in format_markdown(result) and ">= 2.0" in format_markdown(result)
    assert "agrees with ours" in proc.stdout
