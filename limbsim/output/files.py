"""Writing output files safely: one writer per output, no symbolic links followed.

A long batch writes several files next to its output ``out`` (a working file, a settings
record, a lock). Two things could make them lie or do harm, and this module guards both:

* **Two writers on one output.** :class:`OutputLock` takes an exclusive ``flock`` on
  ``<out>.lock`` for the whole run and writes into it who holds it (pid, host, start time,
  command). A second run fails at once with :class:`OutputInUseError` naming that run instead
  of interleaving its rows with the first. The kernel drops a ``flock`` when its process ends,
  however it ends, so a lock file left by a killed run never blocks the next one.
* **Links.** Every file is created with ``O_CREAT | O_EXCL | O_NOFOLLOW`` (or opened with
  ``O_NOFOLLOW``), so nothing is ever written through a symbolic link to a file elsewhere;
  :func:`refuse_link` turns a link found at an output path into an error that says what to do.

Everything here raises ``ValueError`` subclasses with a message naming the path, so that a
command line can report them as bad input (exit 1).
"""

from __future__ import annotations

import errno
import json
import os
import platform
import sys
import time
from pathlib import Path

try:
    import fcntl
except ImportError:  # not POSIX: the lock falls back to an exclusively created file
    fcntl = None  # type: ignore[assignment]

__all__ = [
    "LOCK_SUFFIX",
    "OutputInUseError",
    "OutputLock",
    "create_new",
    "open_existing",
    "refuse_link",
    "remove_file",
    "replace_whole",
]

LOCK_SUFFIX = ".lock"
_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_CLOEXEC = getattr(os, "O_CLOEXEC", 0)
_NEW_FILE_MODE = 0o666  # the process umask applies, as for open(..., "w")


class OutputInUseError(ValueError):
    """Another run holds the lock of this output; the message names it (pid, host, start)."""


def refuse_link(path: Path, what: str) -> None:
    """Raise ValueError when ``path`` is a symbolic link (limbsim writes only its own files).

    Args:
        path: a path limbsim is about to create, replace or remove.
        what: what the file is, for the message (e.g. ``"the working file"``).
    """
    if path.is_symlink():
        raise ValueError(f"{what} {str(path)!r} is a symbolic link (to "
                         f"{os.readlink(path)!r}); limbsim does not write through or replace "
                         f"links: remove the link, or give the real path as out.")


def _link_error(path: Path, what: str, e: OSError) -> ValueError:
    if e.errno == errno.ELOOP or path.is_symlink():
        return ValueError(f"{what} {str(path)!r} is a symbolic link; limbsim does not write "
                          f"through links: remove the link, or give the real path as out.")
    if e.errno == errno.EISDIR or path.is_dir():
        return ValueError(f"{what} {str(path)!r} is a directory; move it away or choose "
                          f"another out.")
    raise e


def create_new(path: Path, what: str) -> int:
    """Create ``path`` as a new, empty regular file and return a write-only descriptor.

    ``O_EXCL`` with ``O_NOFOLLOW``: the call fails rather than open an existing file or a link
    planted at ``path`` (the caller removes an old file of its own first, with
    :func:`remove_file`).

    Raises:
        ValueError: ``path`` is a link or a directory, or exists already.
    """
    try:
        return os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _CLOEXEC,
                       _NEW_FILE_MODE)
    except FileExistsError:
        refuse_link(path, what)
        raise ValueError(f"{what} {str(path)!r} appeared while limbsim was creating it; is "
                         f"another program writing there? Remove it and run again.") from None
    except OSError as e:
        raise _link_error(path, what, e) from None


def open_existing(path: Path, flags: int, what: str) -> int:
    """Open an existing regular file without following a link at ``path``.

    Raises:
        ValueError: ``path`` is a link or a directory.
    """
    try:
        return os.open(path, flags | _NOFOLLOW | _CLOEXEC)
    except OSError as e:
        if isinstance(e, FileNotFoundError):
            raise
        raise _link_error(path, what, e) from None


def replace_whole(path: Path, data: bytes, what: str) -> None:
    """Write ``data`` to ``path`` whole or not at all: a new temporary file beside it (O_EXCL, no
    link followed, named by this process and thread), flushed to disk, then renamed over it.

    Raises:
        ValueError: ``path`` is a link, or the temporary file cannot be created (see
            :func:`create_new`).
    """
    import threading  # noqa: PLC0415

    refuse_link(path, what)
    tmp = path.with_name(f"{path.name}.{os.getpid()}-{threading.get_ident()}.tmp")
    tmp.unlink(missing_ok=True)  # a leftover of this process and thread (the name is ours)
    fd = create_new(tmp, f"{what}'s temporary file")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def remove_file(path: Path, what: str) -> None:
    """Remove a regular file of ours if it exists; refuse a link or a directory there."""
    refuse_link(path, what)
    if path.is_dir():
        raise ValueError(f"{what} {str(path)!r} is a directory; move it away or choose another "
                         f"out.")
    path.unlink(missing_ok=True)


