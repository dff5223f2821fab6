"""Shared fixtures: the paper's scenarios and their designs (solved once per session)."""

from __future__ import annotations

import os

import pytest

import orbitland_viz as ov


@pytest.fixture(autouse=True)
def _fresh_caches_under_mutmut():
    """Under mutmut (docs/mutation_testing.md) each mutant's tests run in a process forked
    from the one that ran the whole selection: the design cache and the cached casadi
    Functions would hand them what the unmutated code built. And mutmut learns which tests
    reach a function from the calls it sees: behind a warm cache only the first test would
    count. So under mutmut every test starts with cold caches (~10 ms each)."""
    if os.environ.get("MUTANT_UNDER_TEST"):
        from orbitland_viz import constraints, inverse_constraint, pipeline, transverse

        pipeline.clear_cache()
        for cached in (constraints._functions, transverse.vectorized_transverse,
                       transverse.vectorized_lateral, inverse_constraint.realize_cached):
            cached.cache_clear()


@pytest.fixture(scope="session")
def case1() -> ov.Scenario:
    return ov.presets.get("paper-case1")


@pytest.fixture(scope="session")
def case2() -> ov.Scenario:
    return ov.presets.get("paper-case2")


@pytest.fixture(scope="session")
def design1(case1):
    return ov.design(case1)


@pytest.fixture(scope="session")
def run1(case1):
    return ov.run(case1)


@pytest.fixture(scope="session")
def run2(case2):
    return ov.run(case2)


@pytest.fixture(scope="module")
def app():
    """A dashboard server in this process on a free loopback port, one per test module."""
    from orbitland_viz.dashboard import create_app

    a = create_app(host="127.0.0.1", port=0)
    try:
        yield a
    finally:
        a.stop()
