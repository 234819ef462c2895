"""The exact model (spec section 3b) as a closed chain in Pinocchio: an independent reference.

Built straight from the model file's data, sharing no code with derive/ or codegen/. The tree:

- the arm, as in tests/pinocchio_reference.py: R_x(alpha), R_y(beta), P_z(r), then at the wrist
  centre R_z(q4), R_y(q5), R_z(q6), each with its body (no piston lumped on the platform here);
- per leg i, a chain from the universe: joint placement at a_i with rotation R0_i = [c_i, n1, n2]
  (right-handed, first column c_i), then RX (Cardan angle theta1 about c_i); a constant Rz(pi),
  then RY (theta2, the Cardan's second axis, perpendicular to c_i); then PZ (the leg length q_i).
  The cylinder's body sits on the RY joint, the piston's on the PZ joint.

With this layout the RY body's frame is R0 Rx(theta1) Rz(pi) Ry(theta2) = [x_l, y_l, z_l]
exactly (for the branch cos(theta2) > 0, which is the one where y_l = c_i x u_i / |c_i x u_i|):
its x axis is -c_i rotated by theta2 about y_l, its y axis y_l, its z axis the leg axis u_i. So
the legs' inertias are given straight in the body frame, centres of mass at z = cylinder_com and
z = piston_com (the piston frame's origin, at joint value q_i, is the spherical-joint centre s_i).

Loop closures: the piston's frame origin must coincide with the platform point b_i (3D point).
Coordinates: v_full = [xdot (6), theta1, theta2, qdot for leg 1, 2, 3] (Pinocchio's order of
addJoint); v_full = S(x) xdot with S = [I; -Jc_leg^{-1} Jc_arm], Jc the 9 x 15 Jacobian of the
three point residuals (piston point minus platform point, world frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from tricept.model import Model

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
ARM_NV = 6
NV = 15


@dataclass
class ExactRef:
    model: pin.Model
    data: pin.Data
    platform_joint: int
    piston_joints: tuple[int, int, int]
    platform_points: tuple[int, int, int]  # frame ids: b_i on the platform joint
    piston_points: tuple[int, int, int]  # frame ids: the piston joint's origin (s_i)
    frames0: tuple[np.ndarray, np.ndarray, np.ndarray]  # R0_i
    base_joints: np.ndarray  # a_i (3 x 3, rows)
    cardan_axes: np.ndarray  # c_i (rows)


def leg_basis(c: np.ndarray) -> np.ndarray:
    """A right-handed rotation whose first column is the unit vector c."""
    c = np.asarray(c, float)
    helper = np.eye(3)[int(np.argmin(np.abs(c)))]
    n1 = np.cross(c, helper)
    n1 /= np.linalg.norm(n1)
    return np.column_stack([c, n1, np.cross(c, n1)])


def _inertia(mass: float, com, inertia: np.ndarray) -> pin.Inertia:
    return pin.Inertia(float(mass), np.asarray(com, float), np.asarray(inertia, float))


def build(model: Model) -> ExactRef:
    exact = model.legs.exact
    if exact is None:
        raise ValueError(f"{model.name}: the model file gives no exact-model leg keys")
    pm = pin.Model()
    pm.gravity = pin.Motion(np.array(model.gravity, float), np.zeros(3))
    d_w = model.geometry.wrist_offset
    layout = [
        ("gimbal", pin.JointModelRX(), np.zeros(3)),
        ("sleeve", pin.JointModelRY(), np.zeros(3)),
        ("platform", pin.JointModelPZ(), np.zeros(3)),
        ("wrist1", pin.JointModelRZ(), np.array([0.0, 0.0, d_w])),
        ("wrist2", pin.JointModelRY(), np.zeros(3)),
        ("wrist3", pin.JointModelRZ(), np.zeros(3)),
    ]
    parent = 0
    platform = 0
    for name, joint, offset in layout:
        jid = pm.addJoint(parent, joint, pin.SE3(np.eye(3), offset), name)
        body = model.body(name)
        pm.appendBodyToJoint(jid, _inertia(body.mass, body.com, body.inertia_matrix()), pin.SE3.Identity())
        if name == "platform":
            platform = jid
        parent = jid
    rz_pi = np.diag([-1.0, -1.0, 1.0])
    frames0, pistons, platform_points, piston_points = [], [], [], []
    for i, (a, b, c) in enumerate(zip(model.geometry.base_joints, model.geometry.platform_joints,
                                      exact.cardan_axes)):
        r0 = leg_basis(np.array(c, float))
        frames0.append(r0)
        j1 = pm.addJoint(0, pin.JointModelRX(), pin.SE3(r0, np.array(a, float)), f"leg{i + 1}_cardan1")
        pm.appendBodyToJoint(j1, pin.Inertia.Zero(), pin.SE3.Identity())
        j2 = pm.addJoint(j1, pin.JointModelRY(), pin.SE3(rz_pi, np.zeros(3)), f"leg{i + 1}_cardan2")
        pm.appendBodyToJoint(j2, _inertia(model.legs.cylinder_mass, [0.0, 0.0, exact.cylinder_com],
                                          exact.cylinder_inertia_matrix()), pin.SE3.Identity())
        j3 = pm.addJoint(j2, pin.JointModelPZ(), pin.SE3.Identity(), f"leg{i + 1}_piston")
        pm.appendBodyToJoint(j3, _inertia(model.legs.piston_mass, [0.0, 0.0, exact.piston_com],
                                          exact.piston_inertia_matrix()), pin.SE3.Identity())
        pistons.append(j3)
        platform_points.append(pm.addFrame(pin.Frame(f"platform_b{i + 1}", platform, 0,
                                                     pin.SE3(np.eye(3), np.array(b, float)),
                                                     pin.FrameType.OP_FRAME)))
        piston_points.append(pm.addFrame(pin.Frame(f"piston_s{i + 1}", j3, 0, pin.SE3.Identity(),
                                                   pin.FrameType.OP_FRAME)))
    assert pm.nq == NV and pm.nv == NV
    return ExactRef(pm, pm.createData(), platform, tuple(pistons), tuple(platform_points), tuple(piston_points),
                    tuple(frames0), np.array(model.geometry.base_joints, float),
                    np.array(exact.cardan_axes, float))


def leg_frame(c: np.ndarray, u: np.ndarray) -> np.ndarray:
    """The spec's leg frame [x_l, y_l, z_l] (columns) for Cardan axis c and leg axis u."""
    y = np.cross(c, u)
    y /= np.linalg.norm(y)
    return np.column_stack([np.cross(y, u), y, u])


