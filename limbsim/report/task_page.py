"""The report of a task (:meth:`limbsim.studies.task.TaskResult.to_dataset`): its table, the residual
capacity of each joint over time (hover for the values), and the notes."""

from __future__ import annotations

import html
from typing import Any

import numpy as np

from limbsim.report.page import ReportInputError, html_table, page

__all__ = ["task_data", "task_report_html"]

_NEEDED = {"step_kind": ("step",), "step_start_s": ("step",), "step_duration_s": ("step",),
           "required_torque_Nm": ("step", "joint"), "max_torque_Nm": ("step", "joint"),
           "mvc_fraction": ("step", "joint"), "endurance_time_s": ("step", "joint"),
           "residual_capacity": ("time", "joint"), "target_load_fraction": ("time", "joint")}


def _text(values) -> list[str]:
    return [v.decode() if isinstance(v, bytes) else str(v) for v in np.asarray(values).tolist()]


def task_data(ds) -> dict[str, Any]:
    """The page's JSON of a task dataset.

    Raises:
        ReportInputError: a variable of the task missing.
    """
    missing = [v for v in _NEEDED if v not in ds.variables]
    if missing:
        raise ReportInputError(f"The task dataset lacks {', '.join(missing)}; give one written "
                               f"by limbsim task --out (TaskResult.to_dataset()).")
    wrong = [f"{v} over {ds[v].dims} (expected {dims})" for v, dims in _NEEDED.items()
             if set(ds[v].dims) != set(dims)]
    if wrong:
        raise ReportInputError(f"The task dataset has {'; '.join(wrong)}; give one written by "
                               f"limbsim task --out (TaskResult.to_dataset()).")
    joints = _text(ds["joint"].values)
    steps = [{"kind": k, "start_s": float(s), "duration_s": float(d)}
             for k, s, d in zip(_text(ds["step_kind"].values), ds["step_start_s"].values,
                                ds["step_duration_s"].values)]
    cap = np.asarray(ds["residual_capacity"].transpose("joint", "time").values, dtype=float)
    target = np.asarray(ds["target_load_fraction"].transpose("joint", "time").values, dtype=float)
    return {"kind": "task", "joints": joints, "steps": steps,
            "time_s": np.asarray(ds["time"].values, dtype=float), "capacity": cap,
            "target": target}


def _table(ds, joints: list[str]) -> str:
    kinds = _text(ds["step_kind"].values)
    labels = _text(ds["step_label"].values) if "step_label" in ds else [""] * len(kinds)
    status = _text(ds["status"].values) if "status" in ds else [""] * len(kinds)
    columns = ["step", "kind", "label", "start (s)", "duration (s)", "status"]
    per_joint = [("required_torque_Nm", "torque (N·m)", 1.0),
                 ("max_torque_Nm", "largest torque (N·m)", 1.0),
                 ("mvc_fraction", "%MVC", 100.0), ("endurance_time_s", "endurance (s)", 1.0),
                 ("capacity_at_step_end", "capacity at end (%)", 100.0)]
    per_joint = [p for p in per_joint if p[0] in ds]
    for j in joints:
        columns += [f"{j} {title}" for _, title, _ in per_joint]
    extra = [v for v in ("limiting_joint_per_step", "limiting_muscle_per_step") if v in ds]
    columns += [{"limiting_joint_per_step": "limiting joint",
                 "limiting_muscle_per_step": "most active muscle"}[v] for v in extra]
    rows = []
    for s in range(len(kinds)):
        row: list[Any] = [s + 1, kinds[s], labels[s], float(ds["step_start_s"].values[s]),
                          float(ds["step_duration_s"].values[s]), status[s]]
        for k, _ in enumerate(joints):
            row += [float(ds[name].values[s, k]) * scale for name, _, scale in per_joint]
        row += [_text(ds[v].values)[s] for v in extra]
        rows.append(row)
    return html_table(columns, rows, table_id="task-table")


def task_report_html(ds) -> str:
    """One self-contained HTML page of a task dataset (see the module docstring)."""
    data = task_data(ds)
    notes = [n for n in str(ds.attrs.get("notes", "")).split("\n") if n]
    limiting = str(ds.attrs.get("limiting_joint", "")) or "none computed"
    failures = []
    if "first_failure_s" in ds:
        for j, t in zip(data["joints"], np.asarray(ds["first_failure_s"].values, dtype=float)):
            if np.isfinite(t):
                failures.append(f"{j} at {t:.1f} s")
    body = (
        "<h1>limbsim task</h1>\n"
        f"<p class=\"meta\">{html.escape(str(ds.attrs.get('model', '')))}</p>\n"
        f"<p>Limiting joint: <strong id=\"limiting-joint\">{html.escape(limiting)}</strong>. "
        f"3CC-r failures: {html.escape(', '.join(failures) or 'none')}.</p>\n"
        f"<p class=\"meta\">%MVC: {html.escape(str(ds.attrs.get('mvc_definition', '')))}.</p>\n"
        "<h2>Residual capacity over the task (3CC-r)</h2>\n"
        "<p class=\"meta\">Hover the plot for the values at a sample.</p>\n"
        "<div id=\"fatigue-plot\"></div>\n<h2>Steps</h2>\n<div class=\"table-wrap\">"
        f"{_table(ds, data['joints'])}</div>\n<h2>Notes</h2>\n<ul class=\"notes\">"
        + "".join(f"<li>{html.escape(n)}</li>" for n in notes) + "</ul>")
    return page("limbsim task", body, data)
