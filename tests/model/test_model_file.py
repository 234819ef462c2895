"""Model files that break the contract (spec section 4) are refused, naming the key."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from tests.conftest import ROOT
from tricept.errors import ModelError
from tricept.model import SHIPPED_MODEL, load_model

SHIPPED_TEXT = SHIPPED_MODEL.read_text()


def _edit(pattern: str, replacement: str, flags: int = 0) -> str:
    text, n = re.subn(pattern, replacement, SHIPPED_TEXT, count=1, flags=re.MULTILINE | flags)
    assert n == 1, f"pattern {pattern!r} not in the shipped model"
    return text


# (id, file text, the key named in the error, a phrase of the problem)
BAD_MODELS = [
    # missing keys
    ("missing_top", _edit(r"^gravity = .*$", ""), "gravity", "missing"),
    ("missing_nested", _edit(r"^tool_offset = .*$", ""), "geometry.tool_offset", "missing"),
    ("missing_body", _edit(r"^\[bodies\.wrist3\].*?(?=^\[)", "", re.DOTALL), "[bodies.wrist3]", "missing table"),
    ("missing_body_mass", _edit(r"^mass = 6\.0$", ""), "bodies.gimbal.mass", "missing"),
    # unknown keys
    ("unknown_top", "colour = 'red'\n" + SHIPPED_TEXT, "colour", "unknown key"),
    ("unknown_nested", _edit(r"^tool_offset = ", "tool_ofset = 0.1\ntool_offset = "),
     "geometry.tool_ofset", "unknown key"),
    ("unknown_body", SHIPPED_TEXT + "\n[bodies.wrist4]\nmass = 1.0\ncom = [0.0, 0.0, 0.0]\n"
     "inertia = [0.1, 0.1, 0.1, 0.0, 0.0, 0.0]\n", "bodies.wrist4", "unknown key"),
    # wrong shapes and types
    ("gravity_shape", _edit(r"^gravity = .*$", "gravity = [0.0, -9.81]"), "gravity", "3 numbers"),
    ("joints_count", _edit(r"^base_joints = .*$", "base_joints = [[0.0, 0.45, 0.0], [0.3, 0.2, 0.0]]"),
     "geometry.base_joints", "3 points"),
    ("joint_shape", _edit(r"^platform_joints = \[\[0\.0, 0\.18, 0\.0\]", "platform_joints = [[0.0, 0.18]"),
     "geometry.platform_joints[0]", "3 numbers"),
    ("inertia_shape", _edit(r"^inertia = \[0\.05, 0\.03, 0\.03, 0\.0, 0\.0, 0\.0\]",
                            "inertia = [0.05, 0.03, 0.03]"), "bodies.gimbal.inertia", "6 numbers"),
    ("wrist_limits_shape", _edit(r"^wrist = .*$", "wrist = [[-3.1, 3.1], [-2.0, 2.0]]"), "limits.wrist",
     "3 intervals"),
    ("string_number", _edit(r"^wrist_offset = 0\.2", "wrist_offset = '0.2'"), "geometry.wrist_offset",
     "expected a number"),
    ("bool_number", _edit(r"^piston_mass = 4\.0", "piston_mass = true"), "legs.piston_mass",
     "expected a number"),
    ("table_expected", "legs = 3\n" + _edit(r"^\[legs\].*", "", re.DOTALL), "legs", "expected a table"),
    ("home_shape", _edit(r"^home = .*$", "home = [0.0, 0.0, 0.85]"), "home", "6 numbers"),
    # non-finite numbers
    ("nan", _edit(r"^wrist_offset = 0\.2", "wrist_offset = nan"), "geometry.wrist_offset", "finite"),
    ("inf", _edit(r"^gravity = \[0\.0, 0\.0, -9\.81\]", "gravity = [0.0, 0.0, -inf]"), "gravity[2]", "finite"),
    ("nan_in_inertia", _edit(r"^inertia = \[0\.05,", "inertia = [nan,"), "bodies.gimbal.inertia[0]", "finite"),
    # masses
    ("negative_body_mass", _edit(r"^mass = 18\.0", "mass = -18.0"), "bodies.sleeve.mass", "non-negative"),
    ("negative_piston_mass", _edit(r"^piston_mass = 4\.0", "piston_mass = -4.0"), "legs.piston_mass",
     "non-negative"),
    ("negative_cylinder_mass", _edit(r"^cylinder_mass = 12\.0", "cylinder_mass = -1.0"), "legs.cylinder_mass",
     "non-negative"),
    # inertia
    ("inertia_not_psd", _edit(r"^inertia = \[1\.1, 1\.1, 0\.15,", "inertia = [1.1, 1.1, -0.15,"),
     "bodies.platform.inertia", "positive semi-definite"),
    ("inertia_triangle", _edit(r"^inertia = \[0\.06, 0\.06, 0\.04,", "inertia = [0.01, 0.01, 0.04,"),
     "bodies.wrist1.inertia", "triangle inequality"),
    ("inertia_products_not_psd", _edit(r"^inertia = \[0\.03, 0\.03, 0\.01, 0\.0, 0\.0, 0\.0\]",
                                       "inertia = [0.03, 0.03, 0.01, 0.05, 0.0, 0.0]"),
     "bodies.wrist3.inertia", "positive semi-definite"),
    # limits
    ("leg_limits_reversed", _edit(r"^leg_length = \[0\.65, 1\.2\]", "leg_length = [1.2, 0.65]"),
     "limits.leg_length", "reversed"),
    ("radial_limits_empty", _edit(r"^radial_length = \[0\.6, 1\.1\]", "radial_length = [0.8, 0.8]"),
     "limits.radial_length", "reversed"),
    ("wrist_limit_reversed", _edit(r"\[-2\.0, 2\.0\]", "[2.0, -2.0]"), "limits.wrist[1]", "reversed"),
    ("leg_limit_non_positive", _edit(r"^leg_length = \[0\.65,", "leg_length = [-0.1,"), "limits.leg_length",
     "positive"),
    # names
    ("name_upper", _edit(r'^name = "tricept"', 'name = "Tricept"'), "name", "[a-z]"),
    ("name_digit", _edit(r'^name = "tricept"', 'name = "9axis"'), "name", "[a-z]"),
    ("name_injection", _edit(r'^name = "tricept"', 'name = "x; system(\\"rm\\")"'), "name", "[a-z]"),
    ("name_path", _edit(r'^name = "tricept"', 'name = "../evil"'), "name", "[a-z]"),
    ("name_too_long", _edit(r'^name = "tricept"', 'name = "' + "a" * 32 + '"'), "name", "[a-z]"),
    ("name_not_string", _edit(r'^name = "tricept"', "name = 7"), "name", "[a-z]"),
    # geometry that cannot work, and a home outside the limits
    ("collinear_base", _edit(r"^base_joints = .*$", "base_joints = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], "
                                                     "[0.2, 0.0, 0.0]]"), "geometry.base_joints", "collinear"),
    ("home_radial", _edit(r"^home = .*$", "home = [0.0, 0.0, 2.0, 0.0, 0.5, 0.0]"), "home[2]", "outside"),
    ("home_wrist", _edit(r"^home = .*$", "home = [0.0, 0.0, 0.85, 0.0, 2.5, 0.0]"), "home[4]", "outside"),
    ("home_legs", _edit(r"^home = .*$", "home = [1.2, 0.0, 0.85, 0.0, 0.5, 0.0]"), "home", "leg"),
    # the exact model's leg keys (spec sections 3b and 4)
    ("exact_partial", _edit(r"^piston_com = .*$", ""), "legs.piston_com", "all together or none"),
    ("exact_unknown", _edit(r"^piston_com = ", "piston_cm = 0.1\npiston_com = "), "legs.piston_cm", "unknown key"),
    ("cardan_not_unit", _edit(r"^cardan_axes = \[\[-1\.0, 0\.0, 0\.0\]", "cardan_axes = [[-1.000000002, 0.0, 0.0]"),
     "legs.cardan_axes[0]", "unit vector within 1e-09"),
    ("cardan_shape", _edit(r"^cardan_axes = \[\[-1\.0, 0\.0, 0\.0\], ", "cardan_axes = [[-1.0, 0.0], "),
     "legs.cardan_axes[0]", "3 numbers"),
    ("cardan_near_leg", _edit(r"^cardan_axes = \[\[-1\.0, 0\.0, 0\.0\]",
                              "cardan_axes = [[0.0, -0.6104534451722556, 0.7920521392416814]"),
     "legs.cardan_axes[0]", "at least 30 deg"),
    ("cylinder_inertia_not_psd", _edit(r"^cylinder_inertia = \[0\.36,", "cylinder_inertia = [-0.36,"),
     "legs.cylinder_inertia", "positive semi-definite"),
    ("piston_inertia_triangle", _edit(r"^piston_inertia = \[0\.14, 0\.14, 0\.0008,",
                                      "piston_inertia = [0.01, 0.01, 0.05,"), "legs.piston_inertia", "triangle"),
    ("piston_com_nan", _edit(r"^piston_com = -0\.32", "piston_com = nan"), "legs.piston_com", "finite"),
    ("cylinder_com_string", _edit(r"^cylinder_com = 0\.28", "cylinder_com = '0.28'"), "legs.cylinder_com",
     "expected a number"),
    # not a model file at all
    ("toml_syntax", SHIPPED_TEXT + "\n[geometry\n", "", "invalid TOML"),
    ("empty_file", "", "", "empty file"),
]


@pytest.mark.parametrize("text,key,problem", [b[1:] for b in BAD_MODELS], ids=[b[0] for b in BAD_MODELS])
def test_bad_model_is_refused_naming_the_key(tmp_path, text, key, problem):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ModelError) as info:
        load_model(path)
    lines = str(info.value).splitlines()
    # One line per problem, each naming the file; the first names the key. A home pose outside
    # the radial limit is one line too: its legs are judged only once r is within its limits.
    assert len(lines) == 1, lines
    assert all(line.startswith(f"{path}: ") for line in lines), lines
    message = lines[0]
    assert message.startswith(f"{path}: {key}") if key else str(path) in message, message
    assert problem in message, message


def test_binary_file_is_refused(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_bytes(b"\x89PNG\r\n\x1a\n\x00\xff\xfe")
    with pytest.raises(ModelError, match="not a UTF-8 text file"):
        load_model(path)


def test_missing_file_is_refused(tmp_path):
    with pytest.raises(ModelError, match="cannot read model file"):
        load_model(tmp_path / "nope.toml")


@pytest.mark.parametrize("case", ["nan", "name_injection", "inertia_triangle", "toml_syntax"])
def test_cli_refuses_bad_model_with_one_line_and_writes_nothing(tmp_path, case):
    text = dict((b[0], b[1]) for b in BAD_MODELS)[case]
    model = tmp_path / "bad.toml"
    model.write_text(text)
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "tricept.cli", "generate", "--model", str(model), "--out",
                           str(out)], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr, proc.stderr
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]


def test_default_home_is_mid_stroke_with_q5_off_the_wrist_singular_set(tmp_path):
    """Spec section 4: alpha = beta = 0, r mid-range, q4 = q6 = 0, q5 = 0.5 rad, each clipped
    into its limits."""
    path = tmp_path / "m.toml"
    path.write_text(_edit(r"^home = .*$", ""))
    model = load_model(path)
    assert model.home == pytest.approx((0.0, 0.0, 0.85, 0.0, 0.5, 0.0), abs=1e-15)
    clipped = re.sub(r"^wrist = .*$", "wrist = [[0.1, 3.1], [-2.0, 0.3], [-3.1, -0.2]]",
                     _edit(r"^home = .*$", ""), count=1, flags=re.MULTILINE)
    path.write_text(clipped)
    assert load_model(path).home == pytest.approx((0.0, 0.0, 0.85, 0.1, 0.3, -0.2), abs=1e-15)
