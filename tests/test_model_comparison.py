"""myoArm beside the paper arm at P1-P4 (limbsim.models.paper_arm.model_comparison): needs the myo extra."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("myo_sim", reason='MyoSuite models need the myo extra: pip install -e ".[myo]" (myo-sim 0.2.3)')

from limbsim.models.paper_arm import model_comparison as mc  # noqa: E402
from limbsim.models.paper_arm import paper  # noqa: E402
from limbsim.solve.closed_loop import BALANCE_TOL_NM  # noqa: E402

DOC = Path(__file__).resolve().parents[1] / "docs" / "myoarm_positions.md"
EQUILIBRIUM_TOL_NM = 1e-9  # N·m; the polished optimum meets A F = tau to round-off (~1e-14 N·m)


@pytest.fixture(scope="module")
def comparison():
    return mc.compare()


def test_committed_document_equals_a_fresh_run(comparison):
    assert DOC.read_text(encoding="utf-8") == mc.render_markdown(comparison), (
        "docs/myoarm_positions.md is stale: regenerate it with python -m limbsim.models.paper_arm.model_comparison")


def test_every_myoarm_solution_holds_in_mujoco(comparison):
    for n in paper.TABLE_2_POSITIONS:
        for label, solution in comparison.myo[n].items():
            assert solution.sharing.success, (n, label, solution.sharing.message)
            assert solution.balance is not None
            assert solution.balance.max_abs_balance_Nm <= BALANCE_TOL_NM, (n, label, solution.balance.message)
            # MuJoCo gives back the tensions the force sharing asked for.
            np.testing.assert_allclose(solution.balance.tension_N, solution.forces_N, rtol=1e-9, atol=1e-8)
            assert np.all(solution.activations >= -1e-9) and np.all(solution.activations <= 1 + 1e-9)


def test_equilibrium_residual_is_round_off(comparison):
    for n in paper.TABLE_2_POSITIONS:
        statics = comparison.statics[n]
        for label, solution in comparison.myo[n].items():
            # over every muscle, the pinned ones included: the full A F = tau
            residual = statics.residual_Nm(solution.forces_N)
            assert np.max(np.abs(residual)) <= EQUILIBRIUM_TOL_NM, (n, label, residual)
        for label, solution in comparison.paper_solutions[n].items():
            assert solution.success, (n, label, solution.message)
            assert np.max(np.abs(solution.sharing.residual_Nm)) <= EQUILIBRIUM_TOL_NM, (n, label)


def test_postures_follow_the_paper_and_the_forearm_is_supinated(comparison):
    arm = comparison.myoarm
    assert arm.balanced == mc.BALANCED
    for n, p in paper.TABLE_2_POSITIONS.items():
        posture = comparison.postures[n]
        assert posture["shoulder_elv_r"] == pytest.approx(p.arm_rad)
        # the hand keeps the paper's absolute orientation even where the elbow is clamped
        hand = posture["shoulder_elv_r"] + posture["elbow_flexion_r"] + posture["flexion_r"]
        assert hand == pytest.approx(p.hand_rad)
        assert posture["pro_sup_r"] == mc.SUPINATED_RAD
    assert comparison.notes[2] and not any(comparison.notes[n] for n in (1, 3, 4))
    # supination is negative pro_sup_r: the pronators pull towards larger values, biceps towards smaller
    st = comparison.statics[3]
    row = st.joint_names.index("pro_sup_r")
    arms = {name: st.moment_arms_m[row, st.muscle_names.index(name)] for name in ("PT", "BIClong", "SUP")}
    assert arms["PT"] > 0 > arms["BIClong"] and arms["SUP"] < 0


def test_load_site_is_at_the_head_of_the_third_metacarpal(comparison):
    m = comparison.myoarm.mj_model
    site = comparison.myoarm.site_id(mc.HAND_SITE)
    import mujoco  # noqa: PLC0415

    data = comparison.myoarm.new_data()
    data.qpos[:] = comparison.myoarm.qpos(comparison.postures[3])
    mujoco.mj_kinematics(m, data)
    phalanx = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, mc.HAND_SITE_NEXT_BODY)
    np.testing.assert_allclose(data.site_xpos[site], data.xpos[phalanx], atol=1e-12)
    # 30 N down at the elbow's lever arm: the load torque at the elbow is 30 N times its horizontal distance
    st = comparison.statics[3]
    elbow = st.joint_names.index("elbow_flexion_r")
    joint = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "elbow_flexion_r")
    axis, anchor = data.xaxis[joint], data.xanchor[joint]
    moment = np.cross(data.site_xpos[site] - anchor, np.array([0.0, 0.0, -mc.LOAD_N]))
    # the couplings do not touch the elbow, so the load's generalised force is the moment about its axis
    assert st.load_torque_Nm[elbow] == pytest.approx(float(moment @ axis), rel=1e-9)


def test_counterparts_exist_in_both_models(comparison):
    assert set(mc.MYOARM_COUNTERPARTS) == set(comparison.paper_arm.muscle_names)
    assert set(mc.MYOARM_COUNTERPARTS.values()) <= set(comparison.myoarm.muscle_names)


def test_main_writes_the_document(tmp_path):
    out = tmp_path / "doc.md"
    assert mc.main(["--out", str(out)]) == 0
    assert out.read_text(encoding="utf-8") == DOC.read_text(encoding="utf-8")
    assert mc.main(["--out", str(tmp_path)]) == 1


def test_without_myo_sim_main_says_what_to_install(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "myo_sim", None)  # import myo_sim raises ImportError
    assert mc.main(["--out", str(tmp_path / "doc.md")]) == 1
    err = capsys.readouterr().err
    assert 'pip install -e ".[myo]"' in err and "Traceback" not in err
    assert not (tmp_path / "doc.md").exists()
