"""A solved motion's files: netCDF, OpenSim ``.sto`` (activation, force), a plot and a video.

Everything here reads the labelled ``xarray.Dataset`` of a static optimisation over a motion
(``MotionSolution.to_dataset()``): dimensions ``time`` (s), ``muscle`` and ``coordinate``; the
variables this module needs are :data:`ACTIVATION` over ``(time, muscle)`` (0-1) and, for the
force file, :data:`FORCE` over ``(time, muscle)`` (N, tension positive); :data:`Q` over ``(time,
coordinate)`` (rad or m) for the plot and the video. Other variables are carried as they are.

* :func:`write_motion_netcdf` / :func:`read_motion_netcdf`: netCDF3 through xarray with SciPy's
  writer (``engine="scipy"``, the engine the locked environment has: neither netCDF4 nor h5netcdf
  is a dependency of limbsim). ``time`` is the record (unlimited) dimension, so that the file of a
  long motion can be written chunk by chunk (:mod:`limbsim.motion.motion_chunks`). What is read
  back is checked: the dimensions, ``activation`` over ``(time, muscle)``, finite strictly
  increasing times.
* :func:`write_motion_sto`: ``<name>_activation.sto`` and ``<name>_force.sto`` in OpenSim's
  StaticOptimization layout (``Static Optimization`` storage, ``version=1``, ``inDegrees=no``,
  one column per muscle named as the muscle, then one ``<coordinate>_reserve`` column per reserve
  actuator in the force file), which OpenSim's ``Storage``/``TimeSeriesTable`` and its plotter
  read; each file is read back with :func:`limbsim.motion.read_sto` and compared.
* :func:`plot_motion`: activations over time under the coordinates that move (degrees for
  rotational ones), one PNG.
* :func:`render_motion_video`: the motion in MuJoCo's geometry with each muscle's tendon coloured
  by its activation, through :class:`limbsim.render.Renderer` (``mujoco`` style), as MP4.

Nothing a user has is overwritten unless ``overwrite=True``; every file appears whole or not at
all (written under a temporary name, then renamed), and no symbolic link is followed.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from limbsim.output.files import refuse_link, replace_whole
from limbsim.motion.motion_file import MotionError, read_sto, write_sto

__all__ = ["ACTIVATION", "FORCE", "Q", "RESERVE", "MotionOutputError", "check_motion_dataset",
           "check_new_file", "moving_coordinates", "plot_motion", "read_motion_netcdf",
           "render_motion_video", "write_motion_netcdf", "write_motion_sto"]

ACTIVATION = "activation"
FORCE = "force"
Q = "q"
RESERVE = "reserve_torque"
NETCDF_ENGINE = "scipy"  # netCDF3 by SciPy (a core dependency); see the module docstring
STO_NAME = "Static Optimization"  # OpenSim's storage name for these files
MOVING_TOLERANCE = 1e-9  # rad or m: a coordinate whose range over the motion is below this is still
TEXT_BYTES = 256  # the width of a text variable over time (longer texts widen it; see netcdf_bytes)
MAX_PLOTTED_COORDINATES = 6  # the plot's upper panel shows at most this many moving coordinates


class MotionOutputError(ValueError):
    """An output that cannot be written or a file that cannot be trusted; the message says why."""


def check_new_file(path: str | os.PathLike, *, overwrite: bool, what: str) -> Path:
    """``path`` as a Path once it may be written: its folder exists, it is not a link or a
    folder, and it does not exist unless ``overwrite``.

    Raises:
        MotionOutputError: the message names the path and what to do.
    """
    p = Path(path)
    try:
        refuse_link(p, what)
    except ValueError as e:
        raise MotionOutputError(str(e)) from None
    if p.is_dir():
        raise MotionOutputError(f"{what} {str(p)!r} is a folder; give a file name.")
    if not p.parent.is_dir():
        raise MotionOutputError(f"The folder of {what} {str(p)!r} does not exist; create "
                                f"{str(p.parent)!r} first.")
    if p.exists() and not overwrite:
        raise MotionOutputError(f"{what} {str(p)!r} exists; pass overwrite=True (--force) to "
                                f"replace it, or choose another name.")
    return p


def check_motion_dataset(ds: Any, where: str = "the dataset") -> None:
    """Check the layout every motion output relies on.

    Raises:
        MotionOutputError: not a Dataset, no ``time`` or ``muscle`` dimension, no
            ``activation`` over ``(time, muscle)``, or times that are not finite and strictly
            increasing.
    """
    import xarray as xr  # noqa: PLC0415

    if not isinstance(ds, xr.Dataset):
        raise MotionOutputError(f"{where} is a {type(ds).__name__}; expected the xarray.Dataset "
                                f"of MotionSolution.to_dataset().")
    for dim in ("time", "muscle"):
        if dim not in ds.dims:
            raise MotionOutputError(f"{where} has no {dim!r} dimension (it has "
                                    f"{', '.join(map(str, ds.dims)) or 'none'}); a solved "
                                    f"motion's Dataset has time, muscle and coordinate.")
    if ACTIVATION not in ds.data_vars or ds[ACTIVATION].dims != ("time", "muscle"):
        dims = ds[ACTIVATION].dims if ACTIVATION in ds.data_vars else None
        raise MotionOutputError(f"{where} has no {ACTIVATION!r} variable over (time, muscle) "
                                f"(found {dims}); it is not a solved motion.")
    t = np.asarray(ds["time"].values, dtype=float)
    if t.size and (not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0)):
        bad = int(np.flatnonzero(~np.isfinite(t) | np.r_[False, np.diff(t) <= 0])[0])
        raise MotionOutputError(f"{where}: time {t[bad]!r} at frame {bad} is not finite or does "
                                f"not increase; the file is damaged or not a solved motion.")


# --- netCDF -----------------------------------------------------------------------------------

def _fixed_width_text(ds: Any) -> Any:
    """``ds`` with each text variable over ``time`` (a frame's message, its solver) as UTF-8 bytes
    of a fixed width, :data:`TEXT_BYTES` (or the next multiple that holds the longest): netCDF3
    stores text as characters of one width per variable, and parts of one width share a header
    (:mod:`limbsim.motion.motion_chunks` joins them by copying records). ``_Encoding`` makes
    xarray read them back as text."""
    out = ds
    for name, v in ds.data_vars.items():
        if "time" not in v.dims or v.dtype.kind not in "OU":
            continue
        encoded = [str(x).encode("utf-8") for x in np.asarray(v.values).ravel()]
        longest = max((len(b) for b in encoded), default=0)
        width = TEXT_BYTES * max(1, math.ceil(longest / TEXT_BYTES))
        data = np.array(encoded, dtype=f"S{width}").reshape(v.shape)
        out = out.assign({name: (v.dims, data, {**v.attrs, "_Encoding": "utf-8"})})
    return out


def netcdf_bytes(ds: Any) -> bytes:
    """The netCDF3 bytes of ``ds`` with ``time`` as the record dimension."""
    return bytes(_fixed_width_text(ds).to_netcdf(None, engine=NETCDF_ENGINE,
                                                 unlimited_dims=["time"]))


def write_motion_netcdf(ds: Any, path: str | os.PathLike, *, overwrite: bool = False) -> Path:
    """Write a solved motion's Dataset as netCDF (``.nc``), whole or not at all.

    Raises:
        MotionOutputError: a Dataset without the motion layout, or a path that may not be
            written (see :func:`check_new_file`).
    """
    check_motion_dataset(ds)
    p = check_new_file(path, overwrite=overwrite, what="The netCDF file")
    if p.suffix.lower() != ".nc":
        raise MotionOutputError(f"{str(p)!r} does not end in .nc; the netCDF file's name must "
                                f"(e.g. arm26.nc).")
    replace_whole(p, netcdf_bytes(ds), "The netCDF file")
    return p


def read_motion_netcdf(path: str | os.PathLike, *, variables: Sequence[str] | None = None) -> Any:
    """A solved motion written by :func:`write_motion_netcdf` (or the motion command), loaded
    into memory and checked (:func:`check_motion_dataset`).

    Args:
        path: the ``.nc`` file.
        variables: load only these data variables (and ``activation``, which the check needs);
            the others are not read (a long motion's file may be larger than the memory).

    Raises:
        MotionOutputError: not a netCDF3 file, not a solved motion's layout, or no such
            variable.
        FileNotFoundError: no such file.
    """
    import xarray as xr  # noqa: PLC0415

    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"No netCDF file {str(p)!r}.")
    try:
        with xr.open_dataset(p, engine=NETCDF_ENGINE) as ds:
            if variables is not None:
                wanted = [ACTIVATION] + [v for v in variables if v != ACTIVATION]
                missing = [v for v in wanted if v not in ds.data_vars]
                if missing:
                    raise MotionOutputError(f"{str(p)!r} has no variable(s) {missing}; it has "
                                            f"{', '.join(map(str, ds.data_vars))}.")
                ds = ds[wanted]
            loaded = ds.load()
    except MotionOutputError:
        raise
    except (ValueError, TypeError, OSError) as e:
        raise MotionOutputError(f"{str(p)!r} is not a netCDF3 file xarray can read ("
                                f"{type(e).__name__}: {e}); it may be cut short: write it "
                                f"again.") from None
    check_motion_dataset(loaded, repr(str(p)))
    return loaded


# --- OpenSim storage files --------------------------------------------------------------------

def _reserve_columns(ds: Any) -> dict[str, np.ndarray]:
    """``<coordinate>_reserve`` -> (N,) for each coordinate whose reserve ever acts."""
    if RESERVE not in ds.data_vars or "coordinate" not in ds[RESERVE].dims:
        return {}
    r = ds[RESERVE].transpose("time", "coordinate")
    values = np.asarray(r.values, dtype=float)
    acting = np.any(np.nan_to_num(values) != 0.0, axis=0)
    return {f"{c}_reserve": values[:, k] for k, c in enumerate(map(str, r["coordinate"].values))
            if acting[k]}


def write_motion_sto(ds: Any, folder: str | os.PathLike, name: str, *,
                     overwrite: bool = False) -> tuple[Path, Path]:
    """Write ``<name>_activation.sto`` and ``<name>_force.sto`` as OpenSim's StaticOptimization
    does, then read each back (:func:`limbsim.motion.read_sto`) and compare it.

    Columns: ``time``, then one per muscle named as the muscle (the activations, 0-1; the
    forces, N); the force file adds ``<coordinate>_reserve`` (N·m or N) for every coordinate
    whose reserve actuator is ever non-zero. NaN (a frame not solved) is written as ``nan``,
    which OpenSim reads as NaN.

    Returns:
        (the activation file, the force file).

    Raises:
        MotionOutputError: a Dataset without the layout, no ``force`` variable, a file that
            exists (without ``overwrite``), or a file that does not read back as written.
    """

    check_motion_dataset(ds)
    if FORCE not in ds.data_vars:
        raise MotionOutputError(f"The dataset has no {FORCE!r} variable; the force file needs "
                                f"the muscles' forces over (time, muscle).")
    folder = Path(folder)
    time = np.asarray(ds["time"].values, dtype=float)
    muscles = [str(m) for m in ds["muscle"].values]
    activation = ds[ACTIVATION].transpose("time", "muscle").values
    force = ds[FORCE].transpose("time", "muscle").values
    files = (
        (folder / f"{name}_activation.sto", {m: activation[:, k] for k, m in enumerate(muscles)}),
        (folder / f"{name}_force.sto", {**{m: force[:, k] for k, m in enumerate(muscles)},
                                        **_reserve_columns(ds)}),
    )
    for path, _ in files:  # both checked before either is written
        check_new_file(path, overwrite=overwrite, what="The .sto file")
    for path, columns in files:
        try:
            write_sto(path, time, columns, name=STO_NAME, in_degrees=False, overwrite=overwrite)
            table = read_sto(path)
        except MotionError as e:
            raise MotionOutputError(str(e)) from None
        expected = np.column_stack([time, *columns.values()])
        if table.labels != ("time", *columns) or not np.array_equal(table.data, expected,
                                                                    equal_nan=True):
            raise MotionOutputError(f"{str(path)!r} does not read back as written; the disk or "
                                    f"the folder may be faulty: write it again.")
    return files[0][0], files[1][0]


# --- plot -------------------------------------------------------------------------------------

def moving_coordinates(ds: Any) -> list[str]:
    """The coordinates whose ``q`` changes over the motion (by more than MOVING_TOLERANCE)."""
    if Q not in ds.data_vars:
        return []
    q = np.asarray(ds[Q].transpose("time", "coordinate").values, dtype=float)
    span = np.nanmax(q, axis=0) - np.nanmin(q, axis=0) if q.shape[0] else np.zeros(q.shape[1])
    return [str(c) for c, s in zip(ds["coordinate"].values, span) if s > MOVING_TOLERANCE]


def _is_rotational(ds: Any, coordinate: str) -> bool:
    """From ``coordinate_unit`` (over ``coordinate``: "rad" or "m"), else ``q``'s ``units``."""
    if "coordinate_unit" in ds.data_vars:
        return str(ds["coordinate_unit"].sel(coordinate=coordinate).values) != "m"
    return str(ds[Q].attrs.get("units", "rad")) != "m"


def plot_motion(ds: Any, path: str | os.PathLike, *, coordinates: Sequence[str] | None = None,
                title: str | None = None, overwrite: bool = False) -> Path:
    """A PNG: the coordinates over time (deg, or m for translational ones) above the muscles'
    activations over time (0-1), on one time axis.

    Args:
        ds: the solved motion's Dataset.
        path: the ``.png`` to write.
        coordinates: the coordinates to show (default: those that move, at most
            :data:`MAX_PLOTTED_COORDINATES`).
        title: the figure's title (default: the Dataset's ``model`` attribute, if any).
        overwrite: replace an existing file.

    Raises:
        MotionOutputError: a Dataset without the layout, an unknown coordinate, a path that may
            not be written.
    """
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    check_motion_dataset(ds)
    p = check_new_file(path, overwrite=overwrite, what="The plot")
    if p.suffix.lower() != ".png":
        raise MotionOutputError(f"{str(p)!r} does not end in .png; the plot is a PNG.")
    names = [str(c) for c in ds["coordinate"].values] if "coordinate" in ds.dims else []
    if coordinates is None:
        shown = moving_coordinates(ds)[:MAX_PLOTTED_COORDINATES]
    else:
        shown = list(coordinates)
        unknown = [c for c in shown if c not in names]
        if unknown:
            raise MotionOutputError(f"Unknown coordinate(s) {unknown} for the plot; the motion "
                                    f"has {', '.join(names) or 'none'}.")
    t = np.asarray(ds["time"].values, dtype=float)
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(8.0, 6.0),
                                      gridspec_kw={"height_ratios": [1, 2]}, layout="constrained")
    try:
        for c in shown:
            v = np.asarray(ds[Q].sel(coordinate=c).values, dtype=float)
            rotational = _is_rotational(ds, c)
            top.plot(t, np.degrees(v) if rotational else v,
                     label=f"{c} ({'deg' if rotational else 'm'})")
        top.set_ylabel("coordinate")
        if shown:
            top.legend(fontsize="small", loc="best")
        else:
            top.text(0.5, 0.5, "no coordinate moves", ha="center", va="center",
                     transform=top.transAxes)
        activation = ds[ACTIVATION].transpose("time", "muscle").values
        muscles = [str(m) for m in ds["muscle"].values]
        for k, m in enumerate(muscles):
            bottom.plot(t, activation[:, k], label=m if len(muscles) <= 12 else None)
        bottom.set_ylim(0.0, max(1e-3, float(np.nanmax(activation, initial=0.0))) * 1.05)
        bottom.set_ylabel("activation")
        bottom.set_xlabel("time (s)")
        if len(muscles) <= 12:
            bottom.legend(fontsize="small", ncol=2, loc="best")
        else:
            bottom.set_title(f"{len(muscles)} muscles", fontsize="small")
        fig.suptitle(title if title is not None else str(ds.attrs.get("model", "")))
        tmp = p.with_name(f".{p.stem}.{os.getpid()}.partial.png")
        try:
            fig.savefig(tmp, dpi=100)
            os.replace(tmp, p)
        finally:
            tmp.unlink(missing_ok=True)
    finally:
        plt.close(fig)
    return p


# --- video ------------------------------------------------------------------------------------

def render_motion_video(model: Any, ds: Any, path: str | os.PathLike, *, fps: float | None = None,
                        every: int = 1, width: int = 480, height: int = 480,
                        backend: str | None = None, view: Any = None,
                        overwrite: bool = False) -> Path:
    """An MP4 of the motion: each frame drawn by
    :class:`limbsim.render.Renderer` (``mujoco`` style) at the frame's ``q`` with the tendons
    coloured by the frame's activations (NaN, a frame not solved: gray), labelled with the time.

    The renderer fits its camera to each posture, so the limb fills every frame.

    Args:
        model: the :class:`~limbsim.model.model.Model` that was solved.
        ds: its solved motion's Dataset (``q`` over ``(time, coordinate)`` with the model's
            coordinate names; ``activation`` in ``model.muscle_names`` order or any order).
        path: the ``.mp4`` to write.
        fps: frames per second of the video (default: real time, the motion's rate / every).
        every: draw every ``every``-th frame.
        width, height: pixels.
        backend: the OpenGL backend (see :func:`limbsim.render.select_backend`).
        view: a :class:`limbsim.render.MujocoView` (default: along +X, Z up).
        overwrite: replace an existing file.

    Raises:
        MotionOutputError: a Dataset without the layout or without ``q``, a muscle of the model
            missing from it, a bad ``every``/``fps``, a path that may not be written.
        limbsim.render.RenderError: no OpenGL backend, or no ffmpeg.
    """
    import mediapy  # noqa: PLC0415

    from limbsim.render import Renderer  # noqa: PLC0415  (lazy: limbsim.render needs OpenGL)
    from limbsim.render.files import _ensure_ffmpeg  # noqa: PLC0415

    check_motion_dataset(ds)
    p = check_new_file(path, overwrite=overwrite, what="The video")
    if p.suffix.lower() != ".mp4":
        raise MotionOutputError(f"{str(p)!r} does not end in .mp4; the video is an MP4.")
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise MotionOutputError(f"every={every!r}; give a whole number of frames >= 1.")
    if Q not in ds.data_vars:
        raise MotionOutputError(f"The dataset has no {Q!r} over (time, coordinate); the video "
                                f"needs the coordinates of each frame.")
    muscles = [str(m) for m in ds["muscle"].values]
    missing = [m for m in model.muscle_names if m not in muscles]
    if missing:
        raise MotionOutputError(f"The dataset has no activation for the model's muscle(s) "
                                f"{missing[:3]}; was it solved with another model?")
    t = np.asarray(ds["time"].values, dtype=float)
    frames = np.arange(0, t.size, every)
    if fps is None:
        step = float(np.median(np.diff(t))) if t.size > 1 else 1.0
        fps = 1.0 / (step * every)
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise MotionOutputError(f"fps={fps!r}; give a positive number of frames per second.")
    activation = ds[ACTIVATION].sel(muscle=list(model.muscle_names)).transpose(
        "time", "muscle").values
    import mujoco  # noqa: PLC0415

    q = ds[Q].transpose("time", "coordinate")
    names = [str(c) for c in q["coordinate"].values]
    m = model.mj_model
    address = {}  # coordinate -> its qpos address (a hinge or slide: one number)
    for k, c in enumerate(names):
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, c)
        if j >= 0:
            address[k] = int(m.jnt_qposadr[j])
    if not address:
        raise MotionOutputError(f"None of the dataset's coordinates ({', '.join(names[:4])}) is "
                                f"a joint of the model; was it solved with another model?")
    values = np.asarray(q.values, dtype=float)
    default = model.qpos(None)
    images = []
    with Renderer(model, width=width, height=height, backend=backend, style="mujoco",
                  view=view) as r:
        for f in frames:
            qpos = default.copy()
            for k, a in address.items():
                qpos[a] = values[f, k]
            images.append(r.render(qpos, activation[f], label=f"t = {t[f]:.3f} s",
                                   muscle_labels=None))
    _ensure_ffmpeg()  # the renderer's one place that finds ffmpeg
    tmp = p.with_name(f".{p.stem}.{os.getpid()}.partial.mp4")
    try:
        mediapy.write_video(tmp, images, fps=fps)
        os.replace(tmp, p)
    finally:
        tmp.unlink(missing_ok=True)
    return p
