"""The interleaved A/B driver's command line (``benchmarks/ab_variants.py``), no browser:
what a variant spec means, what is refused, and how the rounds are summarized."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))
import ab_variants as ab  # noqa: E402


def test_a_variant_is_a_script_with_its_environment():
    v = ab.parse_variant("lean=app.py,ORBIT_A=1,ORBIT_B=x=y")
    assert v == ab.Variant("lean", "app.py", (("ORBIT_A", "1"), ("ORBIT_B", "x=y")))
    assert ab.parse_variant("floor=benchmarks/latency_floor_app.py").env == ()


@pytest.mark.parametrize("spec, says", [
    ("app.py", "expected name=script"),
    ("=app.py", "expected name=script"),
    ("dash=", "expected name=script"),
    ("dash=no_such_script.py", "'no_such_script.py' is not a file"),
    ("dash=app.py,NOVALUE", "'NOVALUE' is not KEY=value"),
    ("dash=app.py,1X=2", "'1X=2' is not KEY=value"),
])
def test_a_bad_variant_is_refused_by_name(spec, says):
    with pytest.raises(ValueError, match=says):
        ab.parse_variant(spec)


@pytest.mark.parametrize("argv, says", [
    (["a=app.py", "a=app.py"], "variant names must differ"),
    (["a=app.py", "--rounds", "0"], "--rounds 0: allowed 1 to 50"),
    (["a=app.py", "--changes", "1"], "--changes 1: allowed 2 to 200"),
    (["a=app.py", "--gap", "-1"], "--gap -1.0: allowed 0.0 to 10.0 s"),
    (["a=nope.py"], "'nope.py' is not a file"),
])
def test_the_command_line_refuses_bad_values_before_starting_anything(argv, says, capsys):
    with pytest.raises(SystemExit) as exc:
        ab.main(argv)
    assert exc.value.code == 2
    assert says in capsys.readouterr().err


def test_the_summary_is_the_median_over_the_rounds_of_each_figure():
    rounds = {"a": [{"plot_median_ms": p, "arrive_median_ms": a, "in_page_median_ms": i}
                    for p, a, i in [(100, 50, 40), (300, 70, 200), (200, 60, 90)]],
              "b": [{"plot_median_ms": 10, "arrive_median_ms": 5, "in_page_median_ms": 4},
                    {"plot_median_ms": 30, "arrive_median_ms": 9, "in_page_median_ms": 8}]}
    assert ab.summary(rounds) == {
        "a": {"plot_median_ms": 200, "arrive_median_ms": 60, "in_page_median_ms": 90},
        "b": {"plot_median_ms": 20, "arrive_median_ms": 7, "in_page_median_ms": 6}}


def test_the_rounds_alternate_the_order_of_the_variants(monkeypatch, capsys):
    """ABBA: the first series of a round is not always the same variant's."""
    seen = []

    def fake(browser, v, **kw):
        seen.append(v.name)
        return {"plot_median_ms": 1.0, "arrive_median_ms": 0.5, "in_page_median_ms": 0.5,
                "fps": 60.0}

    monkeypatch.setattr(ab, "measure_round", fake)
    variants = [ab.Variant("a", "app.py"), ab.Variant("b", "app.py"), ab.Variant("c", "x")]
    out = ab.run_rounds(None, variants, rounds=3, changes=2, paused=True, gap=0.0)
    assert seen == ["a", "b", "c", "c", "b", "a", "a", "b", "c"]
    assert {k: len(v) for k, v in out.items()} == {"a": 3, "b": 3, "c": 3}
    assert "round 2 c" in capsys.readouterr().out
