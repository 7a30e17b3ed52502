"""Output files that are never lost: checked before any work, written whole or not at all.

Every file ``modcore`` writes (a result's JSON, a figure, a generated scene,
a bench CSV) goes through here:

- :func:`check_output_path` refuses, before a solve starts, a target that
  cannot be written or must not be: an existing folder, a special file (a
  device, a pipe), a read-only file, a missing or unwritable folder, one of
  the files the command is reading (the scene, the config), a suffix the
  writer does not know.
- :func:`atomic_write_text` / :func:`atomic_output` write to a temporary file
  in the target's own folder and rename it over the target, so a crash
  mid-write leaves the old file or the new one, never half of one.
- :func:`write_with_fallback` writes there and, if that still fails (a full
  disk, a folder removed meanwhile), writes a named fallback file in the
  current folder or, failing that, the temporary folder, and says where.

Public API
----------
:class:`OutputRefused`, :class:`Written`, :func:`check_output_path`,
:func:`atomic_write_text`, :func:`atomic_write_bytes`, :func:`atomic_output`,
:func:`write_with_fallback`, :data:`PLOT_SUFFIXES`.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Iterator

from modcore.errors import ModcoreError

__all__ = [
    "PLOT_SUFFIXES",
    "OutputRefused",
    "Written",
    "atomic_output",
    "atomic_write_bytes",
    "atomic_write_text",
    "check_output_path",
    "write_with_fallback",
]

PLOT_SUFFIXES = (".png", ".pdf", ".svg", ".svgz", ".eps", ".ps", ".jpg", ".jpeg", ".tif", ".tiff", ".webp")
"""Figure suffixes matplotlib's Agg, PDF, SVG and PS canvases write (``--plot``, ``modcore plot``)."""


class OutputRefused(ModcoreError):
    """An output path refused before any work: the CLI prints its one line and exits 2."""


@dataclass(frozen=True)
class Written:
    """Where a file went: ``path``; ``fallback`` True when the target failed and ``error`` says why."""

    path: Path
    fallback: bool = False
    error: str = ""

    def describe(self, what: str, target: str | Path) -> str:
        """One line for the user: ``RESULT written to PATH`` or where the fallback went, and why."""
        if not self.fallback:
            return f"{what} written to {self.path}"
        return f"{what} NOT written to {target} ({self.error}); saved instead to {self.path}"


