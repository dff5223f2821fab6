"""Evaluate a casadi SX Function over many points at once, with numpy.

The AD terms of :mod:`orbitland_viz.constraints` stay casadi expressions (the single source
of truth), but calling a casadi ``map`` over hundreds of times costs ~1.5 µs per point,
mostly in the virtual machine and the DM → numpy conversion. The expression graphs here
are small (tens of instructions), so replaying their instruction list with one numpy
operation per instruction over the whole batch is ~10x faster. Tests hold the two to
1e-14.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import casadi as ca
import numpy as np

_UNARY: dict[int, Callable[[np.ndarray], np.ndarray]] = {
    ca.OP_ASSIGN: lambda a: a,
    ca.OP_NEG: np.negative,
    ca.OP_EXP: np.exp,
    ca.OP_LOG: np.log,
    ca.OP_SQRT: np.sqrt,
    ca.OP_SQ: np.square,
    ca.OP_TWICE: lambda a: 2.0 * a,
    ca.OP_SIN: np.sin,
    ca.OP_COS: np.cos,
    ca.OP_TAN: np.tan,
    ca.OP_ASIN: np.arcsin,
    ca.OP_ACOS: np.arccos,
    ca.OP_ATAN: np.arctan,
    ca.OP_SINH: np.sinh,
    ca.OP_COSH: np.cosh,
    ca.OP_TANH: np.tanh,
    ca.OP_FABS: np.abs,
    ca.OP_SIGN: np.sign,
    ca.OP_FLOOR: np.floor,
    ca.OP_CEIL: np.ceil,
    ca.OP_INV: np.reciprocal,
    ca.OP_NOT: lambda a: (a == 0).astype(float),
}
_BINARY: dict[int, Callable[[np.ndarray, np.ndarray], np.ndarray]] = {
    ca.OP_ADD: np.add,
    ca.OP_SUB: np.subtract,
    ca.OP_MUL: np.multiply,
    ca.OP_DIV: np.divide,
    ca.OP_POW: np.power,
    ca.OP_CONSTPOW: np.power,
    ca.OP_ATAN2: np.arctan2,
    ca.OP_FMIN: np.minimum,
    ca.OP_FMAX: np.maximum,
    ca.OP_FMOD: np.fmod,
    ca.OP_COPYSIGN: np.copysign,
    ca.OP_LT: lambda a, b: (a < b).astype(float),
    ca.OP_LE: lambda a, b: (a <= b).astype(float),
    ca.OP_EQ: lambda a, b: (a == b).astype(float),
    ca.OP_NE: lambda a, b: (a != b).astype(float),
    ca.OP_AND: lambda a, b: ((a != 0) & (b != 0)).astype(float),
    ca.OP_OR: lambda a, b: ((a != 0) | (b != 0)).astype(float),
    ca.OP_IF_ELSE_ZERO: lambda c, x: np.where(c != 0, x, 0.0),
}


class VectorizedFunction:
    """A casadi SX Function replayed with numpy over a batch of k points.

    Call it with one array per input, shaped (nnz_in, k) or (nnz_in, 1) to share a value
    across the batch (column-major nonzeros, as casadi stores them). It returns one dense
    array per output, shaped (rows, cols, k).
    """

    def __init__(self, fn: ca.Function) -> None:
        if not fn.is_a("SXFunction"):
            fn = fn.expand()
        self.name = fn.name()
        self._out_shapes = [(fn.size1_out(i), fn.size2_out(i)) for i in range(fn.n_out())]
        self._out_nz = [np.asarray(fn.sparsity_out(i).find(), dtype=int)
                        for i in range(fn.n_out())]
        self._n_in = fn.n_in()
        self._n_work = fn.sz_w()
        prog = []
        for k in range(fn.n_instructions()):
            op = fn.instruction_id(k)
            ins = fn.instruction_input(k)
            outs = fn.instruction_output(k)
            if op == ca.OP_CONST:
                prog.append((op, outs[0], float(fn.instruction_constant(k)), None))
            elif op in (ca.OP_INPUT, ca.OP_OUTPUT):
                prog.append((op, tuple(outs), tuple(ins), None))
            elif op in _UNARY:
                prog.append((op, outs[0], ins[0], _UNARY[op]))
            elif op in _BINARY:
                prog.append((op, outs[0], (ins[0], ins[1]), _BINARY[op]))
            else:
                raise NotImplementedError(f"casadi operation {op} in {self.name}")
        self._prog = prog

    def __call__(self, *inputs: np.ndarray) -> list[np.ndarray]:
        if len(inputs) != self._n_in:
            raise TypeError(f"{self.name} takes {self._n_in} inputs, got {len(inputs)}")
        args = [np.atleast_2d(np.asarray(a, dtype=float)) for a in inputs]
        k = max(a.shape[1] for a in args)
        outs = [np.zeros((r * c, k)) for r, c in self._out_shapes]
        w: list[np.ndarray | float] = [0.0] * max(self._n_work, 1)
        with np.errstate(all="ignore"):
            for op, dst, src, fun in self._prog:
                if op == ca.OP_CONST:
                    w[dst] = src
                elif op == ca.OP_INPUT:
                    w[dst[0]] = args[src[0]][src[1]]
                elif op == ca.OP_OUTPUT:
                    outs[dst[0]][self._out_nz[dst[0]][dst[1]]] = w[src[0]]
                elif isinstance(src, tuple):
                    w[dst] = fun(w[src[0]], w[src[1]])
                else:
                    w[dst] = fun(w[src])
        return [o.reshape(c, r, k).transpose(1, 0, 2)
                for o, (r, c) in zip(outs, self._out_shapes, strict=True)]


def vectorize(fn: ca.Function) -> VectorizedFunction:
    return VectorizedFunction(fn)


def column(values: Sequence[float] | np.ndarray) -> np.ndarray:
    """A shared (n, 1) input from a vector."""
    return np.asarray(values, dtype=float).reshape(-1, 1)
