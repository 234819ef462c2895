"""Evaluate the mass matrix B(x) of a model, notebook style (docs/python.md, example 1)."""

import casadi as ca
import numpy as np

import tricept

robot = tricept.load_model()  # the shipped model; tricept.load_model("my_robot.toml") for yours
print(robot.name, "has", len(robot.function_names()), "functions:", ", ".join(robot.function_names()))

B = robot.function("mass_matrix")  # a casadi.Function: x (6) -> B (6x6)
print(B)

x = np.array(robot.home)  # (alpha, beta, r, q4, q5, q6): rad, rad, m, rad, rad, rad
Bx = np.array(B(x))
print(np.array2string(Bx, precision=4, suppress_small=True))
eig = np.linalg.eigvalsh(Bx)
print("eigenvalues of B at home:", np.array2string(eig, precision=4))
assert np.allclose(Bx, Bx.T) and eig.min() > 0  # symmetric positive definite

# The kinetic energy of the energy function is 1/2 xdot^T B xdot.
xdot = np.array([0.1, -0.2, 0.05, 0.3, 0.0, -0.1])
T, U = robot.function("energy")(x, xdot)
assert abs(float(T) - 0.5 * xdot @ Bx @ xdot) < 1e-12
print(f"T = {float(T):.6f} J, U = {float(U):.4f} J")

# A model file with the exact leg keys also has the exact model (legs as rigid bodies, spec 3b).
if robot.legs.exact is not None:
    B_exact = np.array(robot.function("exact_mass_matrix")(x))
    print(f"the legs' own inertia changes B by {np.linalg.norm(B_exact - Bx) / np.linalg.norm(B_exact):.1%} at home")

# Called with symbols, the same Function expands into an expression: here the sensitivity of
# the inertia about the alpha axis, B[0, 0], to the pose.
x_sym = ca.SX.sym("x", 6)
dB00 = ca.Function("dB00", [x_sym], [ca.jacobian(B(x_sym)[0, 0], x_sym)])
print("d B[0,0] / dx at home:", np.array2string(np.array(dB00(x)).ravel(), precision=4, suppress_small=True))
