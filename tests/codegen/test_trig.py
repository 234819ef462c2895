"""The trigonometry pass (codegen.trig): what it rewrites and what it leaves alone, the accuracy
of the helper it emits against libm, and on the whole tree of both models that with libm's
trigonometry selected (TRICEPT_LIBM_TRIG) it changes nothing, bit for bit.
"""

from __future__ import annotations

import os
import re
import subprocess
from concurrent.futures import ThreadPoolExecutor

import casadi as ca
import numpy as np
import pytest

from tests.codegen.test_codegen import _inputs
from tests.conftest import STRICT_CFLAGS, compile_shared, render_model, rendered
from tricept.codegen import emit, scalar, trig
from tricept.codegen.table import function_specs
from tricept.codegen.tree import write_tree
from tricept.model.sampling import random_configurations

OPENING = ("static int casadi_f0(const casadi_real** arg, casadi_real** res, casadi_int* iw, casadi_real* w, "
           "int mem) {")


def _file(*statements: str, signature: str = "f:(x[3])->(y[3])") -> str:
    decl = sorted({v for s in statements for v in re.findall(r"\ba\d+\b", s)})
    return "\n".join([f"/* {signature} */", OPENING, "  (void)arg; (void)res; (void)iw; (void)w; (void)mem;",
                      f"  casadi_real {', '.join(decl)};", *[f"  {s}" for s in statements], "  return 0;", "}", ""])


def _statements(code: str) -> list[str]:
    lines = code.split("\n")
    start = lines.index(OPENING) + 1
    return [line.strip() for line in lines[start:lines.index("}", start)]]


def test_trigonometry_of_a_short_input_goes_through_one_helper_call_on_a_copy():
    code = trig.share_trig(_file("a0=arg[0]? arg[0][1] : 0;", "a1=cos(a0);", "a2=(a1*a1);", "a0=sin(a0);",
                                 "a3=arg[0]? arg[0][2] : 0;", "a3=sin(a3);", "a5=arg[0]? arg[0][0] : 0;",
                                 "a5=cos(a5);", "a4=(a0+a3+a5);"))
    body = _statements(code)
    assert body[2:9] == ["casadi_real tricept_x0[4], tricept_s0[4], tricept_c0[4];",
                         "tricept_x0[0]=arg[0]? arg[0][1] : 0;", "tricept_x0[1]=arg[0]? arg[0][2] : 0;",
                         "tricept_x0[2]=arg[0]? arg[0][0] : 0;", "tricept_x0[3]=0;",
                         "casadi_sincos_in(tricept_x0, 4, 7, tricept_s0, tricept_c0);", "a0=arg[0]? arg[0][1] : 0;"]
    assert body[9:17] == ["a1=tricept_c0[0];", "a2=(a1*a1);", "a0=tricept_s0[0];", "a3=arg[0]? arg[0][2] : 0;",
                          "a3=tricept_s0[1];", "a5=arg[0]? arg[0][0] : 0;", "a5=tricept_c0[2];", "a4=(a0+a3+a5);"]
    # The helper is emitted once, before the body's comment line.
    assert code.count(f"static void {trig.HELPER}(") == 1
    assert code.index(f"static void {trig.HELPER}(") < code.index("/* f:(x[3])->(y[3]) */")


def test_fewer_than_three_input_angles_keep_libm_with_each_pair_adjacent():
    """Two angles (the functions of x_p alone) are faster through libm's sincos: no helper, and
    the sin of a0 moves next to its cos so that the compiler merges them."""
    code = trig.share_trig(_file("a0=arg[0]? arg[0][1] : 0;", "a1=cos(a0);", "a2=(a1*a1);", "a0=sin(a0);",
                                 "a3=arg[0]? arg[0][2] : 0;", "a3=sin(a3);", "a4=(a0+a3);"))
    assert trig.HELPER not in code
    assert _statements(code)[2:11] == ["casadi_real a5;", "a0=arg[0]? arg[0][1] : 0;", "a5=sin(a0);", "a1=cos(a0);",
                                       "a2=(a1*a1);", "a0=a5;", "a3=arg[0]? arg[0][2] : 0;", "a3=sin(a3);",
                                       "a4=(a0+a3);"]


def _angles(*entries: int) -> list[str]:
    out = []
    for k, m in enumerate(entries):
        out += [f"a{k}=arg[0]? arg[0][{m}] : 0;", f"a{k}=sin(a{k});"]
    return out


