"""ctypes binding of the C harness (harness/include/th.h) and its build cache.

Python only orchestrates: every number of CLDK, control and simulation is computed in C. The
struct mirrors below are checked against the library's own ``th_abi_sizes`` on load.
"""

from __future__ import annotations

import ctypes as C
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from tricept.errors import RunError
from tricept.model import Model
from tricept.native.build import ensure_built, ensure_built_for_model

if TYPE_CHECKING:  # imported where used: a warm command from a model never loads CasADi or derives
    from tricept.codegen.generate import GeneratedCode

D3, D4, D6 = C.c_double * 3, C.c_double * 4, C.c_double * 6

TH_OK, TH_E_NONFINITE, TH_E_RANGE, TH_E_SINGULAR, TH_E_PARAM = 0, 2, 3, 4, 5
TH_E_DIVERGED, TH_E_AMBIGUOUS, TH_E_UNREACHABLE, TH_E_SENSOR = 8, 10, 11, 12
STATUS_NAMES = ("TH_OK", "TH_E_NULL", "TH_E_NONFINITE", "TH_E_RANGE", "TH_E_SINGULAR", "TH_E_PARAM",
                "TH_E_NOT_UNIT", "TH_E_GENERATED", "TH_E_DIVERGED", "TH_E_CAPACITY",
                "TH_E_AMBIGUOUS", "TH_E_UNREACHABLE", "TH_E_SENSOR")
TH_CLDK_INVERSE, TH_CLDK_TRANSPOSE = 0, 1
TH_INTEGRATOR_EULER, TH_INTEGRATOR_HEUN = 0, 1
TH_SINGULAR_REFUSE, TH_SINGULAR_DAMPED = 0, 1
# th_orientation_form, by the scenario's [impedance] orientation
ORIENTATION_FORMS = {"quaternion": 0, "euler_zyz": 1, "euler_zyx": 2}
SIM_STAGES = ("reading the sensors", "the CLDK", "the desired path", "the controller", "the plant",
              "the measurement supervisor")
STAGE_SENSORS, STAGE_CLDK, STAGE_PATH, STAGE_CONTROLLER, STAGE_PLANT, STAGE_MONITOR = range(len(SIM_STAGES))
TH_MAX_PLANES = TH_MAX_DISTURBANCES = TH_MAX_FAULTS = 8
# th_monitor_channel: the supervisor's channels, in the order of its arrays
MONITOR_CHANNELS = ("q1", "q2", "q3", "q4", "q5", "q6", "fx", "fy", "fz", "mux", "muy", "muz")
FAULT_KINDS = {"dropout": 0, "stuck": 1, "nonfinite": 2, "spike": 3}  # th_fault_kind
MONITOR_MODES = ("normal", "hold", "degrade", "stop")  # th_monitor_mode
NCH = len(MONITOR_CHANNELS)
TH_MAX_BASE_PARAMS = 76
ELASTIC_SATURATION_WARN = 0.9  # TH_ELASTIC_SATURATION_WARN (th_ctrl.h)


class CldkOptions(C.Structure):
    _fields_ = [("variant", C.c_int), ("integrator", C.c_int), ("gain", C.c_double), ("dt", C.c_double),
                ("min_rcond", C.c_double), ("check_limits", C.c_int), ("gain_auto", C.c_int),
                ("gain_margin", C.c_double), ("gain_refresh", C.c_double), ("min_separation", C.c_double)]


class CldkState(C.Structure):
    _fields_ = [("opt", CldkOptions), ("x_p", D3), ("error", D3), ("steps", C.c_long), ("gain", C.c_double),
                ("gain_x_p", D3)]


TH_DK_MAX_SOLUTIONS = 28


class DkInfo(C.Structure):
    _fields_ = [("n_roots", C.c_int), ("n_candidates", C.c_int), ("pair", C.c_int), ("iterations", C.c_int),
                ("tail", C.c_double), ("max_residual", C.c_double)]


class FrameMotion(C.Structure):
    _fields_ = [("p", D3), ("v", D3), ("a", D3), ("quat", D4), ("w", D3), ("wdot", D3)]


