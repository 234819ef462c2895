"""Structural facts of a model's dynamics: which coordinates each term depends on.

Symbolic dependency is not enough (CasADi does not apply sin^2 + cos^2 = 1, so a constant
like B_rr, the total moving mass, would look configuration dependent); a term is taken to
depend on a coordinate where its partial derivative is nonzero at random configurations.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from tricept.derive import dynamics as dyn
from tricept.derive import rnea
from tricept.model import Model
from tricept.model.sampling import random_configurations

COORDINATES = ("alpha", "beta", "r", "q4", "q5", "q6")
_SAMPLES = 20
_RELATIVE_ZERO = 1e-11


def _dependencies(expr: ca.SX, x: ca.SX, model: Model) -> list[tuple[str, ...]]:
    flat = ca.reshape(expr, -1, 1)
    f = ca.Function("deps", [x], [flat, ca.jacobian(flat, x)])
    xs = random_configurations(model, _SAMPLES, np.random.default_rng(0))
    values = np.array([np.array(f(xv)[0]).ravel() for xv in xs])
    jacs = np.array([np.array(f(xv)[1]) for xv in xs])
    scale = max(1.0, float(np.max(np.abs(values))))
    nonzero = np.max(np.abs(jacs), axis=0) > _RELATIVE_ZERO * scale
    return [tuple(n for k, n in enumerate(COORDINATES) if nonzero[i, k]) for i in range(flat.shape[0])]


def mass_matrix_dependencies(model: Model) -> list[list[tuple[str, ...]]]:
    """For each entry B_ij, the coordinates it depends on (empty: a constant)."""
    x = ca.SX.sym("x", 6)
    deps = _dependencies(rnea.mass_matrix_rnea(model, x), x, model)
    return [[deps[j * 6 + i] for j in range(6)] for i in range(6)]  # column-major storage


def gravity_dependencies(model: Model) -> list[tuple[str, ...]]:
    x = ca.SX.sym("x", 6)
    return _dependencies(dyn.gravity_vector(model, x), x, model)
