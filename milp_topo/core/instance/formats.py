"""Which format an instance file is in, told by its content: JSON or an OCST benchmark file.

A JSON instance is an object, so its first character (past white space and a
byte-order mark) is ``{``; an OCST file starts with its node count ``n``.  The
extension decides only when the content fits neither (a broken ``.json`` file is
then read as JSON, whose reader says what is wrong); anything else is one
:class:`~milp_topo.errors.InstanceError` that names the formats tried and what
the file starts with, never a message of the wrong reader (``README.md`` read as
an OCST file used to say ``n: expected the node count, got '#'``).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Literal

from ...errors import WHOLE_FILE, InstanceError
from .checks import show
from .files import check_regular_file

__all__ = ["detect_format", "FORMATS"]

#: The instance formats, as ``--format`` names them.
FORMATS = ("json", "ocst")

_PREFIX_BYTES = 4096  # enough to see the first token of any instance file
_INTEGER = re.compile(r"[+]?\d+")


def detect_format(path: str | Path) -> Literal["json", "ocst"]:
    """``"json"`` or ``"ocst"``, by the file's content (the extension only breaks a tie).

    Raises
    ------
    InstanceError
        If the file is missing or not a regular file, is empty, or starts like
        neither format (the message names both and the file's first characters).

    Examples
    --------
    >>> detect_format("instances/paper_example.json")
    'json'
    >>> detect_format("README.md")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    milp_topo.errors.InstanceError: README.md: not an instance file: tried JSON (an object, starting with '{') and OCST (the node count n first), but it starts with '# milp_topo'; --format json|ocst reads it as one
    """  # noqa: E501
    path = Path(path)
    source = str(path)
    check_regular_file(path, source, WHOLE_FILE, "instance")
    try:
        with path.open("rb") as f:
            head = f.read(_PREFIX_BYTES)
    except OSError as exc:
        raise InstanceError(source, WHOLE_FILE, f"cannot read the instance: {exc.strerror or exc}") from None
    text = head.decode("utf-8", errors="replace").lstrip("\ufeff").lstrip()
    if not text:
        raise InstanceError(source, WHOLE_FILE, "empty file (expected a JSON instance or an OCST file)")
    if text.startswith("{"):
        return "json"
    first = text.split(None, 1)[0]
    if _INTEGER.fullmatch(first):
        return "ocst"
    if path.suffix.lower() == ".json":
        return "json"  # a broken JSON file: the JSON reader says where
    start = show(text.splitlines()[0][:40])
    raise InstanceError(
        source,
        WHOLE_FILE,
        "not an instance file: tried JSON (an object, starting with '{') and OCST (the node count n first), "
        f"but it starts with {start}; --format json|ocst reads it as one",
    )
