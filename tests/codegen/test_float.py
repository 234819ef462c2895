"""Single precision: every generated function compiled with -Dcasadi_real=float, through its
typed entry point, against the double build, on 300 random states per function and model.

Both builds get the same inputs, rounded to float. The error of an output is normwise: max_i |f_i - d_i| / max(1, max_i |d_i|), i.e. relative to
the output's largest entry, and absolute for outputs below one unit (angles in rad, lengths in
m: their rounding is absolute). States keep 2 cm / 0.02 rad inside the limits and |sin q5| >=
0.1, where J_p, J_e and the wrist are well conditioned; closer to a singular set the float
error grows like 1 / rcond, which the harness's TH_DEFAULT_MIN_RCOND bounds (docs/harness.md).
The worst errors are printed for docs/performance.md ("Single precision").
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from tests.conftest import compile_shared
from tricept.codegen.table import function_specs
from tricept.derive.regressor import base_parameters
from tricept.model.sampling import function_inputs, inputs_of, random_configurations

N_STATES = 300
BAR = 1e-4
# The CLDK rates carry K (q_pd - k(x_p)): k(x_p) evaluated in float is only good to about one
# ulp of a leg length (FLT_EPSILON q), and the gain multiplies that before J_p maps it, so their
# float error is bounded by K FLT_EPSILON max(q) ||J_p|| whatever the arithmetic (1e-4 to 2e-4 at
# the default K = 0.5 / dt = 500 1/s); they are held to that bound instead of BAR.
GAIN_LIMITED = ("cldk_inverse_rate", "cldk_transpose_rate")
FLT_EPSILON = float(np.finfo(np.float32).eps)


def _at(model, x: np.ndarray, rng, functions) -> dict:
    """Every input at configuration x (tricept.model.sampling, the one sampler), and ||J_p||_1 there."""
    return {**function_inputs(x, functions["fk"], functions["ik"], rng, base_parameters(model).values),
            "jac_p_norm": np.linalg.norm(np.array(functions["jac_p"](x[:3])), 1)}


@pytest.fixture(scope="module")
def libraries(compiled, tmp_path_factory):
    out = tmp_path_factory.mktemp(f"float-{compiled.model.name}")
    sources = sorted(compiled.tree.glob("*.c"))
    strict = ["-Wdouble-promotion", "-Wfloat-conversion"]
    single = compile_shared(sources, out / "libsingle.so", ["-Dcasadi_real=float", *strict])
    double = compile_shared(sources, out / "libdouble.so", strict)
    return ctypes.CDLL(str(double)), ctypes.CDLL(str(single))


def _call(lib, name: str, spec, inputs: list[np.ndarray], dtype) -> list[np.ndarray]:
    fn = getattr(lib, name)
    args = [np.ascontiguousarray(v, dtype=dtype) for v in inputs]
    outs = [np.zeros(p.rows * p.cols, dtype=dtype) for p in spec.outputs]
    status = fn(*[a.ctypes.data_as(ctypes.c_void_p) for a in args + outs])
    assert status == 0, f"{name} returned {status}"
    return outs


def test_every_function_in_float_is_within_1e_4_of_double(compiled, libraries, capsys):
    double, single = libraries
    rng = np.random.default_rng(2026)
    xs = random_configurations(compiled.model, N_STATES, rng, min_abs_sin_q5=0.1, margin=0.02)
    states = [_at(compiled.model, x, rng, compiled.functions) for x in xs]
    worst = {}
    for spec in function_specs(model=compiled.model):
        name = f"{compiled.model.name}_{spec.suffix}_eval"
        errors = []
        for at in states:
            # Both builds get the same numbers (the float ones): what is measured is the
            # computation's rounding, not that of writing the inputs in float.
            inputs = [v.astype(np.float32) for v in inputs_of(spec, at)]
            d = _call(double, name, spec, inputs, np.float64)
            f = _call(single, name, spec, inputs, np.float32)
            bound = BAR
            if spec.suffix in GAIN_LIMITED:
                bound = max(BAR, 2 * 500.0 * FLT_EPSILON * np.max(inputs[1]) * at["jac_p_norm"])
            for port, dv, fv in zip(spec.outputs, d, f):
                assert np.all(np.isfinite(fv)), f"{name}.{port.name}: non-finite in float at x = {at['x']}"
                errors.append((np.max(np.abs(fv - dv)) / max(1.0, np.max(np.abs(dv))), bound))
        worst[spec.suffix] = max(errors, key=lambda e: e[0] / e[1])
    with capsys.disabled():
        print(f"\n[float vs double, {compiled.model.name}, worst of {N_STATES} states]")
        for k, (err, bound) in sorted(worst.items(), key=lambda kv: -kv[1][0]):
            print(f"  {k:<24} {err:.2e}  (bound {bound:.1e})")
    over = {k: v for k, v in worst.items() if v[0] > v[1]}
    assert not over, f"float errors above their bounds (error, bound): {over}"
