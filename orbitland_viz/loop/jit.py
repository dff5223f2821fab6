"""How the loop's code is compiled: numba, cached, without the GIL.

- :data:`stage`: the code every step runs, inlined into the driver at numba's IR level
  (``inline="always"``). The inlining is what keeps the stages free: measured
  (benchmarks/bench_loop_stages.py), the driver calling the same stages as separate
  compiled functions ran the 60 s loop 3.8x slower than the single function it replaced.
- :data:`helper`: the code of a capability that is off in the paper's run (the harmonics'
  series, the rigid body, the wind's drag, the design family), compiled once as a function
  of its own and called. Inlined at each of its call sites it made a cold compile of the
  loop 2x as long; called, it costs a call only where the capability is on.
"""

from __future__ import annotations

import numba as nb

stage = nb.njit(cache=True, nogil=True, inline="always")
helper = nb.njit(cache=True, nogil=True)
