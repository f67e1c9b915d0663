"""Outputs written whole or not at all: to a temporary name in the same folder, renamed when
complete (``os.replace``, atomic on one file system).

A write that fails (disk full, file-size limit, unwritable or vanished folder, /proc) leaves
nothing behind: no truncated ``.npz``, no half-drawn PNG, no bag without its footer. The
failure is one :class:`OutputError` naming the output and the cause, which ``nip-twin``
prints in one line with exit status 2 (nip_twin/cli/__init__.py).

    with output_file(out) as tmp:            # tmp: same folder, same suffix, hidden name
        np.savez(tmp, ...)
    write_text(out, text)                    # the same for a text
    with output_files(png, json) as (a, b):  # several files: all renamed, or none kept
        ...
    with output_folder(dst) as tmp:          # a new folder (a bag, a report): renamed as a whole
        ...
    with output_folder(dst, merge=True) as tmp:   # into an existing folder: each file whole
        ...

Standard library only: importing this costs nothing (the quick commands import it).
"""

from __future__ import annotations

import contextlib
import os
import shutil
from pathlib import Path
from typing import Iterator

__all__ = ["OutputError", "output_file", "output_files", "output_folder", "write_text", "save_figure"]


class OutputError(Exception):
    """An output could not be written; nothing of it was left."""

    def __init__(self, path, cause) -> None:
        reason = cause.strerror if isinstance(cause, OSError) and cause.strerror else str(cause)
        super().__init__(f"cannot write {path}: {reason}; nothing was written")
        self.path = Path(path)
        self.reason = reason


def _temporary(path: Path) -> Path:
    """A hidden name beside ``path`` with its suffix (numpy, matplotlib and rosbags choose the
    format by the suffix or append one)."""
    return path.with_name(f".{path.stem}.partial-{os.urandom(4).hex()}{path.suffix}")


def _remove(p: Path) -> None:
    with contextlib.suppress(OSError):
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()


@contextlib.contextmanager
def output_files(*paths) -> Iterator[tuple[Path, ...]]:
    """Temporary names for ``paths``; renamed to them when the block ends without an error.
    On any error the temporary files are removed and an OSError becomes :class:`OutputError`
    (other errors pass unchanged); a file the block did not write is not created."""
    final = [Path(p) for p in paths]
    temps = [_temporary(p) for p in final]
    try:
        yield tuple(temps)
        for t, p in zip(temps, final):
            if t.exists():
                os.replace(t, p)
    except (OSError, OutputError) as exc:    # OutputError: of a nested write into a temporary name
        where = str(exc.path if isinstance(exc, OutputError) else exc.filename)
        bad = next((p for t, p in zip(temps, final) if t.stem in where or str(p) == where), final[0])
        raise OutputError(bad, exc.reason if isinstance(exc, OutputError) else exc) from None
    finally:
        for t in temps:
            if t.exists():
                _remove(t)


@contextlib.contextmanager
def output_file(path) -> Iterator[Path]:
    """:func:`output_files` for one file."""
    with output_files(path) as (tmp,):
        yield tmp


def write_text(path, text: str) -> None:
    """``Path(path).write_text(text)``, whole or not at all."""
    with output_file(path) as tmp:
        tmp.write_text(text)


def save_figure(fig, path, **kwargs) -> None:
    """``fig.savefig(path)``, whole or not at all (the format from the suffix of ``path``)."""
    with output_file(path) as tmp:
        fig.savefig(tmp, **kwargs)


@contextlib.contextmanager
def output_folder(path, merge: bool = False, create: bool = True) -> Iterator[Path]:
    """A temporary folder ``tmp`` whose last part is the name of ``path`` (a rosbag2 bag names
    its .mcap after its folder), inside a hidden folder beside ``path``; renamed to ``path``
    when the block ends without an error, removed on any error.

    ``merge=False``: ``path`` must not exist; the folder appears whole or not at all.
    ``merge=True`` (a report folder written again): an existing ``path`` keeps its other
    files and gets each file of ``tmp`` by its own rename, once the block has ended without
    an error. Each file is then whole, but the set is not atomic: a failure between two
    renames (a vanished folder) leaves the files renamed so far new and the rest old.
    ``create=False``: ``tmp`` is not made (for a writer that makes its folder itself)."""
    final = Path(path)
    made = final.parent          # the outermost folder made here (removed again on failure)
    while not made.parent.exists() and made.parent != made:
        made = made.parent
    made = None if made.exists() else made
    outer = _temporary(final.with_suffix(""))
    try:
        if not merge and final.exists():
            raise FileExistsError(17, "exists already", str(final))
        final.parent.mkdir(parents=True, exist_ok=True)
        outer.mkdir()
    except OSError as exc:
        if made is not None:
            _remove(made)
        raise OutputError(final, exc) from None
    tmp = outer / final.name
    ok = False
    try:
        if create:
            tmp.mkdir()
        yield tmp
        if merge and final.is_dir():
            for f in sorted(tmp.rglob("*")):
                dest = final / f.relative_to(tmp)
                if f.is_dir():
                    dest.mkdir(exist_ok=True)
                else:
                    os.replace(f, dest)
        else:
            os.replace(tmp, final)
        ok = True
    except (OSError, OutputError) as exc:
        raise OutputError(final, exc.reason if isinstance(exc, OutputError) else exc) from None
    finally:
        _remove(outer)
        if not ok and made is not None:
            _remove(made)