class CtrlParams(C.Structure):
    _fields_ = [(n, D3) for n in ("kp_position", "kd_position", "kp_orientation", "kd_orientation", "mass",
                                  "damping", "stiffness", "rot_mass", "rot_damping", "rot_stiffness")] + [
        ("dt", C.c_double), ("min_rcond", C.c_double), ("singular_policy", C.c_int), ("damping_factor", C.c_double),
        ("dynamics_model", C.c_int), ("use_base_params", C.c_int), ("base_params", C.c_double * TH_MAX_BASE_PARAMS),
        ("orientation", C.c_int), ("separate_passes", C.c_int)]


class CtrlState(C.Structure):
    _fields_ = [("par", CtrlParams), ("dp", D3), ("dv", D3), ("q_dc", D4), ("dw", D3), ("phi", D3), ("phidot", D3), ("c", FrameMotion),
                ("steps", C.c_long)]


class CtrlDiag(C.Structure):
    _fields_ = [("gamma", D6), ("y", D6), ("p_e", D3), ("quat_e", D4), ("pos_error", D3), ("ori_error", D3),
                ("rcond_je", C.c_double), ("damped", C.c_int), ("elastic_moment", D3), ("rate_map_rcond", C.c_double),
                ("elastic_saturation", C.c_double)]


class Plane(C.Structure):
    _fields_ = [("point", D3), ("normal", D3), ("stiffness", C.c_double), ("damping", C.c_double)]


class Disturbance(C.Structure):
    _fields_ = [("t_start", C.c_double), ("t_end", C.c_double), ("wrench", D6)]


class Environment(C.Structure):
    _fields_ = [("n_planes", C.c_int), ("planes", Plane * TH_MAX_PLANES), ("n_disturbances", C.c_int),
                ("disturbances", Disturbance * TH_MAX_DISTURBANCES)]


class MonitorOptions(C.Structure):
    _fields_ = [("dt", C.c_double), ("noise", C.c_double * NCH), ("rate", C.c_double * NCH),
                ("hold_cycles", C.c_int), ("wrench_stop", C.c_int)]


class MonitorState(C.Structure):
    _fields_ = [("opt", MonitorOptions), ("last", C.c_double * NCH), ("raw", C.c_double * NCH),
                ("raw_valid", C.c_int * NCH), ("count", C.c_int * NCH), ("cycles", C.c_long)]


class MonitorDiag(C.Structure):
    _fields_ = [("degraded", C.c_uint), ("zeroed", C.c_uint), ("reason", C.c_int * NCH), ("count", C.c_int * NCH),
                ("mode", C.c_int), ("channel", C.c_int)]


class SimFault(C.Structure):
    _fields_ = [("channel", C.c_int), ("kind", C.c_int), ("t_start", C.c_double), ("t_end", C.c_double),
                ("value", C.c_double)]


class FaultState(C.Structure):
    _fields_ = [("delivered", C.c_double * NCH), ("frozen", C.c_double * TH_MAX_FAULTS),
                ("captured", C.c_int * TH_MAX_FAULTS), ("started", C.c_int)]


class SimSupervision(C.Structure):
    _fields_ = [("monitor", MonitorState), ("faults", FaultState)]


class SimConfig(C.Structure):
    _fields_ = [("duration", C.c_double), ("dt", C.c_double), ("substeps", C.c_int), ("output_every", C.c_int),
                ("x0", D6), ("target_p", D3), ("target_quat", D4), ("move_time", C.c_double),
                ("osc_position", D3), ("osc_rotation", D3), ("osc_frequency", C.c_double), ("ctrl", CtrlParams),
                ("cldk", CldkOptions), ("env", Environment), ("plant_model", C.c_int), ("payload_error", C.c_double),
                ("noise_leg_length", C.c_double), ("noise_force", C.c_double), ("noise_moment", C.c_double),
                ("noise_seed", C.c_ulong), ("delay_cycles", C.c_int), ("n_faults", C.c_int),
                ("faults", SimFault * TH_MAX_FAULTS), ("monitor_custom", C.c_int), ("monitor", MonitorOptions)]


