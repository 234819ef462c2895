"""`tricept bench` runs and reports every figure. Timings are reported, never asserted."""

from __future__ import annotations

import json
import subprocess
import sys

from tests.conftest import ROOT
from tricept.codegen.table import function_specs


def test_bench_reports_every_function(tmp_path):
    out = tmp_path / "bench.json"
    proc = subprocess.run([sys.executable, "-m", "tricept.cli", "bench", "--no-pinocchio", "--quick", "--json", str(out),
                           "--work", str(tmp_path / "work")], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    result = json.loads(out.read_text())
    names = [f["name"] for f in result["functions"]]
    assert names == [f"tricept_{s.suffix}" for s in function_specs()]
    for f in result["functions"]:
        assert f["ns"] is not None and f["ns"] > 0
        assert f["object_bytes"] > 0
        assert 0 < sum(f["flops"].values()) <= f["instructions"]
    assert "tricept_inverse_dynamics" in proc.stdout
