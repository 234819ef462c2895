"""Pictures of the robot moving through a result: ``tricept render`` (spec section 6; docs/mujoco.md,
"Rendering").

A ``tricept simulate`` or ``tricept cldk`` result CSV (columns ``t`` and ``alpha, beta, r, q4, q5,
q6``; ``fx, fy, fz`` where present) becomes a PNG (one frame), a GIF or an MP4:

- Frames at ``fps`` from the CSV's time column, each ``x`` (and contact force) interpolated
  linearly between the rows around it.
- Each frame is drawn by MuJoCo's offscreen renderer (``mujoco.Renderer``; headless through EGL,
  chosen before MuJoCo is first imported when no display is set) from the exported closed chain
  (:func:`tricept.mujoco.mjcf.mjcf_xml`) posed at ``x`` by :func:`tricept.mujoco.mjcf.qpos_qvel`
  and ``mj_forward``; nothing is simulated. Where no OpenGL context can be had (or MuJoCo is not
  installed) the same scene is drawn with matplotlib from the model's numeric kinematics
  (:mod:`tricept.model.pose`), and one line on stderr says so.
- The scene: the robot; the scenario's contact planes as translucent square patches around the
  tool's path (from ``--scenario``, or the result's ``.meta.json`` sidecar, which names the
  scenario of a ``simulate`` run or lists the planes themselves); the contact force ``f`` (the
  force the tool exerts on the environment, spec section 2) as an arrow whose head is at the
  tool point, its length proportional to ``|f|`` (the result's largest force drawn
  :data:`FORCE_ARROW` times the scene's radius); the time and ``|f|`` burnt into the picture.
- Camera: framed from the model's dimensions and the motion (a sphere around the robot at home
  and at every frame, and the base), fixed for the whole film; up in the picture is against
  gravity (base z where gravity is zero). Named views (:data:`CAMERAS`) or ``AZ,EL`` in degrees
  (MuJoCo's convention: azimuth of the viewing direction about the up axis from base x,
  elevation negative looking down).

Layer: beside :mod:`tricept.analysis` (imports neither it nor anything above); ``mujoco``,
``imageio`` and ``matplotlib`` are imported only inside the functions that need them.
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Iterator, Sequence

import numpy as np

from tricept.errors import InputError, OutputError, RunError
from tricept.io.csvio import check_output_path, read_csv_columns, user_file_mode
from tricept.io.provenance import read_sidecar
from tricept.model import Model, pose

X_COLUMNS = ("alpha", "beta", "r", "q4", "q5", "q6")
FORCE_COLUMNS = ("fx", "fy", "fz")
FORMATS = (".png", ".gif", ".mp4")
RENDERERS = ("auto", "mujoco", "matplotlib")
# TRICEPT_RENDERER=matplotlib (or mujoco, auto) sets the default of --renderer.
RENDERER_ENV = "TRICEPT_RENDERER"
# Named views: (azimuth, elevation) in degrees, MuJoCo's convention in the display frame (up =
# against gravity): the camera looks along (cos el cos az, cos el sin az, sin el).
CAMERAS = {
    "free": (120.0, -20.0),  # the default: a three-quarter view from slightly above
    "front": (90.0, 0.0),  # from -y, looking along +y (x to the right)
    "side": (180.0, 0.0),  # from +x, looking along -x (y to the right)
    "top": (90.0, -90.0),  # from above, x to the right, y up
    "iso": (225.0, -math.degrees(math.atan(1 / math.sqrt(2)))),  # from (+1, +1, +1)
}
DEFAULT_FPS = 30.0
DEFAULT_SIZE = (640, 480)
MAX_FPS = 240.0
SIZE_RANGE = (16, 4096)
MAX_FRAMES = 36000  # 20 minutes at 30 fps
FOVY_DEG = 45.0
# matplotlib's 3-D axes drawn this much larger than their box, so that the fallback's framing
# matches MuJoCo's camera.
MPL_ZOOM = 1.5
# The largest force of the result is drawn this many scene radii long.
FORCE_ARROW = 0.35
# Colours (RGBA, 0..1): the force arrow, the plane patches.
FORCE_RGBA = (0.95, 0.15, 0.65, 1.0)
PLANE_RGBA = (0.35, 0.65, 0.45, 0.4)


def _note(message: str) -> None:
    print(f"tricept render: {message}", file=sys.stderr, flush=True)


# --------------------------------------------------------------------------- options


def parse_size(text: str | Sequence[int]) -> tuple[int, int]:
    """``"WxH"`` (pixels) or ``(W, H)``, each within :data:`SIZE_RANGE`."""
    if isinstance(text, str):
        parts = text.lower().replace("\u00d7", "x").split("x")
        try:
            w, h = (int(p) for p in parts)
        except ValueError:
            raise InputError(f"--size {text}: expected WIDTHxHEIGHT in pixels, e.g. 640x480") from None
    else:
        try:
            w, h = (int(v) for v in text)
        except (TypeError, ValueError):
            raise InputError(f"size {text!r}: expected (width, height) in pixels") from None
    lo, hi = SIZE_RANGE
    if not (lo <= w <= hi and lo <= h <= hi):
        raise InputError(f"--size {w}x{h}: width and height must be within {lo}..{hi} pixels")
    return w, h


def parse_camera(text: str | tuple[float, float]) -> tuple[str, float, float]:
    """(label, azimuth, elevation in degrees) of a named view (:data:`CAMERAS`) or ``"AZ,EL"``."""
    if not isinstance(text, str):
        az, el = (float(v) for v in text)
        text = f"{az:g},{el:g}"
    key = text.strip().lower()
    if key in CAMERAS:
        return (key, *CAMERAS[key])
    names = ", ".join(CAMERAS)
    try:
        az, el = (float(v) for v in key.split(","))
    except ValueError:
        raise InputError(f"--camera {text}: expected one of {names}, or AZIMUTH,ELEVATION in degrees") from None
    if not (math.isfinite(az) and math.isfinite(el) and -90.0 <= el <= 90.0):
        raise InputError(f"--camera {text}: the elevation must be within -90..90 degrees (azimuth any finite angle)")
    return (f"{az:g},{el:g}", az, el)


def check_fps(fps: float) -> float:
    fps = float(fps)
    if not (math.isfinite(fps) and 0 < fps <= MAX_FPS):
        raise InputError(f"--fps {fps:g}: must be within (0, {MAX_FPS:g}] frames per second")
    return fps


def output_format(out: Path) -> str:
    """``.png``, ``.gif`` or ``.mp4`` from ``out``'s extension (case-insensitive)."""
    ext = Path(out).suffix.lower()
    if ext not in FORMATS:
        raise InputError(f"--out {out}: unknown picture format '{ext or '(none)'}': use .png (one frame), "
                         ".gif or .mp4")
    return ext


