"""The one check of a command's output paths, and the writing of them.

Every command names what it will write (:class:`Output`: ``-o``, ``--plot``,
``--animate``, ``--draw``, ``--frames``, ``--out``, ...) and what it reads (the
instance, its ``flow_matrix`` side files, a tree file, a mission's phase files,
results files: :func:`instance_files`), and :func:`check_outputs` refuses, in
one line and before any solve, an output that

- is one of the inputs (the same file, by name, link or hard link),
- is named by two outputs of the same command,
- is a directory, sits in a folder that does not exist or cannot be written,
- exists where the command must not overwrite (``generate`` without ``--force``),
- is a picture whose extension matplotlib does not write (``--animate``: ``.gif``).

The files are written atomically (:mod:`milp_topo.core.atomic_files`: a
temporary file beside the target, then a rename; an existing file keeps its
mode, a new one follows the umask), and a failed write (a full disk) is one line
naming the option and the file, the old file kept, no temporary file left.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..core.atomic_files import write_atomically
from ..errors import OptionError

__all__ = [
    "Output",
    "check_outputs",
    "instance_files",
    "mission_files",
    "picture_formats",
    "write_output",
    "picture_errors",
]

KINDS = ("data", "picture", "gif", "dir")


@dataclass(frozen=True)
class Output:
    """A path a command will write.

    Attributes
    ----------
    flag : str
        The option that names it (``-o``, ``--plot``, ...), for the messages.
    path : str
    kind : str
        ``data`` (any name), ``picture`` (a format matplotlib writes, by
        extension), ``gif`` (``.gif`` only) or ``dir`` (a folder, created).
    overwrite : bool
        False: an existing file is refused (``generate`` without ``--force``).
    """

    flag: str
    path: str
    kind: str = "data"
    overwrite: bool = True


def picture_formats() -> list[str]:
    """The extensions a picture may have: matplotlib's formats, except ``pgf`` (it needs LaTeX)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    return sorted(set(FigureCanvasAgg.get_supported_filetypes()) - {"pgf"})


def _short(path: str, limit: int = 80) -> str:
    return path if len(path) <= limit else f"{path[:40]}...{path[-20:]} ({len(path)} characters)"


def _same(a: Path, b: Path) -> bool:
    """Whether two paths name one file (links included); paths that do not exist are compared by name."""
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    try:
        return os.path.realpath(a) == os.path.realpath(b)
    except (OSError, ValueError):
        return False


def check_outputs(outputs: Sequence[Output | None], inputs: Iterable[str | os.PathLike[str] | None]) -> None:
    """Refuse, in one line, any output that is an input, is named twice, or cannot be written.

    Raises
    ------
    OptionError
        Naming the output's flag, the path and what is wrong.
    """
    given = [o for o in outputs if o is not None and o.path]
    read = [Path(p) for p in inputs if p]
    for out in given:
        try:
            _check_one(out)
        except OSError as exc:  # a name too long, a loop of links, ...
            raise OptionError(out.flag, f"cannot write {_short(out.path)!r}: {exc.strerror or exc}") from None
        target = Path(out.path)
        for path in read:
            if _same(target, path):
                raise OptionError(out.flag, f"{out.path!r} is an input file; refusing to overwrite it")
    for i, a in enumerate(given):
        for b in given[i + 1 :]:
            if _same(Path(a.path), Path(b.path)):
                raise OptionError(b.flag, f"{b.path!r} is also the file of {a.flag}; give two files")


