"""The harness core is MISRA C:2012 clean for every mandatory and required rule, as cppcheck's
MISRA addon reports it (docs/misra.md): no such finding may be located in harness/src or
harness/include. Advisory findings are allowed (docs/misra.md lists the ones kept and why) and
printed by rule. A required rule that is deviated from is suppressed in the source with a
cppcheck-suppress comment, which needs an entry in the deviation table of docs/misra.md."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from collections import Counter
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HARNESS = ROOT / "harness"

# MISRA C:2012 (with amendments 1 and 2) categories. Every rule not listed here is required.
MANDATORY = {"9.1", "12.5", "13.6", "17.3", "17.4", "17.6", "19.1", "21.13", "21.17", "21.18", "21.19",
             "21.20", "22.2", "22.4", "22.5", "22.6"}
ADVISORY = {"1.2", "2.3", "2.4", "2.5", "2.6", "2.7", "4.2", "5.9", "8.7", "8.9", "8.11", "8.13", "10.5", "11.4",
            "11.5", "12.1", "12.3", "12.4", "13.3", "13.4", "15.1", "15.4", "15.5", "17.5", "17.8", "18.4", "18.5",
            "19.2", "20.1", "20.5", "20.10", "21.12"}

# file:line:column: severity: message [misra-c2012-R.N]
FINDING = re.compile(r"^(?P<file>[^\n:]+):(?P<line>\d+):(?P<column>\d+): \w+: [^\n]*\[misra-c2012-(?P<rule>\d+\.\d+)\]$",
                     re.MULTILINE)


def category(rule: str) -> str:
    if rule in MANDATORY:
        return "mandatory"
    return "advisory" if rule in ADVISORY else "required"


def _in_core(path: str) -> bool:
    """A finding located in harness/src or harness/include (not in the generated code, which
    the harness's sources include)."""
    p = Path(path).resolve()
    return any(p.is_relative_to(HARNESS / d) for d in ("src", "include"))


def _check_command(build_dir: Path) -> list[str]:
    """docs/misra.md's command; -j and a build folder only make it faster and keep cppcheck's
    dump files out of the source tree (the findings are the same)."""
    return ["cppcheck", "--addon=misra", "--enable=style", "--inline-suppr", "-q", "--std=c99",
            f"-j{min(8, os.cpu_count() or 1)}", f"--cppcheck-build-dir={build_dir}",
            "-I", str(HARNESS / "include"), "-I", str(HARNESS / "src"), "-I", str(ROOT / "generated_c"),
            *sorted(str(p) for p in (HARNESS / "src").glob("*.c"))]


def test_no_mandatory_or_required_misra_finding_in_the_harness_core(tmp_path):
    if shutil.which("cppcheck") is None:
        pytest.skip("needs cppcheck (apt-get install cppcheck)")
    version = subprocess.run(["cppcheck", "--version"], capture_output=True, text=True).stdout.strip()
    build_dir = tmp_path / "cppcheck"
    build_dir.mkdir()
    run = subprocess.run(_check_command(build_dir), cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert run.returncode == 0, run.stdout + run.stderr
    findings = [m.groupdict() for m in FINDING.finditer(run.stderr)]
    # The addon ran: the core keeps advisory findings (15.5 and others), so none at all means
    # that cppcheck did not run the MISRA checks (e.g. the addon or its Python is missing).
    assert findings, f"no MISRA findings at all from {version}: did the addon run?\n{run.stdout}{run.stderr}"
    core = [f for f in findings if _in_core(f["file"])]
    blocking = sorted({(f["file"], int(f["line"]), f["rule"]) for f in core if category(f["rule"]) != "advisory"})
    advisory = Counter(f["rule"] for f in core if category(f["rule"]) == "advisory")
    print(f"{version}: advisory findings in the harness core, by rule: "
          + ", ".join(f"{r} {n}" for r, n in sorted(advisory.items(), key=lambda kv: (-kv[1], kv[0]))))
    assert not blocking, "mandatory or required MISRA C:2012 findings in the harness core:\n" + "\n".join(
        f"{Path(f).relative_to(ROOT)}:{line}: rule {rule} ({category(rule)})" for f, line, rule in blocking)
