"""The compiled closed loop as a driver of stages (docs/architecture.md).

One module per idea of the paper, each a numba-compiled stage with typed records:
:mod:`.measurement` (noise, delay), :mod:`.plate_belief` (the plate as designed or as
estimated), :mod:`.supervisor` (phase, phase lock, descent plan), :mod:`.transverse_state`
(ζ (9)-(11a), (38)), :mod:`.lateral_axis`, :mod:`.modified_lqr` ((22)-(23)),
:mod:`.feedback` ((14)), :mod:`.observer` (the disturbance observer), :mod:`.plant` ((28),
(26c), the plant's errors and the wind), :mod:`.exits` (status, records). The driver
(:mod:`.driver`) calls them once per step; :mod:`.build` makes their records from a
Scenario and a Design.
"""

from ..numba_cache import stamp_loop_together

stamp_loop_together()   # before any stage is decorated (numba_cache says why)
