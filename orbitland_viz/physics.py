"""Physical constants of the paper, in one module that imports nothing of the package (so
that :mod:`orbitland_viz.scenario` and :mod:`orbitland_viz.plate_motion` can both use them
without importing each other)."""

G = 9.81  # gravity of the paper, m/s²
