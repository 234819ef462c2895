"""The analysis layer: studies that run the native harness and plot: the workspace, the direct
kinematics' solution maps, the exact-model study, the impedance study, and the result plots.

It may import every layer below it (model, derive, codegen, io, native); not ident, bench or the
application.
"""