def default_renderer() -> str:
    value = os.environ.get(RENDERER_ENV, "auto").strip().lower() or "auto"
    if value not in RENDERERS:
        raise InputError(f"{RENDERER_ENV}={value}: expected one of {', '.join(RENDERERS)}")
    return value


# --------------------------------------------------------------------------- the result


@dataclass(frozen=True)
class Motion:
    """A result's time (s, increasing), x (n x 6; rad, m) and contact force f (n x 3, N; None
    without the columns fx, fy, fz)."""

    t: np.ndarray
    x: np.ndarray
    force: np.ndarray | None


def _header(path: Path) -> list[str]:
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            return [n.strip() for n in fh.readline().split(",")]
    except OSError:
        return []  # read_csv_columns reports it


def load_motion(path: Path) -> Motion:
    """The motion of a ``simulate`` or ``cldk`` result CSV; InputError names the file, row and column."""
    path = Path(path)
    names = _header(path)
    with_force = all(n in names for n in FORCE_COLUMNS)
    columns = ("t", *X_COLUMNS) + (FORCE_COLUMNS if with_force else ())
    table = read_csv_columns(path, columns, what="result CSV")
    t = table.data[:, 0]
    bad = np.nonzero(np.diff(t) <= 0)[0]
    if bad.size:
        k = int(bad[0]) + 1
        raise InputError(f"{path}: row {int(table.rows[k])}, column t: time {t[k]:.9g} s does not increase "
                         f"(previous row {t[k - 1]:.9g} s)")
    return Motion(t, table.data[:, 1:7], table.data[:, 7:10] if with_force else None)


def frame_times(t: np.ndarray, fps: float) -> np.ndarray:
    """Frame times from ``t[0]`` every ``1/fps`` s to ``t[-1]`` (at least one)."""
    n = int(math.floor((t[-1] - t[0]) * fps + 1e-9)) + 1
    if n > MAX_FRAMES:
        raise InputError(f"--fps {fps:g}: {n} frames over {t[-1] - t[0]:.6g} s, more than {MAX_FRAMES}: "
                         "lower --fps")
    return t[0] + np.arange(n) / fps


def sample(motion: Motion, times: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    """x (and f) at ``times``, linear between rows (clamped at the ends)."""
    x = np.column_stack([np.interp(times, motion.t, motion.x[:, k]) for k in range(6)])
    f = None if motion.force is None else np.column_stack(
        [np.interp(times, motion.t, motion.force[:, k]) for k in range(3)])
    return x, f


# --------------------------------------------------------------------------- planes


@dataclass(frozen=True)
class PlaneSpec:
    """A contact plane as :class:`tricept.io.scenario.Plane` has it (the fields mjcf_xml reads)."""

    point: tuple[float, float, float]
    normal: tuple[float, float, float]
    stiffness: float = 0.0
    damping: float = 0.0


def _planes_from_meta(items) -> list[PlaneSpec] | None:
    try:
        out = []
        for item in items:
            point = tuple(float(v) for v in item["point"])
            normal = np.array([float(v) for v in item["normal"]])
            if len(point) != 3 or normal.shape != (3,) or not np.all(np.isfinite(np.r_[point, normal])) \
                    or np.linalg.norm(normal) < 1e-9:
                return None
            out.append(PlaneSpec(point, tuple(normal / np.linalg.norm(normal)),  # type: ignore[arg-type]
                                 float(item.get("stiffness", 0.0)), float(item.get("damping", 0.0))))
        return out
    except (TypeError, KeyError, ValueError, AttributeError):
        return None


def result_planes(csv: Path, model: Model, scenario: str | None = None,
                  warn: Callable[[str], None] = _note) -> tuple[list, str]:
    """The contact planes to draw and where they came from: ``scenario`` (a file or a shipped
    name; its errors are the caller's), else the sidecar's ``planes`` list or the scenario file
    it records (a missing or unreadable one is a warning), else none."""
    from tricept.io.scenario import load_scenario

    if scenario:
        return list(load_scenario(scenario, model).planes), f"--scenario {scenario}"
    meta = read_sidecar(Path(csv)) or {}
    if "planes" in meta:
        planes = _planes_from_meta(meta["planes"])
        if planes is not None:
            return planes, "the result's sidecar"
        warn(f"{csv}: the sidecar's planes are not a list of {{point, normal}}: drawn without planes")
        return [], "none"
    recorded = meta.get("scenario")
    if not recorded:
        return [], "none"
    candidates = [Path(recorded)]
    if not Path(recorded).is_absolute():
        candidates.append(Path(csv).parent / recorded)
    for path in candidates:
        if path.is_file():
            try:
                return list(load_scenario(path, model).planes), f"scenario {path}"
            except InputError as exc:
                warn(f"the scenario {path} recorded in {csv}'s sidecar is refused ({exc.problems[0]}): drawn "
                     "without planes (pass --scenario)")
                return [], "none"
    warn(f"the scenario {recorded} recorded in {csv}'s sidecar is not there: drawn without planes (pass --scenario)")
    return [], "none"


# --------------------------------------------------------------------------- scene geometry


def display_frame(model: Model) -> np.ndarray:
    """Rotation D (columns in the base frame) of the display frame: its z is against gravity (base
    z where gravity is zero), its x base x (or y) made perpendicular to it."""
    g = np.array(model.gravity, dtype=float)
    up = -g / np.linalg.norm(g) if np.linalg.norm(g) > 1e-9 else np.array([0.0, 0.0, 1.0])
    if up @ np.array([0.0, 0.0, 1.0]) > 1 - 1e-12:
        return np.eye(3)
    for seed in (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])):
        xd = seed - (seed @ up) * up
        if np.linalg.norm(xd) > 1e-3:
            xd /= np.linalg.norm(xd)
            return np.column_stack([xd, np.cross(up, xd), up])
    raise AssertionError("unreachable")


