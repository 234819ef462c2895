"""The batched C evaluation behind ``tricept workspace`` (:mod:`tricept.analysis.workspace`): the
binding of ``th_workspace_eval`` and ``th_workspace_jacobians`` (harness/include/th_workspace.h),
the names of their columns and the meaning of their flags (the workspace module's notes). Its
own module so that the workspace's run and its plots both read the columns without importing
each other.
"""

from __future__ import annotations

import ctypes as C

import numpy as np

from tricept.errors import RunError

COLUMNS = ("flags", "q1", "q2", "q3", "margin", "det_jp_inv", "rcond_jp", "det_je", "rcond_je", "w_e", "w_v",
           "pex", "pey", "pez", "owx", "owy", "owz")
COL = {name: i for i, name in enumerate(COLUMNS)}
RADIAL_OUT, LEG_OUT, WRIST_OUT, UNDEFINED, PASSIVE_OUT = 1, 2, 4, 8, 16
OUTSIDE = RADIAL_OUT | LEG_OUT | WRIST_OUT | PASSIVE_OUT
# The limits that depend on x_p alone (legs, r, passive joints): no wrist angle brings them back.
XP_OUTSIDE = RADIAL_OUT | LEG_OUT | PASSIVE_OUT
X_COLUMNS = ("alpha", "beta", "r", "q4", "q5", "q6")

_P = C.POINTER(C.c_double)


class Evaluator:
    """``th_workspace_eval`` and ``th_workspace_jacobians`` of a harness library, on numpy arrays.

    The signatures are declared here (not in harness_lib) and the column names are checked
    against the library's own on construction."""

    def __init__(self, harness):
        self.harness = harness
        lib = harness.lib
        lib.th_workspace_eval.argtypes = [C.c_long, _P, _P]
        lib.th_workspace_jacobians.argtypes = [C.c_long, _P, _P, _P]
        lib.th_workspace_columns.argtypes = [C.POINTER(C.c_int)]
        lib.th_workspace_column_name.argtypes = [C.c_int, C.POINTER(C.c_char_p)]
        for fn in (lib.th_workspace_eval, lib.th_workspace_jacobians, lib.th_workspace_columns,
                   lib.th_workspace_column_name):
            fn.restype = C.c_int
        k = C.c_int()
        harness.check(lib.th_workspace_columns(C.byref(k)), "th_workspace_columns")
        names = []
        for i in range(k.value):
            text = C.c_char_p()
            harness.check(lib.th_workspace_column_name(i, C.byref(text)), "th_workspace_column_name")
            names.append(text.value.decode())
        if tuple(names) != COLUMNS:
            raise RunError(f"th_workspace_eval's columns {names} are not the binding's {list(COLUMNS)} (a stale "
                           "harness build: remove the cache folder and run again)")
        self.lib = lib

    def eval(self, x: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """The (n, 17) rows of ``COLUMNS`` for poses ``x`` (n, 6); one C call."""
        x = np.ascontiguousarray(x, dtype=np.float64).reshape(-1, 6)
        if out is None:
            out = np.empty((len(x), len(COLUMNS)))
        self.harness.check(self.lib.th_workspace_eval(len(x), x.ctypes.data_as(_P), out.ctypes.data_as(_P)),
                           f"th_workspace_eval of {len(x)} poses")
        return out

    def jacobians(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(J_p^-1 (n, 3, 3), J_e (n, 6, 6)) of poses ``x`` (n, 6)."""
        x = np.ascontiguousarray(x, dtype=np.float64).reshape(-1, 6)
        jp, je = np.empty((len(x), 9)), np.empty((len(x), 36))
        self.harness.check(self.lib.th_workspace_jacobians(len(x), x.ctypes.data_as(_P), jp.ctypes.data_as(_P),
                                                           je.ctypes.data_as(_P)), "th_workspace_jacobians")
        # column-major in C: element (i, j) at i + n j, i.e. the transpose of a row-major reshape
        return jp.reshape(-1, 3, 3).transpose(0, 2, 1), je.reshape(-1, 6, 6).transpose(0, 2, 1)


def within(out: np.ndarray) -> np.ndarray:
    """Boolean mask of the rows within every limit."""
    return (out[:, COL["flags"]].astype(np.int64) & OUTSIDE) == 0
