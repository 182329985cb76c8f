"""Files written whole or not at all: a temporary file beside the target, then a rename.

Every file the package writes (a result, a CSV, a picture, a generated instance)
goes through here.  The data is written to a temporary file in the target's own
folder (so the rename stays on one file system), flushed to disk, given the
target's mode, then renamed over the target: a reader sees the old file or the
new one, never half of one, and a failure (a full disk, a killed process)
leaves the old file as it was and no temporary file behind.

The mode: an existing target keeps its own; a new file gets ``0o666`` less the
umask, as ``open()`` would give it (``tempfile.mkstemp`` makes ``0o600`` files).

Only the standard library is imported here: the command line uses it before any
heavy import.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

__all__ = ["atomic_path", "write_atomically", "save_figure", "file_mode", "is_path"]


def is_path(target: object) -> bool:
    """Whether ``target`` names a file (a ``str`` or path-like), not an open file object."""
    return isinstance(target, str | os.PathLike)


def file_mode(path: Path) -> int:
    """The mode a file written at ``path`` gets: the existing file's, else ``0o666`` less the umask."""
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except FileNotFoundError:
        mask = os.umask(0o022)
        os.umask(mask)
        return 0o666 & ~mask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], *, replace: bool = True) -> Iterator[Path]:
    """A temporary path beside ``path`` (with its suffix) to write; on success it becomes ``path``.

    The suffix is kept so that writers that choose the format by extension
    (matplotlib, Pillow) write the format ``path`` asks for.  With ``replace``
    false the temporary file is linked into place, which fails with
    :class:`FileExistsError` if ``path`` exists (a file is never overwritten by
    accident).  On any error the temporary file is removed and ``path`` is untouched.

    Raises
    ------
    OSError
        If the folder cannot be written, the disk is full, ...
    """
    target = Path(path)
    folder = target.parent if str(target.parent) else Path(".")
    fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=f".tmp{target.suffix}", dir=folder)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with open(tmp, "rb") as fh:  # the writer may have closed it without syncing
            os.fsync(fh.fileno())
        os.chmod(tmp, file_mode(target))
        if replace:
            os.replace(tmp, target)
        else:
            try:
                os.link(tmp, target)
            except FileExistsError:
                raise
            except OSError:  # no hard links on this file system: check, then rename
                if target.exists():
                    raise FileExistsError(17, "File exists", str(target)) from None
                os.replace(tmp, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def write_atomically(path: str | os.PathLike[str], data: str | bytes, *, replace: bool = True) -> None:
    """Write ``data`` (text as UTF-8) to ``path`` through :func:`atomic_path`."""
    blob = data.encode("utf-8") if isinstance(data, str) else data
    with atomic_path(path, replace=replace) as tmp:
        with open(tmp, "wb") as fh:
            view = memoryview(blob)
            while view:
                view = view[fh.write(view) :]
            fh.flush()


def save_figure(fig: object, path: str | os.PathLike[str] | object, **kwargs: object) -> None:
    """``fig.savefig(path, **kwargs)`` written atomically when ``path`` names a file.

    The format is ``path``'s extension (``png`` without one); an open file
    object is written as it is.
    """
    if not is_path(path):
        fig.savefig(path, **kwargs)  # type: ignore[attr-defined]
        return
    fmt = Path(path).suffix.lstrip(".").lower() or "png"  # type: ignore[arg-type]
    with atomic_path(path) as tmp:  # type: ignore[arg-type]
        fig.savefig(tmp, format=fmt, **kwargs)  # type: ignore[attr-defined]
