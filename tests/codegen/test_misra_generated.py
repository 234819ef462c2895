"""MISRA C:2012 on the generated C of a model the project does not ship (codegen/misra.py,
docs/misra.md "Generated code"): cppcheck's MISRA addon finds no mandatory or required rule
broken.

The addon takes seconds per file and preprocessor configuration, so the test checks a covering
subset of the tree: for each construct the emission rewrites (docs/misra.md), the smallest file
that has it (each includes the header), in the configuration of a default build; and the
smallest file in every configuration cppcheck finds (the frame's #if branches: symbol prefix,
export macro, fma mapping, which every file shares). The command in docs/misra.md checks the
whole tree in every configuration.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from tests.conftest import ASYMMETRIC, rendered
from tricept.codegen.tree import write_tree
from tricept.model import load_model

# MISRA C:2012 (with amendments 1 and 2) rule categories; every rule in neither set is required.
MANDATORY = {"9.1", "12.5", "13.6", "17.3", "17.4", "17.6", "19.1", "21.13", "21.17", "21.18", "21.19", "21.20",
             "22.2", "22.4", "22.5", "22.6"}
ADVISORY = {"1.2", "2.3", "2.4", "2.5", "2.6", "2.7", "4.2", "5.9", "8.7", "8.9", "8.11", "8.13", "10.5", "11.4",
            "11.5", "12.1", "12.3", "12.4", "13.3", "13.4", "15.1", "15.4", "15.5", "17.5", "17.8", "18.4", "18.5",
            "19.2", "20.1", "20.5", "20.10", "21.12"}

# What the emission rewrites, by a pattern of its compliant form: the files checked cover each.
CONSTRUCTS = {
    "input read": r"\(arg\[\d+\]!=NULL\) \? arg\[\d+\]\[\d+\]",
    "output write": r"if \(res\[\d+\]!=NULL\) \{",
    "comparison": r"\) \? TRICEPT_R\(1\.0\) : TRICEPT_R\(0\.0\)\);",
    "logical not": r"==TRICEPT_R\(0\.0\)\) \? TRICEPT_R\(1\.0\)",
    "if-else-zero": r"!=TRICEPT_R\(0\.0\)\) \? a\d+ : TRICEPT_R\(0\.0\)\);",
    "casadi_sq": r"static casadi_real casadi_sq\(",
    "casadi_fabs": r"static casadi_real casadi_fabs\(",
    "trig helper": r"static void casadi_sincos_in\(",
    "trig helper on a copy": r"casadi_sincos_in\(tricept_x\d+,",
    "trig helper on an input window": r"casadi_sincos_in\(\(arg\[\d+\]!=NULL\) \? &arg",
    "trig helper on an input": r"casadi_sincos_in\(\(arg\[\d+\]!=NULL\) \? arg\[\d+\] :",
    "several outputs": r"res\[1\]",
}
FINDING = re.compile(r"\[misra-c2012-(\d+\.\d+)\]")


def _cppcheck(source: Path, work: Path, every_configuration: bool) -> subprocess.CompletedProcess:
    work.mkdir()  # each run in its own folder: the addon writes a file list into the current one
    configurations = [] if every_configuration else ["--max-configs=1"]
    return subprocess.run(["cppcheck", "--addon=misra", "--enable=style", "--inline-suppr", "-q", "--std=c99",
                           *configurations, f"-I{source.parent}", str(source)], cwd=work, capture_output=True,
                          text=True, timeout=600)


def test_the_generated_code_of_an_unshipped_model_breaks_no_mandatory_or_required_rule(tmp_path):
    if shutil.which("cppcheck") is None:
        pytest.skip("needs cppcheck (apt-get install cppcheck)")
    tree = tmp_path / "asym"
    files = rendered(load_model(ASYMMETRIC))
    write_tree(files, tree)
    sources = sorted(name for name in files if name.endswith(".c"))
    chosen = set()
    for what, pattern in CONSTRUCTS.items():
        having = [name for name in sources if re.search(pattern, files[name])]
        assert having, f"no generated file has the construct '{what}': update CONSTRUCTS with the emission"
        chosen.add(min(having, key=lambda name: (len(files[name]), name)))
    smallest = min(sources, key=lambda name: (len(files[name]), name))
    jobs = sorted(chosen | {smallest})
    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:
        runs = list(pool.map(lambda name: _cppcheck(tree / name, tmp_path / f"run_{name}", name == smallest), jobs))
    findings: dict[str, list[str]] = {}
    for name, run in zip(jobs, runs):
        assert run.returncode == 0, f"cppcheck on {name} failed: {run.stderr[-2000:]}"
        for line in run.stderr.splitlines():
            m = FINDING.search(line)
            if m:
                findings.setdefault(m.group(1), []).append(line)
    # The addon ran: the header alone always has advisory findings (2.5, macros a file does not use).
    assert findings, "cppcheck's MISRA addon reported nothing at all: did it run?"
    broken = {rule: lines for rule, lines in findings.items() if rule not in ADVISORY}
    shown = "\n".join(f"{rule} ({'mandatory' if rule in MANDATORY else 'required'}): {len(lines)}, e.g. {lines[0]}"
                      for rule, lines in sorted(broken.items()))
    assert not broken, f"MISRA C:2012 mandatory or required findings in {', '.join(jobs)}:\n{shown}"
