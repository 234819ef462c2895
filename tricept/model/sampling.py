"""Random configurations inside a model's limits, for tests and benchmarks."""

from __future__ import annotations

import numpy as np

from tricept.model import Model, leg_lengths, pose

# alpha and beta have no limits of their own: the leg strokes bound them. The box is the whole
# branch cos(beta) > 0 of the spherical coordinates; rejection against the limits does the rest.
TILT_BOX = 1.5  # rad


def random_configurations(model: Model, n: int, rng: np.random.Generator,
                          min_abs_sin_q5: float = 0.0, margin: float = 0.0) -> np.ndarray:
    """``n`` configurations x (rows) with legs, r, wrist and passive joints inside the limits.

    ``margin`` (m or rad) keeps every limited coordinate that far inside its interval (and every
    passive joint's swing from home that far below ``limits.cardan`` or ``limits.spherical``);
    ``min_abs_sin_q5`` keeps the wrist away from its singular set ``sin q5 = 0``.
    """
    lim = model.limits
    out = []
    attempts = 0
    while len(out) < n:
        attempts += 1
        if attempts > 10000 * max(n, 1):
            raise RuntimeError(f"{model.name}: could not sample {n} configurations inside the limits")
        x = np.empty(6)
        x[:2] = rng.uniform(-TILT_BOX, TILT_BOX, 2)
        x[2] = rng.uniform(lim.radial_length[0] + margin, lim.radial_length[1] - margin)
        for i, (lo, hi) in enumerate(lim.wrist):
            x[3 + i] = rng.uniform(lo + margin, hi - margin)
        if abs(np.sin(x[4])) < min_abs_sin_q5:
            continue
        q = leg_lengths(model.geometry, tuple(x[:3]))
        if np.all(q >= lim.leg_length[0] + margin) and np.all(q <= lim.leg_length[1] - margin) and \
                passive_within(model, x[:3], margin):
            out.append(x)
    return np.array(out)


def passive_within(model: Model, x_p, margin: float = 0.0) -> bool:
    """Whether every Cardan and spherical joint at ``x_p`` has swung at least ``margin`` (rad)
    less than ``limits.cardan`` and ``limits.spherical`` from home (True without them)."""
    lim = model.limits
    if lim.cardan is None and lim.spherical is None:
        return True
    cardan, spherical = pose.passive_angles(model.geometry, model.home[:3], x_p)
    return all(bound is None or bool(np.all(angles <= bound - margin))
               for bound, angles in ((lim.cardan, cardan), (lim.spherical, spherical)))


def function_inputs(x: np.ndarray, fk, ik, rng: np.random.Generator,
                    pi_b: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """A valid value for every input port of the generated functions (codegen/table.py), by
    port name, at configuration ``x``: the tool pose and leg lengths from ``fk`` and ``ik``
    (callables of the generated ``fk`` and ``ik``), velocities, accelerations and forces of a
    realistic size, unit quaternions, a positive definite stiffness. Matrices are flattened in
    column-major order, as the generated code stores them. The one sampler of the tests and
    benchmarks: a new input port needs a line here, and a caller that meets an unknown port
    fails naming it (:func:`inputs_of`). ``pi_b``, the model's base parameters, is perturbed by
    up to 10 % for the ``*_param`` functions' input; a payload is 0.5 to 3 kg off the flange."""
    p_e, r_e = (np.array(v, dtype=float).ravel(order="F") for v in fk(x))
    q_p = np.array(ik(x[:3]), dtype=float).ravel()
    quat = rng.normal(size=4)
    a = rng.normal(size=(3, 3))
    extra = {} if pi_b is None else {"pi_b": np.asarray(pi_b, float) * rng.uniform(0.9, 1.1, len(pi_b))}
    payload_mass = rng.uniform(0.5, 3.0)
    extra.update({"mass": np.array([payload_mass]), "com": rng.uniform(-0.05, 0.05, 3) + [0.0, 0.0, 0.1],
                  "inertia": np.concatenate([rng.uniform(0.002, 0.01, 3), rng.uniform(-5e-4, 5e-4, 3)])})
    # The control step's: a wrench, a desired motion near the tool's pose, an impedance
    # deviation and gains about the controller's defaults (th_ctrl_default_params), dt 1 ms.
    def near_unit(scale):
        q = np.concatenate([[1.0], rng.normal(scale=scale, size=3)])
        return q / np.linalg.norm(q)

    desired_quat = pose.quat_mul(pose.rot_to_quat(r_e.reshape((3, 3), order="F")), near_unit(0.1))
    defaults = {"kp_position": 2500, "kd_position": 100, "kp_orientation": 2500, "kd_orientation": 100, "mass": 5,
                "damping": 300, "stiffness": 1000, "rot_mass": 0.5, "rot_damping": 20, "rot_stiffness": 50}
    extra.update({"h": np.concatenate([rng.uniform(-50, 50, 3), rng.uniform(-5, 5, 3)]),
                  "d_p": p_e + rng.uniform(-0.01, 0.01, 3), "d_quat": desired_quat,
                  **{f"d_{n}": rng.uniform(-0.2, 0.2, 3) for n in ("v", "a", "w", "wdot")},
                  "dp": rng.uniform(-0.01, 0.01, 3), "dv": rng.uniform(-0.01, 0.01, 3), "q_dc": near_unit(0.05),
                  "dw": rng.uniform(-0.1, 0.1, 3), "par_dt": np.array([1e-3]),
                  **{f"par_{n}": v * rng.uniform(0.5, 2.0, 3) for n, v in defaults.items()}})
    return {**extra, "x": np.asarray(x, dtype=float), "x_p": np.asarray(x[:3], dtype=float), "xdot": rng.uniform(-1, 1, 6),
            "y": rng.uniform(-5, 5, 6), "gamma": rng.uniform(-100, 100, 6), "gamma_ext": rng.uniform(-100, 100, 6),
            "q_pd": q_p + rng.uniform(-1e-3, 1e-3, 3), "qdot_pd": rng.uniform(-0.1, 0.1, 3),
            "gain": np.array([500.0]), "p_e": p_e, "R_e": r_e,
            "quat": quat / np.linalg.norm(quat), "K_o": (50 * (a @ a.T) + np.eye(3)).ravel(order="F"),
            "phi": rng.uniform(-np.pi, np.pi, 3), "phidot": rng.uniform(-2, 2, 3)}


def inputs_of(spec, values: dict[str, np.ndarray], shaped: bool = False) -> list[np.ndarray]:
    """The inputs of the table row ``spec`` from :func:`function_inputs`'s ``values``, flat or
    (``shaped``) as ``rows x cols`` matrices for a casadi.Function."""
    out = []
    for port in spec.inputs:
        if port.name not in values:
            raise KeyError(f"tricept.model.sampling.function_inputs has no sampler for input port '{port.name}' "
                           f"of {spec.suffix}: add one")
        v = values[port.name]
        out.append(np.reshape(v, (port.rows, port.cols), order="F") if shaped else v)
    return out
