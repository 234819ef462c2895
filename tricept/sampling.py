"""Random configurations inside a model's limits, for tests and benchmarks."""

from __future__ import annotations

import numpy as np

from tricept.model import Model, leg_lengths

# alpha and beta have no limits of their own: the leg strokes bound them. The box is the whole
# branch cos(beta) > 0 of the spherical coordinates; rejection against the limits does the rest.
TILT_BOX = 1.5  # rad


def random_configurations(model: Model, n: int, rng: np.random.Generator,
                          min_abs_sin_q5: float = 0.0, margin: float = 0.0) -> np.ndarray:
    """``n`` configurations x (rows) with legs, r and wrist inside the limits.

    ``margin`` (m or rad) keeps every limited coordinate that far inside its interval;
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
        if np.all(q >= lim.leg_length[0] + margin) and np.all(q <= lim.leg_length[1] - margin):
            out.append(x)
    return np.array(out)
