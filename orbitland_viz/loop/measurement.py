"""The measurement stage: what the controller sees of the true state, with noise and delay.

The controller measures the state of ``delay_steps`` control steps ago (a ring buffer of
the true states) plus the Gaussian noise of ``noise`` (made before the loop, one row per
control step, reproducible from ``noise.seed``). No noise and no delay: the measurement
is the true state, and the controller may re-use the plant's trigonometry
(:attr:`Measurement.exact`).
"""

from __future__ import annotations

from typing import NamedTuple

from .jit import stage


class Measurement(NamedTuple):
    """The sensor, one typed record. Built by :func:`orbitland_viz.loop.build.measurement`;
    its noise, (n_steps + 1, 12) or (0, 12) without noise, travels beside it
    (``LoopRecords.noise``)."""

    #: the controller measures the state of this many control steps ago
    delay_steps: int
    #: no noise and no delay: the measured state is the true one
    exact: bool


@stage
def start(ring, x0):
    """Fill the ring of true states, (delay + 1, 12): slot k % (delay+1) gets s_k, and the
    slot after it holds s_{k−delay} (the initial state before that)."""
    for i in range(ring.shape[0]):
        for j in range(12):
            ring[i, j] = x0[j]


@stage
def measure(sensor, noise, ring, s, k, out):
    """out = the state measured at step k, from the true state s (kept in ``ring``)."""
    n_delay = sensor.delay_steps
    use_noise = noise.shape[0] > 0
    if n_delay > 0:
        slot = k % (n_delay + 1)
        for j in range(12):
            ring[slot, j] = s[j]
        old = (k + 1) % (n_delay + 1)
        for j in range(12):
            out[j] = ring[old, j] + (noise[k, j] if use_noise else 0.0)
    else:
        for j in range(12):
            out[j] = s[j] + (noise[k, j] if use_noise else 0.0)