class SimStats(C.Structure):
    _fields_ = [("cycles", C.c_long), ("max_quat_norm_error", C.c_double), ("reference_sign_flips", C.c_long),
                ("cldk_error_early", C.c_double), ("cldk_error_late", C.c_double),
                ("max_abs_tau_legs", C.c_double), ("max_abs_tau_wrist", C.c_double), ("damped_cycles", C.c_long),
                ("max_elastic_saturation", C.c_double), ("t_elastic_saturation", C.c_double), ("t_last", C.c_double), ("x_last", D6), ("x_hat_last", D6), ("stage_last", C.c_int),
                ("degraded_cycles", C.c_long), ("degraded_channels", C.c_uint), ("sensor_channel", C.c_int)]


_MIRRORS = (CldkOptions, CldkState, FrameMotion, CtrlParams, CtrlState, Environment, SimConfig, CtrlDiag, SimStats,
            DkInfo, MonitorOptions, MonitorState, MonitorDiag, SimFault, FaultState, SimSupervision)
_P = C.POINTER


class HarnessError(RunError):
    """A harness call returned an error status; ``status`` is the th_status code."""

    def __init__(self, status: int, message: str):
        super().__init__(message)
        self.status = status


class AbiError(RunError):
    """The built library's structs do not match the binding's mirrors (a stale or foreign build)."""


def status_name(status: int) -> str:
    return STATUS_NAMES[status] if 0 <= status < len(STATUS_NAMES) else f"status {status}"


@dataclass
class Harness:
    lib: C.CDLL
    model: Model
    functions: Mapping  # suffix -> a casadi.Function of the generated C the library was built from

    def message(self, status: int) -> str:
        text = C.c_char_p()
        self.lib.th_status_message(status, C.byref(text))
        return text.value.decode()

    def describe(self, status: int) -> str:
        """``message (TH_E_NAME, status N)``."""
        return f"{self.message(status)} ({status_name(status)}, status {status})"

    def check(self, status: int, what: str) -> None:
        if status != TH_OK:
            raise HarnessError(status, f"{what}: {self.describe(status)}")

    def sim_columns(self) -> list[str]:
        names = []
        text = C.c_char_p()
        while self.lib.th_sim_column_name(len(names), C.byref(text)) == TH_OK:
            names.append(text.value.decode())
        return names


def _declare(lib: C.CDLL) -> None:
    sigs = {
        "th_status_message": [C.c_int, _P(C.c_char_p)],
        "th_abi_sizes": [_P(C.c_long)],
        "th_cldk_default_options": [C.c_int, C.c_double, _P(CldkOptions)],
        "th_cldk_transpose_gain": [_P(C.c_double), C.c_double, _P(C.c_double)],
        "th_cldk_transpose_bound": [_P(C.c_double), C.c_double, _P(C.c_double)],
        "th_cldk_init": [_P(CldkState), _P(CldkOptions), _P(C.c_double)],
        "th_cldk_init_from_legs": [_P(CldkState), _P(CldkOptions), _P(C.c_double), _P(C.c_double), _P(C.c_int)],
        "th_dk_solve": [_P(C.c_double), _P(C.c_double), _P(C.c_int), C.c_int, _P(C.c_int), _P(DkInfo)],
        "th_dk_leg_lengths": [_P(C.c_double), _P(C.c_double)],
        "th_cldk_step": [_P(CldkState), _P(C.c_double), _P(C.c_double), _P(C.c_double), _P(C.c_double)],
        "th_readings_to_joints": [_P(C.c_double), _P(C.c_double)],
        "th_path_eval": [_P(C.c_double), _P(C.c_double), _P(C.c_double), _P(C.c_double), C.c_double, C.c_double,
                         _P(FrameMotion)],
        "th_ctrl_init": [_P(CtrlState), _P(CtrlParams), _P(FrameMotion)],
        "th_ctrl_set_base_params": [_P(CtrlState), _P(C.c_double), C.c_int],
        "th_n_base_params": [_P(C.c_int)],
        "th_model_base_params": [_P(C.c_double)],
        "th_payload_base_params": [C.c_double, _P(C.c_double), _P(C.c_double), _P(C.c_double)],
        "th_ctrl_task_length": [_P(C.c_double)],
        "th_ctrl_step": [_P(CtrlState), _P(C.c_double), _P(C.c_double), _P(C.c_double), _P(FrameMotion),
                         _P(C.c_double), _P(CtrlDiag)],
        "th_sim_column_name": [C.c_int, _P(C.c_char_p)],
        "th_sim_rows": [_P(SimConfig), _P(C.c_long)],
        "th_sim_run": [_P(SimConfig), _P(C.c_double), C.c_long, _P(C.c_long), _P(SimStats)],
        "th_monitor_default_options": [C.c_double, _P(MonitorOptions)],
        "th_monitor_init": [_P(MonitorState), _P(MonitorOptions), _P(C.c_double)],
        "th_monitor_predict": [_P(MonitorState), _P(CldkState), _P(C.c_double), _P(C.c_double)],
        "th_monitor_check": [_P(MonitorState), _P(C.c_double), _P(C.c_int), _P(C.c_double), _P(C.c_double),
                             _P(MonitorDiag)],
        "th_sim_supervisor_options": [_P(SimConfig), _P(MonitorOptions)],
        "th_sim_supervise": [_P(SimConfig), _P(SimSupervision), _P(CldkState), C.c_long, C.c_double, _P(C.c_double),
                             _P(C.c_double), _P(C.c_double), _P(SimStats), _P(C.c_double)],
        "th_sim_faults_init": [_P(FaultState)],
        "th_sim_faults_apply": [_P(FaultState), C.c_int, _P(SimFault), C.c_double, _P(C.c_double), _P(C.c_int),
                                _P(C.c_uint)],
    }
    for name, args in sigs.items():
        fn = getattr(lib, name)
        fn.argtypes = args
        fn.restype = C.c_int


