"""Shared fixtures: the paper's scenarios and their designs (solved once per session)."""

from __future__ import annotations

import pytest

import orbitland_viz as ov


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