def robot_points(model: Model, x) -> dict[str, np.ndarray]:
    """The robot's key points at ``x`` (base frame, m), by the numeric kinematics (spec section
    2): ``a`` (3x3, Cardan centres), ``s`` (3x3, spherical-joint centres ``p + R_p b_i``), ``p``
    (platform origin), ``z_p`` (radial-link axis), ``o_w`` (wrist centre), ``p_e`` and ``r_e``
    (tool point and orientation)."""
    geom = model.geometry
    x = np.asarray(x, dtype=float)
    rp = pose.platform_rotation(x)
    p = rp[:, 2] * x[2]
    p_e, r_e = pose.tool_pose(geom, x)
    return {"a": np.array(geom.base_joints, dtype=float), "s": p + np.array(geom.platform_joints, float) @ rp.T,
            "p": p, "z_p": rp[:, 2], "o_w": rp[:, 2] * (x[2] + geom.wrist_offset), "p_e": p_e, "r_e": r_e}


def _scale(model: Model) -> float:
    """The size of the joint circles (as mjcf_xml sizes its drawing)."""
    a = np.array(model.geometry.base_joints, float)
    b = np.array(model.geometry.platform_joints, float)
    return max(float(np.max(np.linalg.norm(a - a.mean(0), axis=1))),
               float(np.max(np.linalg.norm(b - b.mean(0), axis=1))), 1e-3)


def _outline(model: Model, x) -> np.ndarray:
    """Points that bound the robot's drawing at ``x`` (rows, base frame)."""
    pts = robot_points(model, x)
    low = pts["p"] - model.limits.radial_length[0] * pts["z_p"]
    return np.vstack([pts["a"], pts["s"], np.zeros(3), pts["p"], low, pts["o_w"], pts["p_e"]])


@dataclass(frozen=True)
class View:
    """A fixed camera (base frame): ``pos``, looking along ``forward``, ``up`` in the picture and
    ``right``; ``fovy`` (deg); ``lookat`` and ``radius`` of the sphere it frames; ``label``,
    ``azimuth`` and ``elevation`` (deg, display frame); ``display`` the display frame."""

    label: str
    azimuth: float
    elevation: float
    lookat: np.ndarray
    radius: float
    distance: float
    pos: np.ndarray
    forward: np.ndarray
    up: np.ndarray
    right: np.ndarray
    fovy: float
    display: np.ndarray


def frame_view(model: Model, xs: np.ndarray, camera: str | tuple[float, float], size: tuple[int, int]) -> View:
    """The camera that frames the robot at home and at every ``xs`` (rows), whole, in a picture
    of ``size`` (W, H), from the view ``camera``."""
    label, az, el = parse_camera(camera)
    pts = np.vstack([_outline(model, x) for x in [np.array(model.home), *np.asarray(xs, float)]])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    lookat = (lo + hi) / 2
    scale = _scale(model)
    radius = float(np.max(np.linalg.norm(pts - lookat, axis=1))) + 0.3 * scale
    w, h = size
    half_y = math.radians(FOVY_DEG) / 2
    half_x = math.atan(math.tan(half_y) * w / h)
    distance = radius / math.sin(min(half_y, half_x)) * 1.08
    d = display_frame(model)
    a, e = math.radians(az), math.radians(el)
    heading, vertical = np.array([math.cos(a), math.sin(a), 0.0]), np.array([0.0, 0.0, 1.0])
    forward = math.cos(e) * heading + math.sin(e) * vertical
    up = -math.sin(e) * heading + math.cos(e) * vertical
    right = np.cross(forward, up)
    forward, up, right = d @ forward, d @ up, d @ right
    return View(label, az, el, lookat, radius, distance, lookat - distance * forward, forward, up, right, FOVY_DEG, d)


