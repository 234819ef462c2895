"""The documented Python API (docs/python.md): load_model, Robot.function, generate, and the
two examples, which are run here as the document shows them."""

from __future__ import annotations

import re
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

import tricept
from tests.conftest import ROOT, compile_shared
from tricept.codegen.config import GROUPS as CONFIG_GROUPS
from tricept.codegen.table import GROUPS, function_specs
from tricept.codegen.tree import write_tree

DOC = (ROOT / "docs" / "python.md").read_text()
EXAMPLES = ["evaluate_mass_matrix.py", "min_effort_motion.py"]


@pytest.mark.parametrize("name", EXAMPLES)
def test_docs_show_the_examples_verbatim_and_they_run(name, tmp_path):
    source = (ROOT / "examples" / name).read_text()
    blocks = re.findall(r"```python\n(.*?)```", DOC, re.DOTALL)
    assert source in blocks, f"docs/python.md does not show examples/{name} as it is"
    proc = subprocess.run([sys.executable, str(ROOT / "examples" / name)], capture_output=True, text=True,
                          cwd=tmp_path, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_load_model_returns_the_validated_model_with_its_functions():
    robot = tricept.load_model()
    assert isinstance(robot, tricept.Model) and isinstance(robot, tricept.Robot)
    assert robot.name == "tricept" and len(robot.home) == 6
    assert robot.function_names() == tuple(s.suffix for s in function_specs())
    B = robot.function("mass_matrix")
    assert robot.function("mass_matrix") is B  # derived once
    assert B.name() == "tricept_mass_matrix" and B.name_in() == ["x"] and B.name_out() == ["B"]
    numeric = np.array(B(robot.home))
    assert numeric.shape == (6, 6) and np.allclose(numeric, numeric.T)


def test_functions_are_sx_and_mx_callable():
    robot = tricept.load_model()
    f = robot.function("inverse_dynamics")
    rng = np.random.default_rng(3)
    x = np.array(robot.home) + rng.uniform(-0.05, 0.05, 6)
    xd, y = rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6)
    want = np.array(f(x, xd, y)).ravel()
    sx = [ca.SX.sym(n, 6) for n in "abc"]
    mx = [ca.MX.sym(n, 6) for n in "abc"]
    through_sx = ca.Function("g", sx, [f(*sx)])
    through_mx = ca.Function("g", mx, [f(*mx)])
    assert isinstance(f(*sx), ca.SX) and isinstance(f(*mx), ca.MX)
    assert np.max(np.abs(np.array(through_sx(x, xd, y)).ravel() - want)) < 1e-12
    assert np.max(np.abs(np.array(through_mx(x, xd, y)).ravel() - want)) < 1e-12


def test_an_unknown_function_names_the_closest():
    robot = tricept.load_model()
    with pytest.raises(tricept.UnknownFunctionError, match="did you mean 'mass_matrix'"):
        robot.function("mass_matrx")


def test_codegen_config_is_checked():
    assert set(GROUPS) == set(CONFIG_GROUPS)
    for bad in ({"scalar": "half"}, {"integer": "short"}, {"groups": {"kinematics", "everything"}},
                {"groups": set()}):
        with pytest.raises(tricept.InputError, match="CodegenConfig"):
            tricept.CodegenConfig(**bad)


def test_groups_select_rows_of_the_table():
    robot = tricept.load_model()
    code = robot.generate(tricept.CodegenConfig(groups={"kinematics"}))
    suffixes = {s.suffix for s in function_specs(("kinematics",))}
    assert set(code.functions) == suffixes and "mass_matrix" not in code.functions
    assert set(code.files) == {"tricept.h", "tricept-model.h"} | {f"tricept_{s}.c" for s in suffixes}


def test_a_float_build_compiles_warning_free_and_agrees_with_double(tmp_path):
    """scalar = "float" makes casadi_real float in the header and every body."""
    robot = tricept.load_model()
    code = robot.generate(tricept.CodegenConfig(scalar="float", groups={"kinematics"}))
    assert "#define casadi_real float" in code.files["tricept.h"]
    tree = tmp_path / "c_float"
    write_tree(code.files, tree)
    lib = compile_shared(sorted(tree.glob("*.c")), tmp_path / "libfloat.so")
    import ctypes

    dll = ctypes.CDLL(str(lib))
    assert dll.tricept_fk_casadi_real_size() == 4
    x = (ctypes.c_float * 6)(*robot.home)
    p, r = (ctypes.c_float * 3)(), (ctypes.c_float * 9)()
    arg = (ctypes.POINTER(ctypes.c_float) * 1)(x)
    res = (ctypes.POINTER(ctypes.c_float) * 2)(p, r)
    w = (ctypes.c_float * 1000)()
    iw = (ctypes.c_longlong * 100)()
    assert dll.tricept_fk(arg, res, iw, w, 0) == 0
    p_double = np.array(robot.function("fk")(robot.home)[0]).ravel()
    assert np.max(np.abs(np.array(p[:]) - p_double)) < 1e-6


def test_a_replaced_robot_derives_its_own_functions():
    import dataclasses

    robot = tricept.load_model()
    f = robot.function("ik")
    other = dataclasses.replace(robot, name="other")
    g = other.function("ik")
    assert g is not f and g.name() == "other_ik"
