"""orbitland_viz: orbital stabilization of a VToL UAV landing on an oscillating platform.

The GUI-free core, in the order data flows::

    scenario = orbitland_viz.presets.get("paper-case1")   # Scenario (validated)
    d = orbitland_viz.design(scenario)                      # constraints → (17) → (21)
    r = orbitland_viz.run(scenario)                         # (14), (22) + plant (28)

The dashboard lives in :mod:`orbitland_viz.dashboard` and is never imported from here.
"""

import os as _os

import numpy as _np  # noqa: F401  (loads numpy's BLAS before the limit below)
import scipy.linalg as _sla  # noqa: F401  (loads scipy's BLAS before the limit below)
from threadpoolctl import threadpool_limits as _threadpool_limits

from .numba_cache import ensure_writable_cache as _ensure_writable_cache

_ensure_writable_cache()  # before numba is imported (a read-only install, see numba_cache)

from . import presets  # noqa: E402
from .pipeline import Design, DesignError, Run, design, run  # noqa: E402
from .scenario import (  # noqa: E402
    Control,
    Estimation,
    Gains,
    InitialState,
    Noise,
    Platform,
    Scenario,
    ScenarioError,
    Sim,
    Task,
    Uncertainty,
    Vehicle,
)

# The matrices here are at most 18×18, and numpy and scipy each bring their own OpenBLAS:
# with two BLAS threads per library spinning on a 2-core machine, a 12×12 by 12×10k
# product took 16 ms instead of 0.2 ms. One BLAS thread is the fast setting for this
# workload (threadpoolctl only limits libraries already loaded, hence the imports above).
# Set ORBITLAND_KEEP_BLAS_THREADS=1 to leave the process's setting alone.
if not _os.environ.get("ORBITLAND_KEEP_BLAS_THREADS"):
    _threadpool_limits(1, user_api="blas")

__all__ = [
    "Control", "Design", "DesignError", "Estimation", "Gains", "InitialState", "Noise",
    "Platform", "Run", "Scenario", "ScenarioError", "Sim", "Task", "Uncertainty", "Vehicle",
    "design", "presets", "run",
]
__version__ = "0.1.0"
