"""Euler angles for the classical rotational impedance, the baseline of docs/impedance.md.

A convention names three axes ``a_1 a_2 a_3`` of the moving frame: ``R(phi) = R_a1(phi_1)
R_a2(phi_2) R_a3(phi_3)`` (``"zyz"``: ``R_z R_y R_z``; ``"zyx"``: ``R_z R_y R_x``, yaw-pitch-roll).

The rate map ``T(phi)`` gives the angular velocity of ``R(phi)`` in the frame it is expressed
in, ``omega = T(phi) phidot`` with ``Rdot = S(omega) R``. Composing the three elementary
rotations, each turns about its own axis carried by the ones before it:
``omega = a_1 phidot_1 + R_a1(phi_1) a_2 phidot_2 + R_a1(phi_1) R_a2(phi_2) a_3 phidot_3``
(Siciliano, Sciavicco, Villani, Oriolo, *Robotics*, eq. (3.64) for ZYZ). Its determinant is
``-sin phi_2`` for ZYZ (singular at ``phi_2 = 0``: at the identity itself) and ``-cos phi_2`` for
ZYX (singular at ``phi_2 = +-pi/2``).

A moment ``mu`` (in the same frame as omega) does the power ``mu . omega = (T^T mu) . phidot``,
so ``T^T(phi) mu`` is the generalized force conjugate to ``phi``: the classical impedance
``M_o phiddot + D_o phidot + K_o phi = T^T(phi) mu`` (Caccavale, Natale, Siciliano, Villani,
IEEE Trans. Robot. Autom. 15(2), 1999, the Euler-angle form that their angle/axis forms replace).
"""

from __future__ import annotations

import casadi as ca

from tricept.derive.kinematics import rot_x, rot_y, rot_z

SX = ca.SX

_ROT = {"x": rot_x, "y": rot_y, "z": rot_z}
_AXIS = {"x": ca.DM([1, 0, 0]), "y": ca.DM([0, 1, 0]), "z": ca.DM([0, 0, 1])}
CONVENTIONS: tuple[str, ...] = ("zyz", "zyx")


def _axes(convention: str) -> str:
    if convention not in CONVENTIONS:
        raise ValueError(f"Euler convention must be one of {', '.join(CONVENTIONS)}, got {convention!r}")
    return convention


def euler_rotation(convention: str, phi: SX) -> SX:
    """``R(phi) = R_a1(phi_1) R_a2(phi_2) R_a3(phi_3)``, rad."""
    a = _axes(convention)
    return ca.mtimes(ca.mtimes(_ROT[a[0]](phi[0]), _ROT[a[1]](phi[1])), _ROT[a[2]](phi[2]))


def euler_rate_map(convention: str, phi: SX) -> SX:
    """``T(phi)`` (3x3), ``omega = T(phi) phidot``: column k is the axis of ``phi_k`` carried by
    the rotations before it. Independent of ``phi_3``."""
    a = _axes(convention)
    r_1 = _ROT[a[0]](phi[0])
    r_12 = ca.mtimes(r_1, _ROT[a[1]](phi[1]))
    return ca.horzcat(_AXIS[a[0]], ca.mtimes(r_1, _AXIS[a[1]]), ca.mtimes(r_12, _AXIS[a[2]]))


def euler_rate_map_dot_rate(convention: str, phi: SX, phidot: SX) -> SX:
    """``Tdot(phi, phidot) phidot``, the velocity-product term of ``omegadot = T phiddot +
    Tdot phidot``."""
    return ca.jtimes(ca.mtimes(euler_rate_map(convention, phi), phidot), phi, phidot)


def euler_impedance(convention: str, phi: SX, phidot: SX) -> list[SX]:
    """What one step of the Euler-angle impedance needs: ``R(phi)``, ``T(phi)`` and
    ``Tdot phidot``."""
    return [euler_rotation(convention, phi), euler_rate_map(convention, phi),
            euler_rate_map_dot_rate(convention, phi, phidot)]