def plane_patches(planes: Sequence, model: Model, xs: np.ndarray, radius: float) -> list[tuple[np.ndarray, ...]]:
    """Each plane as a square patch ``(centre, normal, u, v, half_size)`` (base frame): centred
    where the tool's mean position over the frames projects onto it, ``radius * 0.6`` half wide."""
    tool = np.mean([pose.tool_pose(model.geometry, x)[0] for x in np.asarray(xs, float)], axis=0)
    out = []
    for plane in planes:
        n = np.array(plane.normal, float)
        n /= np.linalg.norm(n)
        p0 = np.array(plane.point, float)
        c = tool - ((tool - p0) @ n) * n
        seed = np.eye(3)[int(np.argmin(np.abs(n)))]
        u = np.cross(n, seed)
        u /= np.linalg.norm(u)
        out.append((c, n, u, np.cross(n, u), 0.6 * radius))
    return out


def force_scale(motion: Motion, radius: float) -> float:
    """Metres of arrow per newton: the result's largest |f| is :data:`FORCE_ARROW` radii long
    (0 without forces, or where they all vanish)."""
    if motion.force is None:
        return 0.0
    peak = float(np.max(np.linalg.norm(motion.force, axis=1)))
    return FORCE_ARROW * radius / peak if peak > 1e-9 else 0.0


def _arrow(f: np.ndarray | None, tool: np.ndarray, per_newton: float, radius: float):
    """(tail, head) of the force arrow, head at the tool point; None if too short to show."""
    if f is None or per_newton <= 0:
        return None
    length = float(np.linalg.norm(f)) * per_newton
    if length < 0.01 * radius:
        return None
    return tool - f * per_newton, tool


# --------------------------------------------------------------------------- MuJoCo painter


def prepare_gl() -> None:
    """Before MuJoCo's first import: headless (no DISPLAY nor WAYLAND_DISPLAY) means EGL unless
    MUJOCO_GL says otherwise, and PyOpenGL on the same platform."""
    if "mujoco" in sys.modules:
        return
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
        os.environ.setdefault("MUJOCO_GL", "egl")
    gl = os.environ.get("MUJOCO_GL", "").strip().lower()
    if gl in ("egl", "osmesa"):
        os.environ.setdefault("PYOPENGL_PLATFORM", gl)


class _GlContextPatch:
    """If MuJoCo was imported before :func:`prepare_gl` chose EGL (its GL backend is picked at
    import) and there is no display, let ``mujoco.Renderer`` make an EGL context instead of GLFW."""

    def __init__(self, mujoco):
        self.module, self.saved, self.used = None, None, None
        if os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
            return
        module = getattr(sys.modules.get(mujoco.Renderer.__module__), "gl_context", None)
        current = getattr(module, "GLContext", None)
        if current is None or not current.__module__.startswith("mujoco.glfw"):
            return
        from mujoco.egl import GLContext as EglContext  # ImportError: no EGL here

        self.module, self.saved = module, current
        module.GLContext = EglContext
        self.used = "EGL"

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self.module is not None:
            self.module.GLContext = self.saved


def _xml_num(v: float) -> str:
    return repr(float(v) + 0.0)


def _xml_vec(v) -> str:
    return " ".join(_xml_num(c) for c in v)


def scene_xml(model: Model, planes: Sequence, view: View) -> str:
    """:func:`tricept.mujoco.mjcf.mjcf_xml` plus what a picture needs: a sky, the camera
    ``render_camera`` of ``view``, a key light and, for a robot standing on its base (up in the
    picture is base z), a checkered floor in the base's plane."""
    from tricept.mujoco.mjcf import mjcf_xml

    text = mjcf_xml(model, planes)
    scale = _scale(model)
    up = view.display[:, 2]
    key_dir = view.display @ np.array([-0.4, 0.6, -1.0])
    standing = up[2] > 0.9
    sky = ("0.92 0.94 0.97", "0.6 0.65 0.72") if standing else ("0.8 0.83 0.87", "0.8 0.83 0.87")
    extra = [
        "<!-- added by tricept render (not part of the exported model) -->",
        "<asset>",
        # MuJoCo's skybox gradient runs along world z: flat where up in the picture is not base z.
        f'  <texture name="render_sky" type="skybox" builtin="gradient" rgb1="{sky[0]}" rgb2="{sky[1]}" '
        'width="512" height="512"/>',
        '  <texture name="render_grid" type="2d" builtin="checker" rgb1="0.84 0.84 0.84" rgb2="0.74 0.74 0.76" '
        'width="256" height="256" mark="edge" markrgb="0.62 0.62 0.64"/>',
        f'  <material name="render_grid" texture="render_grid" texuniform="true" texrepeat="{_xml_num(2 / scale)} '
        f'{_xml_num(2 / scale)}"/>',
        "</asset>",
        "<worldbody>",
        f'  <light name="render_key" directional="true" pos="{_xml_vec(view.lookat - 3 * view.radius * key_dir)}" '
        f'dir="{_xml_vec(key_dir)}" diffuse="0.45 0.45 0.45" specular="0.1 0.1 0.1" castshadow="false"/>',
        f'  <camera name="render_camera" pos="{_xml_vec(view.pos)}" xyaxes="{_xml_vec(view.right)} '
        f'{_xml_vec(view.up)}" fovy="{_xml_num(view.fovy)}"/>',
    ]
    if standing:  # on its base: the floor is the base's plane
        centre = view.lookat - (view.lookat[2] + 0.03 * scale) * np.array([0.0, 0.0, 1.0])
        half = 1.6 * view.radius
        extra.append(f'  <geom name="render_floor" type="plane" pos="{_xml_vec(centre)}" '
                     f'size="{_xml_num(half)} {_xml_num(half)} {_xml_num(0.1 * scale)}" material="render_grid" '
                     'contype="0" conaffinity="0" group="2"/>')
    extra.append("</worldbody>")
    at = text.rfind("</mujoco>")
    return text[:at] + "\n".join(extra) + "\n" + text[at:]