def test_trigonometry_of_a_long_input_is_read_in_place_by_as_few_calls_as_possible():
    # Entries 1, 3 and 4 of x[6] fit in one window of four lanes starting at 1.
    body = _statements(trig.share_trig(_file(*_angles(1, 3, 4), signature="f:(x[6])->(y)")))
    assert body[2:5] == ["casadi_real tricept_s0[4], tricept_c0[4];", "static const casadi_real tricept_zero[4] = {0};",
                         "casadi_sincos_in(arg[0] ? arg[0]+1 : tricept_zero, 4, 13, tricept_s0, tricept_c0);"]
    assert body[5:11] == ["a0=arg[0]? arg[0][1] : 0;", "a0=tricept_s0[0];", "a1=arg[0]? arg[0][3] : 0;",
                          "a1=tricept_s0[2];", "a2=arg[0]? arg[0][4] : 0;", "a2=tricept_s0[3];"]
    # Entries 0, 1, 3, 4, 5 do not fit in four: one call over their span of six.
    body = _statements(trig.share_trig(_file(*_angles(0, 1, 3, 4, 5), signature="f:(x[6],y[6])->(z[6])")))
    assert body[4] == "casadi_sincos_in(arg[0] ? arg[0]+0 : tricept_zero, 6, 59, tricept_s0, tricept_c0);"
    assert body[-2] == "a4=tricept_s0[5];"


def test_an_input_overwritten_before_its_call_is_not_taken_from_the_input():
    code = trig.share_trig(_file("a0=arg[0]? arg[0][1] : 0;", "a0=(a0+a0);", "a1=sin(a0);", "a2=(a1*a0);",
                                 "a3=cos(a0);"))
    body = _statements(code)
    assert trig.HELPER not in code
    # The computed value's pair is made adjacent through a fresh variable, so a compiler can merge it.
    assert body[4:9] == ["a0=(a0+a0);", "a4=cos(a0);", "a1=sin(a0);", "a2=(a1*a0);", "a3=a4;"]
    assert body[2] == "casadi_real a4;"


def test_a_pair_whose_first_call_overwrites_its_argument_reads_it_first():
    body = _statements(trig.share_trig(_file("a0=(a1*a1);", "a0=sin(a0);", "a2=(a0+a1);", "a3=cos(a0);")))
    # Here a0 is overwritten by sin(a0), so the later cos(a0) is of another value: not a pair.
    assert body[2:] == ["a0=(a1*a1);", "a0=sin(a0);", "a2=(a0+a1);", "a3=cos(a0);", "return 0;"]
    body = _statements(trig.share_trig(_file("a0=(a1*a1);", "a2=sin(a0);", "a3=(a2+a1);", "a0=cos(a0);")))
    assert body[3:8] == ["a0=(a1*a1);", "a4=cos(a0);", "a2=sin(a0);", "a3=(a2+a1);", "a0=a4;"]


def test_code_without_trigonometry_is_unchanged_and_the_pass_is_deterministic():
    plain = _file("a0=arg[0]? arg[0][0] : 0;", "a1=(a0*a0);")
    assert trig.share_trig(plain) == plain
    with_trig = _file("a0=arg[0]? arg[0][0] : 0;", "a1=sin(a0);", "a2=cos(a0);")
    assert trig.share_trig(with_trig) == trig.share_trig(with_trig)


_ACCURACY_C = r"""
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#define casadi_real double
%s
static int64_t ord(double x) { int64_t i; memcpy(&i, &x, 8); return i < 0 ? INT64_MIN - i : i; }
static double ulps(double a, double b) { int64_t d = ord(a) - ord(b); return (double)(d < 0 ? -d : d); }
int main(void) {
  double x[8], s[8], c[8], worst = 0, beyond = 0;
  unsigned long long state = 88172645463325252ull;
  long n;
  int k;
  for (n = 0; n < 400000; ++n) {
    for (k = 0; k < 8; ++k) {
      double u;
      state ^= state << 13; state ^= state >> 7; state ^= state << 17;
      u = (double)(state >> 11) / 9007199254740992.0;
      switch (n %% 4) {
        case 0: x[k] = (u - 0.5) * 12.0; break;
        case 1: x[k] = (u - 0.5) * 199.0; break;
        case 2: x[k] = (double)((long)(state %% 127) - 63) * 1.5707963267948966 + (u - 0.5) * 1e-9; break;
        default: x[k] = (u - 0.5) * 1e4; break;
      }
    }
    casadi_sincos_in(x, 8, 255, s, c);
    for (k = 0; k < 8; ++k) {
      double e = ulps(s[k], sin(x[k])) > ulps(c[k], cos(x[k])) ? ulps(s[k], sin(x[k])) : ulps(c[k], cos(x[k]));
      if (fabs(x[k]) < 100) { if (e > worst) worst = e; }
      else if (e > beyond) beyond = e;
    }
  }
  x[0] = 1.0 / 0.0; x[1] = -x[0]; x[2] = 0.0 / 0.0; x[3] = 1e300; x[4] = 0.0; x[5] = 1.5707963267948966;
  x[6] = 3.141592653589793; x[7] = -1e-300;
  casadi_sincos_in(x, 8, 255, s, c);
  printf("%%g %%g %%d %%d", worst, beyond, isnan(s[0]) && isnan(c[0]) && isnan(s[1]) && isnan(s[2]) && isnan(c[2]),
         s[3] == sin(x[3]) && c[3] == cos(x[3]) && s[4] == 0 && c[4] == 1 && ulps(c[5], cos(x[5])) <= 1 &&
         ulps(s[6], sin(x[6])) <= 1 && s[7] == -1e-300 && c[7] == 1);
  return 0;
}
"""