def check_output_path(
    target: str | Path,
    flag: str,
    reading: Iterable[str | Path | None] = (),
    suffixes: Iterable[str] | None = None,
) -> Path:
    """Refuse an output path that cannot or must not be written; return the path to write.

    Parameters
    ----------
    target
        The path the user gave.
    flag
        How the user gave it (``--json``, ``--plot``, ``-o``), for the message.
    reading
        Files the command reads (scene, config, result); writing over one is refused.
    suffixes
        The suffixes the writer knows (lower case, with the dot); None for any.
        A figure path without a suffix gets the first one (``.png``), as
        matplotlib would, and the returned path says so.

    Returns
    -------
    pathlib.Path
        The path that will be written (``target``, or ``target`` + ``.png``).

    Raises
    ------
    OutputRefused
        One line naming the flag, the path and what is wrong.
    """
    text = os.fspath(target)
    if not text.strip():
        raise OutputRefused(f"{flag}: an empty path")
    if "\0" in text:
        raise OutputRefused(f"{flag} {text!r}: the path holds a NUL byte")
    path = Path(text)
    for source in reading:
        if source is not None and _same_file(path, Path(source)):
            raise OutputRefused(f"{flag} {text}: is the input file {source} this command reads; "
                                "writing it would overwrite it")
    if suffixes is not None and not _exists(path):
        known = tuple(suffixes)
        if not path.suffix:
            path = path.with_name(path.name + known[0])
            for source in reading:
                if source is not None and _same_file(path, Path(source)):
                    raise OutputRefused(f"{flag} {path}: is the input file {source} this command reads")
        elif path.suffix.lower() not in known:
            raise OutputRefused(f"{flag} {text}: unknown suffix {path.suffix!r}; use one of {', '.join(known)}")
    try:
        info = os.stat(path)
    except FileNotFoundError:
        info = None
    except NotADirectoryError:
        blocking = next((p for p in path.parents if _exists(p) and not _is_folder(p)), path.parent)
        raise OutputRefused(f"{flag} {text}: {blocking} is a file, not a folder") from None
    except OSError as exc:
        raise OutputRefused(f"{flag} {text}: cannot be read as a path ({exc.strerror or exc})") from None
    if info is not None:
        if stat.S_ISDIR(info.st_mode):
            raise OutputRefused(f"{flag} {text}: is a folder; give a file name inside it")
        if not stat.S_ISREG(info.st_mode):
            raise OutputRefused(f"{flag} {text}: is not a regular file (a device, pipe or socket)")
        if not info.st_mode & 0o222:
            raise OutputRefused(f"{flag} {text}: is read-only")
        if suffixes is not None and path.suffix.lower() not in tuple(suffixes):
            raise OutputRefused(f"{flag} {text}: unknown suffix {path.suffix!r}; use one of {', '.join(suffixes)}")
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise OutputRefused(f"{flag} {text}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputRefused(f"{flag} {text}: folder {folder} is not writable")
    return path


def _is_folder(path: Path) -> bool:
    try:
        return path.is_dir()
    except OSError:
        return False


def _exists(path: Path) -> bool:
    """True for anything at ``path`` (a file, folder, device, pipe or dangling link)."""
    try:
        os.lstat(path)
        return True
    except OSError:
        return False


def _same_file(a: Path, b: Path) -> bool:
    """True when ``a`` and ``b`` name one file (by inode when both exist, by resolved path otherwise)."""
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
        return a.resolve() == b.resolve()
    except OSError:
        return False


@contextlib.contextmanager
def atomic_output(target: str | Path, suffix: str | None = None) -> Iterator[Path]:
    """A temporary path in ``target``'s folder, renamed over ``target`` when the block ends without error.

    Parameters
    ----------
    target
        The final file.
    suffix
        The temporary file's suffix (default ``target``'s; matplotlib picks
        the format from it).

    Yields
    ------
    pathlib.Path
        Where to write; removed if the block raises.
    """
    target = Path(target)
    folder = target.parent if str(target.parent) else Path(".")
    handle, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=suffix if suffix is not None else target.suffix,
                                    dir=folder)
    os.close(handle)
    temporary = Path(name)
    try:
        yield temporary
        _keep_mode(target, temporary)
        os.replace(temporary, target)
    except BaseException:
        with contextlib.suppress(OSError):
            temporary.unlink()
        raise


def _keep_mode(target: Path, temporary: Path) -> None:
    """Give the new file the old one's permissions, or the umask's default (mkstemp makes 0600)."""
    try:
        mode = stat.S_IMODE(os.stat(target).st_mode)
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        mode = 0o666 & ~umask
    os.chmod(temporary, mode)


def atomic_write_bytes(target: str | Path, data: bytes) -> None:
    """Write ``data`` to ``target`` through a temporary file in its folder, flushed to disk, then renamed."""
    with atomic_output(target) as temporary:
        with open(temporary, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())


def atomic_write_text(target: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``target`` atomically (:func:`atomic_write_bytes`)."""
    atomic_write_bytes(target, text.encode("utf-8"))


def write_with_fallback(
    target: str | Path,
    write: Callable[[Path], object],
    what: str = "result",
    fallback_dirs: Iterable[str | Path] | None = None,
) -> Written:
    """Write atomically to ``target``; if that fails, to a new named file in a fallback folder.

    Parameters
    ----------
    target
        The file the user asked for.
    write
        Writes the content to the path it is given (a temporary file).
    what
        What the file holds, for the fallback's name (``modcore-result-...``).
    fallback_dirs
        Where to try next, in order (default: the current folder, then the
        temporary folder).

    Returns
    -------
    Written
        Where the content went and, for a fallback, why the target failed.

    Raises
    ------
    OSError
        Only when every folder failed too (the content could not be saved anywhere).
    """
    target = Path(target)
    try:
        with atomic_output(target) as temporary:
            write(temporary)
        return Written(target)
    except OSError as exc:
        error = f"{type(exc).__name__}: {exc.strerror or exc}"
    folders = list(fallback_dirs) if fallback_dirs is not None else [Path.cwd(), Path(tempfile.gettempdir())]
    last: OSError | None = None
    for folder in folders:
        name = None
        try:
            handle, name = tempfile.mkstemp(prefix=f"modcore-{what}-{target.stem}-", suffix=target.suffix,
                                            dir=folder)
            os.close(handle)
            write(Path(name))
            return Written(Path(name), fallback=True, error=error)
        except OSError as exc:
            last = exc
            if name is not None:
                with contextlib.suppress(OSError):
                    os.unlink(name)
    assert last is not None
    raise last
