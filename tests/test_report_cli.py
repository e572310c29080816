"""``limbsim task`` and ``limbsim report`` (limbsim/cli/task.py, limbsim/cli/report.py), run in
process through their own add_parser/run, and the page's embedded data (no browser here; see
tests/test_report_browser.py for one)."""

from __future__ import annotations

import argparse
import json
import re

import numpy as np
import pytest
import xarray as xr

from limbsim.cli import report as cli_report
from limbsim.cli import task as cli_task
from limbsim.report import ReportInputError, report_html
from limbsim.report.page import script_json

HOLDS = ("kind,label,duration_s,shoulder_deg,elbow_deg,wrist_deg,load_N\n"
         "hold,carry,30,0,90,0,60\nrest,,20,,,,\nhold,lift,30,10,70,0,40\n")
DATA = re.compile(r'<script type="application/json" id="limbsim-data">(.*?)</script>', re.S)


def _run(*argv: str) -> int:
    parser = argparse.ArgumentParser(prog="limbsim")
    sub = parser.add_subparsers(dest="command")
    cli_task.add_parser(sub)
    cli_report.add_parser(sub)
    args = parser.parse_args(list(argv))
    return args.func(args)


@pytest.fixture()
def holds(tmp_path):
    path = tmp_path / "task.csv"
    path.write_text(HOLDS, encoding="utf-8")
    return path


def test_task_prints_json_and_writes_the_dataset_once(holds, tmp_path, capsys):
    out = tmp_path / "task.nc"
    assert _run("task", "--holds", str(holds), "--json", "--out", str(out)) == 0
    printed = json.loads(capsys.readouterr().out)
    assert [s["kind"] for s in printed["steps"]] == ["hold", "rest", "hold"]
    assert printed["joints"] == ["elbow", "wrist"] and printed["limiting_joint"] in ("elbow", "wrist")
    with xr.open_dataset(out, engine="scipy") as ds:
        assert ds.attrs["title"] == "limbsim task"
        np.testing.assert_allclose(ds["mvc_fraction"].values[0] * 100,
                                   [printed["steps"][0]["elbow_mvc_percent"],
                                    printed["steps"][0]["wrist_mvc_percent"]])
    before = out.read_bytes()
    assert _run("task", "--holds", str(holds), "--out", str(out)) == 1  # not overwritten
    assert "exists; pass --overwrite" in capsys.readouterr().err and out.read_bytes() == before
    assert _run("task", "--holds", str(holds), "--out", str(out), "--overwrite") == 0


def test_task_bad_input_is_exit_1_with_the_row(tmp_path, capsys):
    path = tmp_path / "bad.csv"
    path.write_text("duration_s,elbow_deg\n10,90\n0,90\n", encoding="utf-8")
    assert _run("task", "--holds", str(path)) == 1
    assert "row 2 (line 3), column 'duration_s': got '0'" in capsys.readouterr().err
    assert _run("task", "--holds", str(path), "--rest-multiplier", "shoulder") == 1
    assert "--rest-multiplier takes NAME=VALUE" in capsys.readouterr().err


def test_report_of_a_task_embeds_the_dataset_numbers_exactly(holds, tmp_path, capsys):
    nc = tmp_path / "task.nc"
    assert _run("task", "--holds", str(holds), "--out", str(nc)) == 0
    assert _run("report", str(nc)) == 0
    page = (tmp_path / "task.html").read_text(encoding="utf-8")
    data = json.loads(DATA.search(page).group(1))
    with xr.open_dataset(nc, engine="scipy") as ds:
        cap = ds["residual_capacity"].values
        assert data["time_s"] == ds["time"].values.tolist()  # exactly, not approximately
        for j in range(cap.shape[1]):
            assert [math_or_none(v) for v in cap[:, j]] == data["capacity"][j]
    assert 'id="task-table"' in page and "http://" not in page.replace(
        "http://www.w3.org/2000/svg", "")  # no resource fetched: only the SVG namespace
    assert _run("report", str(nc)) == 1  # the page exists: not overwritten
    assert "exists" in capsys.readouterr().err


def math_or_none(v: float):
    return float(v) if np.isfinite(v) else None


def test_report_runs_a_holds_file_directly(holds, tmp_path):
    out = tmp_path / "direct.html"
    assert _run("report", "--holds", str(holds), "--out", str(out)) == 0
    assert "limbsim task" in out.read_text(encoding="utf-8")


def test_report_refuses_what_is_not_a_task_or_map(tmp_path, capsys):
    other = tmp_path / "other.nc"
    xr.Dataset({"a": ("x", np.arange(3.0))}, attrs={"title": "mine"}).to_netcdf(
        other, engine="scipy")
    assert _run("report", str(other), "--out", str(tmp_path / "o.html")) == 1
    assert "title is 'mine'" in capsys.readouterr().err
    with pytest.raises(ReportInputError, match="not a file"):
        report_html(tmp_path / "missing.nc")


def test_text_from_a_file_cannot_close_the_script_element():
    text = script_json({"label": "</script><script>alert(1)</script>", "x": [1.0, float("nan")]})
    assert "</" not in text and "<" not in text
    assert json.loads(text) == {"label": "</script><script>alert(1)</script>", "x": [1.0, None]}


def test_a_task_dataset_read_back_is_checked(holds, tmp_path):
    nc = tmp_path / "task.nc"
    assert _run("task", "--holds", str(holds), "--out", str(nc)) == 0
    with xr.open_dataset(nc, engine="scipy") as ds:
        ds = ds.load()
    with pytest.raises(ReportInputError, match="lacks residual_capacity"):
        report_html(ds.drop_vars("residual_capacity"))
    broken = ds.assign(mvc_fraction=("step", ds["mvc_fraction"].values[:, 0]))
    with pytest.raises(ReportInputError, match=r"mvc_fraction over \('step',\)"):
        report_html(broken)


def test_a_map_page_names_the_model_and_prints_settings_as_numbers():
    """A map of another model (myoArm) says which model on its page, and its settings read as
    numbers: the step a grid's coordinates give (0.1 + round-off), the direction as a vector."""
    from limbsim.report.map_page import map_report_html

    x = 0.5 + np.arange(3) * 0.1  # 0.5, 0.6, 0.7: their steps are 0.1 with round-off
    ds = xr.Dataset({"isotropic_force_N": (("z", "x"), np.ones((2, 3)))},
                    coords={"x": x, "z": 1.0 + x[:2]},
                    attrs={"title": "limbsim capability map", "kind": "capability",
                           "model": "myoarm", "site": "mc3_head_r",
                           "direction": np.array([0.0, 0.0, -1.0]), "step_m": x[2] - x[1]})
    assert ds.attrs["step_m"] != 0.1  # the round-off a page should not show
    meta = re.search(r'<p class="meta">(.*?)</p>', map_report_html(ds)).group(1)
    assert meta.startswith("model: myoarm; kind: capability; site: mc3_head_r;"), meta
    assert "direction: (0, 0, -1)" in meta and "step_m: 0.1" in meta.split("; "), meta
