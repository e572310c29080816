"""Reliability through the Python API: bad input, faults, determinism and security.

- Bad input: a malformed or missing MJCF, a muscle without Fmax, angles and loads that are not
  finite real numbers of the right shape, angles outside the joint ranges (rejected, never
  clamped), unknown names (the message lists the valid ones). The command line has no option
  for an MJCF file, so the MJCF cases run through ``load_model(path=...)`` only; the command
  line's own cases are in ``test_cli.py``.
- Faults: a case whose solver raises is one failed row; every output file appears complete or
  not at all (temporary name, then ``os.replace``). The SIGKILL-and-resume test of a real batch
  is in ``test_batch.py``.
- Determinism: the same input gives bit-identical numbers in one process, after other solves,
  and in fresh interpreters with different hash seeds.
- Security: a solve and a batch open only their own input and output and the package's data
  (checked with an audit hook that also refuses any socket), and the package source loads no
  pickles or code and imports nothing that reaches the network.
"""

from __future__ import annotations

import ast
import json
import math
import os
import re
import stat
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import limbsim
from limbsim import (BodyMoment, ModelError, PointLoad, PostureSolver, compute_statics, downward_load,
                     load_model)
from limbsim import render
from limbsim.models.paper_arm import reproduce
from limbsim.studies.batch.study import read_results, solve_batch
from limbsim.models.paper_arm.model import MJCF_FILES
from limbsim.models.paper_arm.table4_plot import Table4Curve

SUBPROCESS_TIMEOUT_S = 180
PACKAGE_DIR = Path(limbsim.__file__).resolve().parent
SHIPPED_MJCF = Path(load_model().path).resolve()
MODEL = load_model()
K = MODEL.n_muscles


# -- bad input: the MJCF -------------------------------------------------------------------


def _edited_copy(tmp_path: Path, old: str, new: str, name: str = "edited.xml") -> Path:
    text = SHIPPED_MJCF.read_text()
    assert text.count(old) == 1, old
    path = tmp_path / name
    path.write_text(text.replace(old, new))
    return path


BICEPS_MUSCLE = '<muscle name="BIClong" tendon="BIClong" force="525.1"'


@pytest.mark.parametrize("make, words", [
    (lambda d: d / "missing.xml", ["missing.xml", "does not exist"]),
    (lambda d: d, ["is a directory", MJCF_FILES["anatomical"]]),
    (lambda d: _write(d / "empty.xml", ""), ["empty.xml", "could not be loaded", "empty"]),
    (lambda d: _write(d / "cut.xml", SHIPPED_MJCF.read_text()[:5000]),
     ["cut.xml", "could not be loaded", "XML", "Line number="]),
    (lambda d: _write(d / "text.xml", "hello, world\n"), ["text.xml", "could not be loaded"]),
    (lambda d: _edited_copy(d, BICEPS_MUSCLE, '<muscle name="BIClong" tendon="BIClong"'),
     ["Muscle 'BIClong'", "edited.xml", "no positive force (Fmax)", 'set force="..."']),
    (lambda d: _edited_copy(d, BICEPS_MUSCLE, BICEPS_MUSCLE.replace("525.1", "0")),
     ["Muscle 'BIClong'", "no positive force (Fmax) but 0.0"]),
    (lambda d: _edited_copy(d, BICEPS_MUSCLE, BICEPS_MUSCLE.replace("525.1", "-300")),
     ["Muscle 'BIClong'", "no positive force (Fmax)"]),
])
def test_a_bad_mjcf_is_a_one_line_model_error_naming_file_and_fix(tmp_path, make, words) -> None:
    path = make(tmp_path)
    with pytest.raises(ModelError) as info:
        load_model(path=path)
    message = str(info.value)
    assert "\n" not in message, message  # MuJoCo's multi-line parser message is joined
    for word in words:
        assert word in message, f"{word!r} missing from: {message}"
    assert isinstance(info.value, ValueError)  # the CLI maps it to exit 1


