"""Every documented Python name resolves: the top-level API (``tricept.load_model``, ``Robot``,
``generate``, ``CodegenConfig``, ``write_tree``, ...) and every dotted ``tricept.*`` name that the
README, ARCHITECTURE.md, docs/ and examples/ mention, so that moving a module cannot silently
break what users were told to import."""

from __future__ import annotations

import importlib
import re

import pytest

from tests.conftest import ROOT

# Names in the docs that are files, not Python: the shipped model, the pkg-config file, headers.
_FILE_SUFFIXES = {"toml", "pc", "h", "c", "json", "csv", "md", "py", "png", "so", "xml"}
# tricept.harness is the installed folder of the C harness's sources (the README's layout), data
# that the build reads, not a module to import.
_NOT_PYTHON = {"tricept.harness"}
_DOTTED = re.compile(r"\btricept(?:\.[A-Za-z_][A-Za-z0-9_]*)+")


def documented_names() -> list[str]:
    texts = [ROOT / "README.md", ROOT / "ARCHITECTURE.md", *sorted((ROOT / "docs").glob("*.md")),
             *sorted((ROOT / "examples").rglob("*.py")), *sorted((ROOT / "examples").rglob("*.md"))]
    names = set()
    for path in texts:
        for name in _DOTTED.findall(path.read_text(encoding="utf-8")):
            if name.rsplit(".", 1)[-1] not in _FILE_SUFFIXES and name not in _NOT_PYTHON:
                names.add(name)
    return sorted(names)


def resolve(name: str):
    """The object a dotted name denotes: the longest importable module prefix, then attributes."""
    parts = name.split(".")
    for k in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:k]))
        except ModuleNotFoundError:
            continue
        for attr in parts[k:]:
            obj = getattr(obj, attr)
        return obj
    raise ModuleNotFoundError(name)


def test_the_top_level_api():
    import tricept

    for name in ("load_model", "Robot", "Model", "generate", "GeneratedCode", "CodegenConfig", "write_tree",
                 "load_scenario", "TriceptError", "InputError", "ModelError", "RunError", "UnknownFunctionError",
                 "Table", "workspace", "dk_map", "exact_study", "plot", "excite", "identify", "calibrate", "benchmark",
                 "equation_docs", "run_demo"):
        assert getattr(tricept, name) is not None, name
    for method in ("simulate", "cldk", "calibration_poses", "workspace", "dk_map", "exact_study", "harness",
                   "direct_kinematics", "mjcf", "render", "generate", "base_parameters", "standard_parameters"):
        assert callable(getattr(tricept.Robot, method)), method
    robot = tricept.load_model()
    assert isinstance(robot, tricept.Model) and isinstance(robot, tricept.Robot)


def test_the_docs_mention_names_that_this_test_reads():
    names = documented_names()
    assert {"tricept.load_model", "tricept.model.limit_problems", "tricept.native.dk.solve"} <= set(names), names


@pytest.mark.parametrize("name", documented_names())
def test_every_documented_name_resolves(name):
    assert resolve(name) is not None