def _check_one(out: Output) -> None:
    if out.kind not in KINDS:
        raise ValueError(f"unknown output kind {out.kind!r}")
    target = Path(out.path)
    if out.kind == "dir":
        if target.exists() and not target.is_dir():
            raise OptionError(out.flag, f"cannot write {out.path!r}: it is a file, not a directory")
        return
    if out.kind == "gif" and target.suffix.lower() != ".gif":
        raise OptionError(out.flag, f"the animation is written as a GIF: give a .gif file, not {out.path!r}")
    if out.kind == "picture":
        formats = picture_formats()
        ext = target.suffix.lower().lstrip(".")
        if ext not in formats:
            got = f"extension .{ext}" if ext else "no extension"
            raise OptionError(
                out.flag, f"{out.path!r} has {got}; the picture's format is its extension: {', '.join(formats)}"
            )
    if target.is_dir():
        raise OptionError(out.flag, f"{out.path!r} is a directory")
    parent = target.parent if str(target.parent) else Path(".")
    if not parent.is_dir():
        raise OptionError(out.flag, f"directory {str(parent)!r} does not exist")
    if target.exists() and not out.overwrite:
        raise OptionError(out.flag, f"{out.path} exists; pass --force to overwrite it")
    if not os.access(parent, os.W_OK) or (target.exists() and not os.access(target, os.W_OK)):
        raise OptionError(out.flag, f"cannot write {out.path!r}: permission denied")


def _side_files(doc: Any, base: Path) -> list[Path]:
    """The ``.npy``/``.csv`` side files a decoded instance or mission document names."""
    if not isinstance(doc, dict):
        return []
    named = [doc.get("flow_matrix")]
    phases = doc.get("phases")
    if isinstance(phases, list):
        named += [p.get("flow_matrix") for p in phases if isinstance(p, dict)]
    return [base / x for x in named if isinstance(x, str) and x]


def instance_files(path: str | os.PathLike[str], doc: Any = None) -> list[Path]:
    """The files reading instance (or mission) ``path`` reads: itself and the side files its document names."""
    files = [Path(path)]
    if doc is None and Path(path).suffix.lower() == ".json":
        from ..core.instance.files import load_json

        with contextlib.suppress(Exception):  # a bad file is the reader's one-line error, later
            doc = load_json(path, "instance")
    return files + _side_files(doc, Path(path).parent)


def mission_files(path: str | os.PathLike[str], doc: Any) -> list[Path]:
    """The files a mission reads: itself and every phase's side file."""
    return instance_files(path, doc)


def write_output(out: Output, data: str | bytes) -> None:
    """Write ``data`` to ``out.path`` atomically; a failure is one line naming the flag and the file."""
    try:
        write_atomically(out.path, data, replace=out.overwrite)
    except FileExistsError:
        raise OptionError(out.flag, f"{out.path} exists; pass --force to overwrite it") from None
    except OSError as exc:
        raise OptionError(out.flag, f"cannot write {out.path!r}: {exc.strerror or exc}") from None


@contextlib.contextmanager
def picture_errors(out: Output) -> Iterator[None]:
    """Draw ``out`` inside: a failed draw or write is one line naming the flag and the file.

    The drawing functions write atomically themselves
    (:func:`~milp_topo.core.atomic_files.save_figure`), so a full disk or a
    format the writer refuses leaves the old file as it was.
    """
    try:
        yield
    except OSError as exc:
        raise OptionError(out.flag, f"cannot write {out.path!r}: {exc.strerror or exc}") from None
    except ValueError as exc:  # a writer refusing the format or the data
        raise OptionError(out.flag, f"cannot write the picture {out.path!r}: {exc}") from None


def write_stdout(text: str) -> None:
    """Print ``text`` and flush it; a full device is one line (``BrokenPipeError``, a closed reader, passes on).

    After a failed write, stdout is pointed at ``/dev/null`` so that Python's own
    flush at exit adds no second message.
    """
    import sys

    try:
        sys.stdout.write(text)
        sys.stdout.flush()
    except BrokenPipeError:
        raise
    except OSError as exc:
        _silence_stdout()
        raise OptionError("stdout", f"cannot write the output: {exc.strerror or exc}") from None


def _silence_stdout() -> None:
    import sys

    with contextlib.suppress(OSError, ValueError, AttributeError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
