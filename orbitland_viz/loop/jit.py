"""How a stage is compiled: numba, cached, without the GIL, and inlined into its caller at
numba's IR level (``inline="always"``).

The inlining is what keeps the stages free: measured (benchmarks/bench_loop_stages.py),
the driver calling the same stages as separate compiled functions ran the 60 s loop 3.8x
slower than the single function it replaced, since every call passes its records (tuples
of arrays) by value and LLVM did not inline them.
"""

from __future__ import annotations

import numba as nb

stage = nb.njit(cache=True, nogil=True, inline="always")
