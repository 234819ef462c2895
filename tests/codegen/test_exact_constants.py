"""Every emitted constant that comes from the model's numbers is the correctly rounded value of
its exact expression (issue 23, point 2).

The reference here is sympy's rational arithmetic on the model file's decimal strings, in code
that shares nothing with the derivation: the standard inertial parameters (``PARAMS_INIT``), the
regrouped chain that the generated recursions carry (re-derived here by the regrouping rules of
Khalil and Kleinfinger, in sympy), and the base parameters (``BASE_PARAMS_INIT``). Each must be
emitted as ``float(exact)``, and no literal in the generated tree may sit a few ulps away from
one of them (the signature of a constant summed in floating point).
"""

from __future__ import annotations

import math
import re
import tomllib
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from tests.conftest import ASYMMETRIC, render_model
from tricept.derive import regressor
from tricept.model import SHIPPED_MODEL, load_model

MODELS = [SHIPPED_MODEL, ASYMMETRIC, Path(__file__).resolve().parents[2] / "tests" / "models" / "irregular.toml"]
BODIES = ("gimbal", "sleeve", "platform", "wrist1", "wrist2", "wrist3")
_LITERAL = re.compile(r"(?<![\w.])[-+]?\d+\.\d*(?:[eE][-+]?\d+)?")


def _rational_document(path: Path) -> dict:
    return tomllib.loads(path.read_text(), parse_float=lambda s: sp.Rational(s.replace("_", "")))


def _to_float(value: sp.Rational) -> float:
    return float(Fraction(int(value.p), int(value.q)))  # Python's int / int: correctly rounded


