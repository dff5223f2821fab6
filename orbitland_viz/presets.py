"""The paper's two case studies of Section V, as named scenarios."""

from __future__ import annotations

from collections.abc import Callable

from .scenario import Noise, Scenario, ScenarioError


def paper_case1() -> Scenario:
    """Case 1: ideal measurements (Fig. 2 and Fig. 3)."""
    return Scenario()


def paper_case2() -> Scenario:
    """Case 2: Gaussian white noise, σ = 1e-2 translational and 1e-3 rotational (Figs. 4-5)."""
    return Scenario(noise=Noise(enabled=True, sigma_translational=1e-2,
                                sigma_rotational=1e-3, seed=0))


PRESETS: dict[str, tuple[str, Callable[[], Scenario]]] = {
    "paper-case1": ("Paper case 1: ideal measurements (Figs. 2-3)", paper_case1),
    "paper-case2": ("Paper case 2: Gaussian measurement noise (Figs. 4-5)", paper_case2),
}


def names() -> list[str]:
    return list(PRESETS)


def describe(name: str) -> str:
    return _lookup(name)[0]


def get(name: str) -> Scenario:
    """The preset called ``name`` (see :func:`names`)."""
    return _lookup(name)[1]()


def _lookup(name: str) -> tuple[str, Callable[[], Scenario]]:
    if not isinstance(name, str) or name not in PRESETS:
        raise ScenarioError("preset", name, "must be one of " + ", ".join(PRESETS))
    return PRESETS[name]