def test_a_model_mujoco_warns_about_leaves_no_log_file_behind(tmp_path, monkeypatch,
                                                              caplog) -> None:
    """MuJoCo writes its warnings to MUJOCO_LOG.TXT in the working directory by default; while
    limbsim compiles a model they go to its logger instead (an extra hinge without armature
    makes the inertia matrix singular)."""
    path = _edited_copy(tmp_path, '<joint name="shoulder" ',
                        '<joint name="finger" range="-1 1"/>\n<joint name="shoulder" ')
    import mujoco

    handler = mujoco.get_mju_user_warning()
    monkeypatch.chdir(tmp_path)
    with pytest.raises(ModelError, match="joints finger that are neither"):
        load_model(path=path)
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()
    assert "Inertia matrix is too close to singular" in caplog.text
    assert mujoco.get_mju_user_warning() is handler  # the previous handler is back


def _write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def test_an_edited_copy_of_the_mjcf_is_what_gets_loaded(tmp_path) -> None:
    """path= is honoured (no silent fallback to the shipped file): a 10 % stronger biceps."""
    path = _edited_copy(tmp_path, BICEPS_MUSCLE, BICEPS_MUSCLE.replace("525.1", "577.61"))
    edited = load_model(path=path)
    assert edited.path == path
    assert edited.muscle_parameters.fmax_N[edited.muscle_index("BIClong")] == pytest.approx(577.61)


# -- bad input: angles and loads -----------------------------------------------------------


SOLVER = PostureSolver(MODEL)


@pytest.mark.parametrize("angles", [
    ["0", "1.5", "0"], ("a", 1.0, 0.0), [0.0, None, 0.0], [True, True, False],
    [0.0, 1j, 0.0], {"elbow": 1.5}, "0 90 0", [[0.0, 1.5], [0.0]],
])
def test_angles_that_are_not_real_numbers_are_refused(angles) -> None:
    with pytest.raises(ValueError, match=r"are not real numbers; give \(shoulder, elbow, "
                                         r"wrist\) in radians"):
        SOLVER.solve(angles)


@pytest.mark.parametrize("angles", [np.zeros(2), np.zeros(4), np.zeros((3, 1)), 0.5, []])
def test_angles_of_the_wrong_shape_are_refused(angles) -> None:
    with pytest.raises(ValueError, match=r"need shape \(3,\).*got shape"):
        compute_statics(MODEL, angles)


def test_one_row_of_angles_is_a_batch_of_one() -> None:
    q = np.array([0.1, 1.5, -0.2])
    batch = compute_statics(MODEL, q[None, :])
    one = compute_statics(MODEL, q)
    assert batch.batched and len(batch) == 1 and not one.batched
    np.testing.assert_allclose(batch[0].moment_arms_m, one.moment_arms_m, rtol=0, atol=1e-12)
    np.testing.assert_allclose(batch[0].required_torque_Nm, one.required_torque_Nm, rtol=0,
                               atol=1e-12)


@pytest.mark.parametrize("joint", range(3))
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_angles_name_the_joint(joint, value) -> None:
    q = [0.0, 1.5, 0.0]
    q[joint] = value
    with pytest.raises(ValueError, match=f"{MODEL.joint_names[joint]}=.* is not a finite"):
        SOLVER.solve(q)


@pytest.mark.parametrize("joint", range(3))
@pytest.mark.parametrize("side", [0, 1])
def test_angles_are_never_clamped_into_range(joint, side) -> None:
    """1 µrad beyond a limit is refused, naming the range; the limit itself is used as given."""
    lo_hi = MODEL.joint_ranges_rad[joint]
    q = np.array([0.0, 1.5, 0.0])
    q[joint] = lo_hi[side] + (1e-6 if side else -1e-6)
    with pytest.raises(ValueError, match=f"{MODEL.joint_names[joint]}=.*outside its range"):
        SOLVER.solve(q)
    q[joint] = lo_hi[side]
    sol = SOLVER.solve(q)
    assert np.array_equal(sol.statics.angles_rad, q)


