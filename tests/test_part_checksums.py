"""Nothing a long run wrote is read back unchecked: map parts, batch parts and the rows of a
batch's working file carry checksums; a damaged or edited one is computed again, with a note
naming it, and the result equals a clean run (limbsim.output.part_checksums)."""

from __future__ import annotations

import shutil
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

xr = pytest.importorskip("xarray", reason="the maps extra brings xarray")
pa = pytest.importorskip("pyarrow", reason="the maps extra brings pyarrow")
import pyarrow.parquet as pq  # noqa: E402

from limbsim.studies.maps import study as maps  # noqa: E402
from limbsim.studies.batch.study import read_results, solve_batch  # noqa: E402
from limbsim.output.part_checksums import DamagedPartWarning, checksum_path  # noqa: E402

STEP = 0.1  # 13 x 13 cells
CHUNK_CELLS = 30  # 6 chunks
LOAD = 19.6
VICTIM = "part-000003.parquet"  # a chunk with reachable cells (forces, activations)
POSTURES = np.radians([[0, 90, 0], [0, 60, 10], [0, 120, -20], [10, 30, 0], [20, 100, 30]])
BATCH = dict(loads=(0.0, 30.0), objectives=("F02",), chunk_size=2, progress=False)


def _effort(out: Path, **kwargs):
    return maps.effort_map(LOAD, STEP, out=out, chunk_cells=CHUNK_CELLS, workers=1,
                           progress=False, **kwargs)


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """A finished map's folder and its map."""
    out = tmp_path_factory.mktemp("clean") / "m"
    return out, _effort(out)


def _overwrite(path: Path, fraction: float, n: int = 64) -> None:
    data = bytearray(path.read_bytes())
    at = min(int(fraction * len(data)), len(data) - n)
    data[at:at + n] = bytes((b ^ 0x5A) for b in data[at:at + n])  # every byte changed
    path.write_bytes(bytes(data))


def _resume_noting(out: Path, name: str):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ds = _effort(out)
    notes = [str(w.message) for w in caught if issubclass(w.category, DamagedPartWarning)]
    assert len(notes) == 1 and name in notes[0] and "computed again" in notes[0], notes
    return ds


def _copy(clean, tmp_path: Path) -> Path:
    out = tmp_path / "m"
    shutil.copytree(clean[0], out)
    return out


# the first bytes (Parquet's magic), the data pages, the footer (schema and statistics)
@pytest.mark.parametrize("fraction", [0.0, 0.1, 0.3, 0.5, 0.7, 0.9, 1.0])
def test_a_map_part_damaged_anywhere_is_recomputed_and_the_map_equals_a_clean_run(
        clean, tmp_path, fraction) -> None:
    out = _copy(clean, tmp_path)
    part = out / "effort.parts" / VICTIM
    _overwrite(part, fraction)
    ds = _resume_noting(out, VICTIM)
    assert ds.attrs["chunks_resumed"] == ds.attrs["chunks"] - 1
    xr.testing.assert_equal(ds.drop_attrs(), clean[1].drop_attrs())
    assert part.read_bytes() == (clean[0] / "effort.parts" / VICTIM).read_bytes()


def _edit_parquet(path: Path, column: str, row: int, value) -> None:
    """A hand edit: the file rewritten by pyarrow, a valid Parquet file with one value
    changed (its metadata, names and the other values kept)."""
    table = pq.read_table(path)
    values = table.column(column).to_numpy().copy()
    values[row] = value
    i = table.column_names.index(column)
    table = table.set_column(i, column, pa.array(values))
    pq.write_table(table.replace_schema_metadata(pq.read_schema(path).metadata), path)


def test_a_hand_edited_value_in_a_map_part_is_recomputed(clean, tmp_path) -> None:
    out = _copy(clean, tmp_path)
    part = out / "effort.parts" / VICTIM
    table = pq.read_table(part)
    row = int(np.flatnonzero(np.isfinite(table.column("max_activation").to_numpy()))[0])
    _edit_parquet(part, "max_activation", row, 0.0)
    ds = _resume_noting(out, VICTIM)
    xr.testing.assert_equal(ds.drop_attrs(), clean[1].drop_attrs())


def test_a_map_part_without_its_checksum_is_recomputed(clean, tmp_path) -> None:
    out = _copy(clean, tmp_path)
    checksum_path(out / "effort.parts" / VICTIM).unlink()  # a run cut short between the two
    ds = _resume_noting(out, VICTIM)
    xr.testing.assert_equal(ds.drop_attrs(), clean[1].drop_attrs())
    assert checksum_path(out / "effort.parts" / VICTIM).is_file()


