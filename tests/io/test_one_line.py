"""One mistake, one line: a check that depends on another runs only when that one passed, a
missing table is called a missing table; and the files the toolchain writes get the user's
umask (atomic writes go through mkstemp, whose files are 0600)."""

from __future__ import annotations

import os
import re
import stat
from pathlib import Path

import numpy as np
import pytest

from tricept.errors import InputError, ModelError
from tricept.io.scenario import load_scenario, resolve_scenario_path
from tricept.model import SHIPPED_MODEL, limit_problems, load_model

PUSH = resolve_scenario_path("push")


def _scenario(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "scenario.toml"
    path.write_text(text)
    return path


def _drop_table(text: str, name: str) -> str:
    """``text`` without the table ``[name]`` (its header and its lines up to the next header);
    ``name`` ending in "." drops every table under it."""
    out, dropping = [], False
    for line in text.splitlines(keepends=True):
        if line.startswith("["):
            header = line.strip().strip("[]")
            dropping = header == name or (name.endswith(".") and header.startswith(name))
        if not dropping:
            out.append(line)
    return "".join(out)


def _problems(exc: pytest.ExceptionInfo) -> list[str]:
    return str(exc.value).splitlines()


def _r_far_out(model) -> float:
    return model.limits.radial_length[1] + 6.0  # far beyond the stroke: every leg is out too


def test_r_out_of_limits_is_one_line_not_one_per_leg(tmp_path):
    model = load_model()
    r = _r_far_out(model)
    x = [0.0, 0.0, r, 0.0, 0.5, 0.0]
    lines = limit_problems(model, x)
    assert len(lines) == 1 and lines[0].startswith(f"r = {r:.6g} m above limits.radial_length"), lines
    # The legs are judged once r is within its limits.
    x_ok_r = [0.6, 0.0, model.limits.radial_length[1], 0.0, 0.5, 0.0]
    assert all("radial" not in line for line in limit_problems(model, x_ok_r))

    text = _drop_table(PUSH.read_text(), "initial")
    path = _scenario(tmp_path, text + f"\n[initial]\nx = {x}\n")
    with pytest.raises(InputError) as exc:
        load_scenario(path, model)
    assert _problems(exc) == [f"{path}: initial.x: {lines[0]}"]


def test_a_home_with_r_out_of_limits_is_one_line(tmp_path):
    model = load_model()
    r = _r_far_out(model)
    text = re.sub(r"(?m)^home = .*$", "", SHIPPED_MODEL.read_text())
    path = tmp_path / "model.toml"
    path.write_text(f"home = [0.0, 0.0, {r}, 0.0, 0.5, 0.0]\n" + text)
    with pytest.raises(ModelError) as exc:
        load_model(path)
    lines = _problems(exc)
    assert len(lines) == 1 and "home[2]" in lines[0] and "radial_length" in lines[0], lines


@pytest.mark.parametrize("table", ["controller", "impedance", "target", "simulation"])
def test_a_missing_scenario_table_says_so(tmp_path, table):
    text = _drop_table(PUSH.read_text(), table)
    assert f"[{table}]" not in text
    path = _scenario(tmp_path, text)
    with pytest.raises(InputError) as exc:
        load_scenario(path, load_model())
    assert _problems(exc) == [f"{path}: [{table}]: missing table"]


@pytest.mark.parametrize("table", ["legs", "geometry", "limits", "bodies", "bodies.wrist2"])
def test_a_missing_model_table_says_so(tmp_path, table):
    text = _drop_table(SHIPPED_MODEL.read_text(), table)
    if table == "bodies":
        text = _drop_table(text, "bodies.")
    assert f"[{table}]" not in text and (table != "bodies" or "[bodies." not in text)
    path = tmp_path / "model.toml"
    path.write_text(text)
    with pytest.raises(ModelError) as exc:
        load_model(path)
    assert f"{path}: [{table}]: missing table" in _problems(exc), _problems(exc)
    assert not any("missing required key" in line for line in _problems(exc))


def test_a_missing_key_is_still_a_missing_key(tmp_path):
    text = re.sub(r"(?m)^tool_offset = .*$", "", SHIPPED_MODEL.read_text())
    path = tmp_path / "model.toml"
    path.write_text(text)
    with pytest.raises(ModelError) as exc:
        load_model(path)
    assert _problems(exc) == [f"{path}: geometry.tool_offset: missing required key"]


# --------------------------------------------------------------------------- file modes


@pytest.fixture(params=[0o022, 0o027, 0o002], ids=["022", "027", "002"])
def umask(request):
    old = os.umask(request.param)
    yield request.param
    os.umask(old)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_written_files_get_the_users_umask(umask, tmp_path):
    from tricept.codegen.tree import write_tree
    from tricept.io.csvio import write_csv, write_text
    from tricept.io.provenance import write_sidecar

    plain = tmp_path / "plain.txt"
    plain.write_text("x\n")  # what open() gives: the reference
    assert _mode(plain) == 0o666 & ~umask
    csv = tmp_path / "out.csv"
    write_csv(csv, ["a", "b"], np.zeros((2, 2)))
    sidecar = write_sidecar(csv, load_model())
    toml = tmp_path / "model.toml"
    write_text(toml, "name = 'x'\n")
    tree = tmp_path / "generated_c"
    write_tree({"a.c": "/* DO NOT EDIT. Regenerate with `tricept generate` */\n"}, tree)
    for path in (csv, sidecar, toml, tree / "a.c"):
        assert _mode(path) == 0o666 & ~umask, (path, oct(_mode(path)))
    (tmp_path / "made_by_mkdir").mkdir()
    assert _mode(tree) == _mode(tmp_path / "made_by_mkdir") == 0o777 & ~umask
    # Overwriting keeps to the umask too (the temporary file replaces the old one).
    write_csv(csv, ["a"], np.ones((1, 1)))
    assert _mode(csv) == 0o666 & ~umask


def test_a_png_and_a_csv_of_one_command_get_the_same_mode(umask, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from tricept.io.csvio import write_csv

    fig = plt.figure()
    png = tmp_path / "a.png"
    fig.savefig(png)
    plt.close(fig)
    csv = tmp_path / "a.csv"
    write_csv(csv, ["a"], np.zeros((1, 1)))
    assert _mode(png) == _mode(csv) == 0o666 & ~umask
