"""Without the mujoco package (hidden in a fresh interpreter): ``import tricept`` and the MJCF text
still work, what needs MuJoCo raises InputError naming ``pip install mujoco``, and ``tricept export
mjcf`` writes the file unchecked. Runs whether or not MuJoCo is installed."""

from __future__ import annotations

import subprocess
import sys

from tests.conftest import ROOT

HIDDEN = """
import sys
sys.modules["mujoco"] = None  # import mujoco now raises ImportError
import tricept
from tricept.errors import InputError
from tricept.mujoco.mjcf import mjcf_xml, qpos_qvel
robot = tricept.load_model()
text = robot.mjcf()
assert text == mjcf_xml(robot) and text.startswith('<mujoco model="tricept">'), text[:80]
try:
    qpos_qvel(robot, robot.home)
except InputError as exc:
    assert "pip install mujoco" in str(exc), str(exc)
else:
    raise AssertionError("qpos_qvel without MuJoCo did not raise InputError")
from tricept.cli import main
assert main(["export", "mjcf", "--out", sys.argv[1]]) == 0
print("ok")
"""


def test_without_mujoco_the_text_is_made_and_the_rest_says_how_to_install_it(tmp_path):
    out = tmp_path / "robot.xml"
    proc = subprocess.run([sys.executable, "-c", HIDDEN, str(out)], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0 and proc.stdout.strip().endswith("ok"), proc.stderr
    assert "not checked: MuJoCo is not installed" in proc.stdout
    assert out.read_text().startswith('<mujoco model="tricept">')


def test_import_tricept_does_not_import_mujoco():
    code = ("import sys, tricept; from tricept.mujoco import mjcf; tricept.load_model().mjcf(); "
            "print('mujoco' in sys.modules)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT)
    assert proc.returncode == 0 and proc.stdout.strip() == "False", proc.stderr
