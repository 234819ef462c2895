"""The native layer: building the C harness for a model (cached by content), the ctypes binding to
it, and the runs that go through it: closed-loop direct kinematics, simulation, direct kinematics.

It may import the model, derive, codegen and io layers; nothing above it.
"""
