"""Tendon slack lengths and length ranges of a written MJCF, from a first compile of it: the
slack lengths that keep the reference model's fibre lengths, the tendon lengths' range over
the joint ranges (:func:`limbsim.models.paper_arm.mjcf_writer.build_mjcf`'s second pass).
"""

from __future__ import annotations


import numpy as np

from limbsim.model.joint_equality import POLYCOEF_COUNT
from limbsim.models.paper_arm.mjcf_geometry import _Geometry, JOINT_RANGES, JOINTS
from limbsim.models.paper_arm.reference import reference_points

__all__: list[str] = []


def _fit_tendon_slack(xml: str, geo: _Geometry) -> dict[str, float]:
    """Tendon slack lengths that carry the reference model's fibre lengths over to this routing.

    A string routed differently from the source (straight pieces instead of wrapping, one
    special point instead of several via points) is shorter or longer than the source's by a
    nearly constant amount. To keep the source's fibre lengths (and so its operating range on
    the force-length curve), the tendon slack length is shifted by the mean difference between
    this model's muscle-tendon length and the source's over the usable points of the elbow and
    wrist sweeps (:mod:`limbsim.models.paper_arm.reference`; the points whose reported moment arm is not
    the slope of the length are kept here: the lengths are what is used; the shoulder sweep is
    left out because the source's shoulder girdle moves there and this model's frame does not):
    ``l_slack = l_slack_source + mean(L_model - L_source)``. The reference curves are the
    supinated forearm's; the neutral-forearm file takes the one neutral reference length, at
    the reference posture (all joints at 0).
    """
    import mujoco

    m, _d, tendon_lengths = _tendon_length_function(xml)
    table = {mus["name"]: float(mus["tendon_slack_length_m"]) for mus in geo.muscles}
    if geo.pose == "neutral":
        # the reference curves are the supinated forearm's; in the neutral pose the one
        # reference length is the reference posture's (all joints at 0)
        at_zero = tendon_lengths((0.0, 0.0, 0.0))
        return {mus["name"]: table[mus["name"]] + float(
            at_zero[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, mus["name"])])
            - float(mus["mtu_length_neutral_m"]) for mus in geo.muscles}
    diffs: dict[str, list[float]] = {}
    for p in reference_points(consistent_only=False):
        if p.joint == "shoulder":
            continue
        tid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_TENDON, p.muscle)
        diffs.setdefault(p.muscle, []).append(
            float(tendon_lengths(p.joint_angles_rad)[tid]) - p.mtu_length_m)
    return {n: table[n] + float(np.mean(diffs[n])) for n in table}


def _tendon_length_function(xml: str):
    """Compile ``xml``; return (model, data, f) with f(joint angles) -> tendon lengths (m).

    The helper joints follow their joints as the file's joint equalities say (this module
    cannot use
    :mod:`limbsim.models.paper_arm.model`, which loads the files it writes).
    """
    import mujoco

    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    adr = {j: m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] for j in JOINTS}
    helper = []  # (qpos address of the follower, of its joint, polynomial coefficients c0..c4)
    for e in range(m.neq):
        if m.eq_type[e] == mujoco.mjtEq.mjEQ_JOINT:
            helper.append((m.jnt_qposadr[m.eq_obj1id[e]], m.jnt_qposadr[m.eq_obj2id[e]],
                           m.eq_data[e, :POLYCOEF_COUNT].copy()))

    def tendon_lengths(q) -> np.ndarray:
        for j, v in zip(JOINTS, q):
            d.qpos[adr[j]] = v
        for follower, driver, coef in helper:
            d.qpos[follower] = np.polynomial.polynomial.polyval(d.qpos[driver], coef)
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        mujoco.mj_tendon(m, d)
        return d.ten_length

    return m, d, tendon_lengths


def _sweep_lengthranges(xml: str) -> dict[str, tuple[float, float]]:
    """Min and max of every tendon length over a grid spanning the joint ranges."""
    import mujoco

    m, d, tendon_lengths = _tendon_length_function(xml)
    grids = [np.linspace(*JOINT_RANGES[j], 13) for j in JOINTS]
    lo = np.full(m.ntendon, np.inf)
    hi = np.full(m.ntendon, -np.inf)
    for a in grids[0]:
        for b in grids[1]:
            for c in grids[2]:
                lengths = tendon_lengths((a, b, c))
                lo = np.minimum(lo, lengths)
                hi = np.maximum(hi, lengths)
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_TENDON, i) for i in range(m.ntendon)]
    return {n: (float(lo[i]), float(hi[i])) for i, n in enumerate(names)}
