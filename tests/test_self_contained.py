"""The project stands on its own: no tracked file points outside the repository, and the
errata page names tests that exist."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# Written so that this file matches neither itself nor a grep for the pointers.
OUTSIDE = re.compile(r"\.\./shared\b|/work" r"/shared\b|\bshared[/]paper\b")


def _tracked_text_files() -> list[Path]:
    try:
        out = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True,
                             check=True, timeout=60).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout: the tracked files are unknown")
    files = []
    for name in out.decode().split("\0"):
        path = REPO / name
        if name and path.is_file():
            data = path.read_bytes()
            if b"\0" not in data[:4096]:  # text only (the GLB assets are binary)
                files.append(path)
    return files


def test_no_tracked_file_points_outside_the_repository():
    files = _tracked_text_files()
    assert any(p.name == "README.md" for p in files)
    hits = [f"{p.relative_to(REPO)}:{n}: {line.strip()}"
            for p in files
            for n, line in enumerate(p.read_text(encoding="utf-8", errors="replace")
                                     .splitlines(), 1)
            if OUTSIDE.search(line)]
    assert not hits, "pointers outside the repository:\n" + "\n".join(hits)


def test_the_pattern_catches_the_pointers_it_is_for():
    for line in ("see .." "/shared" "/paper/ERRATA.md", "(`/work" "/shared" "/paper`)",
                 "shared" "/paper/ERRATA.md"):
        assert OUTSIDE.search(line), line
    assert not OUTSIDE.search("What is shared between clients")


def test_errata_page_names_tests_that_exist():
    text = (REPO / "docs" / "errata.md").read_text(encoding="utf-8")
    named = re.findall(r"`(test_\w+\.py)::(test_\w+)`", text)
    assert len(named) >= 20
    for item in range(1, 13):  # every item has a row with a test in it
        row = next((line for line in text.splitlines() if line.startswith(f"| {item} |")),
                   None)
        assert row is not None and "::test_" in row, f"errata item {item} names no test"
    missing = [f"{f}::{t}" for f, t in named
               if not re.search(rf"^def {t}\(", (REPO / "tests" / f).read_text(), re.M)]
    assert not missing, f"docs/errata.md names tests that do not exist: {missing}"
