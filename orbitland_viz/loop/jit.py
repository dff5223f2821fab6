"""How the loop's code is compiled: numba, cached, without the GIL.

- :data:`stage`: the code the paper's run (and the phase lock of the basin) executes at
  every step, inlined into the driver at numba's IR level (``inline="always"``). The
  inlining is what keeps the stages free: measured (benchmarks/bench_loop_stages.py), the
  driver calling the same stages as separate compiled functions ran the 60 s loop 3.8x
  slower than the single function it replaced. Small functions a helper calls are stages
  too (inlined into the helper).
- :data:`helper`: the body of a capability that is off in the paper's run (the harmonics'
  series and phases, the timed touchdown of the deck and the harmonics, the heave's level
  force, the lateral axis, the disturbance observer's prediction, the rigid body, the
  wind's drag, the design family), compiled once as a function of its own and called
  behind the capability's flag: off, it costs one branch. Inlined, every statement of it
  is paid at each level it is inlined into: numba copies a callee's IR twice per call site,
  and each block's copy copies the whole scope of the callee, so the cost grows as blocks
  times variables of everything inlined below (measured: the supervisor, with the deck's
  and the harmonics' code inlined, took 1305 statements and most of the inlining pass).
  A helper has its own cost too (~0.1 s of CPU for the smallest, and its code is
  generated again where it is linked in), so code of a few lines stays inlined, and a
  helper does not call helpers of its own when a stage would do (``plate_belief.estimate``
  cost 1.16 s of CPU as a helper calling the filter's helpers; copying it inline, 0.11 s).
  Measured on the deck's code: the inlining pass fell by ~2 s of CPU and the new helpers
  took about as much, so the cold compile stayed where it was (0.98 of main's); the rule
  keeps the driver from growing as blocks times variables with each capability.

docs/architecture.md ("Rules that keep it fast") lists every helper and gives the
measurements.
"""

from __future__ import annotations

import numba as nb

stage = nb.njit(cache=True, nogil=True, inline="always")
helper = nb.njit(cache=True, nogil=True)