@pytest.mark.parametrize("make, match", [
    (lambda: PointLoad("hand_end", (0.0, 0.0, math.nan)), r"Force \[0.0, 0.0, nan\] at hand_end "
                                                          r"is not finite"),
    (lambda: PointLoad("hand_end", (math.inf, 0.0, 0.0)), "is not finite"),
    (lambda: PointLoad("hand_end", (0.0, -30.0)), r"3 components.*got shape \(2,\)"),
    (lambda: PointLoad("hand_end", ("down", 0.0, 0.0)), "is not three numbers"),
    (lambda: BodyMoment("hand", (0.0, math.nan, 0.0)), "Moment .* is not finite"),
    (lambda: downward_load(math.nan), "Load nan N is not a finite non-negative number"),
    (lambda: downward_load(math.inf), "Load inf N"),
    (lambda: downward_load(-30.0), "Load -30.0 N"),
    (lambda: downward_load("30"), "Load '30' N"),
    (lambda: downward_load(True), "Load True N"),
])
def test_non_finite_or_malformed_loads_are_refused(make, match) -> None:
    with pytest.raises(ValueError, match=match):
        make()


def test_unknown_names_list_the_valid_ones() -> None:
    statics = compute_statics(MODEL, [0.0, 1.5, 0.0])
    cases = [
        (lambda: SOLVER.solve([0.0, 1.5, 0.0], [PointLoad("nose", (0.0, 0.0, -1.0))]),
         r"Unknown site 'nose' in .*upper_limb.xml; load sites are hand_end, hand_com"),
        (lambda: SOLVER.solve([0.0, 1.5, 0.0], [BodyMoment("leg", (0.0, 1.0, 0.0))]),
         r"Unknown body 'leg' in .*upper_limb.xml; the bodies are .*arm, forearm, .*hand"),
        (lambda: statics.moment_arm("biceps", "elbow"), "Unknown muscle 'biceps'; the model has "
                                                        "BIClong, BICshort"),
        (lambda: statics.moment_arm("BIClong", "knee"), "Unknown joint 'knee'; the model has "
                                                        "shoulder, elbow, wrist"),
        (lambda: PostureSolver(MODEL, objective="F04"), "Unknown objective 'F04'; accepted.*F01"),
        (lambda: PostureSolver(MODEL, bounds="loose"), "Unknown bounds 'loose'.*physiological"),
        (lambda: PostureSolver(MODEL, balanced=("knee",)), "Unknown joint 'knee' to balance"),
        (lambda: PostureSolver(MODEL, solver="NOPE"), "Solver 'NOPE' is not installed.*CLARABEL"),
        (lambda: load_model("arm"), "Unknown model variant 'arm'; choose one of anatomical, "
                                    "paper"),
        (lambda: load_model(centre_of_mass="top"), "choose one of midpoint, reference"),
        (lambda: SOLVER.solve([0.0, 1.5, 0.0]).forces_by_group({"g": ["BIC"]}),
         "unknown muscle strings \\['BIC'\\]; the model has BIClong"),
    ]
    for make, match in cases:
        with pytest.raises(ValueError, match=match):
            make()
    with pytest.raises(KeyError, match="Unknown muscle 'BIC'; this result has BIClong"):
        SOLVER.solve([0.0, 1.5, 0.0]).sharing.force("BIC")


# -- faults --------------------------------------------------------------------------------


def test_a_solver_that_raises_fails_its_row_only(monkeypatch) -> None:
    original = PostureSolver.solve
    poison = 1.0  # rad, the elbow angle of the one case whose solver blows up

    def flaky(self, q, loads=()):
        if q[1] == poison:
            raise RuntimeError("simulated solver crash")
        return original(self, q, loads)

    monkeypatch.setattr(PostureSolver, "solve", flaky)
    postures = np.array([[0.0, 0.5, 0.0], [0.0, poison, 0.0], [0.0, 1.5, 0.0]])
    result = solve_batch(postures, loads=(30.0,))
    status = result.cases().set_index("posture_id")["status"]
    assert status.tolist() == ["OPTIMAL", "SOLVER_ERROR", "OPTIMAL"]
    message = result.cases().set_index("posture_id").loc[1, "message"]
    assert message == "RuntimeError: simulated solver crash"
    assert np.isnan(result.forces().loc[(1, 30.0)].to_numpy(dtype=float)).all()


