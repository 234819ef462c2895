"""The generated C: compiled, loaded and compared; its header; determinism; --check."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from tests.conftest import ASYMMETRIC, ROOT, STRICT_CFLAGS, render_model
from tricept.codegen.table import function_specs
from tricept.codegen.tree import TreeError, check_tree, write_tree
from tricept.derive.regressor import base_parameters
from tricept.model.sampling import function_inputs, inputs_of, random_configurations


def _inputs(compiled, spec, rng, x):
    """Valid random inputs for one function (tricept.model.sampling, the one sampler)."""
    pi_b = base_parameters(compiled.model).values
    return inputs_of(spec, function_inputs(x, compiled.functions["fk"], compiled.functions["ik"], rng, pi_b),
                     shaped=True)


def test_every_function_matches_in_process_casadi(compiled):
    rng = np.random.default_rng(1)
    xs = random_configurations(compiled.model, 50, rng)
    for spec in function_specs(model=compiled.model):
        ext, ref = compiled.external(spec.suffix), compiled.functions[spec.suffix]
        assert ext.n_in() == len(spec.inputs) and ext.n_out() == len(spec.outputs)
        for i, port in enumerate(spec.inputs):
            assert ext.name_in(i) == port.name and ext.size_in(i) == (port.rows, port.cols)
        for i, port in enumerate(spec.outputs):
            assert ext.name_out(i) == port.name and ext.size_out(i) == (port.rows, port.cols)
            assert ext.sparsity_out(i).is_dense()
        for x in xs:
            args = _inputs(compiled, spec, rng, x)
            got, want = ext(*args), ref(*args)
            got = got if isinstance(got, tuple) else (got,)
            want = want if isinstance(want, tuple) else (want,)
            for g, w in zip(got, want):
                scale = max(1.0, float(np.max(np.abs(np.array(w)))))
                assert np.max(np.abs(np.array(g) - np.array(w))) <= 1e-12 * scale, spec.suffix


def _header_check_program(compiled) -> str:
    """A C99 program that allocates work arrays from the size macros and checks them."""
    name, up = compiled.model.name, compiled.model.name.upper()
    lines = [f'#include "{name}.h"', "#include <stdio.h>", "int main(void) {", "  int bad = 0;",
             "  casadi_int a, r, i, w;"]
    for spec in function_specs():
        fn, m = f"{name}_{spec.suffix}", f"{up}_{spec.suffix.upper()}"
        lines += [
            f"  {fn}_work(&a, &r, &i, &w);",
            f"  if (a != {m}_SZ_ARG || r != {m}_SZ_RES || i != {m}_SZ_IW || w != {m}_SZ_W) {{"
            f' printf("{fn}: work sizes differ\\n"); bad = 1; }}',
            f"  if ({fn}_n_in() != {m}_N_IN || {fn}_n_out() != {m}_N_OUT) {{"
            f' printf("{fn}: port counts differ\\n"); bad = 1; }}',
            f"  if (a > {up}_SZ_ARG_MAX || r > {up}_SZ_RES_MAX || i > {up}_SZ_IW_MAX || w > {up}_SZ_W_MAX) {{"
            f' printf("{fn}: exceeds a _MAX macro\\n"); bad = 1; }}',
        ]
    lines += [
        "  {",
        f"    const casadi_real home[6] = {up}_HOME_INIT;",
        f"    const casadi_real x_p[3] = {{home[0], 0.0, {up}_RADIAL_LENGTH_MIN}};",
        "    casadi_real q_p[3];",
        f"    const casadi_real* arg[{up}_SZ_ARG_MAX]; casadi_real* res[{up}_SZ_RES_MAX];",
        f"    casadi_int iw[{up}_SZ_IW_MAX]; casadi_real w[{up}_SZ_W_MAX];",
        "    arg[0] = x_p; res[0] = q_p;",
        f"    if ({name}_ik(arg, res, iw, w, 0) != 0) {{ printf(\"ik failed\\n\"); bad = 1; }}",
        '    printf("%.17g %.17g %.17g\\n", q_p[0], q_p[1], q_p[2]);',
        "  }",
        "  return bad;", "}",
    ]
    return "\n".join(lines) + "\n"


def test_header_macros_match_and_size_static_work_arrays(compiled, tmp_path):
    src = tmp_path / "check_header.c"
    src.write_text(_header_check_program(compiled))
    exe = tmp_path / "check_header"
    cmd = ["cc", *STRICT_CFLAGS, f"-I{compiled.tree}", str(src), *map(str, sorted(compiled.tree.glob("*.c"))),
           "-lm", "-o", str(exe)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0 and proc.stderr == "", proc.stderr
    run = subprocess.run([str(exe)], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout
    x_p = [compiled.model.home[0], 0.0, compiled.model.limits.radial_length[0]]
    want = np.array(compiled.functions["ik"](x_p)).ravel()
    assert np.max(np.abs(np.array(run.stdout.split(), dtype=float) - want)) < 1e-15


def test_embedded_types_override_with_defines(compiled_shipped, tmp_path):
    """casadi_real and casadi_int stay overridable, as CasADi's own code allows."""
    for src in sorted(compiled_shipped.tree.glob("*.c")):
        cmd = ["cc", *STRICT_CFLAGS, "-Dcasadi_real=float", "-Dcasadi_int=int", "-c", str(src),
               "-o", str(tmp_path / (src.stem + ".o"))]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        assert proc.returncode == 0 and proc.stderr == "", proc.stderr