def _holder_text() -> str:
    """Who holds a lock, as one JSON line (read back by the run that finds the lock taken)."""
    return json.dumps({
        "pid": os.getpid(),
        "host": platform.node() or "unknown",
        "started": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "command": " ".join(sys.argv)[:500],
    }) + "\n"


def _show_started(started: str) -> str:
    """The holder's start time, recorded as ISO 8601 UTC (``2026-12-15T13:37:29Z``), as a
    reader writes it: ``2026-12-15 13:37:29 UTC`` (anything else is shown as recorded)."""
    try:
        return time.strftime("%Y-%m-%d %H:%M:%S UTC", time.strptime(started,
                                                                    "%Y-%m-%dT%H:%M:%SZ"))
    except (TypeError, ValueError):
        return str(started)


def _describe_holder(text: str) -> str:
    try:
        info = json.loads(text)
        return (f"pid {info['pid']} on host {info['host']}, started "
                f"{_show_started(info['started'])}, command {info['command']!r}")
    except (ValueError, KeyError, TypeError):
        return "a run that has not yet written its name"


class OutputLock:
    """An exclusive lock on one output, held for a whole run (a context manager).

    The lock is ``flock(LOCK_EX | LOCK_NB)`` on ``<out>.lock`` (created without following a
    link); the file holds one JSON line naming the holder. :meth:`release` removes the file
    while still holding the lock; a run that opened the old file before it was removed sees
    that the path no longer names the file it locked and tries again, so two runs can never
    both hold "the" lock. Where ``fcntl`` does not exist the lock file is created with
    ``O_EXCL`` instead, and a run that was killed leaves it behind (the message says so).

    Args:
        out: the output the lock protects; the lock file is ``<out>.lock`` beside it.
    """

    def __init__(self, out: Path) -> None:
        self.out = Path(out)
        self.path = self.out.with_name(self.out.name + LOCK_SUFFIX)
        self._fd: int | None = None

    def acquire(self) -> OutputLock:
        """Take the lock; raise :class:`OutputInUseError` naming the holder if it is taken."""
        if self._fd is not None:
            return self
        what = "The lock file"
        if fcntl is None:
            try:
                fd = create_new(self.path, what)
            except ValueError:
                raise OutputInUseError(self._busy(self._read_holder(), stale_possible=True)
                                       ) from None
        else:
            while True:
                try:
                    fd = os.open(self.path, os.O_RDWR | os.O_CREAT | _NOFOLLOW | _CLOEXEC,
                                 _NEW_FILE_MODE)
                except OSError as e:
                    raise _link_error(self.path, what, e) from None
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    holder = os.read(fd, 4096).decode("utf-8", "replace")
                    os.close(fd)
                    raise OutputInUseError(self._busy(holder, stale_possible=False)) from None
                except BaseException:
                    os.close(fd)
                    raise
                try:
                    here = os.stat(self.path, follow_symlinks=False)
                except FileNotFoundError:
                    here = None
                mine = os.fstat(fd)
                if here is not None and (here.st_dev, here.st_ino) == (mine.st_dev, mine.st_ino):
                    break
                os.close(fd)  # the holder removed the file as we opened it: try the new one
            os.ftruncate(fd, 0)
        os.write(fd, _holder_text().encode())
        self._fd = fd
        return self

    def release(self) -> None:
        """Remove the lock file and drop the lock (a no-op when not held)."""
        if self._fd is None:
            return
        try:
            self.path.unlink(missing_ok=True)
        finally:
            os.close(self._fd)
            self._fd = None

    def _read_holder(self) -> str:
        try:
            fd = open_existing(self.path, os.O_RDONLY, "The lock file")
        except (OSError, ValueError):
            return ""
        try:
            return os.read(fd, 4096).decode("utf-8", "replace")
        finally:
            os.close(fd)

    def _busy(self, holder: str, stale_possible: bool) -> str:
        text = (f"{str(self.out)!r} is being written by another batch ({_describe_holder(holder)});"
                f" wait for it to finish or stop it, or choose another out.")
        if stale_possible:
            text += (f" If that run no longer exists, delete {str(self.path)!r}.")
        else:
            text += " (The lock is released when that process ends.)"
        return text

    def __enter__(self) -> OutputLock:
        return self.acquire()

    def __exit__(self, *exc: object) -> None:
        self.release()
