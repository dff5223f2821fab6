"""The measurement stage: what the controller sees of the true state, with noise and delay.

The controller measures the state of ``delay_steps`` control steps ago (a ring buffer of
the true states) plus the Gaussian noise of ``noise`` (made before the loop, one row per
control step, reproducible from ``noise.seed``). No noise and no delay: the measurement
is the true state, and the controller may re-use the plant's trigonometry
(:attr:`Measurement.exact`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .jit import stage


class Measurement(NamedTuple):
    """The sensor, one typed record. Built by :func:`orbitland_viz.loop.build.measurement`."""

    #: (n_steps + 1, 12) the noise added at each control step; (0, 12) without noise
    noise: np.ndarray
    #: the controller measures the state of this many control steps ago
    delay_steps: int
    #: no noise and no delay: the measured state is the true one
    exact: bool


@stage
def new_ring(sensor, x0):
    """The ring of true states: slot k % (delay+1) gets s_k, and the slot after it holds
    s_{k−delay} (the initial state before that)."""
    ring = np.empty((sensor.delay_steps + 1, 12))
    for i in range(sensor.delay_steps + 1):
        for j in range(12):
            ring[i, j] = x0[j]
    return ring


@stage
def measure(sensor, ring, s, k, out):
    """out = the state measured at step k, from the true state s (kept in ``ring``)."""
    n_delay = sensor.delay_steps
    use_noise = sensor.noise.shape[0] > 0
    if n_delay > 0:
        slot = k % (n_delay + 1)
        for j in range(12):
            ring[slot, j] = s[j]
        old = (k + 1) % (n_delay + 1)
        for j in range(12):
            out[j] = ring[old, j] + (sensor.noise[k, j] if use_noise else 0.0)
    else:
        for j in range(12):
            out[j] = s[j] + (sensor.noise[k, j] if use_noise else 0.0)
