"""Configurations you can share: short URL-safe codes, links, and JSON files.

A code is ``"ol1." + base64url(zlib(JSON))`` where the JSON holds only the fields that
differ from the defaults (the paper's case 1), as ``{group: {field: value}}``. The
default scenario is ``"ol1.eNqrrgUAAXUA-Q"``; case 2 needs a few more characters.

Decoding never trusts the code: it caps the code's length before anything else, checks
the alphabet, decompresses at most :data:`MAX_DECOMPRESSED_BYTES` (a zip bomb stops
there), and validates the JSON with :meth:`Scenario.from_json` (which refuses unknown
keys and out-of-range values by field path). Every failure raises
:class:`~orbitland_viz.scenario.ScenarioError` with a plain message, never another
exception.

Versioning. The ``ol1`` prefix means "differences from the defaults of format 1". The
defaults are the paper's settings and are not expected to move; if they ever do, the
format gets a new prefix and ``ol1`` codes must keep decoding against the old defaults.

For the dashboard (GUI-free):

- :func:`encode` / :func:`decode` for a code to copy or paste (``decode`` also takes a
  whole link and picks its ``config`` parameter);
- :func:`link` for ``base_url?config=<code>``; :func:`code_from_url` reads it back;
- :func:`scenario_json` / :func:`load_json` for a JSON download / upload (size-capped,
  validated; an uploaded run summary is accepted too, its ``"scenario"`` is used).
"""

from __future__ import annotations

import base64
import binascii
import json
import re
import zlib
from typing import Any
from urllib.parse import parse_qsl, urlencode, urlsplit, urlunsplit

from .scenario import MAX_JSON_BYTES, Scenario, ScenarioError

__all__ = [
    "MAX_CODE_CHARS",
    "MAX_DECOMPRESSED_BYTES",
    "PREFIX",
    "QUERY_KEY",
    "code_from_url",
    "decode",
    "differences",
    "encode",
    "link",
    "load_json",
    "scenario_json",
]

#: Version prefix of every code.
PREFIX = "ol1."
#: Name of the query parameter in a link.
QUERY_KEY = "config"
#: Longest code accepted (a full scenario with every field changed is ~ 600 chars).
MAX_CODE_CHARS = 4096
#: Largest JSON a code may expand to; a scenario's JSON is far below it.
MAX_DECOMPRESSED_BYTES = min(MAX_JSON_BYTES, 16 * 1024)

_ALPHABET = re.compile(r"[A-Za-z0-9_-]*")
_PATH = "config"


def differences(scenario: Scenario, base: Scenario | None = None
                ) -> dict[str, dict[str, Any]]:
    """The fields of ``scenario`` that differ from ``base`` (default ``Scenario()``), as
    ``{group: {key: value in scenario}}``."""
    if not isinstance(scenario, Scenario):
        raise ScenarioError("scenario", type(scenario).__name__, "must be a Scenario")
    base = (Scenario() if base is None else base).to_dict()
    out: dict[str, dict[str, Any]] = {}
    for group, values in scenario.to_dict().items():
        changed = {k: v for k, v in values.items() if base[group][k] != v}
        if changed:
            out[group] = changed
    return out


def encode(scenario: Scenario) -> str:
    """A short URL-safe code for ``scenario`` (only what differs from the defaults)."""
    text = json.dumps(differences(scenario), separators=(",", ":"), sort_keys=True,
                      allow_nan=False)
    packed = zlib.compress(text.encode("utf-8"), 9)
    return PREFIX + base64.urlsafe_b64encode(packed).decode("ascii").rstrip("=")


