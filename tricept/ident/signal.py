"""Zero-phase low-pass filtering and differentiation of sampled signals, numpy only.

Used by ``tricept identify`` (docs/identification.md) to get velocities and accelerations from
measured positions and to give the measured forces the same filter.

- :func:`butterworth_sos`: a digital Butterworth low-pass of order ``n`` designed by the bilinear
  transform with the cutoff pre-warped, so that its magnitude is exactly
  ``|H(f)| = 1 / sqrt(1 + (tan(pi f / fs) / tan(pi fc / fs))^(2 n))`` (:func:`butterworth_gain`),
  ``1/sqrt(2)`` at ``fc``. It is a cascade of second-order sections (and one first-order one for
  an odd order), each scaled to unit gain at DC, so that low cutoffs (``fc / fs`` of 1e-3) keep
  their accuracy. :func:`sosfilt` runs the cascade block by block through its state space
  (numpy matrix products, no Python loop over samples).
- :func:`filtfilt`: the filter run forward, then backward over the result, so the phase cancels
  (zero phase, magnitude ``|H|^2``, an effective order ``2 n``). Before filtering, each end of
  the signal is extended by odd reflection about its end sample (``2 x[0] - x[k]``), which
  continues the value and the slope; each pass starts in the steady state of its first sample.
  What is left of the edge transient is the bend in the second derivative at the reflection:
  :func:`edge_samples` is how many samples to drop at each end.
- :func:`central_differences`: first and second derivatives of the interior samples.
"""

from __future__ import annotations

import math

import numpy as np

DEFAULT_ORDER = 4
# Samples dropped at each end after filtfilt: EDGE_PERIODS periods of the cutoff. The second
# derivative of an odd reflection bends at the end sample; the order-4 filter's response to that
# bend (twice the end acceleration) has decayed below 3e-4 of the acceleration amplitude after 3
# periods of the cutoff (tests/ident/test_identify.py).
EDGE_PERIODS = 3.0