@pytest.mark.parametrize("flags", [["-O2"], ["-O3", "-march=native", "-ffp-contract=fast"]], ids=["O2", "native"])
def test_the_helper_is_within_one_ulp_of_libm_and_libm_beyond(tmp_path, flags):
    src = tmp_path / "accuracy.c"
    src.write_text(_ACCURACY_C % trig._HELPER_C)
    exe = tmp_path / "accuracy"
    build = subprocess.run(["cc", *STRICT_CFLAGS, *flags, str(src), "-lm", "-o", str(exe)], capture_output=True,
                           text=True)
    assert build.returncode == 0 and not build.stderr, build.stderr
    worst, beyond, nan_ok, special_ok = subprocess.run([str(exe)], capture_output=True, text=True,
                                                        check=True).stdout.split()
    assert float(worst) <= 1, f"{worst} ulp from libm for |x| < 100"
    assert float(beyond) == 0, "beyond |x| = 100 the helper must return libm's values"
    assert nan_ok == "1" and special_ok == "1"


_FLOAT_ACCURACY_C = r"""
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#define casadi_real float
#define TRICEPT_REAL_IS_FLOAT 1
#define TRICEPT_R(x) x##f
#define TRICEPT_SIN sinf
#define TRICEPT_COS cosf
#define TRICEPT_FABS fabsf
%s
/* Floats ordered as integers, so that a difference counts the representable values between. */
static int64_t ord(float x) { int32_t i; memcpy(&i, &x, 4); return i < 0 ? -(int64_t)(i & 0x7fffffff) : i; }
static double ulps(float a, float b) { int64_t d = ord(a) - ord(b); return (double)(d < 0 ? -d : d); }
int main(void) {
  float x[6], s[6], c[6];
  double worst = 0, beyond = 0;
  unsigned long long state = 88172645463325252ull;
  long n;
  int k, skipped;
  for (n = 0; n < 1000000; ++n) {
    for (k = 0; k < 6; ++k) {
      double u;
      state ^= state << 13; state ^= state >> 7; state ^= state << 17;
      u = (double)(state >> 11) / 9007199254740992.0;
      switch (n %% 4) {
        case 0: x[k] = (float)((u - 0.5) * 12.0); break;
        case 1: x[k] = (float)((u - 0.5) * 199.0); break;
        /* the floats nearest to multiples of pi/2, where the reduction cancels most */
        case 2: x[k] = nextafterf((float)((double)((long)(state %% 127) - 63) * 1.5707963267948966),
                                  (state & 1u) ? 1e9f : -1e9f); break;
        default: x[k] = (float)((u - 0.5) * 1e4); break;
      }
    }
    casadi_sincos_in(x, 6, 63U, s, c);
    for (k = 0; k < 6; ++k) {
      /* the reference: sin and cos in double, rounded once to float (correctly rounded) */
      double e = ulps(s[k], (float)sin((double)x[k])), ec = ulps(c[k], (float)cos((double)x[k]));
      if (ec > e) e = ec;
      if (fabsf(x[k]) < 100.0f) { if (e > worst) worst = e; }
      else {
        e = ulps(s[k], sinf(x[k])) + ulps(c[k], cosf(x[k]));
        if (e > beyond) beyond = e;
      }
    }
  }
  /* lanes not in `used` are not written */
  s[1] = c[1] = 7.0f;
  x[1] = 0.5f;
  casadi_sincos_in(x, 6, 61U, s, c);
  skipped = s[1] == 7.0f && c[1] == 7.0f;
  x[0] = 1.0f / 0.0f; x[1] = -x[0]; x[2] = 0.0f / 0.0f; x[3] = 1e30f; x[4] = 0.0f; x[5] = -1e-30f;
  casadi_sincos_in(x, 6, 63U, s, c);
  printf("%%g %%g %%d %%d %%d", worst, beyond, isnan(s[0]) && isnan(c[0]) && isnan(s[1]) && isnan(s[2]) && isnan(c[2]),
         s[3] == sinf(x[3]) && c[3] == cosf(x[3]) && s[4] == 0 && c[4] == 1 && s[5] == -1e-30f && c[5] == 1, skipped);
  return 0;
}
"""


