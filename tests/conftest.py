"""Shared fixtures: the paper's scenarios and their designs (solved once per session)."""

from __future__ import annotations

import os

import pytest

import orbitland_viz as ov


def pytest_collection_modifyitems(config, items):
    """``make mutate MUTATE_TESTS="..."`` (docs/mutation_testing.md) narrows mutmut's test
    selection for one module: only the tests whose node id starts with one of the
    space-separated prefixes of ``ORBITLAND_MUTATE_TESTS`` run, the others are deselected
    (mutmut reads its selection from pyproject.toml only)."""
    prefixes = tuple(os.environ.get("ORBITLAND_MUTATE_TESTS", "").split())
    if not prefixes:
        return
    drop = [item for item in items if not item.nodeid.startswith(prefixes)]
    if drop:
        config.hook.pytest_deselected(items=drop)
        items[:] = [item for item in items if item.nodeid.startswith(prefixes)]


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
def viser_server():
    """A bare viser server in this process on a free loopback port, one per test module,
    for the views and the scene without the dashboard around them."""
    import viser

    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield srv
    srv.stop()


@pytest.fixture(scope="module")
def app():
    """A dashboard server in this process on a free loopback port, one per test module."""
    from orbitland_viz.dashboard import create_app

    a = create_app(host="127.0.0.1", port=0)
    try:
        yield a
    finally:
        a.stop()


# The CLI's tests (test_cli, test_cli_exits): bad flags are refused before any computation.
@pytest.fixture
def no_computation(monkeypatch):
    """Counts every entry into the computing stages; each raises if it is reached."""
    from orbitland_viz import basin, pipeline

    calls: list[str] = []

    def stage(name):
        def fn(*args, **kwargs):
            calls.append(name)
            raise AssertionError(f"{name} ran before the flags were checked")
        return fn

    for module, name in ((pipeline, "run"), (pipeline, "design"), (pipeline, "simulate"),
                         (basin, "sweep")):
        monkeypatch.setattr(module, name, stage(f"{module.__name__}.{name}"))
    return calls
