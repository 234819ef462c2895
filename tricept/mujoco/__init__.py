"""MuJoCo export: the robot's closed chain as an MJCF model (``tricept export mjcf``), and the
MuJoCo state of a configuration, so that MuJoCo can serve as an independent reference for the
derived dynamics (docs/mujoco.md); :mod:`tricept.mujoco.plant` steps it as the plant of a
simulation (``simulation.plant = "mujoco"``) with the harness's C controller in the loop.

Layer: beside ``tricept.analysis`` (neither imports the other); it may import the model,
derive, codegen, io and native layers. The ``mujoco`` package itself is imported only inside the
functions that need it, so ``import tricept`` works without it; where it is missing they raise
:class:`tricept.errors.InputError` naming ``pip install mujoco``. :func:`tricept.mujoco.mjcf.mjcf_xml`
needs only numpy.
"""