class _Crash(Exception):
    """Raised by the tests' writers part way through a file."""


def _half_written(path: str | os.PathLike, data: bytes = b"\x89PNG partial") -> None:
    with open(path, "wb") as f:
        f.write(data)
    raise _Crash("killed while writing")


def _only(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()}


def test_a_png_is_complete_or_absent(tmp_path, monkeypatch) -> None:
    import mediapy

    image = np.full((8, 8, 3), 255, dtype=np.uint8)
    target = tmp_path / "figure.png"
    monkeypatch.setattr(mediapy, "write_image", lambda path, a, **kw: _half_written(path))
    with pytest.raises(_Crash):
        render.save_png(image, target)
    assert _only(tmp_path) == set()  # neither the PNG nor its temporary
    monkeypatch.undo()
    render.save_png(image, target)
    previous = target.read_bytes()
    monkeypatch.setattr(mediapy, "write_image", lambda path, a, **kw: _half_written(path))
    with pytest.raises(_Crash):
        render.save_png(image, target)
    assert target.read_bytes() == previous  # the old complete file, untouched
    assert _only(tmp_path) == {"figure.png"}


class _FakeRenderer:
    """Stands in for the Renderer so that the video writer runs without OpenGL."""

    def __init__(self, model, *, width, height, backend=None):
        self.shape = (height, width, 3)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return None

    def render(self, q, **kwargs):
        return np.zeros(self.shape, dtype=np.uint8)


def test_an_mp4_is_complete_or_absent(tmp_path, monkeypatch) -> None:
    import mediapy

    from limbsim.render import video as render_video

    monkeypatch.setattr(render_video, "Renderer", _FakeRenderer)
    monkeypatch.setattr(render_video, "_ensure_ffmpeg", lambda: None)
    written = []

    def fake_video(path, frames, fps):
        written.append(Path(path))
        _half_written(path, b"\x00\x00\x00\x18ftypmp42 partial")

    monkeypatch.setattr(mediapy, "write_video", fake_video)
    target = tmp_path / "flexion.mp4"
    with pytest.raises(_Crash):
        render.render_flexion_video(MODEL, target, angles_deg=[30.0, 90.0], width=16, height=16)
    assert _only(tmp_path) == set()
    assert written[0].suffix == ".mp4" and written[0] != target  # ffmpeg reads the suffix

    monkeypatch.setattr(mediapy, "write_video",
                        lambda path, frames, fps: Path(path).write_bytes(b"complete video"))
    video = render.render_flexion_video(MODEL, target, angles_deg=[30.0, 90.0], width=16,
                                        height=16)
    assert video.path == target and target.read_bytes() == b"complete video"
    assert _only(tmp_path) == {"flexion.mp4"}


