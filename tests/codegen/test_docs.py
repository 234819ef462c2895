"""The rendered docs (``tricept docs``): every equation in plain trigonometric form.

sympy's quaternion algebra, which the reference derivation uses for its rotations, writes every
rotation in half angles (``cos(q/2)``, ``sin(q/2)``). The renderer rewrites them in full angles
(:func:`tricept.codegen.docs.plain_trig`). Two checks: (a) no half-angle form reaches the
rendered text, with a self-check that the patterns catch the forms seen before the fix; (b) each
printed expression equals the derivation's unsimplified one at random points, so the rewrite
cannot silently change an equation.
"""

from __future__ import annotations

import random
import re
from pathlib import Path

import pytest
import sympy as sp

from tricept.codegen import docs
from tricept.derive.structure import gravity_dependencies, mass_matrix_dependencies
from tricept.model import load_model

ROOT = Path(__file__).resolve().parents[2]

# sin/cos/tan whose parenthesised argument (one nesting level allowed) contains "/2" or "/ 2".
# "(?![\d.])" keeps "/20" or "/2.5" out; a square of a half angle, "cos(q/2)**2", matches too.
HALF_ANGLE_TEXT = re.compile(r"\b(?:sin|cos|tan)\s*\((?:[^()]|\([^()]*\))*?/\s*2(?![\d.])")
# The same squared, spelled out: "cos(q/2)**2" or "cos(q / 2) ** 2".
HALF_ANGLE_SQUARED = re.compile(r"\b(?:sin|cos|tan)\s*\((?:[^()]|\([^()]*\))*?/\s*2(?![\d.])[^()]*\)\s*\*\*\s*2")
# LaTeX as sympy prints it: \sin{\left(\frac{q_{4}}{2} \right)}, \cos^{2}{\left(\frac{\alpha}{2} \right)}:
# a trig function whose \left( ... \right) argument holds a fraction over 2 ("}{2}").
HALF_ANGLE_LATEX = re.compile(r"\\(?:sin|cos|tan)(?:\^\{\d+\})?\s*\{?\\left\((?:(?!\\right\)).)*?\}\{2\}", re.S)

PATTERNS = (HALF_ANGLE_TEXT, HALF_ANGLE_SQUARED, HALF_ANGLE_LATEX)


def _half_angle_forms(text: str) -> list[str]:
    return [m.group(0) for p in PATTERNS for m in p.finditer(text)]


@pytest.fixture(scope="module")
def rendered():
    """``(files, pairs)``: the docs exactly as ``tricept docs`` renders them (tricept/cli.py
    ``_cmd_docs``), and every ``(unsimplified, printed)`` expression pair the renderer printed,
    recorded by wrapping ``plain_trig`` (which passes its result through unchanged)."""
    pairs = []
    original = docs.plain_trig

    def recording(expr):
        out = original(expr)
        pairs.append((expr, out))
        return out

    model = load_model(None)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(docs, "plain_trig", recording)
        files = docs.render_docs(model.name, mass_matrix_dependencies(model), gravity_dependencies(model))
    return files, pairs


def test_patterns_catch_half_angles():
    q4, q, a, b = sp.symbols("q4 q alpha beta")
    caught = ["2 sin(q4/2) cos(q4/2)", "cos(q/2)**2 - sin(q/2)**2", "sin(q4 / 2)", "cos((a + b)/2)",
              "cos(q / 2) ** 2", str(2 * sp.sin(q4 / 2) * sp.cos(q4 / 2)), str(sp.cos(q / 2) ** 2 - sp.sin(q / 2) ** 2),
              sp.latex(2 * sp.sin(q4 / 2) * sp.cos(q4 / 2)), sp.latex(sp.cos(q / 2) ** 2 - sp.sin(q / 2) ** 2),
              sp.latex(sp.sin((a + b) / 2)), sp.latex(sp.Matrix([[b * sp.cos(a / 2) ** 2]]))]
    for text in caught:
        assert _half_angle_forms(text), f"half angle not caught in {text!r}"
    assert HALF_ANGLE_SQUARED.search("cos(q/2)**2 - sin(q/2)**2")
    q_2 = sp.Symbol("q_2")
    plain = ["sin(q4)", "2 sin(q4) cos(q4)/2", "cos(q5)**2", "sin(q/20)", "sin(q4)/2", "\\sin q_5 = 0",
             sp.latex(sp.sin(q_2) * sp.cos(q_2) / 2), sp.latex(sp.sin(a) ** 2 / 2),
             "\\tfrac12 m_i \\dot p_{C_i}^T", sp.latex(sp.Matrix([[sp.sin(a) * b / 2, sp.cos(q_2)]]))]
    for text in plain:
        assert not _half_angle_forms(text), f"false alarm on {text!r}"


