"""N postures solved in parts (chunks): joined in memory, or streamed to one ``.npy`` file per field.

:class:`limbsim.PostureSolver` solves a batch chunk by chunk; :func:`concatenate_parts` joins the
chunks' :class:`~limbsim.solve.posture_result.PostureBatch` parts into one, and :class:`BatchSink`
streams them to a folder (``solve(..., out=DIR)``) so that a batch larger than memory is written
whole or not at all. Each field of a batch is one array with the posture on its first axis.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from limbsim.statics.mechanics import Statics
from limbsim.solve.posture_result import PostureBatch
from limbsim.sharing import SharingBatch

__all__ = ["BatchSink", "concatenate_parts"]


def _fields(batch: PostureBatch) -> dict[str, np.ndarray]:
    """Every per-row array of a batch by the name of its .npy file."""
    st, sh = batch.statics, batch.sharing
    return {
        "angles_rad": st.angles_rad, "mtu_length_m": st.mtu_length_m,
        "moment_arms_m": st.moment_arms_m, "gravity_torque_Nm": st.gravity_torque_Nm,
        "load_torque_Nm": st.load_torque_Nm, "required_torque_Nm": st.required_torque_Nm,
        "load_torque_per_newton_Nm": st.load_torque_per_newton_Nm, "load_N": st.load_N,
        "forces_N": sh.forces_N, "objective_value": sh.objective_value,
        "status_code": sh.status_code, "outcome": sh.outcome, "iterations": sh.iterations,
        "sharing_required_torque_Nm": sh.required_torque_Nm, "residual_Nm": sh.residual_Nm,
        "dual_Nm": sh.dual_Nm, "deficit_Nm": sh.deficit_Nm, "max_load_scale": sh.max_load_scale,
        "min_load_scale": sh.min_load_scale,
        "lower_bound_N": sh.lower_bound_N, "upper_bound_N": sh.upper_bound_N,
        "lower_bound_dual": sh.lower_bound_dual, "upper_bound_dual": sh.upper_bound_dual,
        "fibre_length_m": batch.fibre_length_m, "active_force_N": batch.active_force_N,
        "passive_force_N": batch.passive_force_N, "activations": batch.activations,
        "slack": batch.slack,
    }


def _assemble(template: PostureBatch, arrays: Mapping[str, np.ndarray],
              messages: dict[int, str], solvers: dict[int, str], solve_time_s: float,
              newton_s: float, reference_s: float, timings: Mapping[str, float]) -> PostureBatch:
    st, sh = template.statics, template.sharing
    statics = Statics(
        joint_names=st.joint_names, muscle_names=st.muscle_names,
        angles_rad=arrays["angles_rad"], mtu_length_m=arrays["mtu_length_m"],
        moment_arms_m=arrays["moment_arms_m"], gravity_torque_Nm=arrays["gravity_torque_Nm"],
        load_torque_Nm=arrays["load_torque_Nm"], required_torque_Nm=arrays["required_torque_Nm"],
        load_torque_per_newton_Nm=arrays["load_torque_per_newton_Nm"], load_N=arrays["load_N"])
    sharing = SharingBatch(
        muscle_names=sh.muscle_names, joint_names=sh.joint_names, objective=sh.objective,
        forces_N=arrays["forces_N"], objective_value=arrays["objective_value"],
        status_code=arrays["status_code"], outcome=arrays["outcome"],
        iterations=arrays["iterations"], required_torque_Nm=arrays["sharing_required_torque_Nm"],
        residual_Nm=arrays["residual_Nm"], dual_Nm=arrays["dual_Nm"],
        deficit_Nm=arrays["deficit_Nm"], max_load_scale=arrays["max_load_scale"],
        min_load_scale=arrays["min_load_scale"],
        lower_bound_N=arrays["lower_bound_N"], upper_bound_N=arrays["upper_bound_N"],
        lower_bound_dual=arrays["lower_bound_dual"], upper_bound_dual=arrays["upper_bound_dual"],
        messages=messages, solvers=solvers, solve_time_s=solve_time_s, newton_time_s=newton_s,
        reference_time_s=reference_s)
    return PostureBatch(
        statics=statics, sharing=sharing, fibre_length_m=arrays["fibre_length_m"],
        active_force_N=arrays["active_force_N"], passive_force_N=arrays["passive_force_N"],
        activations=arrays["activations"], slack=arrays["slack"],
        balanced_joints=template.balanced_joints, timings_s=dict(timings))


def _offset(mapping: Mapping[int, str], start: int) -> dict[int, str]:
    return {start + int(i): v for i, v in mapping.items()}


def concatenate_parts(parts: Sequence[PostureBatch], timings: Mapping[str, float]) -> PostureBatch:
    """One batch from consecutive chunks."""
    fields = [_fields(p) for p in parts]
    arrays = {name: (None if fields[0][name] is None  # fibre lengths of MuJoCo's curves
                     else np.concatenate([np.asarray(f[name]) for f in fields]))
              for name in fields[0]}
    messages: dict[int, str] = {}
    solvers: dict[int, str] = {}
    start = 0
    for p in parts:
        messages.update(_offset(p.sharing.messages, start))
        solvers.update(_offset(p.sharing.solvers, start))
        start += len(p)
    sh = [p.sharing for p in parts]
    joined = _assemble(parts[0], arrays, messages, solvers, sum(s.solve_time_s for s in sh),
                       sum(s.newton_time_s for s in sh), sum(s.reference_time_s for s in sh),
                       timings)
    # what a model with MuJoCo's muscles adds: its postures over every independent coordinate,
    # MuJoCo's closed-loop balance and, where kept, the single-posture solutions
    solutions = (tuple(s for p in parts for s in p.solutions)
                 if all(p.solutions is not None for p in parts) else None)
    return dataclasses.replace(
        joined, coordinate_names=parts[0].coordinate_names,
        postures=np.concatenate([p.postures for p in parts]),
        max_abs_balance_Nm=np.concatenate([p.max_abs_balance_Nm for p in parts]),
        solutions=solutions)


class BatchSink:
    """Streams the chunks of a batch to ``<dir>/<field>.npy``, all new or not at all.

    The rows are written chunk by chunk (one ``write`` per file and chunk, header first) into a
    fresh hidden staging folder ``<dir>/.partial-*`` (made by ``mkdtemp``, so nothing there can
    be a planted link); only the failed rows' messages stay in memory. :meth:`finish` then
    removes the folder's old ``messages.json``, renames every new ``.npy`` over the old one and
    writes the new ``messages.json`` last. So an earlier run's folder stays whole until the new
    run is complete, and a folder with ``messages.json`` always holds the arrays that file
    belongs to; a folder without it is incomplete. :meth:`abort` (an exception or Ctrl-C)
    removes the staging folder; a SIGKILL leaves it, hidden, beside the earlier run's files.
    """

    def __init__(self, directory: Path, n: int) -> None:
        if directory.exists() and not directory.is_dir():
            raise ValueError(f"out={str(directory)!r} is a file; give a directory for the .npy "
                             f"files (it is created if missing).")
        directory.mkdir(parents=True, exist_ok=True)
        self.directory = directory
        self.staging = Path(tempfile.mkdtemp(dir=directory, prefix=".partial-"))
        self.n = n
        self._files: dict[str, Any] = {}
        self._template: PostureBatch | None = None
        self.messages: dict[int, str] = {}
        self.solvers: dict[int, str] = {}
        self._times = [0.0, 0.0, 0.0]

    def write(self, part: PostureBatch, start: int) -> None:
        arrays = _fields(part)
        if self._template is None:
            self._template = part
            for name, value in arrays.items():
                value = np.asarray(value)
                fh = open(self.staging / f"{name}.npy", "xb")
                np.lib.format.write_array_header_2_0(fh, {
                    "descr": np.lib.format.dtype_to_descr(value.dtype), "fortran_order": False,
                    "shape": (self.n, *value.shape[1:])})
                self._files[name] = fh
        for name, value in arrays.items():
            self._files[name].write(np.ascontiguousarray(value).tobytes())
        self.messages.update(_offset(part.sharing.messages, start))
        self.solvers.update(_offset(part.sharing.solvers, start))
        sh = part.sharing
        self._times[0] += sh.solve_time_s
        self._times[1] += sh.newton_time_s
        self._times[2] += sh.reference_time_s

    def finish(self, timings: Mapping[str, float]) -> PostureBatch:
        for fh in self._files.values():
            fh.flush()
            os.fsync(fh.fileno())
            fh.close()
        staged = self.staging / "messages.json"
        with open(staged, "x", encoding="utf-8") as f:
            f.write(json.dumps(
                {"messages": {str(k): v for k, v in self.messages.items()},
                 "solvers": {str(k): v for k, v in self.solvers.items()},
                 "timings_s": dict(timings)}, indent=1))
            f.flush()
            os.fsync(f.fileno())
        target = self.directory / "messages.json"
        target.unlink(missing_ok=True)  # from here until the end the folder reads incomplete
        for name in self._files:
            os.replace(self.staging / f"{name}.npy", self.directory / f"{name}.npy")
        os.replace(staged, target)
        self.staging.rmdir()
        arrays = {name: np.load(self.directory / f"{name}.npy", mmap_mode="r",
                                  allow_pickle=False)
                  for name in self._files}
        return _assemble(self._template, arrays, self.messages, self.solvers, *self._times,
                         timings)

    def abort(self) -> None:
        """Drop the staged files: the folder keeps what it held before this run."""
        for fh in self._files.values():
            fh.close()
        shutil.rmtree(self.staging, ignore_errors=True)
