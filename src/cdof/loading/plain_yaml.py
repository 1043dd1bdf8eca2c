"""The plainest YAML documents read without PyYAML: nested ``key: value`` lines.

Most sidecars are a few lines of ``key: value`` and indented sub-mappings. Reading
them needs no YAML library, and importing PyYAML costs about 10 ms of a ``cdof
check``'s start-up. :func:`read_plain_mapping` reads a strict subset of YAML and gives
exactly what ``yaml.safe_load`` gives for it; for anything outside the subset it
returns None and the caller parses the document with PyYAML
(:func:`cdof.loading.safe_yaml.parse_yaml`, which also words the errors).

The subset, line by line (anything else, anywhere, and the whole document goes to
PyYAML):

* blank lines and comment lines (``# ...``), no tabs, no carriage returns, no byte
  order mark, no document markers or directives;
* ``key: value`` or ``key:`` followed by more-indented lines (a sub-mapping), siblings
  in one column, a dedent back to an open column, no key twice in one mapping, at
  most :data:`~cdof.loading.limits.MAX_YAML_DEPTH` levels; a ``value`` may be
  followed by `` # comment``;
* keys: a letter or ``_`` then letters, digits, ``_ . -`` (not one of YAML 1.1's
  boolean or null words);
* values: ``true`` / ``false``; decimal integers (``0`` or no leading zero, an optional
  ``-``); decimal floats ``-?digits.digits`` with an optional signed exponent; and
  plain words: a letter or ``_`` then letters, digits, ``_ . - /``, or a non-zero
  digit, digits, then a letter and letters or digits (``3T``, ``2T1R``), none of
  YAML 1.1's boolean or null words. Everything PyYAML would read as another type
  (octal ``017``, hex, sexagesimal, dates, ``.inf``, ``yes``) is outside.
"""

from __future__ import annotations

import re
from typing import Any

from .limits import MAX_YAML_DEPTH

_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-]*\Z")
_LINE = re.compile(r"( *)([^ #:][^:]*?):(?: +(.*?))?(?: +#.*)?\Z")
_INT = re.compile(r"-?(?:0|[1-9][0-9]*)\Z")
_FLOAT = re.compile(r"-?[0-9]+\.[0-9]+(?:[eE][-+][0-9]+)?\Z")
_WORD = re.compile(r"(?:[A-Za-z_][A-Za-z0-9_.\-/]*|[1-9][0-9]*[A-Za-z][A-Za-z0-9]*)\Z")
#: YAML 1.1 words PyYAML reads as booleans or null (any case PyYAML accepts).
_SPECIAL = {w for base in ("yes", "no", "true", "false", "on", "off", "null")
            for w in (base, base.capitalize(), base.upper())} | {"~"}


def _scalar(text: str) -> tuple[bool, Any]:
    """(in the subset, value) of a plain scalar."""
    if text == "true":
        return True, True
    if text == "false":
        return True, False
    if _INT.match(text):
        return True, int(text)
    if _FLOAT.match(text):
        return True, float(text)
    if _WORD.match(text) and text not in _SPECIAL:
        return True, text
    return False, None


def read_yaml(data: bytes | str, label: str) -> Any:
    """The Python value of the YAML document ``data``: by :func:`read_plain_mapping` when
    it is in the plain subset, else by PyYAML (:func:`cdof.loading.safe_yaml.parse_yaml`,
    imported only then, which raises the :class:`~cdof.errors.InputError` of a bad document)."""
    from .files import check_text_size

    raw = data.encode("utf-8") if isinstance(data, str) else data
    check_text_size(raw, label)
    try:
        doc = read_plain_mapping(raw.decode("utf-8"))
    except UnicodeDecodeError:
        doc = None
    if doc is not None:
        return doc
    from .safe_yaml import parse_yaml

    return parse_yaml(raw, label)


def read_plain_mapping(text: str) -> dict | None:
    """The mapping of a document in the plain subset (see the module), or None when
    the document is outside it (then parse it with PyYAML).

    Example:
        >>> read_plain_mapping("end_effector: platform\\nexpect:\\n  mobility: 3  # F\\n  pattern: 3T\\n")
        {'end_effector': 'platform', 'expect': {'mobility': 3, 'pattern': '3T'}}
        >>> read_plain_mapping("loops:\\n  - a\\n") is None
        True
    """
    if "\t" in text or "\r" in text or text.startswith("\ufeff"):
        return None
    root: dict = {}
    stack: list[tuple[int, dict]] = [(0, root)]  # open mappings: (column, mapping)
    pending: dict | None = None  # a "key:" line's mapping, waiting for its first line
    pending_col = 0
    for raw in text.split("\n"):
        stripped = raw.lstrip(" ")
        if not stripped or stripped.startswith("#"):
            continue
        m = _LINE.match(raw)
        if m is None:
            return None
        col, key, value = len(m.group(1)), m.group(2), (m.group(3) or "").rstrip(" ")
        if not _KEY.match(key) or key in _SPECIAL:
            return None
        if pending is not None:
            if col <= pending_col or len(stack) >= MAX_YAML_DEPTH:
                return None  # "key:" with nothing under it is null in YAML: leave it to PyYAML
            stack.append((col, pending))
            pending = None
        while stack and col < stack[-1][0]:
            stack.pop()
        if not stack or col != stack[-1][0]:
            return None  # a dedent to a column no mapping has
        target = stack[-1][1]
        if key in target:
            return None  # a duplicate: PyYAML's path refuses it with its line
        if not value:
            target[key] = pending = {}
            pending_col = col
            continue
        ok, parsed = _scalar(value)
        if not ok:
            return None
        target[key] = parsed
    if pending is not None or not root:
        return None
    return root


__all__ = ["read_plain_mapping", "read_yaml"]
