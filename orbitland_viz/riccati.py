"""Stabilizing periodic solution of the periodic Riccati differential equation.

For the linear periodic LQ problem ``xdot = A(t) x + B(t) u`` with cost ``x'Q x + u'R u`` this
module computes the stabilizing ``period``-periodic solution ``X(t)`` of

    Xdot + A^T X + X A + Q - X B R^{-1} B^T X = 0,        X(t + period) = X(t),

which is the paper's equation (21), ``Rdot + A^T R + R A + Theta = R V^T Gamma^{-1} V R``, with
``X = R``, ``Q = Theta``, ``B = V^T`` and ``R = Gamma``. Nothing here knows about the paper's
vehicle: the module is a generic numerical solver.

Algorithm
---------
1. *Hamiltonian flow.* ``z = [x; p]`` with ``p = X x`` obeys ``zdot = H(t) z``,
   ``H = [[A, -S], [-Q, -A^T]]``, ``S = B R^{-1} B^T``. The period is cut into ``K`` equal steps
   and the transition matrix of each step is the exponential of the 6th-order, 3-point
   Gauss-Legendre Magnus expansion (Blanes, Casas, Oteo & Ros 2009); the commutators of
   Hamiltonian matrices take one product each instead of two. The exponential is a degree-12
   Taylor polynomial (Paterson-Stockmeyer) with scaling and squaring chosen per step from
   ``||Omega^4||`` and ``||Omega^5||`` (Al-Mohy & Higham); ``scipy.linalg.expm`` does the same
   job ~20x slower on stacks of 18x18 matrices. The Hamiltonian is first balanced by a
   constant *symplectic* diagonal similarity ``diag(D, D^-1)``: with ``Q`` up to 2000 and
   ``R = 0.1 I`` its raw norm is ~100x its spectral radius, which would cost many squarings.
2. *No monodromy matrix.* On stiff problems the Hamiltonian monodromy matrix overflows or has
   a condition number far beyond 1e16 (e^60 per mode over one period on the paper's problem),
   and shooting over grouped intervals still loses digits to the growth. Instead every step's
   transition ``Phi`` is converted to its *scattering* (standard symplectic) form
   ``x_b = F x_a - G p_b``, ``p_a = H x_a + F^T p_b`` (``F = Phi22^-T``,
   ``G = -Phi12 Phi22^-1``, ``H = -Phi22^-1 Phi21``; ``G, H`` symmetric positive semi-definite
   for an LQ problem) and consecutive maps are combined by the Redheffer star product. It only
   inverts ``I + G1 H2`` (never singular when ``G, H >= 0``) and keeps every quantity bounded
   however large the growth: multiple shooting whose shooting intervals are collapsed exactly,
   with no products of transition matrices ever formed.
3. *Periodic start value.* The one-period map ``(F, G, H)`` defines the symplectic pencil
   ``L - mu N``, ``L = [[F, 0], [-H, I]]``, ``N = [[I, G], [0, F^T]]``, whose eigenvalues are
   the Hamiltonian Floquet multipliers. ``X(0)`` is the graph ``U2 U1^-1`` of its stable
   deflating subspace. By default it comes from the structure-preserving doubling algorithm
   (SDA: the star product of the period map with itself, quadratically convergent, a few 9x9
   solves); ``method="qz"`` uses ``scipy.linalg.ordqz(..., sort="iuc")`` on the pencil. When
   SDA does not converge, or converges to a non-stabilizing solution (an unstable mode that Q
   does not see), the QZ route decides: multipliers on the unit circle (wrong dimension of the
   stable subspace) or a singular ``U1`` (not stabilizable) raise :class:`RiccatiError`, and
   otherwise it returns the stabilizing solution.
4. *Nodes.* ``X`` is propagated *backward* from ``X(period) = X(0)`` through the steps with
   ``X_j = H_j + F_j^T X_{j+1} (I + G_j X_{j+1})^-1 F_j``. Backward is the stable direction:
   an error in ``X_{j+1}`` is damped by the closed-loop transition on both sides, while forward
   propagation of the stable subspace would amplify errors by the Hamiltonian growth. The
   mismatch between the propagated ``X(0)`` and the start value is reported as
   ``periodicity``; then periodicity is enforced by using the propagated value at both ends.
5. *Dense output.* Between nodes ``X`` is the degree-11 Hermite polynomial through the values
   and exact derivatives (from the Riccati right-hand side) at the six nearest nodes (periodic
   wrap), 12th-order accurate. A cubic Hermite would need ~10x more nodes: on the paper's
   problem ``X(t)`` has harmonics decaying only like 1.7^-k.
6. *Accuracy control.* The number of steps is doubled until the coarser solution, at its
   nodes and interpolated to its midpoints, agrees with the finer one to ``15 * rtol``; the
   achieved accuracy is estimated as that difference / 15, i.e. assuming only 4th-order
   convergence while the scheme is 6th order: deliberately conservative. ``n_steps=`` fixes
   the grid instead. With ``Q >= 0`` the solution must be positive semi-definite, which is
   checked: a problem that is not stabilizable can otherwise look solvable on a coarse grid.

Small linear algebra (18x18) runs with single-threaded BLAS, ~4x faster here than the
threaded default. The per-step work and the star products exist twice: batched numpy (the
default) and numba loops (``ORBITLAND_RICCATI_JIT=1`` in the environment before the
import). In numpy the sequential star products of steps 2 and 4 run in blocks of
L ~ sqrt(K) steps (:class:`_BlockMaps`): L + B sequential products, each batched over the
blocks, then the nodes from two batched steps, instead of K single 9x9 products whose call
overhead dominated; the order of the products changes the round-off only. Compiling the
numba kernels takes 8-35 s on a fresh install and loading them from numba's cache ~0.35 s
per process, so the default path compiles nothing. Measured on the paper's problem in one
process, the two versions alternated (issue 30, docs/maps.md; 2 cores under a load average
of ~7, so the absolute figures are high): a solve at rtol 1e-6 took 12.3 ms of CPU before
the blocks and 7.6 ms with them, at rtol 1e-8 31 ms and 21 ms. The first grid and its first
refinement (32 and 64 steps on the paper's problem, which is all it needs) are solved in
one batch (:func:`_solve_levels`): the step maps of both grids in the same array
operations, the block maps of both in the same star products, each grid's numbers exactly
as alone; and the LAPACK solves go to numpy's gufuncs directly (:func:`_lapack_solve`).
"""

from __future__ import annotations

import contextlib
import math
import os
import time
import warnings
from collections.abc import Callable
from typing import Any, Literal

import numpy as np
import scipy.linalg as sla

try:  # numba makes the sequential 9x9 star products ~10x faster; plain numpy also works
    from numba import njit as _numba_njit

    _HAVE_NUMBA = True

    def _jit(fn: Callable[..., Any]) -> Callable[..., Any]:
        # error_model="numpy": a zero pivot gives inf/nan (caught by the finiteness checks)
        # instead of a ZeroDivisionError from inside compiled code.
        return _numba_njit(cache=True, nogil=True, error_model="numpy")(fn)

except ImportError:  # pragma: no cover - numba is a declared dependency
    _HAVE_NUMBA = False

    def _jit(fn: Callable[..., Any]) -> Callable[..., Any]:
        return fn

#: Whether the solver calls the numba kernels (compiled on first use) instead of numpy.
_USE_JIT = _HAVE_NUMBA and os.environ.get("ORBITLAND_RICCATI_JIT", "") == "1"

__all__ = ["PeriodicRiccatiSolution", "RiccatiError", "solve_periodic_riccati"]

Matrices = np.ndarray
TimeFunction = Callable[[np.ndarray], np.ndarray]


class RiccatiError(ValueError):
    """No stabilizing periodic solution exists, or the inputs are malformed."""


# --------------------------------------------------------------------------------------------
# single-threaded BLAS


_CONTROLLER: Any = None


def _single_thread_blas() -> Any:
    """Context manager limiting BLAS to one thread.

    ``threadpool_limits(1)`` re-scans the loaded libraries on every call (~0.7 ms, a fifth of
    a whole solve), so a controller is built once and reused.
    """
    global _CONTROLLER
    try:
        if _CONTROLLER is None:
            from threadpoolctl import ThreadpoolController

            _CONTROLLER = ThreadpoolController()
        return _CONTROLLER.limit(limits=1, user_api="blas")
    except Exception:  # pragma: no cover - threadpoolctl missing or broken: run as is
        return contextlib.nullcontext()


# --------------------------------------------------------------------------------------------
# sequential kernels: the star-product algebra on n x n blocks
#
# Each kernel exists twice: a plain numpy version (the reference, and the fallback without
# numba) and a numba version written as explicit loops. The loops are deliberate: numba's
# np.linalg, slice assignment and per-layout np.dot specializations add tens of seconds of
# compile time, and for 9x9 blocks loops are as fast as BLAS (call overhead dominates).


try:
    # numpy's own LAPACK gufuncs without np.linalg's Python wrappers: the same routines, so
    # the same bits, but ~11 us less a call, which on 9x9 blocks is a fifth of a star
    # product. A singular matrix gives nan (as the compiled kernels' LU does) instead of
    # raising; the callers check finiteness.
    from numpy.linalg import _umath_linalg

    def _lapack_solve(a: Matrices, b: Matrices) -> Matrices:
        return _umath_linalg.solve(a, b, signature="dd->d")

    def _lapack_inv(a: Matrices) -> Matrices:
        return _umath_linalg.inv(a, signature="d->d")

except (ImportError, AttributeError):  # pragma: no cover - numpy without the private module
    _lapack_solve, _lapack_inv = np.linalg.solve, np.linalg.inv


def _star_np(F1: Matrices, G1: Matrices, H1: Matrices, F2: Matrices, G2: Matrices,
             H2: Matrices) -> tuple[Matrices, Matrices, Matrices]:
    """Redheffer star product: map 1 (a -> b) followed by map 2 (b -> c), of two maps or of
    two stacks of maps (leading axes broadcast).

    x_b = F1 x_a - G1 p_b, p_a = H1 x_a + F1^T p_b and likewise for map 2 give
    F = F2 W F1, G = G2 + F2 W G1 F2^T, H = H1 + F1^T H2 W F1 with W = (I + G1 H2)^-1.
    """
    n = F1.shape[-1]
    W = _lapack_solve(np.eye(n) + G1 @ H2, np.concatenate([F1, G1], axis=-1))
    WF, WG = W[..., :n], W[..., n:]
    G = G2 + F2 @ WG @ F2.swapaxes(-1, -2)
    H = H1 + F1.swapaxes(-1, -2) @ (H2 @ WF)
    return F2 @ WF, 0.5 * (G + G.swapaxes(-1, -2)), 0.5 * (H + H.swapaxes(-1, -2))