def _arm_config(ref: ExactRef, x: np.ndarray) -> np.ndarray:
    q = np.zeros(NV)
    q[:ARM_NV] = x
    return q


def full_configuration(ref: ExactRef, x) -> np.ndarray:
    """q_full: the arm's x, then per leg (theta1, theta2, q_i) from the platform points."""
    x = np.asarray(x, float)
    q = _arm_config(ref, x)
    pin.framesForwardKinematics(ref.model, ref.data, q)
    for i in range(3):
        s = ref.data.oMf[ref.platform_points[i]].translation
        d = s - ref.base_joints[i]
        length = np.linalg.norm(d)
        u = d / length
        c = ref.cardan_axes[i]
        frame = leg_frame(c, u)
        y_l = frame[:, 1]
        r0 = ref.frames0[i]
        # The RY joint's frame G = R0 Rx(theta1) Rz(pi) has columns (-c, y_l, g3), g3 = -c x y_l:
        # y_l = -R0 Rx(theta1) e_y fixes theta1, and u = -c sin(theta2) + g3 cos(theta2) fixes theta2.
        theta1 = np.arctan2(-(r0[:, 2] @ y_l), -(r0[:, 1] @ y_l))
        g3 = np.cross(-c, y_l)
        theta2 = np.arctan2(-(c @ u), g3 @ u)
        q[ARM_NV + 3 * i: ARM_NV + 3 * i + 3] = (theta1, theta2, length)
    return q


def constraint_jacobian(ref: ExactRef, q: np.ndarray) -> np.ndarray:
    """9 x 15: d(s_piston - s_platform)/dv, world frame, for the three legs."""
    pin.computeJointJacobians(ref.model, ref.data, q)
    pin.updateFramePlacements(ref.model, ref.data)
    rows = []
    for i in range(3):
        jp = pin.getFrameJacobian(ref.model, ref.data, ref.piston_points[i], LWA)[:3]
        jb = pin.getFrameJacobian(ref.model, ref.data, ref.platform_points[i], LWA)[:3]
        rows.append(jp - jb)
    return np.vstack(rows)


def constraint_residual(ref: ExactRef, q: np.ndarray) -> np.ndarray:
    pin.framesForwardKinematics(ref.model, ref.data, q)
    return np.concatenate([ref.data.oMf[ref.piston_points[i]].translation
                           - ref.data.oMf[ref.platform_points[i]].translation for i in range(3)])


