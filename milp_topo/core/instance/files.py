"""Reading files: regular files only, UTF-8 text, JSON with every failure as one InstanceError.

Missing, unreadable, non-regular (a directory, a FIFO), empty, non-UTF-8, invalid
and too deeply nested files each give a one-line message naming the file.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import orjson

from ...errors import WHOLE_FILE, InstanceError
from .checks import show

__all__ = ["check_regular_file", "read_text", "load_json"]


def check_regular_file(path: Path, source: str, where: str, what: str) -> None:
    """An :class:`InstanceError` unless ``path`` is a regular file; the path is named once.

    ``source`` is the file the message starts with: ``path`` itself (then it is
    not repeated: ``nofile.json: cannot read the instance: no such file``) or the
    file that names ``path`` (a side file: then ``path`` is named too).
    """
    named = "" if str(path) == source else f" {show(str(path))}"
    try:
        if not path.exists():
            raise InstanceError(source, where, f"cannot read the {what}{named}: no such file")
        if path.is_dir():
            raise InstanceError(source, where, f"cannot read the {what}{named}: it is a directory")
        if not path.is_file():
            raise InstanceError(source, where, f"cannot read the {what}{named}: not a regular file")
    except OSError as exc:
        raise InstanceError(source, where, f"cannot read the {what}{named}: {exc.strerror or exc}") from None


def read_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of a regular file (a leading BOM is dropped), or an InstanceError."""
    source = str(path)
    check_regular_file(Path(path), source, WHOLE_FILE, what)
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise InstanceError(source, WHOLE_FILE, f"cannot read the {what}: {exc.strerror or exc}") from None
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InstanceError(
            source, WHOLE_FILE, f"not UTF-8 text: byte 0x{data[exc.start]:02x} at offset {exc.start}"
        ) from None


def load_json(path: str | Path, what: str = "JSON file") -> Any:
    """Decode a JSON file, turning every way it can fail into one :class:`InstanceError`.

    Covers missing, unreadable, non-regular, empty, non-UTF-8, invalid and
    too deeply nested files, and integers too long to convert.  orjson decodes first (a
    317 MB file of 4M flow entries: about three times faster than ``json``); what it
    refuses goes to ``json``, which accepts the same documents as before (``NaN``,
    integers of any length) and words every error.
    """
    source = str(path)
    text = read_text(path, what)
    if not text or text.isspace():  # (no copy of a large file, as strip() would make)
        raise InstanceError(source, WHOLE_FILE, f"empty file (expected a JSON {what})")
    try:
        return orjson.loads(text)
    except orjson.JSONDecodeError:
        pass  # the standard decoder reads what orjson refuses (NaN, integers past 64 bits) or says why not
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise InstanceError(
            source, WHOLE_FILE, f"not valid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}"
        ) from None
    except RecursionError:
        raise InstanceError(
            source, WHOLE_FILE, "not valid JSON here: nested too deeply (deeper than Python's recursion limit)"
        ) from None
    except ValueError as exc:  # e.g. an integer literal past Python's digit limit
        raise InstanceError(source, WHOLE_FILE, f"not valid JSON: {str(exc).split(';')[0]}") from None
