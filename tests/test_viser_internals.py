"""The viser internals the dashboard relies on (orbitland_viz/dashboard/viser_internals.py).

The first test is the one that fails, with one message listing what is gone, when viser is
upgraded past what the dashboard supports; the others check that the check itself works.
"""

from __future__ import annotations

import logging
import time
import tomllib
from pathlib import Path
from types import SimpleNamespace

import pytest
import viser
from dashboard_helpers import ByteCounter

from orbitland_viz.dashboard import share_panel, viser_internals
from orbitland_viz.dashboard.viser_internals import (
    SUPPORTED,
    UnsupportedViserError,
    problems,
    report,
    require,
    version_supported,
    version_tuple,
)

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture
def server():
    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield srv
    srv.stop()


def _wait_for_client(server, timeout: float = 10.0) -> None:
    end = time.monotonic() + timeout
    while not server.get_clients() and time.monotonic() < end:
        time.sleep(0.02)
    assert server.get_clients(), "the websocket client did not register"


def test_installed_viser_has_every_internal(server):
    """Fails with the list of what is missing when viser changed its internals."""
    button = server.gui.add_upload_button("upload")
    counter = ByteCounter(server.get_port())
    try:
        counter.announce_camera()  # viser lists a client only after its first camera report
        _wait_for_client(server)
        missing = problems(server, upload_button=button)
        assert not missing and version_supported(), report(missing)
        require(server, upload_button=button)  # does not raise
    finally:
        counter.close()


def test_supported_range_is_the_one_pyproject_declares():
    extras = tomllib.loads((REPO / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]
    assert f"viser{SUPPORTED}" in extras["dashboard"]
    assert version_supported("1.1.1") and version_supported("1.1.9")
    assert not version_supported("1.1.0") and not version_supported("1.2.0rc1")
    assert not version_supported("2.0") and not version_supported("")  # no number: refused
    assert version_tuple("1.2.0rc1") == (1, 2, 0) and version_tuple("1.1.1+local") == (1, 1, 1)


def test_missing_internal_gives_a_clear_message():
    # A "viser" whose server keeps its websocket server under another name.
    fake = SimpleNamespace(gui=SimpleNamespace(_current_file_upload_states={}),
                           get_clients=dict)
    missing = problems(fake)
    assert missing and all(m.startswith("server._websock_server.") for m in missing)
    assert any("share_panel.cap_uploads" in m for m in missing)
    with pytest.raises(UnsupportedViserError) as err:
        require(fake)
    text = str(err.value)
    assert f"viser {viser.__version__} is not supported" in text
    assert f"pip install 'viser{SUPPORTED}'" in text
    assert "server._websock_server.register_handler" in text


def test_newer_viser_version_is_refused_even_with_the_internals(server, monkeypatch):
    monkeypatch.setattr(viser, "__version__", "1.2.0")
    with pytest.raises(UnsupportedViserError, match=r"viser 1\.2\.0 is not supported"):
        require(server)


def test_upload_cap_steps_aside_without_the_internals(caplog):
    fake = SimpleNamespace(gui=SimpleNamespace())
    button = SimpleNamespace(_impl=SimpleNamespace(uuid="u"))
    with caplog.at_level(logging.WARNING):
        assert share_panel.cap_uploads(fake, button, 1024, lambda *_: None) is False
    assert "cannot cap upload sizes" in caplog.text and "_websock_server" in caplog.text


def test_every_internal_is_listed_once():
    keys = [(i.root, i.path) for i in viser_internals.INTERNALS]
    assert len(keys) == len(set(keys))
    assert {i.used_by for i in viser_internals.INTERNALS} >= {
        "share_panel.cap_uploads", "app.send_alone"}
