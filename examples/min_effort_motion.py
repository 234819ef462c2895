"""A minimum-effort point-to-point motion with casadi.Opti and the model's dynamics
(docs/python.md, example 2).

Direct transcription on N intervals of constant acceleration: the decision variables are the
states x_k, xdot_k and accelerations y_k; the actuator forces tau_k = J^T gamma_k follow from the
inverse dynamics gamma_k = B y_k + C xdot_k + g. The cost is the integral of tau^T W tau (legs in
N, wrist in N m, W weighs the wrist torques up to the same scale); the leg lengths stay inside
the model's limits. The generated functions are SX Functions: called on Opti's MX variables,
each one becomes a single node of the problem, with exact derivatives.
"""

import casadi as ca
import numpy as np

import tricept

robot = tricept.load_model()
inverse_dynamics = robot.function("inverse_dynamics")  # (x, xdot, y) -> gamma
actuator_forces = robot.function("actuator_forces")  # (x, gamma) -> tau
leg_lengths = robot.function("ik")  # x_p -> q_p

N, duration = 30, 1.2  # intervals, s
h = duration / N
start = np.array(robot.home)
goal = start + np.array([0.12, -0.10, 0.08, 0.4, 0.2, -0.5])
weight = ca.DM([1, 1, 1, 100, 100, 100])
lo, hi = robot.limits.leg_length

opti = ca.Opti()
X, V, Y = opti.variable(6, N + 1), opti.variable(6, N + 1), opti.variable(6, N)
effort = 0
for k in range(N):
    opti.subject_to(X[:, k + 1] == X[:, k] + h * V[:, k] + 0.5 * h * h * Y[:, k])
    opti.subject_to(V[:, k + 1] == V[:, k] + h * Y[:, k])
    tau = actuator_forces(X[:, k], inverse_dynamics(X[:, k], V[:, k], Y[:, k]))
    effort += h * ca.sumsqr(ca.sqrt(weight) * tau)
    opti.subject_to(opti.bounded(lo, leg_lengths(X[:3, k + 1]), hi))
opti.subject_to([X[:, 0] == start, V[:, 0] == 0, X[:, N] == goal, V[:, N] == 0])
opti.minimize(effort)
s = np.linspace(0, 1, N + 1)
opti.set_initial(X, np.outer(start, 1 - s) + np.outer(goal, s))
opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
sol = opti.solve()

taus = np.array([np.array(actuator_forces(sol.value(X[:, k]), inverse_dynamics(
    sol.value(X[:, k]), sol.value(V[:, k]), sol.value(Y[:, k])))).ravel() for k in range(N)])
print(f"effort {sol.value(effort):.1f}, peak leg force {np.abs(taus[:, :3]).max():.1f} N, "
      f"peak wrist torque {np.abs(taus[:, 3:]).max():.2f} N m")
assert np.allclose(sol.value(X[:, N]), goal, atol=1e-8)
legs = np.array([np.array(leg_lengths(sol.value(X[:3, k]))).ravel() for k in range(N + 1)])
assert legs.min() >= lo - 1e-8 and legs.max() <= hi + 1e-8
print(f"leg lengths stay within [{legs.min():.3f}, {legs.max():.3f}] m of limits [{lo}, {hi}]")