def test_reproduce_tables_are_complete_or_absent(tmp_path, monkeypatch) -> None:
    header = ["variant", "value"]
    reproduce._write(tmp_path, "table1", header, [["anatomical", 1.0]], "Table 1")
    before = {n: (tmp_path / n).read_bytes() for n in ("table1.csv", "table1.md")}

    def half_text(self, text, *args, **kwargs):
        _half_written(self, text[: len(text) // 2].encode())

    monkeypatch.setattr(Path, "write_text", half_text)
    with pytest.raises(_Crash):
        reproduce._write(tmp_path, "table1", header, [["anatomical", 2.0]], "Table 1")
    monkeypatch.undo()
    assert {n: (tmp_path / n).read_bytes() for n in before} == before
    assert _only(tmp_path) == set(before)  # no temporary file left

    import matplotlib.figure

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig",
                        lambda self, path, **kw: _half_written(path))
    loads = np.linspace(0.5, 5.0, 10)
    curves = {"anatomical": [Table4Curve("F02", loads, loads / 50, loads / 5,
                                                   ("OPTIMAL",) * 10)]}
    with pytest.raises(_Crash):
        reproduce._plot_table4(tmp_path / "table4.png", curves)
    assert _only(tmp_path) == set(before)


def test_a_failed_final_rewrite_keeps_the_resumable_batch_file(tmp_path, monkeypatch) -> None:
    q = np.array([[0.0, 0.5, 0.0], [0.0, 1.0, 0.2], [0.0, 1.5, -0.2]])
    out = tmp_path / "results.csv"
    real_replace = os.replace

    def crash(src, dst):  # the final rename fails (the settings record's rename may pass)
        if Path(dst).name == out.name:
            raise OSError(28, "No space left on device", str(dst))
        return real_replace(src, dst)

    monkeypatch.setattr(os, "replace", crash)
    with pytest.raises(OSError, match="No space left"):
        solve_batch(q, loads=(0.0, 30.0), out=out, chunk_size=1)
    monkeypatch.setattr(os, "replace", real_replace)
    # the temporary file is removed; no file named results.csv claims to be the finished table
    assert _only(tmp_path) == {"results.csv.partial.csv", "results.csv.partial.csv.sha256",
                               "results.csv.settings.json"}
    assert len(read_results(tmp_path / "results.csv.partial.csv")) == 6 * K  # all cases kept
    resumed = solve_batch(q, loads=(0.0, 30.0), out=out, chunk_size=1)
    assert resumed.n_resumed == 6
    fresh = tmp_path / "fresh.csv"
    solve_batch(q, loads=(0.0, 30.0), out=fresh, chunk_size=1)
    assert out.read_bytes() == fresh.read_bytes()


def test_output_files_get_the_usual_permissions(tmp_path) -> None:
    """Temporary files made with mkstemp are private (0600); the renamed result must not be."""
    umask = os.umask(0)
    os.umask(umask)
    expected = 0o666 & ~umask
    out = tmp_path / "results.csv"
    solve_batch(np.array([[0.0, 1.5, 0.0]]), out=out)
    image = render.save_png(np.zeros((4, 4, 3), dtype=np.uint8), tmp_path / "x.png")
    for path in (out, image):
        assert stat.S_IMODE(path.stat().st_mode) == expected, path


# -- determinism ---------------------------------------------------------------------------

# Runs in this process and in fresh interpreters: every number as float.hex, and the bytes of a
# batch file, so that "the same" means bit for bit.
FINGERPRINT = textwrap.dedent('''
    import hashlib, json, sys
    import numpy as np
    import limbsim
    from limbsim.studies.batch.study import solve_batch

    POSTURES = [(0.0, 1.5707963267948966, 0.0), (0.4, 1.3, 0.3), (-0.5, 0.2, -0.9)]
    OBJECTIVES = (("F01", "paper"), ("F02", "paper"), ("F03", "paper"),
                  ("min_max_normalized_force", "paper"), ("F02", "physiological"),
                  ("sum_activation_power", "physiological"))

    def hexes(values):
        return [float(v).hex() for v in np.ravel(values)]

    def fingerprint(out_csv):
        model = limbsim.load_model()
        statics = limbsim.statics.mechanics.StaticsSolver(model)
        found = {}
        for i, q in enumerate(POSTURES):
            loads = [limbsim.PointLoad("hand_end", (3.0, 0.0, -30.0))]
            st = statics.compute(q, loads)
            found[f"statics {i}"] = hexes(np.concatenate([st.mtu_length_m,
                st.moment_arms_m.ravel(), st.gravity_torque_Nm, st.load_torque_Nm]))
            for objective, bounds in OBJECTIVES:
                sol = limbsim.PostureSolver(model, objective=objective, bounds=bounds).solve(
                    q, loads)
                r = sol.sharing
                found[f"{objective} {bounds} {i}"] = [r.status.name, r.iterations] + hexes(
                    np.concatenate([r.forces_N, sol.activations, r.residual_Nm, r.dual_Nm,
                                    [r.objective_value]]))
        solve_batch(np.array(POSTURES), loads=(0.0, 30.0, 400.0), objectives=("F02", "F01"),
                    out=out_csv, progress=False)
        with open(out_csv, "rb") as f:
            found["batch sha256"] = hashlib.sha256(f.read()).hexdigest()
        return found

    if __name__ == "__main__":
        print(json.dumps(fingerprint(sys.argv[1])))
''')


def _fingerfoundhere(out_csv: Path) -> dict:
    namespace: dict = {"__name__": "fingerprint"}
    exec(FINGERPRINT, namespace)
    return namespace["fingerprint"](str(out_csv))


def _fingerfoundin_a_new_process(out_csv: Path, hash_seed: str) -> dict:
    env = dict(os.environ, PYTHONHASHSEED=hash_seed)
    proc = subprocess.run([sys.executable, "-c", FINGERPRINT, str(out_csv)], capture_output=True,
                          text=True, timeout=SUBPROCESS_TIMEOUT_S, env=env)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_the_same_solve_gives_the_same_bits_in_one_process() -> None:
    solver = PostureSolver(MODEL, objective="F02")
    loads = [downward_load(30.0)]
    q = np.array([0.3, 1.2, -0.4])

    def bits(sol):
        return np.concatenate([sol.forces_N, sol.activations, sol.sharing.dual_Nm,
                               sol.statics.moment_arms_m.ravel(),
                               [sol.sharing.objective_value]]).tobytes()

    first = bits(solver.solve(q, loads))
    for other in ([0.0, 0.1, 0.0], [1.0, 2.5, 1.2], [-0.5, 1.5, -1.0]):  # history must not matter
        solver.solve(other, [downward_load(200.0, "hand_com")])
    assert bits(solver.solve(q, loads)) == first
    assert bits(PostureSolver(MODEL, objective="F02").solve(q, loads)) == first


def test_the_same_input_gives_the_same_bits_in_fresh_processes(tmp_path) -> None:
    here = _fingerfoundhere(tmp_path / "here.csv")
    one = _fingerfoundin_a_new_process(tmp_path / "one.csv", hash_seed="1")
    two = _fingerfoundin_a_new_process(tmp_path / "two.csv", hash_seed="2")
    assert one == two
    assert one == here
    assert (tmp_path / "one.csv").read_bytes() == (tmp_path / "here.csv").read_bytes()


def _package_sources() -> dict[str, str]:
    return {str(p.relative_to(PACKAGE_DIR.parent)): p.read_text(encoding="utf-8")
            for p in sorted(PACKAGE_DIR.rglob("*.py"))}


def test_the_package_draws_no_random_numbers() -> None:
    pattern = re.compile(r"\bnp\.random\b|\bnumpy\.random\b|^\s*(import|from) random\b|"
                         r"\bdefault_rng\(|\bsecrets\b|\buuid\b", re.MULTILINE)
    found = {name: m.group(0) for name, text in _package_sources().items()
             if (m := pattern.search(text))}
    assert not found, f"randomness in the package: {found}"


# -- security ------------------------------------------------------------------------------

FORBIDDEN_IMPORTS = {"pickle", "cPickle", "dill", "shelve", "marshal", "joblib", "urllib",
                     "urllib3", "requests", "httpx", "aiohttp", "http", "socket", "ftplib",
                     "smtplib", "telnetlib", "xmlrpc", "webbrowser", "ssl"}
FORBIDDEN_CALLS = {"eval", "exec", "compile", "__import__"}


def test_the_package_loads_no_pickles_or_code_and_imports_no_network_modules() -> None:
    problems = []
    for name, text in _package_sources().items():
        for node in ast.walk(ast.parse(text, filename=name)):
            if isinstance(node, ast.Import):
                modules = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                modules = [node.module or ""]
            else:
                modules = []
            for module in modules:
                if module.split(".")[0] in FORBIDDEN_IMPORTS:
                    problems.append(f"{name}:{node.lineno} imports {module}")
            if isinstance(node, ast.Call):
                func = node.func
                called = func.id if isinstance(func, ast.Name) else (
                    func.attr if isinstance(func, ast.Attribute) else "")
                if isinstance(func, ast.Name) and called in FORBIDDEN_CALLS:  # not re.compile
                    problems.append(f"{name}:{node.lineno} calls {called}()")
                if called in ("read_pickle", "load") and isinstance(func, ast.Attribute) and (
                        getattr(func.value, "id", "") in ("pd", "pickle", "torch", "yaml")):
                    problems.append(f"{name}:{node.lineno} calls {ast.unparse(func)}()")
                # np.load refuses pickles unless allow_pickle is set (numpy >= 1.16.3; limbsim
                # needs >= 1.26): absent or a literal False is safe, anything else is not.
                if called == "load" and isinstance(func, ast.Attribute) and getattr(
                        func.value, "id", "") == "np" and any(
                        k.arg == "allow_pickle" and getattr(k.value, "value", None) is not False
                        for k in node.keywords):
                    problems.append(f"{name}:{node.lineno} calls np.load with allow_pickle")
    assert not problems, "\n".join(problems)


def test_import_module_only_takes_names_from_a_fixed_list() -> None:
    """render/backend.py imports MuJoCo's GL backend by name: the name must come from BACKENDS."""
    calls = [(name, line) for name, text in _package_sources().items()
             for line in text.splitlines() if "import_module(" in line]
    for name, line in calls:
        assert name.endswith("render/backend.py"), (name, line)
    text = (PACKAGE_DIR / "render" / "backend.py").read_text()
    assert 'importlib.import_module(f"mujoco.{backend}")' in text
    assert "if preferred not in BACKENDS:" in text


AUDITED_RUN = textwrap.dedent('''
    import json, sys
    import limbsim
    from limbsim.studies.batch.study import read_postures_csv, solve_batch

    events = []

    def audit(event, args):
        if event.startswith("socket."):
            raise PermissionError(f"limbsim tried to reach the network: {event}")
        if event == "open":
            events.append(["open", args[0] if isinstance(args[0], int) else str(args[0])])
        elif event in ("subprocess.Popen", "os.system", "os.exec", "os.posix_spawn", "os.fork"):
            events.append([event, str(args[0] if args else "")])

    sys.addaudithook(audit)  # from here on, every open and socket passes through audit()
    model = limbsim.load_model()
    sol = limbsim.PostureSolver(model).solve([0.0, 1.5, 0.0], [limbsim.downward_load(30.0)])
    table = read_postures_csv(sys.argv[1])
    batch = solve_batch(table, loads=(0.0, 30.0), objectives=("F02", "F01"), out=sys.argv[2],
                        progress=False)
    print(json.dumps({"solved": sol.success and batch.n_failed == 0, "model": str(model.path),
                      "events": events}))
''')


def _allowed(path: str, given: set[Path], out_dir: Path, out_name: str) -> bool:
    p = Path(path).resolve()
    if p in given:
        return True
    if p.parent == out_dir and p.name.startswith(out_name):  # the output's temporary file
        return True
    if PACKAGE_DIR in p.parents or SHIPPED_MJCF.parent in p.parents:  # package data and MJCF
        return True
    if p.suffix in (".py", ".pyc", ".so"):  # a dependency importing its own modules lazily
        return True
    # pandas reads the CPU quota to size read_csv's workers
    return str(p).startswith(("/sys/fs/cgroup/", "/proc/"))


def test_a_solve_and_a_batch_open_only_their_files_and_never_the_network(tmp_path) -> None:
    postures = tmp_path / "postures.csv"
    postures.write_text("posture_id,shoulder_deg,elbow_deg,wrist_deg\n1,0,90,0\n2,10,45,5\n")
    out = tmp_path / "results.csv"
    proc = subprocess.run([sys.executable, "-c", AUDITED_RUN, str(postures), str(out)],
                          capture_output=True, text=True, timeout=SUBPROCESS_TIMEOUT_S)
    assert proc.returncode == 0, proc.stderr  # a socket would have raised PermissionError
    report = json.loads(proc.stdout.strip().splitlines()[-1])
    assert report["solved"]
    assert Path(report["model"]).resolve() == SHIPPED_MJCF  # MuJoCo reads it in C: not audited
    given = {postures.resolve(), out.resolve()}
    opened = {e[1] for e in report["events"] if e[0] == "open" and not isinstance(e[1], int)}
    assert postures.resolve() in {Path(p).resolve() for p in opened}
    stray = sorted(p for p in opened if not _allowed(p, given, out.parent.resolve(), out.name))
    assert not stray, f"files opened that the run was not given: {stray}"
    spawned = [e for e in report["events"] if e[0] != "open"]
    assert not spawned, spawned
