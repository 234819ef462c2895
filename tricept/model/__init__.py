"""The model layer, the foundation: the model file (its dataclasses, loader and validation), exact
arithmetic on its numbers, pose numerics, sampling within limits and the integrator's stability.

It imports the standard library, numpy and ``tricept.errors`` only: nothing of the derivations,
the code generator, files other than the model's own, or the native harness. The loader's names
are re-exported here, so ``from tricept.model import Model, load_model`` reads as before.
"""

from tricept.model.loader import (BODY_NAMES, CALIBRATION_KEYS, CARDAN_HOME_MARGIN_DEG,  # noqa: F401
                                  CARDAN_SINGULAR_DEG, CARDAN_UNIT_TOL, DEFAULT_HOME_Q5, EXACT_LEG_KEYS, NAME_PATTERN,
                                  PASSIVE_LIMIT_KEYS, SHIPPED_MODEL, Body, Calibration, ExactLegs, Geometry, Interval,
                                  Legs, Limits, Model, Vec3, cache_key, cardan_angles_deg, check_within_limits,
                                  content_hash, default_home, leg_lengths, leg_limit_problems, limit_problems,
                                  load_model, parse_model, passive_limit_problems)

__all__ = [
    "BODY_NAMES",
    "PASSIVE_LIMIT_KEYS",
    "EXACT_LEG_KEYS",
    "CARDAN_UNIT_TOL",
    "CARDAN_HOME_MARGIN_DEG",
    "CARDAN_SINGULAR_DEG",
    "DEFAULT_HOME_Q5",
    "CALIBRATION_KEYS",
    "NAME_PATTERN",
    "SHIPPED_MODEL",
    "Vec3",
    "Interval",
    "Body",
    "Geometry",
    "Limits",
    "ExactLegs",
    "Legs",
    "Calibration",
    "Model",
    "leg_lengths",
    "parse_model",
    "default_home",
    "cardan_angles_deg",
    "leg_limit_problems",
    "limit_problems",
    "passive_limit_problems",
    "check_within_limits",
    "cache_key",
    "content_hash",
    "load_model",
]