@pytest.mark.parametrize("flags", [["-O2"], ["-O3", "-march=native", "-ffp-contract=fast"]], ids=["O2", "native"])
def test_the_float_helper_is_within_one_ulp_and_libm_beyond(tmp_path, flags):
    """The float build's own kernel (a Cortex-M4F's libm sinf and cosf cost about 100 instructions
    a call): within one ulp of the correctly rounded values for |x| < 100 (checked over every float
    there once, when it was written: 2.24e9 values, at most 1 ulp with and without contraction),
    libm's sinf/cosf beyond, NaN for NaN and infinities, and the unused lanes left alone."""
    src = tmp_path / "accuracy_float.c"
    # as the generated files carry it: literals and math calls scalar-generic (codegen/scalar.py)
    src.write_text(_FLOAT_ACCURACY_C % scalar.scalar_generic(trig._HELPER_C, "helper"))
    exe = tmp_path / "accuracy_float"
    build = subprocess.run(["cc", *STRICT_CFLAGS, *flags, str(src), "-lm", "-o", str(exe)], capture_output=True,
                           text=True)
    assert build.returncode == 0 and not build.stderr, build.stderr
    worst, beyond, nan_ok, special_ok, skipped = subprocess.run([str(exe)], capture_output=True, text=True,
                                                                check=True).stdout.split()
    assert float(worst) <= 1, f"{worst} ulp from the correctly rounded value for |x| < 100"
    assert float(beyond) == 0, "beyond |x| = 100 the helper must return libm's values"
    assert nan_ok == "1" and special_ok == "1" and skipped == "1"


def _tree(model, tmp_path, tag, with_pass=True):
    if with_pass:
        files = rendered(model)  # the default rendering, made once and shared with other tests
    else:
        original = emit.share_trig
        emit.share_trig = lambda body: body
        try:
            files = render_model(model)
        finally:
            emit.share_trig = original
    tree = tmp_path / f"tree_{tag}"
    write_tree(files, tree)
    return tree, files


def test_the_tree_uses_the_helper_and_compiles_clean_for_double_and_float(model, tmp_path):
    tree, files = _tree(model, tmp_path, "both")
    assert any(f"{trig.HELPER}(" in text for text in files.values())
    assert not any(re.search(r"\b(sin|cos)\(arg\[", text) for text in files.values())
    jobs = [(scalar, src) for scalar in ("double", "float") for src in sorted(tree.glob("*.c"))]

    def cc(job):
        scalar, src = job
        return subprocess.run(["cc", *STRICT_CFLAGS, "-O2", f"-Dcasadi_real={scalar}", "-c", str(src), "-o",
                               str(tmp_path / f"{src.stem}_{scalar}.o")], capture_output=True, text=True)

    with ThreadPoolExecutor(max_workers=os.cpu_count() or 2) as pool:  # one compiler per core
        procs = list(pool.map(cc, jobs))
    for (scalar, src), proc in zip(jobs, procs):
        assert proc.returncode == 0 and not proc.stderr, f"{src.name} ({scalar}): {proc.stderr}"


def test_with_libm_trigonometry_the_tree_is_bit_identical_to_the_tree_without_the_pass(model, tmp_path):
    """TRICEPT_LIBM_TRIG makes the helper call libm's sin and cos: every output bit for bit as
    without the pass (baseline target, see test_fma for why not -march=native)."""
    flags = ["-DTRICEPT_LIBM_TRIG", "-DTRICEPT_NO_FMA"]
    libs = {}
    for tag, with_pass in (("pass", True), ("plain", False)):
        tree, _ = _tree(model, tmp_path, tag, with_pass)
        libs[tag] = compile_shared(sorted(tree.glob("*.c")), tmp_path / f"lib{model.name}_{tag}.so", flags)
    rng = np.random.default_rng(11)
    xs = random_configurations(model, 30, rng)

    model_ = model

    class _Funcs:  # what tests.codegen.test_codegen._inputs needs
        model = model_
        functions = {s: ca.external(f"{model.name}_{s}", str(libs["plain"])) for s in ("fk", "ik")}

    for spec in function_specs(model=model):
        a = ca.external(f"{model.name}_{spec.suffix}", str(libs["pass"]))
        b = ca.external(f"{model.name}_{spec.suffix}", str(libs["plain"]))
        for x in xs:
            args = _inputs(_Funcs, spec, rng, x)
            out_a, out_b = a(*args), b(*args)
            out_a, out_b = (o if isinstance(o, tuple) else (o,) for o in (out_a, out_b))
            for got, want in zip(out_a, out_b):
                assert np.array_equal(np.array(got), np.array(want)), spec.suffix
