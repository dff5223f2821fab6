"""orbitland_viz: orbital stabilization of a VToL UAV landing on an oscillating platform.

The GUI-free core, in the order data flows::

    scenario = orbitland_viz.presets.get("paper-case1")   # Scenario (validated)
    d = orbitland_viz.design(scenario)                      # constraints → (17) → (21)
    r = orbitland_viz.run(scenario)                         # (14), (22) + plant (28)

The dashboard lives in :mod:`orbitland_viz.dashboard` and is never imported from here.
"""

from . import presets
from .pipeline import Design, DesignError, Run, design, run
from .scenario import (
    Control,
    Gains,
    InitialState,
    Noise,
    Platform,
    Scenario,
    ScenarioError,
    Sim,
    Task,
    Vehicle,
)

__all__ = [
    "Control", "Design", "DesignError", "Gains", "InitialState", "Noise", "Platform", "Run",
    "Scenario", "ScenarioError", "Sim", "Task", "Vehicle", "design", "presets", "run",
]
__version__ = "0.1.0"