def test_a_map_part_of_other_cells_is_recomputed(clean, tmp_path) -> None:
    """A part renamed over another (with its checksum): whole, but not this chunk's cells."""
    out = _copy(clean, tmp_path)
    parts = out / "effort.parts"
    for suffix in ("", ".sha256"):
        shutil.copyfile(parts / f"part-000002.parquet{suffix}", parts / f"{VICTIM}{suffix}")
    (parts / f"{VICTIM}.sha256").write_text(
        (parts / f"{VICTIM}.sha256").read_text().replace("part-000002", VICTIM[:-8]))
    ds = _resume_noting(out, VICTIM)
    xr.testing.assert_equal(ds.drop_attrs(), clean[1].drop_attrs())


def test_the_command_line_names_the_recomputed_part_in_one_note(clean, tmp_path,
                                                                 capsys) -> None:
    from limbsim.cli import main

    out = _copy(clean, tmp_path)
    _overwrite(out / "effort.parts" / VICTIM, 0.5)
    code = main(["map", "effort", "--step", str(STEP), "--load", str(LOAD), "--out", str(out),
                 "--chunk-cells", str(CHUNK_CELLS), "--workers", "1", "--no-progress"])
    err = capsys.readouterr().err
    assert code == 0, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("limbsim map effort: note: "), err
    assert VICTIM in lines[0] and "does not match its checksum" in lines[0]
    xr.testing.assert_equal(maps.read_map(out / "effort.nc").drop_attrs(),
                            clean[1].drop_attrs())


# --------------------------------------------------------------------------- batch parts


@pytest.fixture(scope="module")
def batch_clean(tmp_path_factory):
    out = tmp_path_factory.mktemp("batch") / "r.csv"
    with ThreadPoolExecutor(max_workers=1) as ex:
        solve_batch(POSTURES, out=out, executor=ex, **BATCH)
    return out


def _batch_copy(clean_out: Path, tmp_path: Path) -> Path:
    out = tmp_path / "r.csv"
    shutil.copytree(clean_out.with_name("r.csv.parts"), tmp_path / "r.csv.parts")
    return out


def _parts_resume_noting(out: Path, name: str):
    with warnings.catch_warnings(record=True) as caught, \
            ThreadPoolExecutor(max_workers=1) as ex:
        warnings.simplefilter("always")
        result = solve_batch(POSTURES, out=out, executor=ex, **BATCH)
    notes = [str(w.message) for w in caught if issubclass(w.category, DamagedPartWarning)]
    assert len(notes) == 1 and name in notes[0] and "solved again" in notes[0], notes
    return result


def _batch_part(folder: Path) -> Path:
    return sorted(folder.glob("part-*.parquet"))[2]


@pytest.mark.parametrize("fraction", [0.0, 0.3, 0.6, 1.0])
def test_a_damaged_batch_part_is_solved_again_and_out_equals_a_clean_run(
        batch_clean, tmp_path, fraction) -> None:
    out = _batch_copy(batch_clean, tmp_path)
    part = _batch_part(tmp_path / "r.csv.parts")
    _overwrite(part, fraction)
    result = _parts_resume_noting(out, part.name)
    assert result.n_resumed == result.n_cases - 2  # the one chunk of two cases
    assert out.read_bytes() == batch_clean.read_bytes()


def test_a_hand_edited_force_in_a_batch_part_is_solved_again(batch_clean, tmp_path) -> None:
    out = _batch_copy(batch_clean, tmp_path)
    part = _batch_part(tmp_path / "r.csv.parts")
    _edit_parquet(part, "force_N", 3, 123.0)
    _parts_resume_noting(out, part.name)
    assert out.read_bytes() == batch_clean.read_bytes()


# --------------------------------------------------------------------------- working file


def _working_copy(tmp_path: Path) -> tuple[Path, Path, bytes]:
    """A batch's working file as a killed run leaves it (every case written), and the file
    the uninterrupted batch writes."""
    full = tmp_path / "full.csv"
    solve_batch(POSTURES, out=full, **BATCH)
    out = tmp_path / "r.csv"
    working = tmp_path / "r.csv.partial.csv"
    # a run stopped before its final rewrite: its working file, checksums and record stay
    import limbsim.studies.batch.study as batch

    real = batch._FileSink.finish
    try:
        batch._FileSink.finish = lambda self, keys: (self._close(), self._lock.release())
        solve_batch(POSTURES, out=out, keep_in_memory=False, **BATCH)
    finally:
        batch._FileSink.finish = real
    assert working.is_file() and not out.exists()
    return out, working, full.read_bytes()