def _body(doc: dict, name: str) -> tuple[sp.Rational, sp.Matrix, sp.Matrix]:
    """(m, m c, I about the frame origin) of a body of the model file, exactly."""
    b = doc["bodies"][name]
    m = sp.Rational(b["mass"])
    c = sp.Matrix([sp.Rational(v) for v in b["com"]])
    ixx, iyy, izz, ixy, ixz, iyz = (sp.Rational(v) for v in b["inertia"])
    i_com = sp.Matrix([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    return m, m * c, i_com + m * ((c.T * c)[0, 0] * sp.eye(3) - c * c.T)


def _vector(m, h, i) -> list[sp.Rational]:
    return [m, h[0], h[1], h[2], i[0, 0], i[0, 1], i[1, 1], i[0, 2], i[1, 2], i[2, 2]]


def _standard_parameters(doc: dict) -> list[sp.Rational]:
    out = []
    for name in BODIES:
        out += _vector(*_body(doc, name))
    legs = doc["legs"]
    if "cardan_axes" not in legs:
        return out + [sp.Rational(legs["piston_mass"]), sp.Rational(legs["cylinder_mass"])]
    for body in ("piston", "cylinder"):
        m, lc = sp.Rational(legs[f"{body}_mass"]), sp.Rational(legs[f"{body}_com"])
        ixx, iyy, izz, ixy, ixz, iyz = (sp.Rational(v) for v in legs[f"{body}_inertia"])
        i = sp.Matrix([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]]) + m * lc ** 2 * sp.diag(1, 1, 0)
        out += [m, m * lc, i[0, 0], i[0, 1], i[1, 1], i[0, 2], i[1, 2], i[2, 2]]
    return out


def _skew(v: sp.Matrix) -> sp.Matrix:
    return sp.Matrix([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def _regrouped_chain(doc: dict) -> list[tuple[sp.Rational, sp.Matrix, sp.Matrix]]:
    """The approximate model's chain alpha (R_x) - beta (R_y) - r (P_z) - q4 (R_z) - q5 (R_y) -
    q6 (R_z), the platform link about the wrist centre with the pistons as point masses at b_i,
    regrouped tip to base: a revolute joint about e hands its parent m, (e.h) e and
    I_kk (1 - e e^T) (k the second axis other than e), a prismatic one its whole rotational
    inertia. Exact (sympy)."""
    d_w = sp.Rational(doc["geometry"]["wrist_offset"])
    w = sp.Matrix([0, 0, d_w])
    links = []
    for name in BODIES:
        m, h, i = _body(doc, name)
        if name == "platform":
            # About the wrist centre (the platform frame's origin is d_w below it).
            p = -w
            h, i = h + m * p, i - _skew(p) * _skew(h) - _skew(h) * _skew(p) - m * _skew(p) * _skew(p)
            m_p = sp.Rational(doc["legs"]["piston_mass"])
            if "cardan_axes" not in doc["legs"]:
                for b in doc["geometry"]["platform_joints"]:
                    rho = sp.Matrix([sp.Rational(v) for v in b]) - w
                    m, h = m + m_p, h + m_p * rho
                    i = i + m_p * ((rho.T * rho)[0, 0] * sp.eye(3) - rho * rho.T)
        links.append([m, h, i])
    kinds = (("R", 0), ("R", 1), ("P", 2), ("R", 2), ("R", 1), ("R", 2))
    offsets = [sp.zeros(3, 1), sp.zeros(3, 1), sp.zeros(3, 1), w, sp.zeros(3, 1), sp.zeros(3, 1)]
    for k in reversed(range(6)):
        m, h, i = links[k]
        kind, axis = kinds[k]
        if kind == "R":
            e = sp.eye(3)[:, axis]
            other = [a for a in range(3) if a != axis][1]
            moved = (m, e * (e.T * h)[0, 0], i[other, other] * (sp.eye(3) - e * e.T))
            links[k] = [sp.Integer(0), h - moved[1], i - moved[2]]
        else:
            moved = (sp.Integer(0), sp.zeros(3, 1), i)
            links[k] = [m, h, sp.zeros(3, 3)]
        if k > 0:
            mm, hh, ii = moved
            p = offsets[k]
            hh, ii = hh + mm * p, ii - _skew(p) * _skew(hh) - _skew(hh) * _skew(p) - mm * _skew(p) * _skew(p)
            links[k - 1] = [links[k - 1][0] + mm, links[k - 1][1] + hh, links[k - 1][2] + ii]
    return [tuple(link) for link in links]


def _literals(files: dict[str, str]) -> dict[float, set[str]]:
    out: dict[float, set[str]] = {}
    for name, text in files.items():
        for token in _LITERAL.findall(text):
            value = float(token)
            if value != 0.0 and math.isfinite(value):
                out.setdefault(abs(value), set()).add(name)
    return out


@pytest.mark.parametrize("path", MODELS, ids=lambda p: p.stem)
def test_emitted_inertial_constants_are_the_correctly_rounded_exact_values(path: Path):
    doc = _rational_document(path)
    model = load_model(path)
    files = render_model(model)
    header = next(t for n, t in files.items() if n.endswith(".h") and "PARAMS_INIT" in t)

    def emitted(key: str) -> list[float]:
        line = next(ln for ln in header.splitlines() if re.match(rf"#define \w+_{key} ", ln))
        return [float(v) for v in re.findall(r"TRICEPT_R\(([^)]*)\)", line)]

    pi = _standard_parameters(doc)
    assert emitted("PARAMS_INIT") == [_to_float(v) for v in pi]

    base = regressor.base_parameters(model)
    forms = regressor.candidates(model).forms[list(base.kept)]
    pi_b = [sum((sp.Rational(c.numerator, c.denominator) * p for c, p in zip(row, pi)), sp.Integer(0))
            for row in forms]
    assert emitted("BASE_PARAMS_INIT") == [_to_float(v) for v in pi_b]

    # The regrouped chain's constants are what the generated recursions multiply by: each nonzero
    # one appears, correctly rounded, in the inverse dynamics (if CasADi did not cancel it), and
    # no literal anywhere is a near miss of one.
    expected = set()
    for m, h, i in _regrouped_chain(doc) if "cardan_axes" not in doc["legs"] else []:
        expected |= {abs(_to_float(v)) for v in [m, *h, *i] if v != 0}
    expected |= {abs(_to_float(v)) for v in pi + pi_b if v != 0}
    literals = _literals(files)
    if "cardan_axes" not in doc["legs"]:
        dynamics = _literals({n: t for n, t in files.items() if n.endswith(("_inverse_dynamics.c", "_mass_matrix.c"))})
        present = [v for v in expected if v in dynamics]
        assert len(present) >= 0.5 * len(expected), (sorted(expected), sorted(dynamics))
    near_misses = []
    for value in expected:
        for lit in literals:
            if lit != value and abs(lit - value) <= 64 * math.ulp(value):
                near_misses.append((lit, value, sorted(literals[lit])))
    assert not near_misses, f"literals a few ulps from a correctly rounded exact constant: {near_misses[:10]}"


def test_a_model_number_keeps_its_decimal_value():
    from tricept.model.exact import ModelNumber, exact

    for text in ("0.1", "1.20", "12e-1", "0.38971143170299740", "1_000.5", "-0.0"):
        n = ModelNumber(text)
        assert exact(n) == Fraction(text.replace("_", "")) and float(n) == float(text.replace("_", ""))
    # More digits than a double holds: the exact value is the string's, not the double's.
    long = ModelNumber("0.1000000000000000000001")
    assert exact(long) == Fraction("0.1000000000000000000001") and float(long) == 0.1
    assert exact(0.1) == Fraction(1, 10) and exact(3) == 3
    import pickle

    assert exact(pickle.loads(pickle.dumps(long))) == exact(long)
    assert np.asarray([long]).dtype == float
