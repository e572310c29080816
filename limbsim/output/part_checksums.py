"""Checksums of the files a long run writes in parts, so that nothing is read back unchecked.

A map (:mod:`limbsim.studies.maps.study`) and a batch on an executor (:mod:`limbsim.studies.batch.parts`) write one
Parquet part file per chunk, and a resumed run reads them back as results. A part damaged on
disk (a bad sector, a copy cut short, a hand edit) could otherwise be read as data: Parquet
checks neither its pages nor its values, so a changed byte may change a force silently, or make
the reader raise an error that says nothing about the part.

Each part ``part-….parquet`` gets a checksum file ``part-….parquet.sha256`` beside it, in
``sha256sum`` format (``<hex digest>  <file name>``, so ``sha256sum -c`` checks it too). The
digest is of the bytes written; the checksum file is written (under a temporary name, then
renamed) only after the part has been renamed into place, so a part without one was cut short
and is not trusted. :func:`read_verified` reads a part's bytes once and returns them only when
they match: what is checked is what is parsed. A part that does not match, or has no checksum,
is recomputed and a :class:`DamagedPartWarning` names it (the command line prints it as a
``note:`` line).
"""

from __future__ import annotations

import contextlib
import hashlib
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path

from limbsim.output.files import replace_whole

__all__ = ["CHECKSUM_SUFFIX", "DamagedPart", "DamagedPartWarning", "checksum_path",
           "notes_on_stderr", "read_verified", "sha256_hex", "write_verified"]

CHECKSUM_SUFFIX = ".sha256"


class DamagedPartWarning(UserWarning):
    """A part file, or rows of a working file, did not match its checksum (or had none) and is
    computed again; the message names it."""


class DamagedPart(ValueError):
    """A part file that cannot be trusted: the message says why (no checksum, a mismatch)."""


def sha256_hex(data: bytes) -> str:
    """The SHA-256 of ``data``, as 64 hex digits."""
    return hashlib.sha256(data).hexdigest()


def checksum_path(part: Path) -> Path:
    """The checksum file of ``part``: ``<part>.sha256``."""
    return part.with_name(part.name + CHECKSUM_SUFFIX)


def write_verified(part: Path, data: bytes) -> None:
    """Write ``data`` to ``part`` (whole or absent), then its checksum file."""
    replace_whole(part, data, "The part file")
    replace_whole(checksum_path(part), f"{sha256_hex(data)}  {part.name}\n".encode(),
                  "The part's checksum file")


def read_verified(part: Path) -> bytes:
    """The bytes of ``part``, read once, when they match its checksum file.

    Raises:
        DamagedPart: there is no checksum file (the run was cut short between the two, or the
            part is from an earlier limbsim), it is not one, or the bytes do not match.
        FileNotFoundError: there is no part.
    """
    data = part.read_bytes()
    try:
        recorded = checksum_path(part).read_text(encoding="ascii")
    except FileNotFoundError:
        raise DamagedPart(f"{part.name} has no checksum file ({part.name}{CHECKSUM_SUFFIX}: "
                          f"its run was cut short, or an earlier limbsim wrote it)") from None
    except (OSError, UnicodeDecodeError):
        raise DamagedPart(f"{part.name}'s checksum file {part.name}{CHECKSUM_SUFFIX} cannot be "
                          f"read") from None
    fields = recorded.split()
    if len(fields) != 2 or fields[1] != part.name or len(fields[0]) != 64:
        raise DamagedPart(f"{part.name}'s checksum file {part.name}{CHECKSUM_SUFFIX} is not one "
                          f"(expected '<sha256>  {part.name}')")
    actual = sha256_hex(data)
    if actual != fields[0].lower():
        raise DamagedPart(f"{part.name} does not match its checksum (SHA-256 {actual[:12]}…, "
                          f"{fields[0][:12]}… recorded when it was written): it changed on disk")
    return data


@contextlib.contextmanager
def notes_on_stderr(command: str, category: type[Warning] = DamagedPartWarning
                    ) -> Iterator[None]:
    """Within the block, each warning of ``category`` is printed as it happens as one line
    ``<command>: note: <message>`` on stderr (not Python's two-line warning); other warnings
    are shown as usual."""
    shown = warnings.showwarning

    def show(message, cat, filename, lineno, file=None, line=None):  # noqa: ANN001
        if issubclass(cat, category):
            print(f"{command}: note: {message}", file=sys.stderr, flush=True)
        else:
            shown(message, cat, filename, lineno, file, line)

    with warnings.catch_warnings():
        warnings.simplefilter("always", category)
        warnings.showwarning = show
        yield