def butterworth_sos(cutoff: float, fs: float, order: int = DEFAULT_ORDER) -> np.ndarray:
    """Second-order sections ``[b0, b1, b2, 1, a1, a2]`` (rows) of the digital Butterworth
    low-pass with cutoff ``cutoff`` (Hz, -3 dB) at sample rate ``fs`` (Hz); each section has
    unit DC gain. Needs ``0 < cutoff < fs / 2``."""
    if not 0.0 < cutoff < 0.5 * fs:
        raise ValueError(f"cutoff {cutoff} Hz must be in (0, fs/2) = (0, {0.5 * fs:g}) Hz")
    if order < 1:
        raise ValueError(f"order {order} must be at least 1")
    warped = 2.0 * fs * math.tan(math.pi * cutoff / fs)  # analog cutoff, rad/s
    sections = []
    for k in range(1, order // 2 + 1):  # one pole of each conjugate pair, upper half plane
        s = warped * np.exp(1j * math.pi * (2 * k + order - 1) / (2 * order))
        z = (2.0 * fs + s) / (2.0 * fs - s)
        a1, a2 = -2.0 * z.real, abs(z) ** 2
        g = (1.0 + a1 + a2) / 4.0  # numerator (1 + z^-1)^2 scaled to unit DC gain
        sections.append([g, 2.0 * g, g, 1.0, a1, a2])
    if order % 2:
        z = (2.0 * fs - warped) / (2.0 * fs + warped)  # the real pole s = -warped
        g = (1.0 - z) / 2.0
        sections.append([g, g, 0.0, 1.0, -z, 0.0])
    return np.array(sections)


def butterworth_gain(f, cutoff: float, fs: float, order: int = DEFAULT_ORDER) -> np.ndarray:
    """The analytic magnitude ``|H(f)|`` of :func:`butterworth_sos` (one pass)."""
    ratio = np.tan(np.pi * np.asarray(f, float) / fs) / math.tan(math.pi * cutoff / fs)
    return 1.0 / np.sqrt(1.0 + ratio ** (2 * order))


def sos_response(sos: np.ndarray, f, fs: float) -> np.ndarray:
    """The complex frequency response of the sections at ``f`` (Hz)."""
    zi = np.exp(-2j * np.pi * np.asarray(f, float) / fs)
    h = np.ones_like(zi)
    for b0, b1, b2, _, a1, a2 in sos:
        h = h * (b0 + b1 * zi + b2 * zi ** 2) / (1.0 + a1 * zi + a2 * zi ** 2)
    return h


def state_space(sos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """``(A, B, C, D)`` of the cascade of sections, each in transposed direct form II
    (``y = b0 u + z1``, ``z1' = b1 u - a1 y + z2``, ``z2' = b2 u - a2 y``)."""
    a_m = np.zeros((0, 0))
    b_m, c_m, d = np.zeros(0), np.zeros(0), 1.0
    for b0, b1, b2, _, a1, a2 in sos:
        a_i = np.array([[-a1, 1.0], [-a2, 0.0]])
        b_i = np.array([b1 - a1 * b0, b2 - a2 * b0])
        c_i = np.array([1.0, 0.0])
        n = len(b_m)
        # Series: this section's input is the cascade's output so far.
        a_m = np.block([[a_m, np.zeros((n, 2))], [np.outer(b_i, c_m), a_i]])
        b_m = np.concatenate([b_m, b_i * d])
        c_m = np.concatenate([b0 * c_m, c_i])
        d = b0 * d
    return a_m, b_m, c_m, d


BLOCK = 64  # samples per block of the block-wise state-space filter


def sosfilt(sos: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Filter ``x`` (samples along axis 0, any trailing axes) through the sections, starting in
    the steady state of the first sample. Computed block by block (BLOCK samples) from the
    cascade's state space, ``y_block = O z + T u_block``, ``z' = A^L z + R u_block``: the same
    numbers as the sample-by-sample recursion, to rounding, in a few matrix products."""
    x = np.asarray(x, dtype=float)
    shape = x.shape
    u = x.reshape(shape[0], -1)
    a_m, b_m, c_m, d = state_space(sos)
    n_s = len(b_m)
    steps = min(BLOCK, shape[0])
    # O (steps x n_s): C A^k; T (steps x steps): D on the diagonal, C A^(i-j-1) B below;
    # R (n_s x steps): A^(steps-1-j) B; A^steps.
    powers = [np.eye(n_s)]
    for _ in range(steps):
        powers.append(a_m @ powers[-1])
    obs = np.array([c_m @ p for p in powers[:steps]])
    markov = np.concatenate([[d], [c_m @ p @ b_m for p in powers[:steps - 1]]])
    toeplitz = np.zeros((steps, steps))
    for k in range(steps):
        toeplitz[k:, k] = markov[:steps - k]
    reach = np.column_stack([powers[steps - 1 - j] @ b_m for j in range(steps)])
    a_block = powers[steps]
    z = np.linalg.solve(np.eye(n_s) - a_m, b_m)[:, None] * u[0][None, :]  # steady state at u[0]
    y = np.empty_like(u)
    for start in range(0, shape[0], steps):
        blk = u[start:start + steps]
        k = len(blk)
        y[start:start + k] = obs[:k] @ z + toeplitz[:k, :k] @ blk
        if k == steps:
            z = a_block @ z + reach @ blk
    return y.reshape(shape)


def pad_length(cutoff: float, fs: float, n: int) -> int:
    """Samples of odd reflection added at each end: three periods of the cutoff, at most n - 1."""
    return int(min(n - 1, math.ceil(3.0 * fs / cutoff)))


def edge_samples(cutoff: float, fs: float) -> int:
    """Samples to drop at each end after :func:`filtfilt` (EDGE_PERIODS periods of the cutoff)."""
    return int(math.ceil(EDGE_PERIODS * fs / cutoff))


def filtfilt(x: np.ndarray, cutoff: float, fs: float, order: int = DEFAULT_ORDER) -> np.ndarray:
    """Zero-phase Butterworth low-pass of ``x`` along axis 0 (module notes): odd reflection of
    :func:`pad_length` samples at each end, forward and backward passes of
    :func:`butterworth_sos`. Magnitude ``butterworth_gain(f)**2``, no phase shift."""
    x = np.asarray(x, dtype=float)
    n = x.shape[0]
    if n < 2:
        raise ValueError("filtfilt needs at least 2 samples")
    sos = butterworth_sos(cutoff, fs, order)
    p = pad_length(cutoff, fs, n)
    front = 2.0 * x[0] - x[p:0:-1]
    back = 2.0 * x[-1] - x[-2:-p - 2:-1]
    ext = np.concatenate([front, x, back], axis=0)
    y = sosfilt(sos, ext)
    y = sosfilt(sos, y[::-1])[::-1]
    return y[p:p + n]


def central_differences(x: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(xdot, xddot)`` at samples ``1 .. n-2`` of ``x`` (axis 0) by central differences:
    ``(x[k+1] - x[k-1]) / (2 dt)`` and ``(x[k+1] - 2 x[k] + x[k-1]) / dt^2`` (errors
    ``(w dt)^2 / 6`` and ``(w dt)^2 / 12`` relative, for a sine of ``w`` rad/s)."""
    x = np.asarray(x, dtype=float)
    return (x[2:] - x[:-2]) / (2.0 * dt), (x[2:] - 2.0 * x[1:-1] + x[:-2]) / dt ** 2
