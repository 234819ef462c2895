"""The base-parameter regrouping of the equivalent chain (derive.rnea.regroup): it must leave
every joint force, the mass matrix and the energy of the chain unchanged, and it must actually
strip what the rules say it strips.
"""

from __future__ import annotations

from dataclasses import replace

import casadi as ca
import numpy as np

from tricept.derive import rnea
from tricept.model.sampling import random_configurations


def _newton_euler_function(links, gravity):
    x, xd, y = (ca.SX.sym(n, 6) for n in ("x", "xd", "y"))
    return ca.Function("ne", [x, xd, y], [rnea.newton_euler(links, gravity, x, xd, y)])


def _kinetic_energy(links, x, xd) -> float:
    """T = 1/2 xd^T B xd with B from the gravity-free RNEA, column by column (y = unit vectors)."""
    f = _newton_euler_function(links, (0.0, 0.0, 0.0))
    b = np.hstack([np.array(f(x, np.zeros(6), e)) for e in np.eye(6)])
    return 0.5 * xd @ b @ xd


def _rel(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(1.0, np.max(np.abs(np.asarray(b)))))


def test_regrouped_chain_gives_the_same_joint_forces(model):
    links = rnea.chain(model)
    grouped = rnea.regroup(links)
    full, reduced = _newton_euler_function(links, model.gravity), _newton_euler_function(grouped, model.gravity)
    rng = np.random.default_rng(7)
    xs = random_configurations(model, 300, rng)
    worst = 0.0
    for x in xs:
        xd, y = rng.uniform(-2, 2, 6), rng.uniform(-5, 5, 6)
        worst = max(worst, _rel(reduced(x, xd, y), full(x, xd, y)))
    assert worst < 1e-13, worst


def test_regrouped_chain_has_the_same_kinetic_energy(model):
    links, grouped = rnea.chain(model), rnea.regroup(rnea.chain(model))
    rng = np.random.default_rng(8)
    for x in random_configurations(model, 20, rng):
        xd = rng.uniform(-2, 2, 6)
        assert abs(_kinetic_energy(grouped, x, xd) - _kinetic_energy(links, x, xd)) < 1e-12 * _kinetic_energy(links, x, xd)


def test_regrouping_strips_what_the_rules_say(model):
    for link in rnea.regroup(rnea.chain(model)):
        if link.kind == "R":
            assert link.mass == 0.0, link.body
            assert link.first_moment[link.axis] == 0.0, link.body
            normal = [k for k in range(3) if k != link.axis]
            assert link.inertia_origin[normal[1], normal[1]] == 0.0, link.body
        else:
            assert not np.any(link.inertia_origin), link.body


def test_a_wrong_regrouping_is_detected(model):
    """The equality test above can fail: moving a wrist body's first moment normal to its joint
    axis (which turns with the joint) into its parent changes the joint forces."""
    links = rnea.chain(model)
    broken = list(links)
    wrist = broken[4]
    broken[4] = replace(wrist, first_moment=np.zeros(3))
    broken[3] = replace(broken[3], first_moment=broken[3].first_moment + wrist.first_moment)
    full, wrong = _newton_euler_function(links, model.gravity), _newton_euler_function(broken, model.gravity)
    rng = np.random.default_rng(9)
    x, xd, y = random_configurations(model, 1, rng)[0], rng.uniform(-2, 2, 6), rng.uniform(-5, 5, 6)
    assert _rel(wrong(x, xd, y), full(x, xd, y)) > 1e-3