class ExternalFunctions(Mapping):
    """The generated functions of a built harness library, by suffix (``"jac_e"``, ...), each a
    ``casadi.external`` of the library's own compiled code: nothing is derived, and CasADi is
    imported only when a function is first used. The suffixes are those of the build's
    generated tree (one ``N_suffix.c`` per function)."""

    def __init__(self, lib_path: Path, model_name: str, tree: Path):
        self._lib, self._prefix = str(lib_path), model_name + "_"
        self._suffixes = tuple(sorted(p.stem[len(self._prefix):] for p in Path(tree).glob(f"{self._prefix}*.c")))
        self._loaded: dict = {}

    def __getitem__(self, suffix: str):
        if suffix not in self._suffixes:
            raise KeyError(suffix)
        if suffix not in self._loaded:
            import casadi as ca

            self._loaded[suffix] = ca.external(self._prefix + suffix, self._lib)
        return self._loaded[suffix]

    def __iter__(self):
        return iter(self._suffixes)

    def __len__(self) -> int:
        return len(self._suffixes)


def load_harness(source: Model | GeneratedCode, progress=lambda message: None) -> Harness:
    """The harness library built against a model's generated code (see build.ensure_built).
    From a Model the build is looked up without deriving (build.ensure_built_for_model: the
    model is derived only on a cache miss) and ``functions`` are the library's own compiled
    functions (:class:`ExternalFunctions`); from a GeneratedCode they are its CasADi Functions."""
    if isinstance(source, Model):
        build = ensure_built_for_model(source, progress)
        lib_path = build / "libtricept_harness.so"
        return _open(lib_path, source, ExternalFunctions(lib_path, source.name, build.parent.parent / "generated_c"))
    return _open(ensure_built(source, progress) / "libtricept_harness.so", source.model, source.functions)


def _open(lib_path: Path, model: Model, functions: Mapping) -> Harness:
    try:
        lib = C.CDLL(str(lib_path))
    except OSError as exc:
        raise AbiError(f"{lib_path}: cannot load the harness library: {exc}") from None
    _declare(lib)
    sizes = (C.c_long * len(_MIRRORS))()
    lib.th_abi_sizes(sizes)
    for mirror, size in zip(_MIRRORS, sizes):
        if C.sizeof(mirror) != size:
            raise AbiError(f"{lib_path}: {mirror.__name__} is {size} bytes in C, {C.sizeof(mirror)} in the binding "
                           "(a stale build: remove the cache folder and run again)")
    return Harness(lib, model, functions)


def as_ptr(a: np.ndarray):
    """A pointer to a contiguous float64 array's data (the array must outlive the call)."""
    assert a.dtype == np.float64 and a.flags["C_CONTIGUOUS"]
    return a.ctypes.data_as(_P(C.c_double))