def test_rendering_is_deterministic(shipped_model):
    assert render_model(shipped_model) == render_model(shipped_model)


def test_preamble_stamps_model_hash_and_versions(compiled_shipped):
    for path in compiled_shipped.tree.iterdir():
        head = path.read_text().splitlines()[:3]
        text = "\n".join(head)
        assert compiled_shipped.model.sha256 in text
        assert f"CasADi {ca.__version__}" in text and "tricept 0." in text and "DO NOT EDIT" in text


def test_check_passes_on_committed_tree(shipped_model):
    assert check_tree(render_model(shipped_model), ROOT / "generated_c") == []


def _tricept(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "tricept.cli", *args], capture_output=True, text=True,
                          cwd=cwd or ROOT)


def test_cli_check_passes_then_fails_on_edit_missing_and_extra(tmp_path):
    tree = tmp_path / "generated_c"
    shutil.copytree(ROOT / "generated_c", tree)
    ok = _tricept("generate", "--check", "--out", str(tree))
    assert ok.returncode == 0, ok.stderr

    target = tree / "tricept_jac_e.c"
    original = target.read_text()
    assert "  return 0;\n" in original
    target.write_text(original.replace("  return 0;\n", "  return 1;\n", 1))
    edited = _tricept("generate", "--check", "--out", str(tree))
    assert edited.returncode == 1
    assert "tricept_jac_e.c: differs (2 lines changed)" in edited.stderr

    (tree / "tricept_fk.c").unlink()
    (tree / "stray.c").write_text("int x;\n")
    both = _tricept("generate", "--check", "--out", str(tree))
    assert both.returncode == 1
    assert "tricept_fk.c: missing" in both.stderr and "stray.c: not produced" in both.stderr


def test_generate_user_model_builds_standalone(tmp_path):
    out = tmp_path / "asym_c"
    gen = _tricept("generate", "--model", str(ASYMMETRIC), "--out", str(out))
    assert gen.returncode == 0, gen.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(["asym.h", "tricept-model.h"] + [f"asym_{s.suffix}.c" for s in function_specs()])
    # Exactly the spec's build line, from an unrelated working directory.
    proc = subprocess.run(f"cc -std=c99 -shared -fPIC {out}/*.c -lm -o {tmp_path}/libasym.so",
                          shell=True, capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    f = ca.external("asym_fk", str(tmp_path / "libasym.so"))
    assert f.n_in() == 1 and f.n_out() == 2
    # Regenerating over a generated folder is allowed and idempotent.
    again = _tricept("generate", "--model", str(ASYMMETRIC), "--out", str(out))
    assert again.returncode == 0 and sorted(p.name for p in out.iterdir()) == names


def test_generate_refuses_a_folder_it_did_not_write(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("precious\n")
    with pytest.raises(TreeError, match="notes.txt"):
        write_tree({"x.h": "/* DO NOT EDIT. Regenerate with `tricept generate` */\n"}, out)
    cli = _tricept("generate", "--out", str(out))
    assert cli.returncode == 2 and "notes.txt" in cli.stderr
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".mine")]


def test_docs_are_up_to_date():
    proc = _tricept("docs", "--check")
    assert proc.returncode == 0, proc.stderr