def decode(code: str) -> Scenario:
    """The scenario of a code from :func:`encode` (or of a link from :func:`link`).

    Raises :class:`ScenarioError` for anything that is not a valid code: wrong type,
    too long, wrong prefix or characters, corrupted or truncated data, more than
    :data:`MAX_DECOMPRESSED_BYTES` once expanded, or a configuration that fails
    validation (then the message names the field).
    """
    if isinstance(code, bytes | bytearray):
        if len(code) > MAX_CODE_CHARS * 4:
            raise ScenarioError(_PATH, f"<{len(code)} bytes>", _too_long())
        try:
            code = bytes(code).decode("ascii")
        except UnicodeDecodeError:
            raise ScenarioError(_PATH, "<bytes>", "a configuration code is plain ASCII "
                                                  "text") from None
    if not isinstance(code, str):
        raise ScenarioError(_PATH, type(code).__name__, "a configuration code must be text")
    if len(code) > 4 * MAX_CODE_CHARS:  # even a link around a code cannot be this long
        raise ScenarioError(_PATH, f"<{len(code)} characters>", _too_long())
    code = code.strip()
    if "?" in code or "&" in code or "://" in code:
        found = code_from_url(code)
        if found is None:
            raise ScenarioError(_PATH, code, f"this link has no {QUERY_KEY}= parameter")
        code = found.strip()
    if len(code) > MAX_CODE_CHARS:
        raise ScenarioError(_PATH, f"<{len(code)} characters>", _too_long())
    if not code.startswith(PREFIX):
        raise ScenarioError(_PATH, code, f"a configuration code starts with {PREFIX!r}")
    body = code[len(PREFIX):]
    if not _ALPHABET.fullmatch(body):
        raise ScenarioError(_PATH, code, "a configuration code uses only letters, digits, "
                                         "'-' and '_' after its prefix")
    if len(body) % 4 == 1:
        raise ScenarioError(_PATH, code, "the code is truncated or has extra characters")
    try:
        packed = base64.urlsafe_b64decode(body + "=" * (-len(body) % 4))
    except (binascii.Error, ValueError):
        raise ScenarioError(_PATH, code, "the code is not valid base64url") from None
    if base64.urlsafe_b64encode(packed).decode("ascii").rstrip("=") != body:
        # Unused bits set in the last character: not a code that encode() wrote.
        raise ScenarioError(_PATH, code, "the code is corrupted (its last character is "
                                         "wrong); copy it again in full")
    text = _inflate(packed, code)
    try:
        data = json.loads(text.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise ScenarioError(_PATH, code, "the code does not hold a JSON configuration") from None
    if not isinstance(data, dict):
        raise ScenarioError(_PATH, code, "the code does not hold a JSON object of groups")
    return Scenario.from_dict(data)


def _too_long() -> str:
    return f"a configuration code has at most {MAX_CODE_CHARS} characters"


def _inflate(packed: bytes, code: str) -> bytes:
    """zlib-decompress at most MAX_DECOMPRESSED_BYTES; refuse anything larger or broken."""
    d = zlib.decompressobj()
    try:
        out = d.decompress(packed, MAX_DECOMPRESSED_BYTES + 1)
    except zlib.error:
        raise ScenarioError(_PATH, code, "the code is corrupted (it does not decompress); "
                                         "copy it again in full") from None
    if len(out) > MAX_DECOMPRESSED_BYTES or d.unconsumed_tail:
        raise ScenarioError(_PATH, f"<{len(code)} characters>",
                            f"the code expands to more than {MAX_DECOMPRESSED_BYTES} bytes; "
                            f"refused")
    if not d.eof:
        raise ScenarioError(_PATH, code, "the code is truncated; copy it again in full")
    if d.unused_data:
        raise ScenarioError(_PATH, code, "the code has extra data after its end")
    return out


def link(base_url: str, scenario: Scenario) -> str:
    """``base_url`` with ``?config=<code>`` (replacing any ``config`` already there)."""
    if not isinstance(base_url, str):
        raise ScenarioError("base_url", type(base_url).__name__, "must be text")
    code = encode(scenario)
    parts = urlsplit(base_url)
    query = [(k, v) for k, v in parse_qsl(parts.query, keep_blank_values=True)
             if k != QUERY_KEY]
    query.append((QUERY_KEY, code))
    return urlunsplit(parts._replace(query=urlencode(query, safe="-_.")))


def code_from_url(url: str) -> str | None:
    """The ``config`` parameter of a link (or a bare ``?config=...`` query), or None."""
    if not isinstance(url, str) or len(url) > 4 * MAX_CODE_CHARS:
        return None
    query = urlsplit(url).query if "://" in url else url.partition("?")[2] or url
    for key, value in parse_qsl(query, keep_blank_values=True):
        if key == QUERY_KEY:
            return value
    return None


def scenario_json(scenario: Scenario) -> str:
    """The JSON download of a configuration (``Scenario.to_json()``, every field)."""
    if not isinstance(scenario, Scenario):
        raise ScenarioError("scenario", type(scenario).__name__, "must be a Scenario")
    return scenario.to_json()


def load_json(data: str | bytes) -> Scenario:
    """A configuration from an uploaded JSON file: size-capped, parsed, validated.

    Takes what :func:`scenario_json` (``Scenario.to_json()``) writes, or a run summary
    (``orbitland simulate --summary``, ``Run.summary()``), whose ``"scenario"`` is used.
    Files over ``MAX_JSON_BYTES`` are refused before parsing; errors raise
    :class:`ScenarioError`.
    """
    if isinstance(data, bytearray | memoryview):
        data = bytes(data)
    if not isinstance(data, str | bytes):
        raise ScenarioError("scenario", type(data).__name__, "JSON must be given as text "
                            "(str or bytes)")
    # A str counts in UTF-8 bytes, as the file would; it has at least as many bytes as
    # characters, so a long one is refused before anything is encoded.
    size = len(data)
    if size <= MAX_JSON_BYTES and isinstance(data, str) and not data.isascii():
        size = len(data.encode("utf-8", "surrogatepass"))
    if size > MAX_JSON_BYTES:
        raise ScenarioError("scenario", f"<{size} bytes>",
                            f"JSON must be at most {MAX_JSON_BYTES} bytes")
    if isinstance(data, bytes) and data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]  # a UTF-8 byte-order mark, as some editors write
    elif isinstance(data, str) and data.startswith("\ufeff"):
        data = data[1:]
    try:
        doc = json.loads(data)
    except (ValueError, RecursionError) as exc:
        raise ScenarioError("scenario", "<document>", f"is not valid JSON ({exc})") from None
    if isinstance(doc, dict) and "scenario" in doc and "metrics" in doc:
        doc = doc["scenario"]  # a run summary
    return Scenario.from_dict(doc)
