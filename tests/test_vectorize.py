"""The numpy replay of casadi Functions equals casadi itself."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from orbitland_viz.constraints import functions, params
from orbitland_viz.vectorize import column, vectorize

NAMES = ["limit", "transverse", "feedback", "first_order", "rho_bar", "coords", "inverse",
         "iota"]


@pytest.mark.parametrize("family", ["roll", "pitch"])
@pytest.mark.parametrize("name", NAMES)
def test_replay_equals_casadi(family, name):
    fn = getattr(functions(family), name)
    v = vectorize(fn)
    rng = np.random.default_rng(11)
    k = 9
    ins = [rng.uniform(-0.6, 0.6, (fn.nnz_in(i), k)) for i in range(fn.n_in())]
    ins[-1] = column(params(1.25, 0.161, -2.0))
    got = v(*ins)
    for j in range(k):
        ref = fn(*[a[:, min(j, a.shape[1] - 1)] for a in ins])
        ref = ref if isinstance(ref, list | tuple) else [ref]
        for g, r in zip(got, ref, strict=True):
            np.testing.assert_allclose(g[:, :, j], np.asarray(r), rtol=1e-14, atol=1e-14)


def test_replay_covers_many_operations():
    x = ca.SX.sym("x", 2)
    expr = ca.vertcat(ca.atan2(x[0], x[1]) + ca.fmax(x[0], 0.1) * ca.sqrt(ca.fabs(x[1])),
                      ca.if_else(x[0] > 0, ca.exp(x[1]), ca.cos(x[0]) ** 3),
                      ca.tanh(x[0]) / (1 + x[1] ** 2))
    fn = ca.Function("f", [x], [expr])
    pts = np.random.default_rng(2).uniform(-2, 2, (2, 50))
    got = vectorize(fn)(pts)[0][:, 0]
    ref = np.hstack([np.asarray(fn(pts[:, j])) for j in range(50)])
    np.testing.assert_allclose(got, ref, rtol=1e-14, atol=1e-15)


def test_wrong_arity_is_refused():
    with pytest.raises(TypeError, match="takes 2 inputs"):
        vectorize(functions("roll").limit)(np.zeros((1, 3)))
