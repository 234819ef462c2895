"""``tricept render``: a result CSV drawn by MuJoCo's offscreen renderer (EGL when headless) to
.png, .gif and .mp4 of the size and frame count asked; frames change when the robot moves and
where the force arrow is; the matplotlib fallback draws the same; bad input exits 2 with one
line and writes nothing. Small pictures and few frames: the whole module takes a few seconds."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest

from tricept.mujoco import render as R

R.prepare_gl()  # before anything imports MuJoCo in this process (harmless if something did)

from tricept.cli import main  # noqa: E402
from tricept.errors import EXIT_BAD_INPUT, EXIT_OK, InputError, RunError  # noqa: E402
from tricept.io.csvio import write_csv  # noqa: E402
from tricept.io.scenario import SHIPPED_SCENARIOS, load_scenario  # noqa: E402
from tricept.model import limit_problems, load_model  # noqa: E402

HOME = np.array(load_model(None).home)
MOVED = HOME + np.array([0.08, -0.06, 0.1, 0.6, 0.3, 0.4])
HEADER = ["t", "alpha", "beta", "r", "q4", "q5", "q6", "fx", "fy", "fz"]


@pytest.fixture(scope="module")
def model():
    return load_model(None)


def _result(path, model, rows=5, duration=0.4, force=True):
    """A synthetic result: from home to MOVED over ``duration``, the force rising in the second half."""
    t = np.linspace(0.0, duration, rows)
    s = t / duration
    x = HOME + s[:, None] * (MOVED - HOME)
    assert all(not limit_problems(model, xi) for xi in x)
    f = np.zeros((rows, 3))
    f[:, 2] = 40.0 * np.clip(2 * s - 1, 0, 1)
    header, data = (HEADER, np.column_stack([t, x, f])) if force else (HEADER[:7], np.column_stack([t, x]))
    write_csv(path, header, data)
    return path


@pytest.fixture(scope="module")
def mujoco_ok(model):
    """Skip where MuJoCo or an OpenGL context (EGL headless) is not to be had."""
    pytest.importorskip("mujoco", reason="MuJoCo is not installed (pip install mujoco)")
    view = R.frame_view(model, [HOME], "free", (32, 24))
    try:
        R.MujocoPainter(model, (), view, (32, 24), []).close()
    except RunError as exc:
        pytest.skip(f"no MuJoCo offscreen rendering here: {exc}")


def _pixels_differing(a, b, threshold=30):
    return np.any(np.abs(a.astype(int) - b.astype(int)) > threshold, axis=2)


def test_frames_change_where_the_robot_moves_and_where_the_force_is(model, mujoco_ok):
    forces = [[0.0, 0.0, 0.0], [0.0, 0.0, 40.0], [0.0, 0.0, 0.0]]
    frames, name = R.render_frames(model, [HOME, HOME, MOVED], size=(160, 120), forces=forces, renderer="mujoco")
    assert name.startswith("MuJoCo") and all(f.shape == (120, 160, 3) and f.dtype == np.uint8 for f in frames)
    arrow = _pixels_differing(frames[0], frames[1])
    assert 10 < arrow.sum() < 0.05 * arrow.size  # the arrow, and nothing else
    r, g, b = (frames[1][arrow].astype(int)[:, k] for k in range(3))
    assert np.median(r - g) > 40 and np.median(b - g) > 20  # magenta: FORCE_RGBA
    assert _pixels_differing(frames[0], frames[2]).sum() > 200  # the robot moved
    top, _ = R.render_frames(model, [HOME], size=(160, 120), camera="top", renderer="mujoco")
    assert _pixels_differing(frames[0], top[0]).sum() > 1000


def test_png_gif_and_mp4_have_the_size_and_frames_asked(model, mujoco_ok, tmp_path, capsys):
    from PIL import Image

    csv = _result(tmp_path / "r.csv", model)
    assert main(["render", str(csv), "--out", str(tmp_path / "a.png"), "--size", "96x72", "--no-progress"]) == EXIT_OK
    with Image.open(tmp_path / "a.png") as im:
        assert im.format == "PNG" and im.size == (96, 72) and im.mode == "RGB"
    assert main(["render", str(csv), "--out", str(tmp_path / "a.gif"), "--size", "96x72", "--fps", "10",
                 "--no-progress"]) == EXIT_OK
    with Image.open(tmp_path / "a.gif") as im:
        assert im.format == "GIF" and im.size == (96, 72) and im.n_frames == 5  # 0, 0.1, ..., 0.4 s
        first = np.array(im.convert("RGB"))
        im.seek(4)
        last = np.array(im.convert("RGB"))
    assert _pixels_differing(first, last).sum() > 100
    out = capsys.readouterr().out
    assert "a.png: 1 frame at t = 0.4 s, 96x72, drawn by MuJoCo" in out and "a.gif: 5 frames at 10 fps" in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif", "a.png", "r.csv"]  # no temporary left

    pytest.importorskip("imageio_ffmpeg", reason="imageio-ffmpeg is not installed: no .mp4")
    import imageio.v3 as iio

    result = R.render_result(model, csv, tmp_path / "a.mp4", size=(64, 48), fps=10, progress=False)
    video = iio.imread(tmp_path / "a.mp4")
    assert video.shape == (5, 48, 64, 3) and result.frames == 5 and result.bytes == (tmp_path / "a.mp4").stat().st_size
    assert np.abs(video[0].astype(int) - video[-1].astype(int)).max() > 50


def test_matplotlib_draws_the_same_scene(model, tmp_path, monkeypatch, capsys):
    """Forced (TRICEPT_RENDERER=matplotlib) it needs no OpenGL; where MuJoCo's renderer cannot
    be had (here: MuJoCo hidden), auto falls back to it with one line on stderr, and a forced
    mujoco fails with exit status 3 and writes nothing."""
    from PIL import Image

    csv = _result(tmp_path / "r.csv", model)
    scenario = load_scenario("push", model)
    monkeypatch.setenv("TRICEPT_RENDERER", "matplotlib")
    assert main(["render", str(csv), "--out", str(tmp_path / "m.png"), "--size", "120x90", "--scenario", "push",
                 "--no-progress"]) == EXIT_OK
    with Image.open(tmp_path / "m.png") as im:
        assert im.size == (120, 90)
    assert "drawn by matplotlib (Agg), 1 plane from --scenario push" in capsys.readouterr().out
    frames, name = R.render_frames(model, [HOME, HOME, MOVED], size=(120, 90), planes=scenario.planes,
                                   forces=[[0, 0, 0], [0, 0, 40], [0, 0, 0]], renderer="matplotlib")
    assert name == "matplotlib (Agg)" and frames[0].shape == (90, 120, 3)
    assert _pixels_differing(frames[0], frames[1]).sum() > 10 and _pixels_differing(frames[0], frames[2]).sum() > 100

    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco raises ImportError
    monkeypatch.setenv("TRICEPT_RENDERER", "auto")
    assert main(["render", str(csv), "--out", str(tmp_path / "f.png"), "--size", "120x90", "--no-progress"]) == EXIT_OK
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not available (MuJoCo is not installed" in err[0], err
    assert err[0].endswith("drawing with matplotlib instead"), err
    assert (tmp_path / "f.png").exists()
    assert main(["render", str(csv), "--out", str(tmp_path / "g.png"), "--renderer", "mujoco", "--no-progress"]) == 3
    assert not (tmp_path / "g.png").exists()


def test_planes_come_from_the_sidecar(model, tmp_path):
    csv = _result(tmp_path / "r.csv", model)
    assert R.result_planes(csv, model) == ([], "none")
    plane = {"point": [0.0, 0.0, 1.22], "normal": [0.0, 0.0, -2.0], "stiffness": 5e4, "damping": 100.0}
    (tmp_path / "r.meta.json").write_text(json.dumps({"planes": [plane]}))
    (got,), where = R.result_planes(csv, model)
    assert where == "the result's sidecar" and got.normal == (0.0, 0.0, -1.0) and got.point == (0.0, 0.0, 1.22)
    warnings = []
    (tmp_path / "r.meta.json").write_text(json.dumps({"scenario": str(tmp_path / "gone.toml")}))
    assert R.result_planes(csv, model, warn=warnings.append) == ([], "none")
    assert len(warnings) == 1 and "gone.toml" in warnings[0] and "--scenario" in warnings[0]
    (tmp_path / "r.meta.json").write_text(json.dumps({"scenario": str(SHIPPED_SCENARIOS / "push.toml")}))
    planes, where = R.result_planes(csv, model)
    assert len(planes) == 1 and where.startswith("scenario ")


def test_a_failed_write_leaves_nothing(tmp_path):
    def frames():
        yield np.zeros((24, 32, 3), np.uint8)
        raise OSError(28, "No space left on device")

    with pytest.raises(RunError, match="No space left"):
        R.write_frames(tmp_path / "x.gif", frames(), 10)
    assert list(tmp_path.iterdir()) == []


def test_a_failed_rendering_keeps_the_demos_other_results(model, tmp_path, monkeypatch):
    from tricept import demo

    def broken(*args, **kwargs):
        raise RuntimeError("the GPU caught fire")

    monkeypatch.setattr(R, "render_result", broken)
    line = demo._render_gif(model, tmp_path, tmp_path / "out", ())
    assert line.startswith("could not render") and "the GPU caught fire" in line and "kept" in line


@pytest.mark.parametrize("args, message", [
    (["missing.csv", "--out", "x.png"], "missing.csv: cannot read result CSV"),
    (["r.csv", "--out", "x.jpg"], "unknown picture format '.jpg'"),
    (["r.csv", "--out", "x.png", "--size", "640by480"], "--size 640by480: expected WIDTHxHEIGHT"),
    (["r.csv", "--out", "x.png", "--size", "8x8"], "within 16..4096"),
    (["r.csv", "--out", "x.mp4", "--size", "65x48"], "even width and height"),
    (["r.csv", "--out", "x.gif", "--fps", "0"], "--fps 0: must be within"),
    (["r.csv", "--out", "x.gif", "--fps", "nan"], "--fps nan"),
    (["r.csv", "--out", "x.png", "--camera", "below"], "--camera below: expected one of free, front, side, top, iso"),
    (["r.csv", "--out", "x.png", "--camera", "10,95"], "elevation must be within -90..90"),
    (["r.csv", "--out", "x.png", "--time", "7"], "--time 7.0: outside the result's time span"),
    (["r.csv", "--out", "x.gif", "--time", "0.1"], "picks the frame of a .png"),
    (["short.csv", "--out", "x.png"], "missing columns q5, q6"),
    (["back.csv", "--out", "x.png"], "row 3, column t: time 0 s does not increase"),
    (["r.csv", "--out", "x.png", "--scenario", "nowhere.toml"], "nowhere.toml"),
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(model, tmp_path, monkeypatch, capsys, args, message):
    monkeypatch.chdir(tmp_path)
    _result(tmp_path / "r.csv", model)
    write_csv(tmp_path / "short.csv", ["t", "alpha", "beta", "r", "q4"], np.zeros((2, 5)))
    write_csv(tmp_path / "back.csv", HEADER, np.vstack([np.r_[0.1, HOME, 0, 0, 0], np.r_[0.0, HOME, 0, 0, 0]]))
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["render", *args, "--no-progress"]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("tricept render: error: ") and message in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_options_are_parsed_and_checked():
    assert R.parse_size("320x240") == (320, 240) and R.parse_size((64, 48)) == (64, 48)
    assert R.parse_camera("ISO")[0] == "iso" and R.parse_camera("30,-20") == ("30,-20", 30.0, -20.0)
    assert R.parse_camera((30, -20))[1:] == (30.0, -20.0)
    with pytest.raises(InputError):
        R.parse_camera("30")
    t = np.array([0.0, 0.25, 1.0])
    assert np.allclose(R.frame_times(t, 4), [0, 0.25, 0.5, 0.75, 1.0])
    x = np.vstack([HOME, HOME + 0.1, HOME + 0.4])
    xs, fs = R.sample(R.Motion(t, x, None), np.array([0.5]))
    assert fs is None and np.allclose(xs[0], HOME + 0.2)