class _BlockMaps:
    """The step maps M_0 .. M_K-1 of one or more grids, grouped in blocks of L (padded with
    identity maps, F = I, G = H = 0, which leave any star product unchanged): for every
    step its map to the end of its block, and for every block its map to the end of the
    period.

    With L ~ sqrt(K) that takes L + B sequential star products, each batched over the
    blocks (~2K matrix products and solves in all) instead of K single ones, whose Python
    and LAPACK call overhead dominated the solve. The star product is associative and
    every quantity stays bounded in any grouping, so only the round-off changes (~1e-15
    relative on the paper's problem). Several grids (a solve's two refinement levels) share
    every star product: each keeps its own L and B, its blocks and its list of blocks
    padded with identity maps to the longest, which gives each grid's maps bit for bit.
    """

    def __init__(self, *grids: tuple[Matrices, Matrices, Matrices]) -> None:
        n = grids[0][0].shape[1]
        self.n = n
        self.shapes = []
        for F, _, _ in grids:
            K = F.shape[0]
            L = max(1, math.isqrt(K - 1) + 1)
            self.shapes.append((K, L, -(-K // L)))
        Lm = max(L for _, L, _ in self.shapes)
        Bm = max(B for _, _, B in self.shapes)
        eye = np.eye(n)
        blocks = []                                        # (F, G, H) of (B, Lm, n, n)
        for (F, G, H), (K, L, B) in zip(grids, self.shapes, strict=True):
            padded = []
            for M, fill in ((F, eye), (G, 0.0), (H, 0.0)):
                Mb = np.empty((B, Lm, n, n))
                Mb[:] = fill
                Mb.reshape(B * Lm, n, n)[_block_slots(K, L, Lm)] = M
                padded.append(Mb)
            blocks.append(padded)
        Fb, Gb, Hb = (np.concatenate([b[k] for b in blocks]) for k in range(3))
        # in-block suffixes: step (b, i) -> end of block b
        SF, SG, SH = Fb.copy(), Gb.copy(), Hb.copy()
        for i in range(Lm - 2, -1, -1):
            SF[:, i], SG[:, i], SH[:, i] = _star_np(Fb[:, i], Gb[:, i], Hb[:, i],
                                                   SF[:, i + 1], SG[:, i + 1], SH[:, i + 1])
        self.first = np.cumsum([0] + [B for *_, B in self.shapes])
        self.SF, self.SG, self.SH = SF, SG, SH
        # block suffixes: start of block b of grid j -> period (b >= B_j: the identity)
        nj = len(grids)
        UF = np.empty((nj, Bm + 1, n, n))
        UF[:] = eye
        UG, UH = np.zeros((nj, Bm + 1, n, n)), np.zeros((nj, Bm + 1, n, n))
        for j, (*_, B) in enumerate(self.shapes):
            rows = slice(self.first[j], self.first[j] + B)
            UF[j, :B], UG[j, :B], UH[j, :B] = SF[rows, 0], SG[rows, 0], SH[rows, 0]
        for b in range(Bm - 2, -1, -1):
            UF[:, b], UG[:, b], UH[:, b] = _star_np(UF[:, b], UG[:, b], UH[:, b],
                                                   UF[:, b + 1], UG[:, b + 1], UH[:, b + 1])
        self.UF, self.UG, self.UH = UF, UG, UH

    def period(self, j: int = 0) -> tuple[Matrices, Matrices, Matrices]:
        """The one-period map of grid j."""
        return self.UF[j, 0], self.UG[j, 0], self.UH[j, 0]

    def sweep(self, X_ends: list[Matrices]) -> list[Matrices]:
        """X at the nodes of every grid from its X(period), as the backward sweep
        X_j = H_j + F_j^T X_j+1 (I + G_j X_j+1)^-1 F_j would give, in two batched steps: X
        at the end of every block from the block suffixes, then X at every node from its
        in-block suffix."""
        n = self.n
        Xe = np.stack(X_ends)[:, None]                                       # (grids, 1, n, n)
        X_blocks = _end_value(self.UF[:, 1:], self.UG[:, 1:], self.UH[:, 1:], Xe)
        at_end = np.concatenate([X_blocks[j, :B] for j, (*_, B) in enumerate(self.shapes)])
        Xj = _end_value(self.SF, self.SG, self.SH, at_end[:, None])        # (ΣB, Lm, n, n)
        out = []
        for j, (K, L, B) in enumerate(self.shapes):
            X = np.empty((K + 1, n, n))
            rows = Xj[self.first[j]:self.first[j] + B].reshape(-1, n, n)
            X[:K] = rows[_block_slots(K, L, Xj.shape[1])]
            X[K] = X_ends[j]
            out.append(X)
        return out


def _block_slots(K: int, L: int, Lm: int) -> np.ndarray:
    """Where steps 0 .. K-1 sit among B blocks of Lm slots, L of them used per block."""
    k = np.arange(K)
    return (k // L) * Lm + k % L


def _end_value(F: Matrices, G: Matrices, H: Matrices, X: Matrices) -> Matrices:
    """X at the start of maps (F, G, H) given X at their end (stacks broadcast):
    H + F^T X (I + G X)^-1 F, the backward Riccati step in scattering form."""
    n = F.shape[-1]
    WF = _lapack_solve(np.eye(n) + G @ X, F)
    Xj = H + F.swapaxes(-1, -2) @ (X @ WF)
    return 0.5 * (Xj + Xj.swapaxes(-1, -2))


def _compose_period_np(F: Matrices, G: Matrices, H: Matrices
                       ) -> tuple[Matrices, Matrices, Matrices, bool]:
    """The one-period map M_0 * ... * M_K-1 (see :class:`_BlockMaps`)."""
    Fp, Gp, Hp = _BlockMaps((F, G, H)).period()
    ok = bool(np.isfinite(Fp).all() and np.isfinite(Gp).all() and np.isfinite(Hp).all())
    return Fp, Gp, Hp, ok


def _doubling_np(F: Matrices, G: Matrices, H: Matrices, tol: float,
                 maxit: int) -> tuple[Matrices, int, bool]:
    Fk, Gk, Hk = F, G, H
    for it in range(maxit):
        Fk, Gk, Hn = _star_np(Fk, Gk, Hk, Fk, Gk, Hk)
        if not (np.isfinite(Hn).all() and np.isfinite(Gk).all() and np.isfinite(Fk).all()):
            return Hn, it + 1, False
        change = np.linalg.norm(Hn - Hk)
        Hk = Hn
        if change <= tol * np.linalg.norm(Hn):
            return Hk, it + 1, True
    return Hk, maxit, False


def _sweep_backward_np(F: Matrices, G: Matrices, H: Matrices, X_end: Matrices,
                       blocks: _BlockMaps | None = None) -> Matrices:
    """X at the nodes from X(period) = X_end (:meth:`_BlockMaps.sweep`; the blocks given or
    computed)."""
    bm = _BlockMaps((F, G, H)) if blocks is None else blocks
    return bm.sweep([X_end])[0]


def _riccati_terms_np(a: Matrices, s: Matrices, q: Matrices, X: Matrices
                      ) -> tuple[Matrices, np.ndarray, np.ndarray]:
    AtX = a.swapaxes(1, 2) @ X
    XSX = X @ s @ X
    return (AtX + AtX.swapaxes(1, 2) + q - XSX, np.linalg.norm(AtX, axis=(1, 2)),
            np.linalg.norm(XSX, axis=(1, 2)))


def _bsbt_np(bl: Matrices) -> Matrices:
    return bl @ bl.swapaxes(1, 2)


if _HAVE_NUMBA:
    @_jit
    def _mm(A: Matrices, B: Matrices, C: Matrices) -> None:
        """C = A B."""
        n, k = A.shape
        m = B.shape[1]
        for i in range(n):
            for j in range(m):
                C[i, j] = 0.0
            for p in range(k):
                a = A[i, p]
                for j in range(m):
                    C[i, j] += a * B[p, j]

    @_jit
    def _mm_tn(A: Matrices, B: Matrices, C: Matrices) -> None:
        """C = A^T B."""
        k, n = A.shape
        m = B.shape[1]
        for i in range(n):
            for j in range(m):
                C[i, j] = 0.0
        for p in range(k):
            for i in range(n):
                a = A[p, i]
                for j in range(m):
                    C[i, j] += a * B[p, j]

    @_jit
    def _mm_nt(A: Matrices, B: Matrices, C: Matrices) -> None:
        """C = A B^T."""
        n, k = A.shape
        m = B.shape[0]
        for i in range(n):
            for j in range(m):
                acc = 0.0
                for p in range(k):
                    acc += A[i, p] * B[j, p]
                C[i, j] = acc

    @_jit
    def _lu_solve(M: Matrices, B: Matrices, A: Matrices, X: Matrices) -> None:
        """X = M^-1 B by Gaussian elimination with partial pivoting; A is workspace.

        A zero pivot yields inf/nan, which the callers' finiteness checks catch.
        """
        n = M.shape[0]
        m = B.shape[1]
        for i in range(n):
            for j in range(n):
                A[i, j] = M[i, j]
            for j in range(m):
                X[i, j] = B[i, j]
        for k in range(n):
            p = k
            best = abs(A[k, k])
            for i in range(k + 1, n):
                if abs(A[i, k]) > best:
                    best = abs(A[i, k])
                    p = i
            if p != k:
                for j in range(n):
                    A[k, j], A[p, j] = A[p, j], A[k, j]
                for j in range(m):
                    X[k, j], X[p, j] = X[p, j], X[k, j]
            inv = 1.0 / A[k, k]
            for i in range(k + 1, n):
                f = A[i, k] * inv
                if f != 0.0:
                    for j in range(k + 1, n):
                        A[i, j] -= f * A[k, j]
                    for j in range(m):
                        X[i, j] -= f * X[k, j]
        for k in range(n - 1, -1, -1):
            inv = 1.0 / A[k, k]
            for j in range(m):
                X[k, j] *= inv
            for i in range(k):
                f = A[i, k]
                if f != 0.0:
                    for j in range(m):
                        X[i, j] -= f * X[k, j]

    @_jit
    def _finite(A: Matrices) -> bool:
        for i in range(A.shape[0]):
            for j in range(A.shape[1]):
                if not math.isfinite(A[i, j]):
                    return False
        return True

    @_jit
    def _star_into(F1: Matrices, G1: Matrices, H1: Matrices, F2: Matrices, G2: Matrices,
                   H2: Matrices, Fo: Matrices, Go: Matrices, Ho: Matrices, ws: Matrices,
                   wide: Matrices) -> None:
        """Star product (see :func:`_star_np`) into Fo, Go, Ho, which may alias the inputs.

        ws: (8, n, n) and wide: (3, n, 2n) workspaces.
        """
        n = F1.shape[0]
        M, Aw, WF, WG, T1, T2, GN, HN = ws[0], ws[1], ws[2], ws[3], ws[4], ws[5], ws[6], ws[7]
        rhs, W = wide[0], wide[1]
        _mm(G1, H2, M)
        for i in range(n):
            M[i, i] += 1.0
            for j in range(n):
                rhs[i, j] = F1[i, j]
                rhs[i, n + j] = G1[i, j]
        _lu_solve(M, rhs, Aw, W)
        for i in range(n):
            for j in range(n):
                WF[i, j] = W[i, j]
                WG[i, j] = W[i, n + j]
        _mm(F2, WG, T1)
        _mm_nt(T1, F2, T2)
        for i in range(n):
            for j in range(n):
                GN[i, j] = G2[i, j] + 0.5 * (T2[i, j] + T2[j, i])
        _mm(H2, WF, T1)
        _mm_tn(F1, T1, T2)
        for i in range(n):
            for j in range(n):
                HN[i, j] = H1[i, j] + 0.5 * (T2[i, j] + T2[j, i])
        _mm(F2, WF, T1)
        for i in range(n):
            for j in range(n):
                Fo[i, j] = T1[i, j]
                Go[i, j] = GN[i, j]
                Ho[i, j] = HN[i, j]

    @_jit
    def _copy_into(src: Matrices, dst: Matrices) -> None:
        # Loops, not dst[:, :] = src: numba's slice assignment costs seconds of compile time.
        for i in range(src.shape[0]):
            for j in range(src.shape[1]):
                dst[i, j] = src[i, j]

    @_jit
    def _periodic_kernel(F: Matrices, G: Matrices, H: Matrices, X_given: Matrices, mode: int,
                         tol: float, maxit: int
                         ) -> tuple[Matrices, bool, Matrices, bool, Matrices]:
        """Period map, X(0) by doubling, and X at the nodes, in one compiled function.

        mode 0: all three; mode 1: the period map only; mode 2: period map and the nodes
        swept from X(period) = X_given. One function rather than three because numba
        re-optimizes shared callees (the star product) inside every caller.
        Returns (period (F, G, H) stacked, period finite, X0, doubling converged, X nodes).
        """
        K, n, _ = F.shape
        per = np.zeros((3, n, n))             # (Fp, Gp, Hp) maps t_{j+1} -> period
        for i in range(n):
            per[0, i, i] = 1.0
        ws = np.empty((8, n, n))
        wide = np.empty((3, n, 2 * n))
        for j in range(K - 1, -1, -1):
            _star_into(F[j], G[j], H[j], per[0], per[1], per[2], per[0], per[1], per[2], ws,
                       wide)
        X = np.empty((K + 1, n, n))
        X0 = np.empty((n, n))
        finite = _finite(per[0]) and _finite(per[1]) and _finite(per[2])
        if mode == 1 or not finite:
            return per, finite, X0, False, X
        converged = True
        if mode == 0:
            # Doubling: after k sweeps cur describes 2^k periods and cur[2] -> X(0)
            # quadratically when the problem is stabilizable and detectable.
            cur = np.empty((3, n, n))
            for i in range(3):
                _copy_into(per[i], cur[i])
            converged = False
            for _ in range(maxit):
                _copy_into(cur[2], X0)
                _star_into(cur[0], cur[1], cur[2], cur[0], cur[1], cur[2], cur[0], cur[1],
                           cur[2], ws, wide)
                if not (_finite(cur[0]) and _finite(cur[1]) and _finite(cur[2])):
                    break
                change = 0.0
                size = 0.0
                for i in range(n):
                    for k in range(n):
                        change += (cur[2, i, k] - X0[i, k]) ** 2
                        size += cur[2, i, k] ** 2
                if change <= tol * tol * size:
                    converged = True
                    break
            _copy_into(cur[2], X0)
            if not converged:
                return per, finite, X0, False, X
        else:
            _copy_into(X_given, X0)
        # Backward sweep, the stable direction: X_j = H_j + F_j^T X_{j+1} (I + G_j X_{j+1})^-1 F_j.
        _copy_into(X0, X[K])
        M, Aw, WF, T1, T2 = ws[0], ws[1], ws[2], ws[3], ws[4]
        for j in range(K - 1, -1, -1):
            Xn = X[j + 1]
            _mm(G[j], Xn, M)
            for i in range(n):
                M[i, i] += 1.0
            _lu_solve(M, F[j], Aw, WF)
            _mm(Xn, WF, T1)
            _mm_tn(F[j], T1, T2)
            for i in range(n):
                for k in range(n):
                    X[j, i, k] = H[j, i, k] + 0.5 * (T2[i, k] + T2[k, i])
        return per, finite, X0, converged, X

    @_jit
    def _riccati_terms_jit(a: Matrices, s: Matrices, q: Matrices, X: Matrices
                           ) -> tuple[Matrices, np.ndarray, np.ndarray]:
        """(A^T X + X A + Q - X S X, ||A^T X||_F, ||X S X||_F) for stacks of matrices."""
        k, n, _ = X.shape
        rhs = np.empty((k, n, n))
        nAtX = np.empty(k)
        nXSX = np.empty(k)
        XS = np.empty((n, n))
        AtX = np.empty((n, n))
        XSX = np.empty((n, n))
        for p in range(k):
            _mm_tn(a[p], X[p], AtX)
            _mm(X[p], s[p], XS)
            _mm(XS, X[p], XSX)
            n1 = 0.0
            n2 = 0.0
            for i in range(n):
                for j in range(n):
                    rhs[p, i, j] = AtX[i, j] + AtX[j, i] + q[p, i, j] - XSX[i, j]
                    n1 += AtX[i, j] ** 2
                    n2 += XSX[i, j] ** 2
            nAtX[p] = math.sqrt(n1)
            nXSX[p] = math.sqrt(n2)
        return rhs, nAtX, nXSX

    @_jit
    def _bsbt_jit(bl: Matrices) -> Matrices:
        """S_k = bl_k bl_k^T for a stack (numpy's batched matmul is slow for 9x4 factors)."""
        k, n, m = bl.shape
        S = np.empty((k, n, n))
        for p in range(k):
            for i in range(n):
                for j in range(i + 1):
                    acc = 0.0
                    for c in range(m):
                        acc += bl[p, i, c] * bl[p, j, c]
                    S[p, i, j] = acc
                    S[p, j, i] = acc
        return S

_riccati_terms = _riccati_terms_jit if _USE_JIT else _riccati_terms_np
_bsbt = _bsbt_jit if _USE_JIT else _bsbt_np


def _periodic_pass_jit(F: Matrices, G: Matrices, H: Matrices, mode: int,
                       X_given: Matrices | None = None
                       ) -> tuple[tuple[Matrices, Matrices, Matrices], bool, Matrices, bool,
                                  Matrices]:
    """Period map, X(0) by doubling and the nodes, see :func:`_periodic_kernel` for mode."""
    n = F.shape[1]
    Xg = np.zeros((n, n)) if X_given is None else np.ascontiguousarray(X_given)
    per, finite, X0, converged, X = _periodic_kernel(F, G, H, Xg, mode, 1e-13, 64)
    return (per[0], per[1], per[2]), finite, X0, converged, X


# --------------------------------------------------------------------------------------------
# transition matrices of the steps, in scattering form


_GAUSS3 = np.array([0.5 - math.sqrt(15.0) / 10.0, 0.5, 0.5 + math.sqrt(15.0) / 10.0])
_TAYLOR = np.array([1.0 / math.factorial(k) for k in range(13)])


def _taylor_theta(tol: float) -> float:
    """Largest alpha for which the degree-12 Taylor remainder alpha^13 / 13! is <= tol.

    ||X^k|| <= alpha^k for k >= 12 with alpha from ||X^4||, ||X^5|| (Al-Mohy & Higham 2009).
    """
    return (tol * math.factorial(13)) ** (1.0 / 13.0)


def _magnus_weights(h: float) -> np.ndarray:
    """Rows give a1 = h H2, a2 = sqrt(15) h/3 (H3 - H1), a3 = 10 h/3 (H3 - 2 H2 + H1)."""
    r = math.sqrt(15.0) * h / 3.0
    return np.array([[0.0, h, 0.0], [-r, 0.0, r], [10.0 * h / 3.0, -20.0 * h / 3.0,
                                                   10.0 * h / 3.0]])


def _ham_commutator(X: Matrices, Y: Matrices) -> Matrices:
    """[X, Y] for stacks of Hamiltonian matrices with one product instead of two.

    For Hamiltonian X, Y: YX = -J (XY)^T J, so with XY = [[a, b], [c, d]] the commutator is
    [[a - d^T, b + b^T], [c + c^T, d - a^T]].
    """
    n = X.shape[-1] // 2
    M = X @ Y
    a, b, c, d = M[..., :n, :n], M[..., :n, n:], M[..., n:, :n], M[..., n:, n:]
    out = np.empty_like(M)
    out[..., :n, :n] = a - d.swapaxes(-1, -2)
    out[..., :n, n:] = b + b.swapaxes(-1, -2)
    out[..., n:, :n] = c + c.swapaxes(-1, -2)
    out[..., n:, n:] = d - a.swapaxes(-1, -2)
    return out


#: Most squarings of one step's exponential in the numpy step maps (a norm bound of the
#: step's exponent above 2^64 θ): past it the maps are reported as not finite.
_MAX_SQUARINGS = 64


def _inv_or_nan(M: Matrices) -> Matrices:
    """Inverses of a stack; nan for a matrix that is singular or not finite (as the
    compiled LU gives), so that one bad step does not raise before alpha is looked at."""
    out = np.full_like(M, np.nan)
    ok = np.flatnonzero(np.isfinite(M).all(axis=(1, 2)))
    try:
        with np.errstate(invalid="ignore"):        # a singular one: nan from the gufunc
            out[ok] = _lapack_inv(M[ok])
    except np.linalg.LinAlgError:                  # np.linalg.inv raises instead
        for j in ok:
            with contextlib.suppress(np.linalg.LinAlgError):
                out[j] = np.linalg.inv(M[j])
    return out


def _step_maps_numpy(a3: Matrices, s3: Matrices, q3: Matrices, d: np.ndarray, h: float,
                     theta: float) -> tuple[Matrices, Matrices, Matrices, float]:
    """Batched-numpy twin of :func:`_step_maps_jit` (the default; see the module doc)."""
    return _step_maps_levels([(a3, s3, q3, h)], d, theta)[0]


def _exponents(a3: Matrices, s3: Matrices, q3: Matrices, d: np.ndarray, h: float
               ) -> Matrices:
    """a1, a2, a3 of the Magnus expansion of one grid's steps, (3, K, 2n, 2n), balanced."""
    _, K, n, _ = a3.shape
    w = _magnus_weights(h)
    dd = d[:, None] * d[None, :]
    al = np.empty((3, K, 2 * n, 2 * n))
    # the three weighted sums over the Gauss nodes, each block in one product
    ab = (w @ a3.reshape(3, -1)).reshape(3, K, n, n) * (d[None, :] / d[:, None])
    al[:, :, :n, :n] = ab
    al[:, :, :n, n:] = (w @ s3.reshape(3, -1)).reshape(3, K, n, n) / (-dd)
    al[:, :, n:, :n] = (w @ q3.reshape(3, -1)).reshape(3, K, n, n) * (-dd)
    al[:, :, n:, n:] = -ab.swapaxes(-1, -2)
    return al


def _step_maps_levels(levels: list[tuple[Matrices, Matrices, Matrices, float]],
                      d: np.ndarray, theta: float
                      ) -> list[tuple[Matrices, Matrices, Matrices, float]]:
    """:func:`_step_maps_numpy` of several grids (a3, s3, q3, h) in one batch: each grid's
    steps get its own scaling, exactly as alone, but every array operation serves all the
    grids, which halves the call overhead of a solve's two refinement levels."""
    n = levels[0][0].shape[2]
    out: list = [None] * len(levels)
    live = []
    for j, (a3, s3, q3, _) in enumerate(levels):
        if np.isfinite(a3).all() and np.isfinite(s3).all() and np.isfinite(q3).all():
            live.append(j)
        else:
            # e.g. Γ⁻¹ overflowed. Not finite maps at once: BLAS on inf/nan is very slow,
            # and the caller would refine the grid up to its cap, computing them at each
            # level.
            bad = np.full((a3.shape[1], n, n), np.nan)
            out[j] = (bad, bad.copy(), bad.copy(), math.inf)
    if not live:
        return out
    a1, a2, a3m = np.concatenate([_exponents(*levels[j][:3], d, levels[j][3]) for j in live],
                                 axis=1)
    ends = np.cumsum([0] + [levels[j][0].shape[1] for j in live])
    # 6th-order Magnus exponent (Blanes, Casas, Oteo & Ros 2009).
    c1 = _ham_commutator(a1, a2)
    c2 = (-1.0 / 60.0) * _ham_commutator(a1, 2.0 * a3m + c1)
    Om = a1 + a3m / 12.0 + _ham_commutator(-20.0 * a1 - a3m + c1, a2 + c2) / 240.0
    # exp by degree-12 Taylor (Paterson-Stockmeyer) with one scaling per grid.
    X2 = Om @ Om
    X3 = X2 @ Om
    X4 = X2 @ X2
    n1 = np.abs(Om).sum(axis=-2).max(axis=-1)
    n4 = np.abs(X4).sum(axis=-2).max(axis=-1)
    bound = np.maximum(n4 ** 0.25, (n4 * n1) ** 0.2)
    squarings = np.zeros(len(live), dtype=int)
    t = np.empty((ends[-1], 13))
    alphas = []
    for g, j in enumerate(live):
        alpha = float(np.max(bound[ends[g]:ends[g + 1]]))
        alphas.append(alpha)
        if not alpha <= theta * 2.0 ** _MAX_SQUARINGS:
            # Steps this long overflow the scattering form anyway (e.g. Γ⁻¹ overflowed):
            # give up before hundreds of squarings of every step; the caller refines the
            # grid on alpha or reports the non-finite maps.
            bad = np.full((ends[g + 1] - ends[g], n, n), np.nan)
            out[j] = (bad, bad.copy(), bad.copy(), alpha)
        elif alpha > 0:
            squarings[g] = max(0, math.ceil(math.log2(alpha / theta)))
        t[ends[g]:ends[g + 1]] = _TAYLOR * 2.0 ** (-squarings[g] * np.arange(13))
    t = t[:, :, None, None]
    diag = np.arange(2 * n)

    def cubic(i: int) -> Matrices:
        P = t[:, i + 1] * Om + t[:, i + 2] * X2 + t[:, i + 3] * X3
        P[..., diag, diag] += t[:, i, :, 0]
        return P

    # Steps too long for the scattering form overflow here; like the compiled kernel
    # (error_model="numpy") they give inf/nan, and the caller refines the grid on alpha.
    with np.errstate(over="ignore", invalid="ignore"):
        P = cubic(8) + t[:, 12] * X4
        P = cubic(4) + X4 @ P
        Phi = cubic(0) + X4 @ P
        for k in range(int(squarings.max())):
            for g in np.flatnonzero(squarings > k):
                part = Phi[ends[g]:ends[g + 1]]
                Phi[ends[g]:ends[g + 1]] = part @ part
    inv22 = _inv_or_nan(Phi[:, n:, n:])
    G = -Phi[:, :n, n:] @ inv22
    H = -inv22 @ Phi[:, n:, :n]
    F = inv22.swapaxes(1, 2)
    G = 0.5 * (G + G.swapaxes(1, 2))
    H = 0.5 * (H + H.swapaxes(1, 2))
    for g, j in enumerate(live):
        if out[j] is None:
            part = slice(ends[g], ends[g + 1])
            out[j] = (np.ascontiguousarray(F[part]), np.ascontiguousarray(G[part]),
                      np.ascontiguousarray(H[part]), alphas[g])
    return out


@_jit
def _ham_commutator_into(X: Matrices, Y: Matrices, M: Matrices, out: Matrices) -> None:
    """out = [X, Y] for Hamiltonian X, Y from the single product M = XY (see above)."""
    np.dot(X, Y, M)
    n = X.shape[0] // 2
    for i in range(n):
        for j in range(n):
            out[i, j] = M[i, j] - M[n + j, n + i]
            out[i, n + j] = M[i, n + j] + M[j, n + i]
            out[n + i, j] = M[n + i, j] + M[n + j, i]
            out[n + i, n + j] = M[n + i, n + j] - M[j, i]


@_jit
def _step_maps_jit(a3: Matrices, s3: Matrices, q3: Matrices, d: np.ndarray, w: np.ndarray,
                   taylor: np.ndarray, theta: float
                   ) -> tuple[Matrices, Matrices, Matrices, float]:
    """Scattering form (F, G, H) of every step's Magnus-exponential transition.

    Per step: balanced Hamiltonian Magnus inputs from the coefficients at the Gauss nodes,
    the 6th-order Magnus exponent, its exponential with the step's own scaling and
    squaring, and the scattering form. Fusing it per step avoids ~60 numpy calls per level
    and lets every step use the smallest scaling it needs. One long function on purpose:
    numba re-optimizes every jitted callee inside each caller, so helpers cost compile time.
    """
    _, K, n, _ = a3.shape
    N = 2 * n
    F = np.empty((K, n, n))
    G = np.empty((K, n, n))
    H = np.empty((K, n, n))
    al = np.empty((3, N, N))
    big = np.empty((10, N, N))
    M, c1, c2, u, v, Om, X2, X3, X4, T1 = (big[0], big[1], big[2], big[3], big[4], big[5],
                                           big[6], big[7], big[8], big[9])
    P = np.empty((N, N))
    small = np.empty((10, n, n))
    rA, rS, rQ, P12, P21, P22, eye, Aw, inv22, T = (small[0], small[1], small[2], small[3],
                                                    small[4], small[5], small[6], small[7],
                                                    small[8], small[9])
    tk = np.empty(13)
    for r in range(n):
        for c in range(n):
            rA[r, c] = d[c] / d[r]              # balancing of the A, S and Q blocks
            rS[r, c] = -1.0 / (d[r] * d[c])
            rQ[r, c] = -d[r] * d[c]
            eye[r, c] = 0.0
        eye[r, r] = 1.0
    alpha_max = 0.0
    for j in range(K):
        # Magnus inputs a1, a2, a3 (rows of w, see _magnus_weights), balanced Hamiltonian.
        for i in range(3):
            w0, w1, w2 = w[i, 0], w[i, 1], w[i, 2]
            for r in range(n):
                for c in range(n):
                    av = w0 * a3[0, j, r, c] + w1 * a3[1, j, r, c] + w2 * a3[2, j, r, c]
                    sv = w0 * s3[0, j, r, c] + w1 * s3[1, j, r, c] + w2 * s3[2, j, r, c]
                    qv = w0 * q3[0, j, r, c] + w1 * q3[1, j, r, c] + w2 * q3[2, j, r, c]
                    ab = av * rA[r, c]
                    al[i, r, c] = ab
                    al[i, n + c, n + r] = -ab
                    al[i, r, n + c] = sv * rS[r, c]
                    al[i, n + r, c] = qv * rQ[r, c]
        a1, a2, a3j = al[0], al[1], al[2]
        # 6th-order Magnus (Blanes, Casas, Oteo & Ros 2009): Om = a1 + a3/12
        # + [-20 a1 - a3 + C1, a2 + C2] / 240, C1 = [a1, a2], C2 = -[a1, 2 a3 + C1] / 60.
        _ham_commutator_into(a1, a2, M, c1)
        for r in range(N):
            for c in range(N):
                u[r, c] = 2.0 * a3j[r, c] + c1[r, c]
        _ham_commutator_into(a1, u, M, c2)
        for r in range(N):
            for c in range(N):
                u[r, c] = a2[r, c] - c2[r, c] / 60.0
                v[r, c] = -20.0 * a1[r, c] - a3j[r, c] + c1[r, c]
        _ham_commutator_into(v, u, M, c2)
        for r in range(N):
            for c in range(N):
                Om[r, c] = a1[r, c] + a3j[r, c] / 12.0 + c2[r, c] / 240.0
        # exp(Om): degree-12 Taylor, Paterson-Stockmeyer in Om^4, scaled so that the
        # Al-Mohy & Higham bound alpha = max(||Om^4||^1/4, ||Om^5||^1/5) of Om/2^s is <= theta.
        np.dot(Om, Om, X2)
        np.dot(X2, Om, X3)
        np.dot(X2, X2, X4)
        n1 = 0.0
        n4 = 0.0
        for c in range(N):
            s1 = 0.0
            s4 = 0.0
            for r in range(N):
                s1 += abs(Om[r, c])
                s4 += abs(X4[r, c])
            n1 = max(n1, s1)
            n4 = max(n4, s4)
        alpha = math.sqrt(math.sqrt(n4))
        if n4 * n1 > 0.0:
            alpha = max(alpha, math.exp(0.2 * math.log(n4 * n1)))
        alpha_max = max(alpha_max, alpha)
        s = 0
        scale = 1.0
        while alpha * scale > theta:
            s += 1
            scale *= 0.5
        f = 1.0
        for k in range(13):
            tk[k] = taylor[k] * f              # (Om / 2^s)^k / k! = (t_k 2^-sk) Om^k
            f *= scale
        for r in range(N):
            for c in range(N):
                P[r, c] = tk[9] * Om[r, c] + tk[10] * X2[r, c] + tk[11] * X3[r, c] \
                    + tk[12] * X4[r, c]
            P[r, r] += tk[8]
        np.dot(X4, P, T1)
        for r in range(N):
            for c in range(N):
                P[r, c] = tk[5] * Om[r, c] + tk[6] * X2[r, c] + tk[7] * X3[r, c] + T1[r, c]
            P[r, r] += tk[4]
        np.dot(X4, P, T1)
        for r in range(N):
            for c in range(N):
                P[r, c] = tk[1] * Om[r, c] + tk[2] * X2[r, c] + tk[3] * X3[r, c] + T1[r, c]
            P[r, r] += tk[0]
        for _ in range(s):
            np.dot(P, P, T1)
            for r in range(N):
                for c in range(N):
                    P[r, c] = T1[r, c]
        # Scattering form: F = P22^-T, G = -P12 P22^-1, H = -P22^-1 P21 (symmetrized).
        for r in range(n):
            for c in range(n):
                P12[r, c] = P[r, n + c]
                P21[r, c] = P[n + r, c]
                P22[r, c] = P[n + r, n + c]
        _lu_solve(P22, eye, Aw, inv22)
        _mm(P12, inv22, T)
        for r in range(n):
            for c in range(n):
                G[j, r, c] = -0.5 * (T[r, c] + T[c, r])
                F[j, r, c] = inv22[c, r]
        _mm(inv22, P21, T)
        for r in range(n):
            for c in range(n):
                H[j, r, c] = -0.5 * (T[r, c] + T[c, r])
    return F, G, H, alpha_max


def _step_maps(a3: Matrices, s3: Matrices, q3: Matrices, d: np.ndarray, h: float,
               theta: float) -> tuple[Matrices, Matrices, Matrices, float]:
    """(F, G, H) per step and the largest per-step spectral-radius bound of the exponent.

    a3, s3, q3 have shape (3, K, n, n): A, S and Q at the 3 Gauss nodes of each step; theta
    is the scaling threshold of the exponential (see :func:`_taylor_theta`).
    """
    return _step_maps_all([(a3, s3, q3, h)], d, theta)[0]


def _step_maps_all(grids: list[tuple[Matrices, Matrices, Matrices, float]], d: np.ndarray,
                   theta: float) -> list[tuple[Matrices, Matrices, Matrices, float]]:
    """:func:`_step_maps` of several grids (a3, s3, q3, h)."""
    if _USE_JIT:
        return [_step_maps_jit(a3, s3, q3, d, _magnus_weights(h), _TAYLOR, theta)
                for a3, s3, q3, h in grids]
    return _step_maps_levels(grids, d, theta)


# --------------------------------------------------------------------------------------------
# coefficient evaluation and validation


def _as_float_array(value: Any, name: str) -> np.ndarray:
    try:
        arr = np.asarray(value)
    except Exception as exc:  # pragma: no cover - exotic objects
        raise RiccatiError(f"{name} could not be converted to an array: {exc}") from exc
    if arr.dtype == object or np.iscomplexobj(arr):
        raise RiccatiError(f"{name} must be real-valued, got dtype {arr.dtype}")
    try:
        arr = arr.astype(float, copy=False)
    except (TypeError, ValueError) as exc:
        raise RiccatiError(f"{name} must be numeric: {exc}") from exc
    return arr


def _is_psd(M: Matrices) -> bool:
    """All matrices of the symmetric stack M positive semi-definite (to round-off)."""
    scale = float(np.abs(M).max())
    if scale == 0.0:
        return True
    return bool(np.linalg.eigvalsh(M).min() >= -1e-10 * scale)


def _grid_times(period: float, K: int, ahead: bool
                ) -> tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray]:
    """The nodes and Gauss points (node major) of K equal steps (and of 2K with
    ``ahead``), and the times the coefficients are evaluated at: each grid's Gauss points
    then its nodes but the last."""
    grids = []
    for k in (K, 2 * K) if ahead else (K,):
        h = period / k
        t_nodes = np.arange(k + 1) * h
        grids.append((t_nodes, (t_nodes[None, :-1] + h * _GAUSS3[:, None]).ravel()))
    return grids, np.concatenate([np.concatenate([tg, tn[:-1]]) for tn, tg in grids])


def evaluation_times(period: float, n_start: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """The times at which :func:`solve_periodic_riccati` (refining from ``n_start``) first
    calls A and B: its probe of n, and its first grid with the first refinement's. A caller
    whose A and B cost per call, not per time, can evaluate these ahead in one batch
    (``TransverseSystem.prefetch``)."""
    return np.zeros(1), _grid_times(float(period), int(n_start), True)[1]


class _Problem:
    """Validated problem data; evaluates A, B, S = B R^-1 B^T and Q on time arrays."""

    def __init__(self, A: TimeFunction, B: TimeFunction, Q: Matrices | TimeFunction,
                 R: Matrices, period: float) -> None:
        if not callable(A):
            raise RiccatiError("A must be a callable t -> array of shape (k, n, n)")
        if not callable(B):
            raise RiccatiError("B must be a callable t -> array of shape (k, n, m)")
        try:
            period = float(period)
        except (TypeError, ValueError) as exc:
            raise RiccatiError(f"period must be a positive number, got {period!r}") from exc
        if not (math.isfinite(period) and period > 0.0):
            raise RiccatiError(f"period must be a positive finite number, got {period!r}")
        self.period = period
        self.A, self.B = A, B
        R = _as_float_array(R, "R")
        if R.ndim != 2 or R.shape[0] != R.shape[1] or R.shape[0] == 0:
            raise RiccatiError(f"R must be a square (m, m) matrix, got shape {R.shape}")
        if not np.all(np.isfinite(R)):
            raise RiccatiError("R contains non-finite values")
        if np.abs(R - R.T).max() > 1e-12 * np.abs(R).max():
            raise RiccatiError("R must be symmetric")
        try:
            self.R_chol = np.linalg.cholesky(R)
        except np.linalg.LinAlgError as exc:
            raise RiccatiError("R must be symmetric positive definite") from exc
        # B R^-1 B^T = (B L^-T)(B L^-T)^T with R = L L^T: symmetric PSD by construction.
        self.LinvT = np.linalg.inv(self.R_chol).T
        self.R = R
        self.m = R.shape[0]
        # n from one probe of A; B and Q(t) are checked at their first evaluation.
        a = self._call(A, "A", np.zeros(1))
        if a.shape[1] != a.shape[2] or a.shape[1] == 0:
            raise RiccatiError(f"A(t) must return shape (k, n, n) for t of shape (k,), got "
                               f"{a.shape} for k=1")
        self.n = a.shape[1]
        if callable(Q):
            self.Q_const = None
            self.Q_fun = Q
        else:
            Qc = _as_float_array(Q, "Q")
            if Qc.shape != (self.n, self.n):
                raise RiccatiError(f"Q must have shape (n, n) = {(self.n, self.n)} (or be a "
                                   f"callable), got {Qc.shape}")
            if not np.all(np.isfinite(Qc)):
                raise RiccatiError("Q contains non-finite values")
            self._check_symmetric(Qc, "Q")
            self.Q_const = Qc
            self.Q_fun = None
        # Whether Q >= 0 (then the stabilizing X must be >= 0 too); for a callable Q it is
        # decided at the first evaluation.
        self.q_psd: bool | None = None if callable(Q) else _is_psd(self.Q_const[None])
        #: the coefficients on the next refinement's grid, evaluated ahead (see on_grid)
        self._ahead: dict[int, tuple] = {}

    @staticmethod
    def _call(fun: TimeFunction, name: str, t: np.ndarray) -> np.ndarray:
        out = _as_float_array(fun(t), f"{name}(t)")
        if out.ndim != 3 or out.shape[0] != t.shape[0]:
            raise RiccatiError(f"{name}(t) must return an array of shape (k, ., .) for t of "
                               f"shape (k,), got {out.shape} for k={t.shape[0]}")
        if not np.isfinite(out).all():
            bad = t[~np.isfinite(out).all(axis=(1, 2))]
            raise RiccatiError(f"{name}(t) returned non-finite values, e.g. at t={bad[0]:.6g}")
        return out

    @staticmethod
    def _check_symmetric(Qs: np.ndarray, name: str) -> None:
        scale = max(np.abs(Qs).max(), 1e-300)
        if np.abs(Qs - Qs.swapaxes(-1, -2)).max() > 1e-10 * scale:
            raise RiccatiError(f"{name} must be symmetric")

    def on_grid(self, K: int, ahead: bool = False
                ) -> tuple[np.ndarray, np.ndarray, tuple[Matrices, ...]]:
        """The nodes and Gauss points (node major) of K equal steps, and A, S, Q at the
        Gauss points then the nodes. With ``ahead``, evaluated together with the grid of
        2K steps, which the refinement asks for next: one call of A and B instead of two
        (on the paper's problem every call replays the casadi expressions, ~0.3 ms
        whatever its length)."""
        got = self._ahead.pop(K, None)
        if got is not None:
            return got
        grids, times = _grid_times(self.period, K, ahead)
        a, _, s, q = self.evaluate(times)
        m = 4 * K
        if ahead:
            self._ahead = {2 * K: (*grids[1], (a[m:], s[m:], q[m:]))}
        return (*grids[0], (a[:m], s[:m], q[:m]))

    def evaluate(self, t: np.ndarray) -> tuple[Matrices, Matrices, Matrices, Matrices]:
        """(A, B, S, Q) at the times t, each of shape (k, ., .)."""
        n, m, k = self.n, self.m, t.shape[0]
        a = self._call(self.A, "A", t)
        if a.shape != (k, n, n):
            raise RiccatiError(f"A(t) must return shape (k, n, n) = {(k, n, n)}, got {a.shape}")
        b = self._call(self.B, "B", t)
        if b.shape != (k, n, m):
            raise RiccatiError(f"B(t) must return shape (k, n, m) = {(k, n, m)} (m from R), got "
                               f"{b.shape}")
        if self.Q_fun is not None:
            q = self._call(self.Q_fun, "Q", t)
            if q.shape != (k, n, n):
                raise RiccatiError(f"Q(t) must return shape (k, n, n) = {(k, n, n)}, got "
                                   f"{q.shape}")
            self._check_symmetric(q, "Q(t)")
            if self.q_psd is None:
                self.q_psd = _is_psd(q)
        else:
            q = np.repeat(self.Q_const[None], k, axis=0)
        a = np.ascontiguousarray(a)
        s = _bsbt((b.reshape(-1, m) @ self.LinvT).reshape(k, n, m))
        return a, b, s, q


# --------------------------------------------------------------------------------------------
# dense output


_HERMITE_HALF = 3          # nodes j-2 .. j+3 around the interval [t_j, t_j+1]: degree 11


def _hermite_matrix(half: int) -> np.ndarray:
    """Maps [X(z_i)..., h X'(z_i)...], z = -half+1 .. half, to monomial coefficients."""
    z = np.arange(-half + 1, half + 1, dtype=float)
    p = np.arange(4 * half)
    V = np.zeros((4 * half, 4 * half))
    V[:2 * half] = z[:, None] ** p[None, :]
    V[2 * half:] = p[None, :] * z[:, None] ** np.maximum(p - 1, 0)[None, :]
    return np.linalg.inv(V)


_HERMITE = _hermite_matrix(_HERMITE_HALF)


class _PeriodicHermite:
    """Local Hermite interpolation (degree 11) of periodic node data (K distinct nodes).

    On [t_j, t_j+1] it is the polynomial through X and Xdot at the 6 nodes t_j-2 .. t_j+3
    (indices wrap around the period). Degree 11 rather than cubic because X of the stiff
    problems has strong high harmonics: on the paper's problem with 32 nodes a cubic Hermite
    is off by 1e-4 relative, this one by 1e-6.
    """

    def __init__(self, period: float, Xn: Matrices, Xdn: Matrices) -> None:
        self.period = period
        self.K, self.n = Xn.shape[0], Xn.shape[1]
        self.h = period / self.K
        nn = self.n * self.n
        offsets = np.arange(-_HERMITE_HALF + 1, _HERMITE_HALF + 1)
        idx = np.mod(offsets[:, None] + np.arange(self.K)[None, :], self.K)   # (6, K)
        # (node value or slope, interval, entry): interval j's data as one column block.
        self.data = np.concatenate([Xn.reshape(self.K, nn)[idx],
                                    (self.h * Xdn).reshape(self.K, nn)[idx]])
        self._p = np.arange(self.data.shape[0])
        self._rows = np.arange(self.K)[:, None]
        self._coef: np.ndarray | None = None

    @property
    def coef(self) -> np.ndarray:
        """Monomial coefficients in tau = (t - t_j)/h, (power, interval, entry); built lazily."""
        if self._coef is None:
            d = self.data
            self._coef = (_HERMITE @ d.reshape(d.shape[0], -1)).reshape(d.shape)
        return self._coef

    def _finish(self, flat: np.ndarray, shape: tuple[int, ...]) -> Matrices:
        X = flat.reshape(*shape, self.n, self.n)
        return 0.5 * (X + X.swapaxes(-1, -2))

    def __call__(self, t: np.ndarray, derivative: bool = False
                 ) -> Matrices | tuple[Matrices, Matrices]:
        s = np.mod(t, self.period) / self.h
        p = self._p
        k = t.shape[0]
        m = k // self.K
        rows = np.repeat(self._rows[:, 0], m) if k and k % self.K == 0 else None
        # The same number of points in every interval, in order (e.g. the gain table's
        # uniform grid, whose points may round onto the next interval's left end): one
        # batched product per interval, no (12, k, n*n) gather.
        by_rows = rows is not None and bool(np.all(np.abs(s - rows - 0.5) <= 0.5 + 1e-9))
        j = rows if by_rows else np.minimum(np.floor(s).astype(np.intp), self.K - 1)
        tau = s - j
        pw = tau[:, None] ** p[None, :]
        dpow = p[None, 1:] * tau[:, None] ** p[None, :-1] if derivative else None
        if by_rows:
            by_interval = self.coef.swapaxes(0, 1)                        # (K, 12, n*n)
            X = self._finish(pw.reshape(self.K, m, -1) @ by_interval, (k,))
            if not derivative:
                return X
            Xd = dpow.reshape(self.K, m, -1) @ by_interval[:, 1:]
            return X, self._finish(Xd / self.h, (k,))
        c = self.coef[:, j]                                               # (12, k, n*n)
        X = self._finish(np.einsum("kc,ckm->km", pw, c), (k,))
        if not derivative:
            return X
        Xd = self._finish(np.einsum("kc,ckm->km", dpow, c[1:]) / self.h, (k,))
        return X, Xd

    def at_fractions(self, tau: np.ndarray, derivative: bool = False
                     ) -> Matrices | tuple[Matrices, Matrices]:
        """X at t_j + tau_r h for all intervals j: shape (r, K, n, n).

        Uses the interpolation weights directly on the node data: one GEMM, no coefficients.
        """
        p = self._p
        r = tau.shape[0]
        data = self.data.reshape(p.shape[0], -1)
        X = self._finish((tau[:, None] ** p[None, :] @ _HERMITE) @ data, (r, self.K))
        if not derivative:
            return X
        dpow = p[None, 1:] * tau[:, None] ** p[None, :-1]
        return X, self._finish((dpow @ _HERMITE[1:]) @ data / self.h, (r, self.K))


# --------------------------------------------------------------------------------------------
# public result


class PeriodicRiccatiSolution:
    """Stabilizing periodic solution X(t) of (21); call it to interpolate.

    Attributes
    ----------
    t_grid : (K+1,) nodes on [0, period], ``t_grid[-1] == period``.
    X_grid : (K+1, n, n) X at the nodes, ``X_grid[-1] == X_grid[0]``.
    Xdot_grid : (K+1, n, n) dX/dt at the nodes from the Riccati right-hand side.
    period : the period.
    residual : max over the midpoints of all grid intervals (where the interpolation error
        peaks) of ``||Xdot + A^T X + X A + Q - X S X||_F / (||Q||_F + 2 ||A^T X||_F +
        ||X S X||_F)``, with X and Xdot from the interpolant, ``S = B R^-1 B^T``.
    periodicity : ``||X_swept(0) - X_start||_F / ||X_start||_F``, X_start being the periodic
        start value and X_swept(0) its propagation back through one period, before periodicity
        is enforced.
    multipliers : (n,) complex closed-loop Floquet multipliers of ``A - S X`` (eigenvalues of
        the closed-loop monodromy matrix), largest modulus first; all of modulus < 1.
        Multipliers far below the largest one are accurate only in absolute terms (~1e-16
        times the largest).
    n_intervals : K, the number of Magnus steps / grid intervals of the returned solution.
    grid_size : K + 1, the length of t_grid.
    converged_rtol : estimated relative accuracy of X (max over the grid, relative to
        ``max_t ||X(t)||_F``); ``nan`` when a fixed ``n_steps`` was used without estimate.
    elapsed : wall-clock seconds of the solve.
    history : list of (K, estimated error) per refinement level.
    method : "sda" or "qz", the route that produced X(0).
    """

    def __init__(self, *, t_grid: np.ndarray, X_grid: Matrices, Xdot_grid: Matrices,
                 period: float, B: TimeFunction, R: Matrices, R_chol: Matrices,
                 residual: float, periodicity: float, multipliers: np.ndarray,
                 converged_rtol: float, elapsed: float, history: list[tuple[int, float]],
                 method: str, interp: _PeriodicHermite | None = None) -> None:
        self.t_grid = t_grid
        self.X_grid = X_grid
        self.Xdot_grid = Xdot_grid
        self.period = period
        self.residual = residual
        self.periodicity = periodicity
        self.multipliers = multipliers
        self.n_intervals = t_grid.shape[0] - 1
        self.converged_rtol = converged_rtol
        self.elapsed = elapsed
        self.history = history
        self.method = method
        self._B = B
        self._R = R
        self._R_chol = R_chol
        self._interp = interp or _PeriodicHermite(period, X_grid[:-1], Xdot_grid[:-1])

    @property
    def n(self) -> int:
        return self.X_grid.shape[1]

    @property
    def grid_size(self) -> int:
        return self.t_grid.shape[0]

    def __call__(self, t: np.ndarray | float) -> Matrices:
        """X(t), shape (k, n, n) for t of shape (k,) (or (n, n) for a scalar t); any real t."""
        tt = np.asarray(t, dtype=float)
        X = self._interp(tt.reshape(-1))
        return X[0] if tt.ndim == 0 else X.reshape(*tt.shape, self.n, self.n)

    def derivative(self, t: np.ndarray | float) -> Matrices:
        """dX/dt of the interpolant, same shapes as :meth:`__call__`."""
        tt = np.asarray(t, dtype=float)
        _, Xd = self._interp(tt.reshape(-1), derivative=True)
        return Xd[0] if tt.ndim == 0 else Xd.reshape(*tt.shape, self.n, self.n)

    def gain(self, t: np.ndarray | float) -> Matrices:
        """Feedback gain R^-1 B(t)^T X(t) (u = -gain x), shape (k, m, n)."""
        tt = np.asarray(t, dtype=float)
        t1 = tt.reshape(-1)
        X = self._interp(t1)
        b = np.asarray(self._B(np.mod(t1, self.period)), dtype=float)
        BtX = b.swapaxes(1, 2) @ X
        L = self._R_chol
        Kg = np.linalg.solve(L.T, np.linalg.solve(L, BtX))
        return Kg[0] if tt.ndim == 0 else Kg.reshape(*tt.shape, *Kg.shape[1:])

    def __repr__(self) -> str:
        return (f"PeriodicRiccatiSolution(n={self.n}, period={self.period:g}, "
                f"n_intervals={self.n_intervals}, converged_rtol={self.converged_rtol:.2g}, "
                f"residual={self.residual:.2g}, max|mu|={np.abs(self.multipliers).max():.3g})")


# --------------------------------------------------------------------------------------------
# solver


class _Options:
    """Solver settings shared by all levels."""

    def __init__(self, method: str, circle_tol: float, rtol: float) -> None:
        self.method = method
        self.circle_tol = circle_tol
        # The exponentials only need to be far more accurate than the requested rtol.
        self.theta = _taylor_theta(min(max(1e-4 * rtol, 1e-16), 1e-10))


class _Level:
    """Solution on one grid of K steps (X in original coordinates)."""

    def __init__(self, K: int, t: np.ndarray, X: Matrices, Xdot: Matrices, periodicity: float,
                 multipliers: np.ndarray, method: str, gauss: tuple[Any, ...]) -> None:
        self.K, self.t, self.X, self.Xdot = K, t, X, Xdot
        self.periodicity, self.multipliers, self.method = periodicity, multipliers, method
        self.gauss = gauss                 # (times, A, S, Q) at the Gauss points, for residual
        self.n = X.shape[1]
        self.interp = _PeriodicHermite(t[-1], X[:-1], Xdot[:-1])


def _stable_start_qz(Fp: Matrices, Gp: Matrices, Hp: Matrices, circle_tol: float) -> Matrices:
    """X(0) from the stable deflating subspace of the period pencil; raises if there is none.

    For an LQ problem (Q >= 0) a stabilizing solution exists iff no Hamiltonian multiplier
    lies on the unit circle (then exactly n are inside) and the stable subspace is the graph
    [I; X] of a matrix, i.e. its top block U1 is invertible (that fails iff the problem is
    not stabilizable).
    """
    n = Fp.shape[0]
    eye, zero = np.eye(n), np.zeros((n, n))
    L = np.block([[Fp, zero], [-Hp, eye]])
    N = np.block([[eye, Gp], [zero, Fp.T]])
    try:
        _, _, alpha, beta, _, Z = sla.ordqz(L, N, sort="iuc", output="real")
    except (ValueError, np.linalg.LinAlgError) as exc:
        raise RiccatiError(f"the QZ decomposition of the period pencil failed: {exc}") from exc
    with np.errstate(divide="ignore", invalid="ignore"):
        modulus = np.abs(alpha) / np.abs(beta)
    on_circle = int(np.count_nonzero(np.abs(modulus - 1.0) <= circle_tol))
    n_in = int(np.count_nonzero(modulus < 1.0 - circle_tol))
    if on_circle or n_in != n:
        raise RiccatiError(
            f"no stabilizing periodic solution: {on_circle} Floquet multipliers of the "
            f"Hamiltonian system lie on the unit circle ({n_in} strictly inside, {n} needed), "
            f"so some mode on the stability boundary is not stabilizable by B or not "
            f"detectable through Q")
    U1, U2 = Z[:n, :n], Z[n:, :n]
    smin = np.linalg.svd(U1, compute_uv=False)[-1]
    if not smin > 1e-11:
        raise RiccatiError(
            "no stabilizing periodic solution: the problem is not stabilizable, some unstable "
            "mode cannot be influenced through B (the stable deflating subspace of the "
            f"Hamiltonian is not a graph: its top block is singular, smallest singular value "
            f"{smin:.1e})")
    X0 = np.linalg.solve(U1.T, U2.T).T
    return 0.5 * (X0 + X0.T)


def _closed_loop_multipliers(Fp: Matrices, Gp: Matrices, X0: Matrices) -> np.ndarray:
    """Eigenvalues of the closed-loop period map x(T) = (I + G X(T))^-1 F x(0), largest first.

    (Scattering form of the period with p(T) = X(T) x(T).)
    """
    n = Fp.shape[0]
    mu = np.linalg.eigvals(np.linalg.solve(np.eye(n) + Gp @ X0, Fp))
    return mu[np.argsort(-np.abs(mu), kind="stable")]


def _stabilizing_start(per: tuple[Matrices, Matrices, Matrices], X0: Matrices,
                       converged: bool, opts: _Options) -> tuple[Matrices, np.ndarray, str]:
    """X(period) = X(0) of the stabilizing solution from the period map, its multipliers
    and the route.

    Doubling converges to the stabilizing solution whenever the problem is stabilizable and
    detectable. If it fails (no convergence) or returns a non-stabilizing solution (an
    unstable mode that Q does not see, where a stabilizing solution may still exist), the QZ
    route decides and either returns the stabilizing solution or explains why there is none.
    """
    bound = 1.0 - opts.circle_tol
    Fp, Gp, Hp = per
    if opts.method == "sda" and converged:
        mu = _closed_loop_multipliers(Fp, Gp, X0)
        if np.isfinite(mu).all() and np.abs(mu).max() < bound:
            return X0, mu, "sda"
    X0 = _stable_start_qz(Fp, Gp, Hp, opts.circle_tol)
    mu = _closed_loop_multipliers(Fp, Gp, X0)
    if not (np.isfinite(mu).all() and np.abs(mu).max() < bound):
        raise RiccatiError(
            f"no stabilizing periodic solution: the closed-loop Floquet multipliers are not "
            f"strictly inside the unit circle (max |mu| = {np.abs(mu).max():.6g}); the problem "
            f"is not stabilizable, or has a mode on the stability boundary that Q does not see")
    return X0, mu, "qz"


_MAPS_NOT_FINITE = ("the transition maps of the Hamiltonian system are not finite: the star "
                    "product broke down (is Q positive semi-definite?) or the coefficients are "
                    "too large for the step size")


def _periodic_solutions(grids: list[tuple[Matrices, Matrices, Matrices]], opts: _Options
                        ) -> list[tuple[Matrices, Matrices, np.ndarray, str]]:
    """For each grid's step maps (F, G, H): X(0) of the stabilizing solution, X at the
    nodes, the multipliers and the route (:func:`_stabilizing_start`). In numpy the grids
    share the star products of :class:`_BlockMaps` and the sweep."""
    if _USE_JIT:
        out = []
        for F, G, H in grids:
            per, finite, X0, converged, X = _periodic_pass_jit(
                F, G, H, 0 if opts.method == "sda" else 1)
            if not finite:
                raise RiccatiError(_MAPS_NOT_FINITE)
            X0, mu, used = _stabilizing_start(per, X0, converged, opts)
            if used == "qz":
                X = _periodic_pass_jit(F, G, H, 2, X0)[4]
            out.append((X0, X, mu, used))
        return out
    n = grids[0][0].shape[1]
    # As in the compiled kernels (error_model="numpy"): an overflow on a problem without a
    # stabilizing solution gives inf/nan, which the finiteness checks turn into the error.
    def quiet() -> Any:
        return np.errstate(over="ignore", invalid="ignore", divide="ignore")

    with quiet():
        blocks = _BlockMaps(*grids)
    starts = []
    for j in range(len(grids)):
        per = blocks.period(j)
        if not all(np.isfinite(m).all() for m in per):
            raise RiccatiError(_MAPS_NOT_FINITE)
        X0, converged = np.zeros((n, n)), False
        if opts.method == "sda":
            with quiet():
                X0, _, converged = _doubling_np(*per, 1e-13, 64)
        starts.append(_stabilizing_start(per, X0, converged, opts))
    with quiet():
        nodes = blocks.sweep([X0 for X0, _, _ in starts])
    return [(X0, X, mu, used) for (X0, mu, used), X in zip(starts, nodes, strict=True)]


def _balancing(a: Matrices, s: Matrices, q: Matrices) -> np.ndarray:
    """d of the symplectic diagonal similarity diag(D, D^-1) that balances the mean |H|.

    LAPACK balances with any diagonal; pairing its scales as d_i = sqrt(t_i / t_n+i) keeps H
    Hamiltonian and X_b = D X D symmetric.
    """
    n = a.shape[-1]
    am = np.abs(a).mean(axis=0)
    absH = np.empty((2 * n, 2 * n))
    absH[:n, :n] = am
    absH[:n, n:] = np.abs(s).mean(axis=0)
    absH[n:, :n] = np.abs(q).mean(axis=0)
    absH[n:, n:] = am.T
    if not absH.any():
        return np.ones(n)
    scale = sla.lapack.dgebal(absH, permute=0, scale=1)[3]
    return np.sqrt(scale[:n] / scale[n:])


def _solve_level(prob: _Problem, K: int, d: np.ndarray | None, opts: _Options,
                 max_alpha: float = math.inf, ahead: bool = False
                 ) -> tuple[_Level | None, np.ndarray, float]:
    """Solve on K equal steps. Returns the level, the balancing vector and the step bound;
    ``ahead``: evaluate the coefficients of the next refinement (2K steps) as well.

    The level is None when the bound alpha on the steps' spectral radius exceeds max_alpha
    (the steps are too long for an accurate scattering form).
    """
    levels, d, alpha = _solve_levels(prob, (K,), d, opts, max_alpha, ahead)
    return levels[0], d, alpha


def _solve_levels(prob: _Problem, Ks: tuple[int, ...], d: np.ndarray | None, opts: _Options,
                  max_alpha: float = math.inf, ahead: bool = False
                  ) -> tuple[list[_Level | None], np.ndarray, float]:
    """:func:`_solve_level` on several grids at once (a refinement's next grid solved before
    it is asked for): each level is what it would be alone, bit for bit, and the grids
    share the batched operations. ``max_alpha`` applies to the first grid: past it every
    level is None; alpha is the first grid's."""
    n, T = prob.n, prob.period
    data = []
    for i, K in enumerate(Ks):
        t_nodes, t_gauss, (a, s, q) = prob.on_grid(K, ahead and i == 0)
        ng = 3 * K
        ag, sg, qg = a[:ng], s[:ng], q[:ng]
        if d is None:        # from the middle Gauss node of each step: enough for a scaling
            d = _balancing(ag[K:2 * K], sg[K:2 * K], qg[K:2 * K])
        data.append((K, t_nodes, t_gauss, a, s, q, ng))
    dd = d[:, None] * d[None, :]
    grids = [(*(np.ascontiguousarray(x[:ng]).reshape(3, K, n, n) for x in (a, s, q)), T / K)
             for K, _, _, a, s, q, ng in data]
    maps = _step_maps_all(grids, d, opts.theta)
    alpha = maps[0][3]
    if not alpha <= max_alpha:
        return [None] * len(Ks), d, alpha
    for Fs, Gs, Hs, _ in maps:
        if not (np.isfinite(Fs).all() and np.isfinite(Gs).all() and np.isfinite(Hs).all()):
            raise RiccatiError("the step transition matrices are not finite: the coefficients "
                               "are too large for the step size")
    levels = []
    for (K, t_nodes, t_gauss, a, s, q, ng), (X0, Xb, mu, used) in zip(
            data, _periodic_solutions([m[:3] for m in maps], opts), strict=True):
        periodicity = float(np.linalg.norm(Xb[0] - X0) / max(np.linalg.norm(X0), 1e-300))
        Xb[K] = Xb[0]                                      # enforce periodicity
        X = Xb / dd                                        # X = D^-1 X_b D^-1
        rhs, _, _ = _riccati_terms(a[ng:], s[ng:], q[ng:], np.ascontiguousarray(X[:-1]))
        Xdot = np.empty_like(X)
        Xdot[:-1] = -rhs
        Xdot[-1] = Xdot[0]
        levels.append(_Level(K, t_nodes, X, Xdot, periodicity, mu, used,
                             (t_gauss, a[:ng], s[:ng], q[:ng])))
    return levels, d, alpha


def _check_semidefinite(prob: _Problem, level: _Level, all_nodes: bool) -> None:
    """With Q >= 0 the stabilizing solution is >= 0; an indefinite X exposes a spurious one.

    That happens for a problem that is not stabilizable when discretization error couples
    the unreachable unstable mode very weakly to the input: the discrete problem then has a
    huge, indefinite "stabilizing" solution. Checks X(0), or X at all nodes.
    """
    if not prob.q_psd:
        return
    X = level.X[:-1] if all_nodes else level.X[:1]
    scale = float(np.sqrt((X ** 2).sum(axis=(1, 2))).max())
    try:
        np.linalg.cholesky(X + (1e-8 * scale + 1e-300) * np.eye(prob.n))
    except np.linalg.LinAlgError:
        lam = np.linalg.eigvalsh(X).min(axis=1)
        j = int(np.argmin(lam))
        raise RiccatiError(
            "no stabilizing periodic solution: the problem is not stabilizable (an unstable "
            "mode is out of reach of B, at least numerically). The computed X(t) is "
            f"indefinite although Q >= 0: smallest eigenvalue {lam[j]:.3g} at t = "
            f"{level.t[j]:.6g}, ||X|| up to {scale:.3g}") from None


def _level_difference(coarse: _Level, fine: _Level) -> float:
    """max ||X_coarse(t) - X_fine(t)||_F over the fine nodes, relative to max ||X_fine||_F.

    The fine nodes are the coarse nodes and the coarse midpoints, so this measures the
    coarse solution's error both at its nodes and of its interpolant.
    """
    if fine.K == 2 * coarse.K:
        Xm = coarse.interp.at_fractions(np.array([0.5]))[0]
        diff = max(np.sqrt(((coarse.X[:-1] - fine.X[:-1:2]) ** 2).sum(axis=(1, 2))).max(),
                   np.sqrt(((Xm - fine.X[1::2]) ** 2).sum(axis=(1, 2))).max())
    else:
        Xc = coarse.interp(fine.t[:-1])
        diff = np.sqrt(((Xc - fine.X[:-1]) ** 2).sum(axis=(1, 2))).max()
    return float(diff / max(np.sqrt((fine.X ** 2).sum(axis=(1, 2))).max(), 1e-300))


def _residual(level: _Level) -> float:
    """Relative Riccati residual of the interpolant at the midpoints of all intervals.

    The midpoints are where the interpolation error peaks (a sample at tau = 1/4, 3/4 or at
    the outer Gauss nodes gives smaller values), and A, S, Q are known there already: the
    midpoint is the middle Gauss node of each step.
    """
    _, a, s, q = level.gauss
    K = level.K
    Xm, Xd = level.interp.at_fractions(np.array([0.5]), derivative=True)
    rhs, nAtX, nXSX = _riccati_terms(a[K:2 * K], s[K:2 * K], q[K:2 * K],
                                     np.ascontiguousarray(Xm[0]))
    num = np.sqrt(((Xd[0] + rhs) ** 2).sum(axis=(1, 2)))
    den = np.sqrt((q[K:2 * K] ** 2).sum(axis=(1, 2))) + 2.0 * nAtX + nXSX
    return float(np.max(num / np.maximum(den, 1e-300)))


_MAX_STEPS = 4096      # first-level step count cap when steps must be shortened


def solve_periodic_riccati(A: TimeFunction, B: TimeFunction, Q: Matrices | TimeFunction,
                           R: Matrices, period: float, *, rtol: float = 1e-8,
                           n_steps: int | None = None, n_start: int = 32,
                           max_refinements: int = 6, estimate_error: bool = False,
                           method: Literal["sda", "qz"] = "sda",
                           unit_circle_tol: float = 1e-6) -> PeriodicRiccatiSolution:
    """Stabilizing periodic solution of the periodic Riccati equation (21).

    Solves ``Xdot + A^T X + X A + Q - X B R^-1 B^T X = 0``, ``X(t + period) = X(t)`` — the
    paper's (21), ``Rdot + A^T R + R A + Theta = R V^T Gamma^-1 V R`` — for the solution that
    makes ``A - B R^-1 B^T X`` asymptotically stable (all closed-loop Floquet multipliers
    strictly inside the unit circle). See the module docstring for the algorithm.

    Parameters
    ----------
    A, B : callables mapping a time array of shape (k,) to arrays (k, n, n) and (k, n, m);
        they are called with times in [0, period].
    Q : (n, n) symmetric (positive semi-definite for an LQ problem) array, or a callable
        t -> (k, n, n).
    R : (m, m) symmetric positive definite array.
    period : the period of A, B and Q.
    rtol : requested relative accuracy of X (relative to ``max_t ||X(t)||_F``).
    n_steps : use exactly this many Magnus steps (no refinement; faster).
    n_start : number of steps of the first refinement level.
    max_refinements : at most this many doublings of the step count after the first level.
    estimate_error : with ``n_steps``, also solve on ``n_steps // 2`` steps to estimate the
        error (otherwise ``converged_rtol`` is nan).
    method : "sda" (doubling, default, fastest) or "qz" (``scipy.linalg.ordqz``) for X(0).
    unit_circle_tol : closed-loop multipliers must satisfy ``|mu| < 1 - unit_circle_tol``;
        Hamiltonian multipliers closer than this to the unit circle count as on it.

    Returns
    -------
    PeriodicRiccatiSolution
        Callable ``X(t)``, ``gain(t)``, the grid and the diagnostics ``residual``,
        ``periodicity``, ``multipliers``, ``n_intervals``, ``converged_rtol``, ``elapsed``.

    Raises
    ------
    RiccatiError
        If an argument has the wrong shape or non-finite values (the message names it), or
        if no stabilizing periodic solution exists.
    """
    t_start = time.perf_counter()
    if method not in ("sda", "qz"):
        raise RiccatiError(f"method must be 'sda' or 'qz', got {method!r}")
    try:
        rtol = float(rtol)
    except (TypeError, ValueError) as exc:
        raise RiccatiError(f"rtol must be a positive number, got {rtol!r}") from exc
    if not (math.isfinite(rtol) and rtol > 0.0):
        raise RiccatiError(f"rtol must be a positive finite number, got {rtol!r}")
    for name, value, low in (("n_steps", n_steps, 4), ("n_start", n_start, 4),
                             ("max_refinements", max_refinements, 1)):
        if value is not None and (not isinstance(value, int | np.integer) or value < low):
            raise RiccatiError(f"{name} must be an integer >= {low}, got {value!r}")

    with _single_thread_blas():
        prob = _Problem(A, B, Q, R, period)
        opts = _Options(method, unit_circle_tol, rtol)
        history: list[tuple[int, float]] = []
        if n_steps is not None:
            K = int(n_steps)
            fine, d, _ = _solve_level(prob, K, None, opts)
            _check_semidefinite(prob, fine, all_nodes=True)
            est = math.nan
            if estimate_error:
                coarse, _, _ = _solve_level(prob, max(K // 2, 2), d, opts)
                est = _level_difference(coarse, fine) / 15.0
            history.append((K, est))
        else:
            # Steps whose Hamiltonian growth exceeds ~e^6 make the scattering form lose
            # digits (or overflow); start on a finer grid then (alpha ~ step length).
            K = int(n_start)
            d = None
            coarse = None
            while coarse is None:
                limit = 6.0 if K < _MAX_STEPS else math.inf
                # the first refinement's grid with it: one batch for both (_solve_levels)
                (coarse, ahead), d, alpha = _solve_levels(prob, (K, 2 * K), d, opts,
                                                          max_alpha=limit, ahead=True)
                if coarse is None:
                    grow = math.ceil(math.log2(alpha / 6.0)) if math.isfinite(alpha) else 4
                    K = min(_MAX_STEPS, K * 2 ** max(1, grow))
            _check_semidefinite(prob, coarse, all_nodes=False)
            history.append((K, math.nan))
            est = math.inf
            prev_diff = math.inf
            fine = coarse
            for _ in range(int(max_refinements)):
                K *= 2
                if ahead is not None:        # solved with the first grid
                    fine, ahead = ahead, None
                else:
                    fine, _, _ = _solve_level(prob, K, d, opts)
                _check_semidefinite(prob, fine, all_nodes=False)
                diff = _level_difference(coarse, fine)
                # Conservative: the scheme is 6th order (interpolation 12th), assume 4th.
                est = diff / 15.0
                history.append((K, est))
                if est <= rtol:
                    break
                if diff > 0.5 * prev_diff and est < 1e-10:
                    break        # round-off floor: refining further does not help
                prev_diff = diff
                coarse = fine
            _check_semidefinite(prob, fine, all_nodes=True)
            if not est <= max(rtol, 1e-2):
                raise RiccatiError(
                    f"the periodic solution does not converge under grid refinement (two grids "
                    f"of {K // 2} and {K} steps differ by {15 * est:.2g} relative): the problem "
                    f"is ill-posed (nearly unstabilizable) or needs more refinements")
            if not est <= rtol:
                warnings.warn(f"solve_periodic_riccati: requested rtol={rtol:.1e} not reached; "
                              f"estimated accuracy {est:.1e} with {K} steps", RuntimeWarning,
                              stacklevel=2)
        residual = _residual(fine)
    elapsed = time.perf_counter() - t_start
    return PeriodicRiccatiSolution(
        t_grid=fine.t, X_grid=fine.X, Xdot_grid=fine.Xdot, period=prob.period, B=prob.B,
        R=prob.R, R_chol=prob.R_chol, residual=residual, periodicity=fine.periodicity,
        multipliers=fine.multipliers.astype(complex), converged_rtol=est, elapsed=elapsed,
        history=history, method=fine.method, interp=fine.interp)
