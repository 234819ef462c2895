"""The benchmark layer: the host bench against Pinocchio, the exact model's anchor, the Cortex-M4F
bench and the warm-command bench (``tricept bench``).

It may import every layer below it; not ident or the application.
"""