class MujocoPainter:
    """Frames drawn by ``mujoco.Renderer``: :meth:`draw` an RGB array (H, W, 3) of the robot at
    ``x`` with the force arrow (tail, head) and the plane patches. Raises :class:`RunError` from
    the constructor where MuJoCo or an OpenGL context is not to be had."""

    name = "MuJoCo"

    def __init__(self, model: Model, planes: Sequence, view: View, size: tuple[int, int], patches) -> None:
        prepare_gl()
        try:
            import mujoco
        except ImportError as exc:
            raise RunError(f"MuJoCo is not installed ({exc}; pip install mujoco)") from None
        if getattr(mujoco, "Renderer", None) is None:
            raise RunError("this MuJoCo has no offscreen renderer (mujoco.Renderer); MUJOCO_GL="
                           f"{os.environ.get('MUJOCO_GL', '')!r}")
        from tricept.mujoco.mjcf import StateMap

        self.mujoco, self.patches = mujoco, patches
        w, h = size
        self.mj_model = mujoco.MjModel.from_xml_string(scene_xml(model, planes, view))
        vis = self.mj_model.vis
        vis.global_.offwidth, vis.global_.offheight = max(w, 16), max(h, 16)
        vis.headlight.ambient[:] = (0.35, 0.35, 0.35)
        vis.headlight.diffuse[:] = (0.55, 0.55, 0.55)
        vis.headlight.specular[:] = (0.1, 0.1, 0.1)
        # The exported plane geoms are one-sided and unbounded: hidden, drawn as patches instead.
        plane_type = int(mujoco.mjtGeom.mjGEOM_PLANE)
        for g in range(self.mj_model.ngeom):
            name = mujoco.mj_id2name(self.mj_model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
            if int(self.mj_model.geom_type[g]) == plane_type and name != "render_floor":
                self.mj_model.geom_rgba[g, 3] = 0.0
        self.data = mujoco.MjData(self.mj_model)
        self.state = StateMap(model, self.mj_model)
        self.camera = mujoco.mj_name2id(self.mj_model, mujoco.mjtObj.mjOBJ_CAMERA, "render_camera")
        self.radius = view.radius
        failure = None
        hook = sys.unraisablehook
        # A GL context whose constructor failed can raise again from __del__ (MuJoCo's OSMesa
        # one does): that second report is noise, swallowed while the first is handled.
        sys.unraisablehook = lambda report: None
        try:
            try:
                with _GlContextPatch(mujoco) as patch:
                    self.renderer = mujoco.Renderer(self.mj_model, height=h, width=w)
            except Exception as exc:  # noqa: BLE001 - EGL, GLFW, OSMesa fail in their own ways
                first = (str(exc).strip().splitlines() or [type(exc).__name__])[0][:160]
                failure = f"{type(exc).__name__}: {first}"
        finally:
            sys.unraisablehook = hook
        if failure is not None:
            raise RunError(f"no OpenGL context (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}): {failure}")
        self.option = mujoco.MjvOption()
        self.option.flags[mujoco.mjtVisFlag.mjVIS_CONSTRAINT] = False
        self.backend = patch.used or os.environ.get("MUJOCO_GL", "").upper() or "default GL"

    def _add(self, kind, size, pos, mat, rgba) -> object | None:
        scene = self.renderer.scene
        if scene.ngeom >= scene.maxgeom:
            return None
        geom = scene.geoms[scene.ngeom]
        self.mujoco.mjv_initGeom(geom, int(kind), np.asarray(size, float), np.asarray(pos, float),
                                 np.asarray(mat, float).reshape(9), np.asarray(rgba, np.float32))
        scene.ngeom += 1
        return geom

    def draw(self, x, arrow) -> np.ndarray:
        mujoco = self.mujoco
        qpos, _ = self.state(x)
        self.data.qpos[:] = qpos
        mujoco.mj_forward(self.mj_model, self.data)
        self.renderer.update_scene(self.data, camera=self.camera, scene_option=self.option)
        thick = 0.004 * self.radius
        for c, n, u, v, half in self.patches:
            self._add(mujoco.mjtGeom.mjGEOM_BOX, [half, half, thick], c - n * thick,
                      np.column_stack([u, v, n]), PLANE_RGBA)
        if arrow is not None:
            geom = self._add(mujoco.mjtGeom.mjGEOM_ARROW, [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], np.eye(3), FORCE_RGBA)
            if geom is not None:
                mujoco.mjv_connector(geom, int(mujoco.mjtGeom.mjGEOM_ARROW), 0.025 * self.radius,
                                     np.asarray(arrow[0], float), np.asarray(arrow[1], float))
        return self.renderer.render()

    def close(self) -> None:
        renderer = getattr(self, "renderer", None)
        if renderer is not None:
            renderer.close()
            self.renderer = None


# --------------------------------------------------------------------------- matplotlib painter


class MatplotlibPainter:
    """The same scene drawn with matplotlib's 3-D axes (Agg, no display) from the numeric
    kinematics: legs (cylinder and piston) from ``a_i`` to the spherical joints, the base and the
    platform, the radial link and its sleeve, the wrist and the tool, the planes, the force."""

    name = "matplotlib"
    backend = "Agg"

    def __init__(self, model: Model, planes: Sequence, view: View, size: tuple[int, int], patches) -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        self.model, self.view, self.size, self.patches = model, view, size, patches
        w, h = size
        self.dpi = 100.0
        self.fig = Figure(figsize=(w / self.dpi, h / self.dpi), dpi=self.dpi, facecolor=(0.86, 0.88, 0.92))
        self.canvas = FigureCanvasAgg(self.fig)
        self.ax = self.fig.add_axes((0, 0, 1, 1), projection="3d")
        self.lw = max(h / 480.0, 0.3)
        scale = _scale(model)
        self.leg_draw = min(0.55 * model.limits.leg_length[1], 0.95 * model.limits.leg_length[0])
        self.scale = scale

    def _d(self, pts) -> np.ndarray:
        """Base-frame points (rows) in the display frame."""
        return np.atleast_2d(np.asarray(pts, float)) @ self.view.display

    def _line(self, a, b, color, width, z=0):
        pts = self._d([a, b])
        self.ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], color=color, linewidth=width * self.lw,
                     solid_capstyle="round", zorder=z)

    def draw(self, x, arrow) -> np.ndarray:
        from mpl_toolkits.mplot3d.art3d import Poly3DCollection

        ax, view, model = self.ax, self.view, self.model
        ax.cla()
        ax.set_axis_off()
        ax.set_facecolor(self.fig.get_facecolor())
        pts = robot_points(model, x)
        orange, steel, dark, blue, red = "#e68c1a", "#b3b3bf", "#4d4d59", "#3366cc", "#cc1a1a"
        # The floor grid at the base (standing robots), as in the MuJoCo scene.
        if view.display[2, 2] > 0.9:
            half, n = 1.6 * view.radius, 9
            for s in np.linspace(-half, half, n):
                for a, b in (((s, -half), (s, half)), ((-half, s), (half, s))):
                    p0 = np.array([view.lookat[0] + a[0], view.lookat[1] + a[1], -0.03 * self.scale])
                    p1 = np.array([view.lookat[0] + b[0], view.lookat[1] + b[1], -0.03 * self.scale])
                    self._line(p0, p1, "#a0a4aa", 0.6)
        base = self._d(pts["a"])
        ax.add_collection3d(Poly3DCollection([base], facecolor=dark, edgecolor=dark, alpha=0.9))
        plat = self._d(pts["s"])
        ax.add_collection3d(Poly3DCollection([plat], facecolor=steel, edgecolor="#808088", alpha=0.95))
        z_p = pts["z_p"]
        self._line(-0.3 * self.scale * z_p, 0.3 * self.scale * z_p, dark, 9)  # sleeve
        self._line(pts["p"] - model.limits.radial_length[0] * z_p, pts["p"], steel, 5)  # radial link
        self._line(pts["p"], pts["o_w"], steel, 5)
        for a, s in zip(pts["a"], pts["s"]):
            u = (s - a) / np.linalg.norm(s - a)
            self._line(a, a + self.leg_draw * u, orange, 6)  # cylinder
            self._line(s, s - self.leg_draw * u, steel, 3.5)  # piston
        ow = self._d(pts["o_w"])[0]
        ax.scatter([ow[0]], [ow[1]], [ow[2]], s=(9 * self.lw) ** 2, color=blue, depthshade=False)
        self._line(pts["o_w"], pts["p_e"], red, 3)
        for c, nrm, u, v, half in self.patches:
            corners = [c + half * (su * u + sv * v) for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
            ax.add_collection3d(Poly3DCollection([self._d(corners)], facecolor=PLANE_RGBA[:3],
                                                 edgecolor=(0.2, 0.45, 0.3), alpha=PLANE_RGBA[3]))
        if arrow is not None:
            tail, head = self._d(arrow[0])[0], self._d(arrow[1])[0]
            d = head - tail
            ax.quiver(tail[0], tail[1], tail[2], d[0], d[1], d[2], color=FORCE_RGBA[:3],
                      linewidth=2.5 * self.lw, arrow_length_ratio=0.25)
        c, r = view.lookat @ view.display, view.radius
        ax.set_xlim(c[0] - r, c[0] + r)
        ax.set_ylim(c[1] - r, c[1] + r)
        ax.set_zlim(c[2] - r, c[2] + r)
        ax.set_box_aspect((1, 1, 1), zoom=MPL_ZOOM)
        ax.set_proj_type("persp", focal_length=1 / math.tan(math.radians(view.fovy) / 2))
        ax.view_init(elev=-view.elevation, azim=view.azimuth + 180.0)
        self.canvas.draw()
        rgba = np.asarray(self.canvas.buffer_rgba())
        out = np.ascontiguousarray(rgba[:, :, :3])
        w, h = self.size
        if out.shape[:2] != (h, w):  # rounding of the figure size: pad or crop to the size asked
            fixed = np.zeros((h, w, 3), np.uint8)
            fixed[:] = out[:1, :1]
            hh, ww = min(h, out.shape[0]), min(w, out.shape[1])
            fixed[:hh, :ww] = out[:hh, :ww]
            out = fixed
        return out

    def close(self) -> None:
        self.fig.clear()


def open_painter(kind: str, model: Model, planes: Sequence, view: View, size: tuple[int, int], patches,
                 note: Callable[[str], None] = _note):
    """The painter ``kind`` asks for (:data:`RENDERERS`); ``auto`` falls back from MuJoCo to
    matplotlib with one line through ``note``. A forced ``mujoco`` that fails is a RunError."""
    if kind not in RENDERERS:
        raise InputError(f"--renderer {kind}: expected one of {', '.join(RENDERERS)}")
    if kind != "matplotlib":
        try:
            return MujocoPainter(model, planes, view, size, patches)
        except RunError as exc:
            if kind == "mujoco":
                raise RunError(f"MuJoCo's offscreen renderer: {exc}") from None
            note(f"MuJoCo's offscreen renderer is not available ({exc}); drawing with matplotlib instead")
    return MatplotlibPainter(model, planes, view, size, patches)


# --------------------------------------------------------------------------- text and files


def _font(height: int):
    from PIL import ImageFont

    size = max(9, int(round(height / 26)))
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: the fixed bitmap font
        return ImageFont.load_default()


def stamp(frame: np.ndarray, text: str, font=None) -> np.ndarray:
    """``frame`` (H, W, 3 uint8) with ``text`` burnt in at the top left (white on a dark outline)."""
    from PIL import Image, ImageDraw

    image = Image.fromarray(frame)
    draw = ImageDraw.Draw(image)
    h = frame.shape[0]
    font = font or _font(h)
    margin = max(3, h // 60)
    try:
        draw.text((margin, margin), text, fill=(255, 255, 255), font=font, stroke_width=max(1, h // 240),
                  stroke_fill=(20, 20, 30))
    except TypeError:  # a bitmap font without strokes
        draw.text((margin, margin), text, fill=(0, 0, 0), font=font)
    return np.asarray(image)


def caption(t: float, f: np.ndarray | None) -> str:
    text = f"t = {t:.3f} s"
    if f is not None:
        text += f"   |f| = {float(np.linalg.norm(f)):.1f} N"
    return text


def _temporary(out: Path) -> Path:
    out.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{out.name}.", suffix=out.suffix.lower(), dir=out.parent)
    os.close(fd)
    return Path(name)


def write_frames(out: Path, frames: Iterator[np.ndarray], fps: float) -> None:
    """Write the frames to ``out`` (.png: the first; .gif: Pillow; .mp4: imageio's FFmpeg, H.264)
    atomically: a temporary file beside ``out``, renamed into place when complete, with the user's
    umask; on any failure nothing is left."""
    out = Path(out)
    ext = output_format(out)
    tmp = None
    try:
        tmp = _temporary(out)
        if ext == ".png":
            from PIL import Image

            Image.fromarray(next(frames)).save(tmp, format="PNG", optimize=True)
        elif ext == ".gif":
            _write_gif(tmp, frames, fps)
        else:
            _write_mp4(tmp, frames, fps)
        os.chmod(tmp, user_file_mode())
        os.replace(tmp, out)
        tmp = None
    except OSError as exc:
        raise OutputError(f"{out}: cannot write: {exc.strerror or exc}") from None
    finally:
        if tmp is not None and tmp.exists():
            tmp.unlink()


def _write_gif(path: Path, frames: Iterator[np.ndarray], fps: float) -> None:
    from PIL import Image

    def paletted(frame: np.ndarray):
        return Image.fromarray(frame).quantize(colors=255, method=Image.Quantize.FASTOCTREE,
                                               dither=Image.Dither.NONE)

    first = paletted(next(frames))
    first.save(path, format="GIF", save_all=True, append_images=(paletted(f) for f in frames),
               duration=max(20, int(round(1000.0 / fps))), loop=0, disposal=1, optimize=False)


def _write_mp4(path: Path, frames: Iterator[np.ndarray], fps: float) -> None:
    try:
        import imageio.v2 as imageio
    except ImportError as exc:
        raise RunError(f"writing .mp4 needs imageio and imageio-ffmpeg ({exc}): pip install imageio "
                       "imageio-ffmpeg") from None
    try:
        writer = imageio.get_writer(path, format="FFMPEG", mode="I", fps=fps, codec="libx264", quality=7,
                                    pixelformat="yuv420p", macro_block_size=1, ffmpeg_log_level="error",
                                    output_params=["-movflags", "+faststart"])
    except (ImportError, RuntimeError, ValueError) as exc:
        raise RunError(f"writing .mp4: no FFmpeg ({exc}): pip install imageio-ffmpeg") from None
    with writer:
        for frame in frames:
            writer.append_data(frame)


# --------------------------------------------------------------------------- the job


@dataclass(frozen=True)
class RenderResult:
    """What :func:`render_result` wrote: ``path``, ``frames``, ``size`` (W, H), ``fps``,
    ``renderer`` ("MuJoCo (EGL)" or "matplotlib (Agg)"), ``setup_seconds`` (the scene and the GL
    context), ``seconds_per_frame`` (drawing and encoding, the first frame's shader compilation
    included), ``bytes`` of the file, ``planes`` drawn and where they came from, ``time`` of a
    .png's frame."""

    path: Path
    frames: int
    size: tuple[int, int]
    fps: float
    renderer: str
    setup_seconds: float
    seconds_per_frame: float
    bytes: int
    planes: int
    planes_from: str
    time: float | None = None

    def summary(self) -> str:
        what = (f"1 frame at t = {self.time:.6g} s" if self.path.suffix.lower() == ".png"
                else f"{self.frames} frames at {self.fps:g} fps")
        planes = "" if not self.planes else \
            f", {self.planes} plane{'s' if self.planes > 1 else ''} from {self.planes_from}"
        return (f"{self.path}: {what}, {self.size[0]}x{self.size[1]}, drawn by {self.renderer}{planes}; "
                f"setup {self.setup_seconds:.2f} s, {self.seconds_per_frame * 1e3:.0f} ms per frame, "
                f"{self.bytes / 1e6:.2f} MB")


def render_result(model: Model, result_csv: str | Path, out: str | Path, *, fps: float = DEFAULT_FPS,
                  size: str | Sequence[int] = DEFAULT_SIZE, camera: str | tuple[float, float] = "free",
                  time_s: float | None = None, renderer: str | None = None, scenario: str | None = None,
                  planes: Sequence | None = None, progress: bool = True,
                  note: Callable[[str], None] = _note) -> RenderResult:
    """Render ``result_csv`` (a ``simulate`` or ``cldk`` result of ``model``) to ``out`` (.png,
    .gif or .mp4; module docstring). ``time_s``: the time of a .png's frame (default: the last
    row's). ``renderer``: ``auto`` (default, or ``$TRICEPT_RENDERER``), ``mujoco`` or
    ``matplotlib``. ``planes`` (objects with ``.point``, ``.normal``) override ``scenario`` and
    the sidecar. Every argument is checked before anything is drawn; InputError names it."""
    out, result_csv = Path(out), Path(result_csv)
    ext = output_format(out)
    check_output_path(out)
    fps = check_fps(fps)
    w, h = parse_size(size)
    if ext == ".mp4" and (w % 2 or h % 2):
        raise InputError(f"--size {w}x{h}: an .mp4 (H.264, 4:2:0) needs an even width and height")
    parse_camera(camera)
    kind = default_renderer() if renderer is None else renderer
    if kind not in RENDERERS:
        raise InputError(f"--renderer {kind}: expected one of {', '.join(RENDERERS)}")
    motion = load_motion(result_csv)
    if ext == ".png":
        t_png = float(motion.t[-1]) if time_s is None else float(time_s)
        if not (math.isfinite(t_png) and motion.t[0] - 1e-12 <= t_png <= motion.t[-1] + 1e-12):
            raise InputError(f"--time {time_s}: outside the result's time span [{motion.t[0]:.6g}, "
                             f"{motion.t[-1]:.6g}] s")
        times = np.array([t_png])
    else:
        if time_s is not None:
            raise InputError(f"--time {time_s}: picks the frame of a .png; a {ext} shows the whole result")
        times = frame_times(motion.t, fps)
    if planes is None:
        planes, planes_from = result_planes(result_csv, model, scenario, note)
    else:
        planes, planes_from = list(planes), "the caller"
    xs, fs = sample(motion, times)
    view = frame_view(model, xs, camera, (w, h))
    patches = plane_patches(planes, model, xs, view.radius)
    per_newton = force_scale(motion, view.radius)

    began = time.perf_counter()
    painter = open_painter(kind, model, planes, view, (w, h), patches, note)
    font = _font(h)
    setup = time.perf_counter() - began

    def frames() -> Iterator[np.ndarray]:
        from tqdm import tqdm

        bar = tqdm(total=len(times), desc="[tricept] render", unit=" frames", file=sys.stderr,
                   disable=not progress or len(times) < 2, leave=False, mininterval=0.5)
        try:
            for k, t in enumerate(times):
                f = None if fs is None else fs[k]
                tool = pose.tool_pose(model.geometry, xs[k])[0]
                frame = painter.draw(xs[k], _arrow(f, tool, per_newton, view.radius))
                yield stamp(frame, caption(float(t), f), font)
                bar.update(1)
        finally:
            bar.close()

    try:
        write_frames(out, frames(), fps)
    finally:
        painter.close()
    elapsed = time.perf_counter() - began - setup
    label = f"{painter.name} ({painter.backend})"
    return RenderResult(out, len(times), (w, h), fps, label, setup, elapsed / len(times), out.stat().st_size,
                        len(planes), planes_from, float(times[0]) if ext == ".png" else None)


def render_frames(model: Model, xs: Iterable, *, size: str | Sequence[int] = (320, 240),
                  camera: str | tuple[float, float] = "free", forces: Iterable | None = None,
                  planes: Sequence = (), renderer: str = "auto", times: Iterable | None = None,
                  note: Callable[[str], None] = _note) -> tuple[list[np.ndarray], str]:
    """The frames (RGB arrays) of configurations ``xs`` (rows) in memory, with ``forces`` (rows
    of f, N) drawn as arrows and ``times`` as text where given; and the renderer's name. For
    notebooks and tests; :func:`render_result` writes files."""
    xs = np.atleast_2d(np.asarray(xs, dtype=float))
    times = None if times is None else [float(t) for t in times]
    w, h = parse_size(size)
    fs = None if forces is None else np.atleast_2d(np.asarray(forces, dtype=float))
    view = frame_view(model, xs, camera, (w, h))
    patches = plane_patches(planes, model, xs, view.radius)
    per_newton = 0.0 if fs is None else force_scale(Motion(np.arange(len(fs)), xs, fs), view.radius)
    painter = open_painter(renderer, model, planes, view, (w, h), patches, note)
    font = _font(h)
    out = []
    try:
        for k, x in enumerate(xs):
            f = None if fs is None else fs[k]
            frame = painter.draw(x, _arrow(f, pose.tool_pose(model.geometry, x)[0], per_newton, view.radius))
            if times is not None:
                frame = stamp(frame, caption(times[k], f), font)
            out.append(frame)
    finally:
        painter.close()
    return out, f"{painter.name} ({painter.backend})"
