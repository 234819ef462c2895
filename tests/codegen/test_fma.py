"""The fused multiply-add pass (codegen.fma): what it fuses and what it must leave alone, and
on the whole tree of both models that it changes nothing without FMA (bit for bit) and
nothing beyond round-off with it.
"""

from __future__ import annotations

import re
import subprocess

import casadi as ca
import numpy as np
import pytest

from tests.codegen.test_codegen import _inputs
from tests.conftest import compile_shared, rendered
from tricept.codegen.fma import fuse_multiply_add
from tricept.codegen.table import function_specs
from tricept.codegen.tree import write_tree
from tricept.model.sampling import random_configurations


def _body(*statements: str) -> str:
    decl = sorted({v for s in statements for v in re.findall(r"\ba\d+\b", s)})
    return "\n".join(["static int casadi_f0(void) {", f"  casadi_real {', '.join(decl)};",
                      *[f"  {s}" for s in statements], "  return 0;", "}", ""])


def _fused(*statements: str) -> tuple[list[str], int]:
    code, n = fuse_multiply_add(_body(*statements))
    return [line.strip() for line in code.splitlines()[2:-2]], n


def test_fuses_a_product_into_its_single_add_in_every_form():
    assert _fused("a2=(a0*a1);", "a3=(a2+a4);", "r=a3;") == (["a3=TRICEPT_FMA(a0,a1,a4);", "r=a3;"], 1)
    assert _fused("a2=(a0*a1);", "a3=(a4+a2);", "r=a3;")[0][0] == "a3=TRICEPT_FMA(a0,a1,a4);"
    assert _fused("a2=(a0*a1);", "a3=(a2-a4);", "r=a3;")[0][0] == "a3=TRICEPT_FMA(a0,a1,-a4);"
    assert _fused("a2=(a0*a1);", "a3=(a4-a2);", "r=a3;")[0][0] == "a3=TRICEPT_FMA(-a0,a1,a4);"
    assert _fused("a2=(2.*a1);", "a3=(a4-a2);", "r=a3;")[0][0] == "a3=TRICEPT_FMA(-2.,a1,a4);"
    assert _fused("a2=casadi_sq(a1);", "a3=(a2+a4);", "r=a3;")[0][0] == "a3=TRICEPT_FMA(a1,a1,a4);"


def test_fuses_a_product_that_overwrites_its_own_factor():
    # CasADi reuses slots: with the product's line gone, a0 still holds the factor.
    assert _fused("a0=(a0*a1);", "a2=(a0+a3);", "r=a2;") == (["a2=TRICEPT_FMA(a0,a1,a3);", "r=a2;"], 1)
    assert _fused("a0=(a0*a1);", "a0=(a0+a3);", "r=a0;") == (["a0=TRICEPT_FMA(a0,a1,a3);", "r=a0;"], 1)


def test_leaves_products_with_other_uses_alone():
    reused = ("a2=(a0*a1);", "a3=(a2+a4);", "a5=(a2*a3);", "r=a5;")
    assert _fused(*reused) == ([s for s in reused], 0)
    not_an_add = ("a2=(a0*a1);", "a3=(a2*a4);", "r=a3;")
    assert _fused(*not_an_add)[1] == 0
    doubled = ("a2=(a0*a1);", "a3=(a2+a2);", "r=a3;")
    assert _fused(*doubled)[1] == 0
    read_by_output = ("a2=(a0*a1);", "if (res[0]!=0) res[0][0]=a2;", "a3=(a2+a4);", "r=a3;")
    assert _fused(*read_by_output)[1] == 0


def test_leaves_a_product_alone_when_a_factor_changes_before_the_add():
    moved = ("a2=(a0*a1);", "a0=(a5+a6);", "a3=(a2+a0);", "r=a3;")
    assert _fused(*moved) == ([s for s in moved], 0)


def test_never_looks_past_the_end_of_a_function():
    code = _body("a2=(a0*a1);", "r=a2;") + _body("a3=(a2+a4);", "r=a3;")
    assert fuse_multiply_add(code) == (code, 0)


def test_prunes_variables_only_the_fused_products_wrote():
    code, n = fuse_multiply_add(_body("a2=(a0*a1);", "a3=(a2+a4);", "r=a3;"))
    assert n == 1 and "  casadi_real a0, a1, a3, a4;" in code.splitlines()


def _fast_fma_available() -> bool:
    probe = subprocess.run(["cc", "-std=c99", "-march=native", "-dM", "-E", "-include", "math.h", "-x", "c", "/dev/null"],
                           capture_output=True, text=True)
    return probe.returncode == 0 and "#define FP_FAST_FMA" in probe.stdout


def _build(model, tmp_path, fma: bool, flags: list[str], tag: str):
    tree = tmp_path / f"tree_{tag}"
    write_tree(rendered(model, fma=fma), tree)  # each rendering made once, shared with other tests
    lib = compile_shared(sorted(tree.glob("*.c")), tmp_path / f"lib{model.name}_{tag}.so", flags)
    return lambda suffix: ca.external(f"{model.name}_{suffix}", str(lib))


def _outputs(ext, args) -> list[np.ndarray]:
    out = ext(*args)
    return [np.array(v) for v in (out if isinstance(out, tuple) else (out,))]


def test_without_fma_the_fused_tree_is_bit_identical_to_casadis(compiled, tmp_path):
    """With TRICEPT_NO_FMA the rewritten bodies compute exactly what CasADi wrote, every output
    bit for bit. Built for the baseline target: with -march=native, GCC 12's SLP vectorizer
    fuses some multiply/add pairs into vfmaddsub on its own even under -std=c99, in either
    tree, so no code shape is bit-reproducible there."""
    flags = ["-DTRICEPT_NO_FMA"]
    fused, plain = (_build(compiled.model, tmp_path, f, flags, t) for f, t in ((True, "fused"), (False, "plain")))
    rng = np.random.default_rng(5)
    xs = random_configurations(compiled.model, 40, rng)
    for spec in function_specs(model=compiled.model):
        a, b = fused(spec.suffix), plain(spec.suffix)
        for x in xs:
            args = _inputs(compiled, spec, rng, x)
            for got, want in zip(_outputs(a, args), _outputs(b, args)):
                assert np.array_equal(got, want), spec.suffix


@pytest.mark.skipif(not _fast_fma_available(), reason="this machine's compiler reports no fast FMA (FP_FAST_FMA)")
def test_with_fma_the_fused_tree_matches_in_process_casadi(compiled, tmp_path):
    fused = _build(compiled.model, tmp_path, True, ["-march=native"], "fma")
    rng = np.random.default_rng(6)
    xs = random_configurations(compiled.model, 40, rng)
    differs = 0
    for spec in function_specs(model=compiled.model):
        ext, ref = fused(spec.suffix), compiled.functions[spec.suffix]
        for x in xs:
            args = _inputs(compiled, spec, rng, x)
            for got, want in zip(_outputs(ext, args), _outputs(ref, args)):
                scale = max(1.0, float(np.max(np.abs(want))))
                assert np.max(np.abs(got - want)) <= 1e-12 * scale, spec.suffix
                differs += not np.array_equal(got, want)
    assert differs > 0  # the fused code did run: some outputs round differently