def _edit_force(working: Path, line_no: int, new: str) -> None:
    lines = working.read_bytes().split(b"\n")
    header = lines[0].decode().split(",")
    fields = lines[line_no].decode().split(",")
    fields[header.index("force_N")] = new
    lines[line_no] = ",".join(fields).encode()
    working.write_bytes(b"\n".join(lines))


def test_a_hand_edited_force_in_the_working_file_is_solved_again(tmp_path) -> None:
    out, working, expected = _working_copy(tmp_path)
    _edit_force(working, 5, "123.0")  # a row of the first case
    with pytest.warns(DamagedPartWarning, match=r"1 case\(s\) do not match their checksums.*"
                                                r"posture_id 0, load_N 0.0"):
        result = solve_batch(POSTURES, out=out, **BATCH)
    assert result.n_resumed == result.n_cases - 1
    assert out.read_bytes() == expected


@pytest.mark.parametrize("damage, words", [
    (b"\x00" * 16, "not rows of the table"),  # a line that no longer parses
    (b"\n", "fewer lines than muscles"),  # one line become two
])
def test_a_damaged_row_in_the_working_file_is_solved_again(tmp_path, damage, words) -> None:
    out, working, expected = _working_copy(tmp_path)
    data = bytearray(working.read_bytes())
    middle = data.index(b"\n", len(data) // 2) + 30  # inside a row of a middle case
    data[middle:middle + len(damage)] = damage
    working.write_bytes(bytes(data))
    with pytest.warns(DamagedPartWarning, match=words):
        result = solve_batch(POSTURES, out=out, **BATCH)
    assert result.n_resumed <= result.n_cases - 1
    assert out.read_bytes() == expected


def test_a_working_file_without_checksums_is_solved_again_whole(tmp_path) -> None:
    out, working, expected = _working_copy(tmp_path)
    working.with_name(working.name + ".sha256").unlink()
    with pytest.warns(DamagedPartWarning, match="has no checksums file"):
        result = solve_batch(POSTURES, out=out, **BATCH)
    assert result.n_resumed == 0
    assert out.read_bytes() == expected
    assert not working.exists() and not working.with_name(working.name + ".sha256").exists()


def test_a_resume_from_the_finished_out_takes_it_as_it_is(tmp_path) -> None:
    """The finished table is the user's own file: a resume that adds cases keeps its cases."""
    out = tmp_path / "r.csv"
    solve_batch(POSTURES[:3], out=out, **BATCH)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DamagedPartWarning)
        grown = solve_batch(POSTURES, out=out, **BATCH)
    assert grown.n_resumed == 3 * 2
    full = solve_batch(POSTURES, **BATCH).table
    pd.testing.assert_frame_equal(read_results(out), full)


def test_limbsim_batch_names_the_cases_solved_again_in_one_note(tmp_path, monkeypatch,
                                                                 capsys) -> None:
    import limbsim.studies.batch.study as batch
    from limbsim.cli import main

    postures = tmp_path / "p.csv"
    postures.write_text("shoulder_deg,elbow_deg,wrist_deg\n0,90,0\n0,60,10\n10,30,0\n")
    out = tmp_path / "r.csv"
    argv = ["batch", "--input", str(postures), "--out", str(out), "--load", "0", "30",
            "--processes", "1", "--no-progress"]
    with monkeypatch.context() as m:  # stopped before the final rewrite: the working file stays
        m.setattr(batch._FileSink, "finish",
                  lambda self, keys: (self._close(), self._lock.release()))
        main(argv)
    capsys.readouterr()
    _edit_force(tmp_path / "r.csv.partial.csv", 30, "1.5")  # a row of the second case
    assert main(argv) == 0
    err = capsys.readouterr().err.strip().splitlines()
    notes = [line for line in err if line.startswith("limbsim batch: note: ")]
    assert len(notes) == 1 and "1 case(s) do not match their checksums" in notes[0], err
    monkeypatch.undo()
    fresh = tmp_path / "fresh.csv"
    assert main([*argv[:3], "--out", str(fresh), *argv[5:]]) == 0
    assert out.read_bytes() == fresh.read_bytes()
