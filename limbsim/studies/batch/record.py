"""What a batch results file was made from: its settings record ``<out>.settings.json``.

A results table holds, per case, its input (posture id, joint angles, load, site, direction)
but not the model and solver settings that turned that input into forces. The settings record
beside it does, so that a resumed batch can tell a continuation of the same batch from a new
batch aimed at the same file::

    {"format": "limbsim batch settings record", "format_version": 1,
     "settings": {"variant": "anatomical", "centre_of_mass": "midpoint", "bounds": "paper",
                  "balanced": ["elbow", "wrist"], "solver": "CLARABEL",
                  "limbsim_version": "0.1.0"},
     "muscles": ["DELT1", ...], "backends": ["reference"]}

A generic MuJoCo model (``solve_batch(model=...)``) records instead of the paper arm's variant
and centre of mass: ``model`` (the path or name given), ``model_file_sha256`` (for a file: the
SHA-256 of its bytes, so an edited MJCF is refused), ``compiled_model_sha256`` (MuJoCo's binary
image of the compiled model: also catches an included file, the added sites or another MuJoCo),
``locked``, ``balanced`` (in column order), ``sites`` (``name=body:x,y,z``), ``bounds``,
``solver`` and the limbsim version.

Every entry of ``settings``, the muscle list and the backend must be equal for a resume.
``backends`` lists the backend that wrote the cases (a list, so that a file written by an
earlier limbsim, which let a resume switch backends, names both and is not resumed): the
``fast`` backend agrees with the ``reference`` one only within its stated tolerance (1e-6), so
a file resumed under the other backend would be neither backend's table, nor byte-identical to
an uninterrupted run. The record is written whole under a temporary name
and renamed, never through a symbolic link.
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from limbsim.output.files import refuse_link, replace_whole

__all__ = ["RECORD_SUFFIX", "BatchRecord", "make_record", "read_record", "record_path",
           "write_record"]

RECORD_SUFFIX = ".settings.json"
_FORMAT = "limbsim batch settings record"
_FORMAT_VERSION = 1


_WHY = {
    "model_file_sha256": " (the MJCF file was changed)",
    "compiled_model_sha256": " (the compiled model differs: its MJCF or an included file, the "
                             "added sites, or MuJoCo's version)",
}
"""What a changed digest means, added to its difference."""


@dataclass(frozen=True)
class BatchRecord:
    """The settings a results file was made with.

    Attributes:
        settings: name -> value (str, or list of str), every one of which must match on resume.
        muscles: (K,) muscle names of the model, the order within each case.
        backends: the backends that wrote cases (one, for a file of this limbsim; compared).
    """

    settings: Mapping[str, Any]
    muscles: tuple[str, ...]
    backends: tuple[str, ...]

    def differences(self, wanted: BatchRecord) -> list[str]:
        """What ``wanted`` (this run) changes against this record (the file), one phrase each,
        e.g. ``"bounds: 'paper' in the file, 'physiological' now"``."""
        changed = []
        for name in sorted(set(self.settings) | set(wanted.settings)):
            old, new = self.settings.get(name), wanted.settings.get(name)
            if old != new:
                changed.append(f"{name}: {_show(old)} in the file, {_show(new)} now"
                               f"{_WHY.get(name, '')}")
        if tuple(self.backends) != tuple(wanted.backends):
            hint = (f"resume with backend={self.backends[0]!r}" if len(self.backends) == 1
                    else "the file mixes them already")
            changed.append(f"backend: {_show_backends(self.backends)} in the file, "
                           f"{_show_backends(wanted.backends)} now (the backends agree only "
                           f"within 1e-6, so the table would be neither's; {hint})")
        if tuple(self.muscles) != tuple(wanted.muscles):
            changed.append(f"muscles: {', '.join(self.muscles)} in the file, "
                           f"{', '.join(wanted.muscles)} now")
        return changed

    def to_text(self) -> str:
        return json.dumps({"format": _FORMAT, "format_version": _FORMAT_VERSION,
                           "settings": dict(self.settings), "muscles": list(self.muscles),
                           "backends": list(self.backends)}, indent=1) + "\n"


def _show(value: Any) -> str:
    if value is None:
        return "nothing"
    if isinstance(value, (list, tuple)):
        return "(" + ", ".join(map(str, value)) + ")"
    return repr(value)


def _show_backends(backends: Sequence[str]) -> str:
    return " and ".join(map(repr, backends)) or "nothing"


def _plain(value: Any) -> Any:
    """Settings as JSON gives them back (tuples become lists), so that records compare equal."""
    return [str(v) for v in value] if isinstance(value, (list, tuple)) else str(value)


def make_record(settings: Mapping[str, Any], muscles: Sequence[str], backend: str
                ) -> BatchRecord:
    """A record of this run's settings (values normalised as the JSON file holds them)."""
    return BatchRecord({k: _plain(v) for k, v in settings.items()}, tuple(muscles), (backend,))


def record_path(out: Path) -> Path:
    """The settings record of the results file ``out``: ``<out>.settings.json``."""
    return out.with_name(out.name + RECORD_SUFFIX)


def read_record(path: Path) -> BatchRecord | None:
    """The record at ``path``; None when there is none.

    Raises:
        ValueError: the file is a link, or not a settings record (the message says how to go
            on).
    """
    refuse_link(path, "The settings record")
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        if data.get("format") != _FORMAT or data.get("format_version") != _FORMAT_VERSION:
            raise ValueError
        return BatchRecord({str(k): _plain(v) for k, v in data["settings"].items()},
                           tuple(map(str, data["muscles"])), tuple(map(str, data["backends"])))
    except (ValueError, KeyError, TypeError, AttributeError, UnicodeDecodeError):
        raise ValueError(f"{str(path)!r} is not a limbsim batch settings record (format "
                         f"{_FORMAT!r} version {_FORMAT_VERSION}), so the settings of its results "
                         f"file are unknown; pass resume=False to recompute, or "
                         f"choose another out.") from None


def write_record(path: Path, record: BatchRecord) -> None:
    """Write the record whole: a new temporary file (O_EXCL, no link followed), then rename."""
    replace_whole(path, record.to_text().encode("utf-8"), "The settings record")