def constraint_drift(ref: ExactRef, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The classical accelerations of the residuals at zero joint accelerations (9)."""
    pin.forwardKinematics(ref.model, ref.data, q, v, np.zeros(NV))
    pin.updateFramePlacements(ref.model, ref.data)
    out = []
    for i in range(3):
        ap = pin.getFrameClassicalAcceleration(ref.model, ref.data, ref.piston_points[i], LWA).linear
        ab = pin.getFrameClassicalAcceleration(ref.model, ref.data, ref.platform_points[i], LWA).linear
        out.append(ap - ab)
    return np.concatenate(out)


def selection(ref: ExactRef, q: np.ndarray) -> np.ndarray:
    """S = d v_full / d xdot (15 x 6) at the consistent configuration q."""
    jc = constraint_jacobian(ref, q)
    s = np.zeros((NV, ARM_NV))
    s[:ARM_NV] = np.eye(ARM_NV)
    s[ARM_NV:] = -np.linalg.solve(jc[:, ARM_NV:], jc[:, :ARM_NV])
    return s


def full_state(ref: ExactRef, x, xdot) -> tuple[np.ndarray, np.ndarray]:
    q = full_configuration(ref, x)
    return q, selection(ref, q) @ np.asarray(xdot, float)


def full_acceleration(ref: ExactRef, q: np.ndarray, v: np.ndarray, y) -> np.ndarray:
    """a_full for xddot = y: the legs' accelerations keep the loops closed (Jc a + drift = 0)."""
    jc = constraint_jacobian(ref, q)
    drift = constraint_drift(ref, q, v)
    a = np.zeros(NV)
    a[:ARM_NV] = y
    a[ARM_NV:] = -np.linalg.solve(jc[:, ARM_NV:], jc[:, :ARM_NV] @ np.asarray(y, float) + drift)
    return a


def full_mass_matrix(ref: ExactRef, q: np.ndarray) -> np.ndarray:
    m = pin.crba(ref.model, ref.data, q)
    return np.triu(m) + np.triu(m, 1).T


def mass_matrix(ref: ExactRef, x) -> np.ndarray:
    q = full_configuration(ref, x)
    s = selection(ref, q)
    return s.T @ full_mass_matrix(ref, q) @ s


def gravity(ref: ExactRef, x) -> np.ndarray:
    q = full_configuration(ref, x)
    return selection(ref, q).T @ pin.computeGeneralizedGravity(ref.model, ref.data, q)


def inverse_dynamics(ref: ExactRef, x, xdot, y) -> np.ndarray:
    """B y + C xdot + g = S^T (M a_full + nle) (the loop forces do no work on S)."""
    q, v = full_state(ref, x, xdot)
    a = full_acceleration(ref, q, v, y)
    s = selection(ref, q)
    return s.T @ pin.rnea(ref.model, ref.data, q, v, a)


def kkt_forward(ref: ExactRef, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(a_full, lambda) of the closed chain: M a + nle = tau + Jc^T lambda, Jc a + drift = 0."""
    m = full_mass_matrix(ref, q)
    nle = pin.nonLinearEffects(ref.model, ref.data, q, v)
    jc = constraint_jacobian(ref, q)
    drift = constraint_drift(ref, q, v)
    k = np.zeros((NV + 9, NV + 9))
    k[:NV, :NV] = m
    k[:NV, NV:] = jc.T
    k[NV:, :NV] = jc
    sol = np.linalg.solve(k, np.concatenate([tau - nle, -drift]))
    return sol[:NV], -sol[NV:]


def forward_dynamics(ref: ExactRef, x, xdot, gamma) -> np.ndarray:
    """xddot from the KKT system on the full tree, gamma on the arm joints, legs passive."""
    q, v = full_state(ref, x, xdot)
    tau = np.zeros(NV)
    tau[:ARM_NV] = gamma
    return kkt_forward(ref, q, v, tau)[0][:ARM_NV]


def constraint_models(ref: ExactRef, reference_frame=pin.ReferenceFrame.LOCAL) -> list:
    """Pinocchio's own loop-closure models: CONTACT_3D between each piston origin and b_i."""
    out = []
    for i in range(3):
        b = ref.model.frames[ref.platform_points[i]].placement
        cm = pin.RigidConstraintModel(pin.ContactType.CONTACT_3D, ref.model, ref.piston_joints[i],
                                      pin.SE3.Identity(), ref.platform_joint, b, reference_frame)
        out.append(cm)
    return out


def forward_dynamics_pinocchio(ref: ExactRef, x, xdot, gamma, reference_frame=pin.ReferenceFrame.LOCAL):
    """The same through pin.constraintDynamics (mu = 0, one iteration: the plain KKT solve)."""
    q, v = full_state(ref, x, xdot)
    tau = np.zeros(NV)
    tau[:ARM_NV] = gamma
    models = constraint_models(ref, reference_frame)
    datas = [cm.createData() for cm in models]
    data = ref.model.createData()
    pin.initConstraintDynamics(ref.model, data, models, datas)
    settings = pin.ProximalSettings(1e-14, 0.0, 1)
    return pin.constraintDynamics(ref.model, data, q, v, tau, models, datas, settings)[:ARM_NV]


def energy(ref: ExactRef, x, xdot) -> tuple[float, float]:
    """(T, U): kinetic energy and potential energy (U up to a constant)."""
    q, v = full_state(ref, x, xdot)
    t = 0.5 * v @ full_mass_matrix(ref, q) @ v
    u = pin.computePotentialEnergy(ref.model, ref.data, q)
    return float(t), float(u)