def test_rendered_docs_have_no_half_angles(rendered):
    files, pairs = rendered
    assert set(files) == {"kinematics.md", "dynamics_structure.md"}
    for name, text in files.items():
        found = _half_angle_forms(text)
        assert not found, f"docs/{name} prints half angles: {found[:3]}"
    for raw, out in pairs:
        assert not _half_angle_forms(str(out)), f"half angle in {out}"
        halves = [f for f in out.atoms(sp.sin, sp.cos, sp.tan) if f.args[0].as_coeff_Mul()[0].q != 1]
        assert not halves, f"fractional angles {halves} in {out}"


def test_every_trig_equation_is_checked(rendered):
    """Every displayed equation with a trig function was printed through plain_trig (so the
    numeric check below covers it), and the rewrite was needed somewhere (it did something)."""
    files, pairs = rendered
    printed = [sp.latex(out) for _, out in pairs]
    for name, text in files.items():
        for block in re.findall(r"\$\$\n(.*?)\n\$\$", text, re.S):
            if "\\sin" in block or "\\cos" in block:
                assert any(block.endswith(" = " + p) for p in printed), f"docs/{name}: unchecked equation {block[:80]}"
    assert any(raw != out for raw, out in pairs)


def _values(symbols, rng: random.Random) -> dict:
    return {s: sp.Float(rng.uniform(-3.0, 3.0), 30) for s in symbols}


def test_printed_expressions_equal_the_derivation(rendered):
    _, pairs = rendered
    rng = random.Random(20240611)
    for raw, out in pairs:
        raw_m = sp.Matrix([raw]) if not isinstance(raw, sp.MatrixBase) else raw
        out_m = sp.Matrix([out]) if not isinstance(out, sp.MatrixBase) else out
        assert raw_m.shape == out_m.shape
        symbols = raw_m.free_symbols | out_m.free_symbols
        for _ in range(4):
            vals = _values(symbols, rng)
            a = raw_m.xreplace(vals).evalf(30)
            b = out_m.xreplace(vals).evalf(30)
            for x, y in zip(a, b):
                assert abs(complex(x) - complex(y)) <= 1e-15 * (1 + abs(complex(x))), f"{raw} -> {out}"


def test_plain_trig_identities():
    x, y, t = sp.symbols("x y t", real=True)
    h = x / 2
    assert docs.plain_trig(2 * sp.sin(h) * sp.cos(h)) == sp.sin(x)
    assert docs.plain_trig(sp.cos(h) ** 2 - sp.sin(h) ** 2) == sp.cos(x)
    assert docs.plain_trig(sp.sin(h) ** 2 + sp.cos(h) ** 2) == 1
    assert sp.expand(docs.plain_trig(t * sp.cos(y / 2) ** 2 + sp.sin(h) ** 2) - (t * (1 + sp.cos(y)) + 1 - sp.cos(x)) / 2) == 0
    e = sp.sin(x) * sp.cos(y) / 2
    assert docs.plain_trig(e) is e  # no half angle: printed as the derivation wrote it
    with pytest.raises(ValueError):
        docs.plain_trig(sp.sin(h))  # a genuine half angle has no full-angle form


def test_docs_spec_is_the_shared_contract_byte_for_byte():
    """docs/spec.md is the project's copy of shared/spec/MODEL.md, kept identical to it."""
    shared = ROOT.parent / "shared" / "spec" / "MODEL.md"
    if not shared.is_file():
        pytest.skip(f"{shared} is not beside this checkout")
    assert (ROOT / "docs" / "spec.md").read_bytes() == shared.read_bytes()
