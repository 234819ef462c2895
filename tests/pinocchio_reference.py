"""The equivalent open chain of a model, built in Pinocchio as an independent reference.

Built straight from the model file's data, sharing no code with derive/: joints R_x, R_y,
P_z, then R_z, R_y, R_z at the wrist centre, with each body's inertia and the pistons as
point masses appended to the platform joint. A tool frame sits d_e along the last z axis.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from tricept.model import Model


def build(model: Model) -> tuple[pin.Model, int]:
    """(Pinocchio model, id of the tool frame)."""
    pm = pin.Model()
    pm.gravity = pin.Motion(np.array(model.gravity), np.zeros(3))
    d_w, d_e = model.geometry.wrist_offset, model.geometry.tool_offset
    layout = [
        ("gimbal", pin.JointModelRX(), np.zeros(3)),
        ("sleeve", pin.JointModelRY(), np.zeros(3)),
        ("platform", pin.JointModelPZ(), np.zeros(3)),
        ("wrist1", pin.JointModelRZ(), np.array([0.0, 0.0, d_w])),
        ("wrist2", pin.JointModelRY(), np.zeros(3)),
        ("wrist3", pin.JointModelRZ(), np.zeros(3)),
    ]
    parent = 0
    for name, joint, offset in layout:
        jid = pm.addJoint(parent, joint, pin.SE3(np.eye(3), offset), name)
        body = model.body(name)
        pm.appendBodyToJoint(jid, pin.Inertia(body.mass, np.array(body.com), body.inertia_matrix()),
                             pin.SE3.Identity())
        if name == "platform":
            for b in model.geometry.platform_joints:
                pm.appendBodyToJoint(jid, pin.Inertia(model.legs.piston_mass, np.array(b), np.zeros((3, 3))),
                                     pin.SE3.Identity())
        parent = jid
    tool = pm.addFrame(pin.Frame("tool", parent, 0, pin.SE3(np.eye(3), np.array([0.0, 0.0, d_e])),
                                 pin.FrameType.OP_FRAME))
    return pm, tool
