"""A long motion solved in chunks of frames: checksummed part files, resume, executors, one netCDF.

Filtering and differentiating a recording needs the whole of it (:mod:`limbsim.motion.kinematics`
pads and filters the record end to end), but each frame's force sharing needs only that frame. So
:func:`solve_in_chunks` takes the motion's :class:`~limbsim.motion.kinematics.Kinematics` (computed
once, small: ``N x K`` numbers), cuts its frames into chunks of ``chunk_frames``, and solves each
chunk with ``solve(model, kinematics_of_the_chunk, **options)``, in this process or on any
``concurrent.futures.Executor``. A worker loads the model again by its
:class:`~limbsim.model.reference.ModelReference` (its registered name or MJCF path, with its locked
and balanced coordinates and added sites), once per process and thread
(:mod:`limbsim.studies.executors`), and refuses it unless its fingerprint
(:func:`~limbsim.model.reference.model_fingerprint`) is the caller's: a worker never solves a model
whose MJCF changed since the run began. A model that exists only in memory (an ``MjSpec``, an
``MjModel``, a model rebuilt after loading) is solved in this process; an executor is refused for
it. A chunk starts cold (the warm start across frames restarts at each chunk).

**On disk** (``out_dir``): each chunk is one netCDF3 part ``<out>/<name>.parts/part-<k>.nc`` with
its checksum file ``part-<k>.nc.sha256`` (:mod:`limbsim.output.part_checksums`), written by the task that
solved it; ``settings.json`` beside them records what was solved (the model, the solver and its
options, the frames, a digest of the kinematics) and ``model_sha256``, the model's fingerprint
(the compiled model: its MJCF and every file it includes). A resumed run trusts a part only when its bytes
match its checksum, its ``limbsim_motion`` attribute is this run's settings digest and its times
are exactly its chunk's frames; every other part is solved again, and one
:class:`~limbsim.output.part_checksums.DamagedPartWarning` names them. A resume with other settings is
refused, naming what changed: after the model's MJCF changed, ``model_sha256`` (give another out
folder, or ``resume=False`` to solve every chunk again). Parts written before limbsim recorded
the fingerprint are refused once for that reason.

**One file.** The parts are then joined into ``<out>/<name>.nc`` without holding more than one
part in memory: netCDF3 stores the records of its unlimited dimension (``time``) one after the
other after a header, and every part of a run has the same header but for its record count (the
same variables, muscles and coordinates); the joined file is that header with the total count,
then each part's records, copied as bytes. A part whose header differs (a solver that wrote a
per-chunk attribute, say) makes the join fall back to ``xarray.concat`` in memory. The joined
file is read back and its times checked against the motion's.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import os
import struct
import sys
import warnings
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import Executor
from pathlib import Path
from typing import Any

import numpy as np

from limbsim.studies.executors import cached, check_executor, executor_died, executor_width, run_in_order
from limbsim.model.loading import load_generic_model
from limbsim.model.reference import ModelReference, model_fingerprint
from limbsim.motion.kinematics import Kinematics
from limbsim.motion.motion_outputs import MotionOutputError, check_motion_dataset, netcdf_bytes
from limbsim.output.files import refuse_link, replace_whole
from limbsim.output.part_checksums import DamagedPart, DamagedPartWarning, read_verified, write_verified
import limbsim

__all__ = ["CHUNK_FRAMES", "ChunkedMotion", "MotionChunksError", "part_name", "solve_in_chunks",
           "solve_motion_frames"]

CHUNK_FRAMES = 2000
"""Frames per chunk by default: a part of myoArm (~60 muscles) is ~8 MB in memory."""

SETTINGS_ATTR = "limbsim_motion"  # the settings digest every part carries
NUMRECS = slice(4, 8)  # netCDF3: the record count, a big-endian int32 after the magic 'CDF\x0N'


class MotionChunksError(RuntimeError):
    """Some chunks did not finish; the message says how many, the first error, and what is kept."""


def part_name(index: int) -> str:
    return f"part-{index:06d}.nc"


@dataclasses.dataclass(frozen=True)
class ChunkedMotion:
    """What :func:`solve_in_chunks` did.

    Attributes:
        path: the joined netCDF file, or None without ``out_dir``.
        dataset: the solved Dataset when there is no ``out_dir``; with one, its ``keep``
            variables (or None: read ``path``).
        chunks: chunks in all.
        solved: the chunks solved by this run (the others were resumed from their parts).
        damaged: what was wrong with each part solved again.
    """

    path: Path | None
    dataset: Any
    chunks: int
    solved: tuple[int, ...]
    damaged: tuple[str, ...]


def solve_motion_frames(model: Any, kinematics: Kinematics, *, loads: Sequence[Any] = (),
                        like: str | None = None,
                        reserves: Sequence[tuple[str, float]] = (),
                        reactions: bool = False) -> Any:
    """The chunk solver of the motion command: :func:`limbsim.solve_motion` on these frames
    (``reactions=True``: with every frame's joint reactions).

    Raises:
        ImportError: this limbsim has no ``solve_motion``.
    """

    solve = getattr(limbsim, "solve_motion", None)
    if solve is None:
        raise ImportError("This limbsim has no solve_motion (static optimisation over a motion); "
                          "update limbsim.")
    return solve(model, kinematics, loads=list(loads), like=like, reserves=dict(reserves),
                 reactions=bool(reactions))


def _rows(kin: Kinematics, a: int, b: int) -> Kinematics:
    return dataclasses.replace(kin, time=kin.time[a:b].copy(), q=kin.q[a:b].copy(),
                               qdot=kin.qdot[a:b].copy(), qddot=kin.qddot[a:b].copy())


def _canonical(value: Any) -> bytes:
    """Bytes that name ``value`` exactly (arrays by dtype, shape and data; dataclasses, mappings
    and sequences by their items; numbers and strings by ``repr``, which is exact), for the
    settings' digest: the same options give the same bytes in any process."""
    if isinstance(value, np.ndarray):
        return (b"ndarray" + str(value.dtype).encode() + repr(value.shape).encode()
                + np.ascontiguousarray(value).tobytes())
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = tuple((f.name, getattr(value, f.name)) for f in dataclasses.fields(value))
        return type(value).__qualname__.encode() + _canonical(fields)
    if isinstance(value, Mapping):
        return b"{" + b",".join(_canonical(k) + b":" + _canonical(v)
                                for k, v in sorted(value.items(), key=lambda kv: repr(kv[0]))) + b"}"
    if isinstance(value, (tuple, list)):
        return b"(" + b",".join(_canonical(v) for v in value) + b")"
    return type(value).__qualname__.encode() + b"=" + repr(value).encode()


def _digest(*parts: bytes) -> str:
    h = hashlib.sha256()
    for p in parts:
        h.update(p)
    return h.hexdigest()


def _kinematics_digest(kin: Kinematics) -> str:
    return _digest(*(np.ascontiguousarray(a, dtype=np.float64).tobytes()
                     for a in (kin.time, kin.q, kin.qdot, kin.qddot)),
                   "\n".join(kin.coordinates).encode())


@dataclasses.dataclass(frozen=True)
class _Settings:
    """What a chunk task needs besides its frames (picklable: the model goes by its reference)."""

    model: ModelReference | None  # how a worker loads the model; None: in this process only
    solve: Callable[..., Any]  # (model, kinematics, **options) -> Dataset or .to_dataset()
    options: tuple[tuple[str, Any], ...]
    key: str  # the digest recorded in every part


def _model(settings: _Settings) -> Any:
    """The worker's model: loaded by its reference once per process and thread, checked by its
    fingerprint."""
    reference = settings.model
    if reference is None:  # solve_in_chunks refuses an executor for such a model
        raise ValueError("This chunk's model exists only in the caller's process; solve the "
                         "motion without executor=.")
    return cached(("limbsim.motion.motion_chunks", reference),
                  lambda: reference.load("Solve the motion without executor= (--workers 1), or "
                                         "restore the model's file as it was when the run "
                                         "began."))


def _solve_chunk(settings: _Settings, index: int, kin: Kinematics, part_dir: str | None,
                 model: Any = None) -> Any:
    """Solve one chunk (with ``model``, in the caller's process; else the settings' model);
    write its part (and return its frame count), or return its Dataset."""
    result = settings.solve(_model(settings) if model is None else model, kin,
                            **dict(settings.options))
    ds = result.to_dataset() if hasattr(result, "to_dataset") else result
    check_motion_dataset(ds, f"the solver's dataset of chunk {index}")
    if not np.array_equal(np.asarray(ds["time"].values, dtype=float), kin.time):
        raise MotionOutputError(f"the solver returned other times for chunk {index} than its "
                                f"frames ({ds.sizes['time']} for {kin.n_frames}).")
    ds = ds.assign_attrs({SETTINGS_ATTR: settings.key})
    if part_dir is None:
        return ds
    write_verified(Path(part_dir) / part_name(index), netcdf_bytes(ds))
    return int(kin.n_frames)


def _open_bytes(data: bytes) -> Any:
    import xarray as xr  # noqa: PLC0415

    with xr.open_dataset(io.BytesIO(data), engine="scipy") as ds:
        loaded = ds.load()
    for v in loaded.variables.values():  # encoded again as the solver's Dataset was
        v.encoding = {}
    loaded.encoding = {}
    return loaded


def _read_part(parts: Path, key: str, index: int, times: np.ndarray) -> tuple[bytes, Any]:
    """(the part's bytes, its Dataset) once checked: checksum, settings, frames, layout.

    Raises:
        DamagedPart: the message says why. FileNotFoundError: no part.
    """
    name = part_name(index)
    data = read_verified(parts / name)
    try:
        ds = _open_bytes(data)
        check_motion_dataset(ds, name)
    except (ValueError, TypeError, OSError) as e:
        raise DamagedPart(f"{name} matches its checksum but is not a solved motion's part "
                          f"({type(e).__name__})") from None
    if ds.attrs.get(SETTINGS_ATTR) != key:
        raise DamagedPart(f"{name} holds a part of another run (other settings)")
    if not np.array_equal(np.asarray(ds["time"].values, dtype=float), times):
        raise DamagedPart(f"{name} holds other frames than chunk {index}")
    return data, ds


def _prepare(out_dir: Path, name: str, record: dict, resume: bool) -> Path:
    if out_dir.exists() and not out_dir.is_dir():
        raise MotionOutputError(f"out={str(out_dir)!r} is a file; give a folder for the motion's "
                                f"files (it is created if missing).")
    parts = out_dir / f"{name}.parts"
    refuse_link(parts, "The parts folder")
    parts.mkdir(parents=True, exist_ok=True)
    manifest = parts / "settings.json"
    if not resume:
        for f in parts.glob("part-*.nc*"):  # the parts and their checksum files
            f.unlink()
    elif manifest.exists():
        try:
            have = json.loads(manifest.read_text(encoding="utf-8"))
        except ValueError:
            have = {}
        if have != record:
            changed = sorted(k for k in set(have) | set(record) if have.get(k) != record.get(k))
            raise MotionOutputError(
                f"{str(parts)!r} holds the parts of a run with other settings (changed: "
                f"{', '.join(changed)}){_model_changed(have, record)}; give another out folder, "
                f"or resume=False (--no-resume) to discard them.")
    replace_whole(manifest, json.dumps(record, indent=1).encode(), "The settings record")
    return parts


def _model_changed(have: dict, record: dict) -> str:
    """What a changed ``model_sha256`` means, for the refusal of a resume ('' if it did not)."""
    if have.get("model_sha256") == record["model_sha256"]:
        return ""
    if "model_sha256" not in have:
        return (": they were written by a limbsim that did not record the model's fingerprint, "
                "so they cannot be checked against this model")
    return (f": {record['model']} is not the model they were solved with (its MJCF or a file it "
            f"includes changed since)")


def _model_settings(model: Any, load: Callable[[str], Any], executor: Executor | None
                    ) -> tuple[Any, ModelReference | None, dict]:
    """(the loaded model, its reference or None, its entries of the settings record).

    Raises:
        ValueError: with an executor, a model that exists only in this process.
    """
    loaded = model if hasattr(model, "mj_model") else load(
        os.fspath(model) if isinstance(model, os.PathLike) else model)
    try:
        reference: ModelReference | None = ModelReference.of(loaded)
    except ValueError:
        reference = None
    if reference is None and executor is not None:
        raise ValueError(f"executor= sends the model to workers, which load it again from its "
                         f"file or name: {loaded.source} exists only in this process (an MjSpec, "
                         f"an MjModel or a model rebuilt after loading). Save it as an MJCF file "
                         f"(MjSpec.to_xml or mujoco.mj_saveLastXML) and pass its path, or solve "
                         f"without executor=.")
    if reference is not None:
        entries = {"model": reference.source, "model_options": repr(reference.load_options),
                   "model_sha256": reference.sha256}
    else:
        entries = {"model": str(loaded.source),
                   "model_options": repr((("balanced", tuple(loaded.balanced)),
                                          ("locked", tuple(loaded.locked)))),
                   "model_sha256": model_fingerprint(loaded)}
    return loaded, reference, entries


def _kept(ds: Any, keep: Sequence[str]) -> Any:
    return ds[[v for v in keep if v in ds.data_vars]]


def _check_joined(path: Path, written: str, head: bytes, header: int, record: int, n: int,
                  times: np.ndarray) -> None:
    """The joined file holds the bytes written (re-read in blocks, SHA-256), and its header with
    its first and last records reads as the motion's first and last frames: checked without
    mapping the whole file into memory (xarray would, to index ``time``).

    Raises:
        MotionOutputError: it does not.
    """
    h = hashlib.sha256()
    with open(path, "rb") as f:
        while block := f.read(1 << 24):
            h.update(block)
        f.seek(header + record * (n - 1))
        last = f.read(record)
    ends = head[:NUMRECS.start] + struct.pack(">i", 2) + head[NUMRECS.stop:header + record] + last
    try:
        both = _open_bytes(ends)
        ok = h.hexdigest() == written and np.array_equal(
            np.asarray(both["time"].values, dtype=float), times[[0, -1]])
    except (ValueError, TypeError, OSError):
        ok = False
    if not ok:
        raise MotionOutputError(f"The joined file {str(path)!r} does not read back as written "
                                f"(its bytes or its first and last frames); the disk may be "
                                f"full or faulty: run the same command again.")


def _join(parts: Path, key: str, starts: Sequence[int], kin: Kinematics, path: Path,
          overwrite: bool, keep: Sequence[str]) -> Any:
    """Join the verified parts into ``path`` one at a time (see the module docstring); returns
    the ``keep`` variables of every frame, gathered on the way."""
    import xarray as xr  # noqa: PLC0415

    n = kin.n_frames
    bounds = [(a, starts[k + 1] if k + 1 < len(starts) else n) for k, a in enumerate(starts)]
    first, ds0 = _read_part(parts, key, 0, kin.time[bounds[0][0]:bounds[0][1]])
    one = len(netcdf_bytes(ds0.isel(time=[0])))
    record = len(netcdf_bytes(ds0.isel(time=[0, 0]))) - one
    header = one - record
    fast = record > 0 and len(first) == header + record * ds0.sizes["time"]
    tmp = path.with_name(f".{path.name}.{os.getpid()}.partial")
    refuse_link(path, "The netCDF file")
    if path.exists() and not overwrite:
        raise MotionOutputError(f"The netCDF file {str(path)!r} exists; pass overwrite=True "
                                f"(--force) to replace it.")
    kept = [_kept(ds0, keep)]
    try:
        if fast:
            digest = hashlib.sha256()
            with open(tmp, "xb") as f:
                start = first[:NUMRECS.start] + struct.pack(">i", n) + first[NUMRECS.stop:header]
                f.write(start)
                digest.update(start)
                for k, (a, b) in enumerate(bounds):
                    data, ds = (first, ds0) if k == 0 else _read_part(parts, key, k,
                                                                      kin.time[a:b])
                    if data[:NUMRECS.start] != first[:NUMRECS.start] or \
                            data[NUMRECS.stop:header] != first[NUMRECS.stop:header] or \
                            len(data) != header + record * (b - a):
                        fast = False
                        break
                    f.write(memoryview(data)[header:])
                    digest.update(memoryview(data)[header:])
                    if k > 0:
                        kept.append(_kept(ds, keep))
                    del data, ds
                f.flush()
                os.fsync(f.fileno())
        if fast:
            _check_joined(tmp, digest.hexdigest(), first, header, record, n, kin.time)
        else:  # headers differ: join in memory
            tmp.unlink(missing_ok=True)
            pieces = [ds0] + [_read_part(parts, key, k, kin.time[a:b])[1]
                              for k, (a, b) in enumerate(bounds) if k > 0]
            joined_ds = xr.concat(pieces, dim="time", data_vars="minimal", coords="minimal")
            replace_whole(tmp, netcdf_bytes(joined_ds), "The netCDF file")
            kept = [_kept(joined_ds, keep)]
            with xr.open_dataset(tmp, engine="scipy") as joined:
                if not np.array_equal(np.asarray(joined["time"].values, dtype=float), kin.time):
                    raise MotionOutputError(f"The joined file {str(path)!r} does not read back "
                                            f"with the motion's {n} times; write it again.")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    if not keep:
        return None
    return xr.concat(kept, dim="time", data_vars="minimal", coords="minimal")


def solve_in_chunks(model: Any, kinematics: Kinematics, *, solve: Callable[..., Any],
                    load: Callable[[str], Any] | None = None, options: dict | None = None,
                    out_dir: str | os.PathLike | None = None, name: str = "motion",
                    chunk_frames: int = CHUNK_FRAMES, resume: bool = True,
                    overwrite: bool = False, executor: Executor | None = None,
                    progress: bool | None = None,
                    keep: Sequence[str] | None = None) -> ChunkedMotion:
    """Solve the frames of ``kinematics`` in chunks (see the module docstring).

    Args:
        model: a loaded :class:`~limbsim.model.model.Model`, or what ``load`` reads in this
            process (a path or a name; an ``MjSpec`` or ``MjModel``). Each worker loads it again by its
            :class:`~limbsim.model.reference.ModelReference`, once, checked by its fingerprint; a
            model that exists only in memory is solved in this process only.
        kinematics: the whole motion's filtered coordinates, speeds and accelerations.
        solve: ``solve(model, kinematics, **options)`` -> the Dataset (or an object with
            ``to_dataset()``) of those frames; a module-level function (executors pickle it by
            name).
        load: ``load(path_or_name)`` -> the model, for a ``model`` given as a path or name
            (default :func:`~limbsim.model.loading.load_generic_model`).
        options: keyword arguments of ``solve`` (picklable; part of the settings).
        out_dir: the folder of the parts and of ``<name>.nc``; None returns the Dataset.
        name: the file name's stem.
        chunk_frames: frames per chunk (>= 1).
        resume: keep the verified parts of an earlier run of the same settings.
        overwrite: replace an existing ``<name>.nc``.
        executor: where the chunks run (default: this process).
        progress: a progress bar on stderr (None: when stderr is a terminal).
        keep: with ``out_dir``, the data variables to return in ``dataset`` too (e.g.
            ``("activation", "force", "q")``: what the ``.sto`` files and the plot need),
            gathered from the parts as they are joined; None returns no dataset (the file may
            be larger than the memory).

    Returns:
        :class:`ChunkedMotion`.

    Raises:
        MotionOutputError: a bad option or output folder, settings that differ from the parts'
            (the model's fingerprint among them).
        ValueError: ``executor`` with a model that exists only in memory.
        MotionChunksError: some chunks failed (the others' parts are kept).
    """
    from tqdm import tqdm  # noqa: PLC0415

    if load is None:
        load = load_generic_model
    if isinstance(chunk_frames, bool) or not isinstance(chunk_frames, (int, np.integer)) \
            or chunk_frames < 1:
        raise MotionOutputError(f"chunk_frames={chunk_frames!r}; give a whole number of frames "
                                f">= 1 per chunk.")
    if executor is not None:
        check_executor(executor)
    if not isinstance(name, str) or not name or any(c in name for c in "/\\\0") \
            or name.startswith("."):
        raise MotionOutputError(f"name={name!r}; give a plain file name stem such as 'arm26'.")
    loaded, reference, model_record = _model_settings(model, load, executor)
    options = dict(options or {})
    opts = tuple(sorted(options.items()))
    record = {**model_record,
              "solver": f"{getattr(solve, '__module__', '?')}.{getattr(solve, '__qualname__', '?')}",
              "options": {k: repr(v) if isinstance(v, (int, float, str, bool, type(None)))
                          else type(v).__name__ for k, v in opts},
              "options_sha256": _digest(_canonical(opts)),
              "frames": kinematics.n_frames, "chunk_frames": int(chunk_frames),
              "kinematics_sha256": _kinematics_digest(kinematics)}
    key = _digest(json.dumps(record, sort_keys=True).encode())
    settings = _Settings(model=reference, solve=solve, options=opts, key=key)
    n = kinematics.n_frames
    starts = list(range(0, n, int(chunk_frames)))
    bounds = [(a, starts[k + 1] if k + 1 < len(starts) else n) for k, a in enumerate(starts)]
    parts = None
    done: set[int] = set()
    damaged: list[str] = []
    if out_dir is not None:
        out = Path(out_dir)
        target = out / f"{name}.nc"
        if target.exists() and not overwrite:
            raise MotionOutputError(f"The netCDF file {str(target)!r} exists; pass "
                                    f"overwrite=True (--force) to replace it, or give another "
                                    f"out folder.")
        parts = _prepare(out, name, record, resume)
        for k, (a, b) in enumerate(bounds):
            try:
                _read_part(parts, key, k, kinematics.time[a:b])
            except FileNotFoundError:
                continue
            except DamagedPart as e:
                damaged.append(str(e))
                continue
            done.add(k)
        if damaged:
            shown = "; ".join(damaged[:3]) + (f"; and {len(damaged) - 3} more"
                                              if len(damaged) > 3 else "")
            warnings.warn(f"in {str(parts)!r}: {shown}; solved again.", DamagedPartWarning,
                          stacklevel=2)
    todo = [k for k in range(len(starts)) if k not in done]
    tasks = ((settings, k, _rows(kinematics, *bounds[k]), None if parts is None else str(parts))
             for k in todo)
    show = progress if progress is not None else bool(getattr(sys.stderr, "isatty",
                                                              lambda: False)())
    pieces: dict[int, Any] = {}
    errors: list[str] = []
    died = False
    with tqdm(total=len(starts), initial=len(done), disable=not show, unit="chunk",
              file=sys.stderr, desc=f"limbsim motion {name}", leave=False) as bar:
        if executor is None:
            for args in tasks:
                try:
                    value = _solve_chunk(*args, model=loaded)
                except Exception as e:  # noqa: BLE001  as on a worker: the other chunks go on
                    errors.append(f"chunk {args[1]}: {type(e).__name__}: {e}")
                    continue
                if parts is None:
                    pieces[args[1]] = value
                bar.update(1)
        else:
            for args, future in run_in_order(executor, _solve_chunk, tasks,
                                             2 * executor_width(executor)):
                try:
                    value = future.result()
                except Exception as e:  # noqa: BLE001  a task's error or a lost worker
                    errors.append(f"chunk {args[1]}: {type(e).__name__}: {e}")
                    died = died or executor_died(e)
                    continue
                if parts is None:
                    pieces[args[1]] = value
                bar.update(1)
    if errors:
        kept = (f"the {len(starts) - len(errors)} finished are kept in {str(parts)!r}; run the "
                f"same command again to solve the rest" if parts is not None
                else "nothing was kept (no out folder)")
        raise MotionChunksError(f"{len(errors)} of {len(starts)} chunks did not finish "
                                f"({errors[0]}); {kept}."
                                + (" A worker was lost (killed, out of memory)." if died else ""))
    solved = tuple(todo)
    if parts is None:
        import xarray as xr  # noqa: PLC0415

        ds = xr.concat([pieces[k] for k in range(len(starts))], dim="time",
                       data_vars="minimal", coords="minimal")
        return ChunkedMotion(path=None, dataset=ds, chunks=len(starts), solved=solved,
                             damaged=tuple(damaged))
    small = _join(parts, key, starts, kinematics, target, overwrite, keep or ())
    return ChunkedMotion(path=target, dataset=small if keep is not None else None,
                         chunks=len(starts), solved=solved, damaged=tuple(damaged))
