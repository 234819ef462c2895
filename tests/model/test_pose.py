"""The numeric kinematics the loaders use (tricept.model.pose) agree with the generated functions."""

from __future__ import annotations

import numpy as np

from tricept.model import pose
from tricept.model.sampling import random_configurations


def test_numeric_pose_matches_the_generated_functions(compiled):
    m, f = compiled.model, compiled.functions
    rng = np.random.default_rng(11)
    for x in random_configurations(m, 50, rng, min_abs_sin_q5=0.05):
        assert np.max(np.abs(pose.leg_lengths(m.geometry, x[:3]) - np.array(f["ik"](x[:3])).ravel())) < 1e-13
        assert np.max(np.abs(pose.jac_p_inv(m.geometry, x[:3]) - np.array(f["jac_p_inv"](x[:3])))) < 1e-12
        assert np.max(np.abs(pose.jac_e(m.geometry, x) - np.array(f["jac_e"](x)))) < 1e-12
        p, r = pose.tool_pose(m.geometry, x)
        p_ref, r_ref = (np.array(v) for v in f["fk"](x))
        assert np.max(np.abs(p - p_ref.ravel())) < 1e-13 and np.max(np.abs(r - r_ref)) < 1e-13
        x_ik = pose.pose_ik(m.geometry, p, r)
        x_ref = np.array(f["ik_pose"](p, r)[0]).ravel()
        assert np.max(np.abs(x_ik - x_ref)) < 1e-10
        q = pose.rot_to_quat(r)
        assert np.max(np.abs(pose.quat_to_rot(q) - r)) < 1e-13 and q[0] >= 0


def test_pose_ik_at_the_wrist_singularity_matches(compiled_shipped):
    m, f = compiled_shipped.model, compiled_shipped.functions
    for q5 in (0.0, np.pi):
        x = np.array([0.05, -0.04, 0.9, 0.3, q5, -0.2])
        p, r = pose.tool_pose(m.geometry, x)
        assert np.max(np.abs(pose.pose_ik(m.geometry, p, r) - np.array(f["ik_pose"](p, r)[0]).ravel())) < 1e-10
