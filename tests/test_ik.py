"""Inverse kinematics (limbsim.ik): round trips through MuJoCo's forward kinematics."""

import math

import mujoco
import numpy as np
import pytest

import limbsim
from limbsim.ik import ArmIK, IKStatus, solve_ik_dls


@pytest.fixture(scope="module")
def model():
    return limbsim.load_model()


@pytest.fixture(scope="module")
def ik(model):
    return ArmIK(model, "hand_end")


def _site_position(model, q, site="hand_end"):
    d = mujoco.MjData(model.mj_model)
    d.qpos[:] = model.qpos(q)
    mujoco.mj_kinematics(model.mj_model, d)
    return d.site_xpos[model.site_id(site)].copy()


def _random_postures(model, n, seed):
    lo, hi = np.array(model.joint_ranges_rad).T
    return np.random.default_rng(seed).uniform(lo, hi, size=(n, 3))


VARIANTS = {"anatomical": {}, "neutral": {"forearm": "neutral"},
            "girdle": {"shoulder_girdle": True}, "paper": {"variant": "paper"}}


@pytest.fixture(scope="module", params=list(VARIANTS))
def variant(request):
    """(name, model, ArmIK of hand_end) of each shipped variant."""
    kw = dict(VARIANTS[request.param])
    m = limbsim.load_model(kw.pop("variant", "anatomical"), **kw)
    return request.param, m, ArmIK(m, "hand_end")


def _wrapped(a):
    return np.mod(a + np.pi, 2 * np.pi) - np.pi


def test_forward_kinematics_equals_mujoco(variant):
    _, model, ik = variant
    m = model.mj_model
    d = mujoco.MjData(m)
    ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in model.joint_names]
    qs = _random_postures(model, 50, 1)
    np.testing.assert_allclose(ik.forward(qs), [_site_position(model, q) for q in qs], atol=1e-12)
    points = ik.joint_points(qs)
    for q, pts in zip(qs, points):
        d.qpos[:] = model.qpos(q)
        mujoco.mj_kinematics(m, d)
        expected = [d.xanchor[j][[0, 2]] for j in ids] + [d.site_xpos[model.site_id("hand_end")][[0, 2]]]
        np.testing.assert_allclose(pts, expected, atol=1e-12)


def test_elbow_axis_is_read_from_the_model(variant):
    name, model, ik = variant
    if name == "paper":
        np.testing.assert_allclose(ik.elbow_axis, [0.0, -1.0, 0.0], atol=1e-12)
        assert ik.planar
    else:  # MoBL-ARMS elbow_flexion, 3.5 deg off mediolateral
        axis = np.array([0.0494, -0.998108, 0.0366])
        np.testing.assert_allclose(ik.elbow_axis, axis / np.linalg.norm(axis), atol=1e-6)
        assert math.degrees(math.acos(-ik.elbow_axis[1])) == pytest.approx(3.5, abs=0.1)
        assert not ik.planar
    for w in (-0.5, 0.0, 0.7):  # plane_y_at: the site's y with the shoulder and elbow at 0
        assert ik.plane_y_at(w) == pytest.approx(_site_position(model, [0.0, 0.0, w])[1],
                                                 abs=1e-12)
    assert ik.plane_y_m == pytest.approx(_site_position(model, [0.0, 0.0, 0.0])[1], abs=1e-12)
    q = np.array([[0.3, 0.2, 0.4], [0.3, 2.0, 0.4], [1.5, 2.0, 0.4]])
    ys = ik.forward(q)[:, 1]
    if ik.planar:  # the paper's arm: one plane per wrist angle
        np.testing.assert_allclose(ys, ik.plane_y_at(0.4), atol=1e-12)
    else:  # the oblique elbow moves the hand off that plane as it bends (cm)
        assert abs(ys[1] - ys[0]) > 5e-3


def _grid_targets(ik, wrist, n=15):
    """(x, z) targets filling a square around the shoulder a little wider than the reach."""
    far = ik.reach_m(wrist)[1]
    g = np.linspace(-1.05 * far, 1.05 * far, n)
    xx, zz = np.meshgrid(g, g)
    return np.column_stack([xx.ravel(), zz.ravel()]) + ik.shoulder_m[[0, 2]]


def test_round_trip_over_a_grid_of_targets_and_wrist_angles(variant):
    """forward(solve(target)) == target (1e-9 m) for every branch found, over a grid of (x, z)
    targets and wrist angles; solve() of the 3-D target (the y the branch puts the site at)
    reaches it; a cell inside the annulus (off its edges) always has both branches."""
    name, model, ik = variant
    for wrist in np.linspace(*model.joint_ranges_rad[2], 5):
        t = _grid_targets(ik, wrist)
        q, in_range, miss = ik.solve_planar(t, wrist)
        assert q.shape == (len(t), 2, 3) and in_range.shape == (len(t), 2)
        found = np.isfinite(q).all(axis=-1)
        for k in range(2):
            p = ik.forward(q[found[:, k], k])
            np.testing.assert_allclose(p[:, [0, 2]], t[found[:, k]], atol=1e-9)
            np.testing.assert_allclose(q[found[:, k], k, 2], wrist, atol=0)
        near, far = ik.reach_m(wrist)
        r = np.linalg.norm(t - ik.shoulder_m[[0, 2]], axis=1)
        inside = (r > near + 0.02) & (r < far - 0.02)
        if name != "girdle":  # the annulus is exact for a fixed shoulder centre
            assert found[inside].all()
            np.testing.assert_allclose(miss[~(found.any(axis=1))],
                                       np.maximum(r - far, near - r)[~found.any(axis=1)],
                                       atol=1e-12)
        assert found[inside].any(axis=1).mean() > 0.99
        assert np.all(miss[found.any(axis=1)] == 0.0) and np.all(miss[~found.any(axis=1)] > 0)
        assert np.all(in_range <= found)
        for i in np.flatnonzero(found.all(axis=1))[::7]:  # the 3-D solve of each branch
            for k, branch in enumerate((1, -1)):
                target = ik.forward(q[i, k])
                sol = ik.solve(target, wrist_rad=wrist)[k]
                assert sol.branch == branch
                assert sol.status in (IKStatus.REACHED, IKStatus.OUT_OF_RANGE), sol.message
                np.testing.assert_allclose(ik.forward(sol.joint_angles_rad), target, atol=1e-9)
                if sol.status is IKStatus.REACHED:
                    np.testing.assert_allclose(_site_position(model, sol.joint_angles_rad),
                                               target, atol=1e-9)
                assert (sol.status is IKStatus.REACHED) == bool(in_range[i, k])


def test_every_posture_is_one_of_the_branches(variant):
    """The posture a target came from is found (the closed form misses none). With the shoulder
    girdle the shoulder centre moves; within a few mm of full reach its two branches are not
    one on each side of the farthest reach, so there the elbow is kept bent (>= 0.35 rad)."""
    name, model, ik = variant
    qs = _random_postures(model, 150, 2)
    if name == "girdle":
        qs = qs[qs[:, 1] >= 0.35]
    for site in ("hand_end", "hand_com", "wrist_centre"):
        sik = ArmIK(model, site)
        t = np.array([_site_position(model, q, site) for q in qs])
        q, in_range, _ = sik.solve_planar(t[:, [0, 2]], qs[:, 2])
        hit = (np.abs(_wrapped(q - qs[:, None, :])) < 1e-8).all(axis=-1)
        assert hit.any(axis=1).all(), qs[~hit.any(axis=1)]
        assert in_range[hit].all()  # the posture it came from is within the ranges
        for q0, target in list(zip(qs, t))[::10]:
            sols = sik.solve(target, wrist_rad=q0[2])
            same = [s for s in sols if np.allclose(_wrapped(s.joint_angles_rad - q0), 0, atol=1e-8)]
            assert same and same[0].status is IKStatus.REACHED, [s.message for s in sols]
            np.testing.assert_allclose(same[0].reached_m, target, atol=1e-9)


def _old_planar_closed_form(ik, t, wrist):
    """The law-of-cosines closed form of an arm whose hinges all turn about -Y (the code this
    module had before the oblique elbow), from the model's geometry at posture 0."""
    a = ik.segments_m[0]
    c = ik._site_from_elbow(np.asarray(wrist))[[0, 2]]
    l1, l2 = np.hypot(*a), np.hypot(*c)
    rel = t - ik.shoulder_m[[0, 2]]
    r = np.hypot(rel[:, 0], rel[:, 1])
    cos2 = (r ** 2 - l1 ** 2 - l2 ** 2) / (2 * l1 * l2)
    phi = np.arctan2(rel[:, 1], rel[:, 0])
    out = []
    for sign in (1.0, -1.0):
        th2 = sign * np.arccos(cos2)
        th1 = phi - np.arctan2(l2 * np.sin(th2), l1 + l2 * np.cos(th2))
        out.append(np.stack([th1 - math.atan2(a[1], a[0]),
                             th2 - math.atan2(c[1], c[0]) + math.atan2(a[1], a[0])], axis=-1))
    return np.stack(out, axis=1), cos2


def test_paper_variant_equals_the_old_planar_closed_form():
    model = limbsim.load_model("paper")
    ik = ArmIK(model)
    for wrist in (-1.0, 0.0, 0.6, 1.3):
        t = _grid_targets(ik, wrist, 25)
        q, _, _ = ik.solve_planar(t, wrist)
        with np.errstate(invalid="ignore"):
            old, cos2 = _old_planar_closed_form(ik, t, wrist)
        well = np.abs(cos2) < 0.999  # acos is exact to ~1e-14 rad here
        assert well.sum() > 200
        np.testing.assert_allclose(_wrapped(q[well][..., :2] - old[well]), 0.0, atol=1e-12)
        # the annulus: |l1 - l2| .. l1 + l2
        l1 = np.hypot(*ik.segments_m[0])
        l2 = np.hypot(*ik._site_from_elbow(np.asarray(wrist))[[0, 2]])
        np.testing.assert_allclose(ik.reach_m(wrist), (abs(l1 - l2), l1 + l2), atol=1e-12)


def test_both_branches_for_a_bent_elbow(variant):
    """Two distinct postures reach the (x, z) of a target; with the oblique elbow they put the
    hand at different y, so the mirror branch misses a 3-D target by that y (posture kept)."""
    name, model, ik = variant
    target = ik.forward(np.array([1.0, 0.6, 0.0]))
    q, _, _ = ik.solve_planar(target[None, [0, 2]], 0.0)
    np.testing.assert_allclose(ik.forward(q[0])[:, [0, 2]], [target[[0, 2]]] * 2, atol=1e-9)
    assert q[0, 0, 1] > 0 and not np.allclose(q[0, 0], q[0, 1])
    plus, minus = ik.solve(target, wrist_rad=0.0)
    assert plus.status is IKStatus.REACHED
    np.testing.assert_allclose(plus.joint_angles_rad, [1.0, 0.6, 0.0], atol=1e-9)
    dy = ik.forward(q[0, 1])[1] - target[1]
    if name == "paper":
        assert abs(dy) < 1e-12
        # the mirror solution has a negative elbow angle here: outside the elbow's 0..150 deg
        assert minus.status is IKStatus.OUT_OF_RANGE and "elbow" in minus.message
    else:
        assert abs(dy) > 1e-3
        assert minus.status is IKStatus.UNREACHABLE and "off the target's y" in minus.message
        np.testing.assert_allclose(minus.joint_angles_rad, q[0, 1], atol=0)
        assert 0 <= minus.miss_m <= abs(dy)


def _brute_force_miss(ik, target, wrist):
    """Distance from ``target`` to the nearest point the site reaches at this wrist angle, by
    a dense search over the elbow (and, with the girdle, the shoulder) angle, then a local
    refinement with SciPy."""
    import scipy.optimize

    def dist(z):
        z = np.atleast_2d(z)
        q = np.column_stack([z[:, 0], z[:, 1], np.full(len(z), wrist)])
        return np.linalg.norm(ik.forward(q) - target, axis=-1)

    if ik._fixed_shoulder:  # a surface of revolution about the shoulder's Y axis: 1-D in e
        e = np.linspace(-np.pi, np.pi, 200001)
        p = ik.forward(np.column_stack([np.zeros_like(e), e, np.full_like(e, wrist)]))
        rho = np.hypot(*(p - ik.shoulder_m)[:, [0, 2]].T)
        r_t = np.hypot(*(target - ik.shoulder_m)[[0, 2]])
        d = np.hypot(rho - r_t, p[:, 1] - target[1])
        i = int(np.argmin(d))

        def radial(x):
            p = ik.forward(np.array([0.0, x, wrist]))
            return math.hypot(math.hypot(*(p - ik.shoulder_m)[[0, 2]]) - r_t, p[1] - target[1])

        fit = scipy.optimize.minimize_scalar(radial, bounds=(e[max(i - 2, 0)], e[min(i + 2, len(e) - 1)]),
                                             method="bounded", options={"xatol": 1e-12})
        return min(float(fit.fun), float(d[i]))
    g = np.linspace(-np.pi, np.pi, 601)
    grid = np.stack(np.meshgrid(g, g, indexing="ij"), axis=-1).reshape(-1, 2)
    d = dist(grid)
    best = grid[int(np.argmin(d))]
    fit = scipy.optimize.minimize(lambda z: float(dist(z)[0]), best, method="Nelder-Mead",
                                  options={"xatol": 1e-12, "fatol": 1e-14, "maxiter": 4000})
    return min(float(fit.fun), float(d.min()))


def test_unreachable_targets_give_the_miss_distance(variant):
    name, model, ik = variant
    shoulder = ik.shoulder_m
    near, far = ik.reach_m(0.0)
    y0 = ik.plane_y_m
    targets = {"beyond the reach": [shoulder[0] + far + 0.25, y0, shoulder[2]],
               "off the arm's y": [shoulder[0] + 0.3, y0 + 0.1, shoulder[2] - 0.3],
               "too close": [shoulder[0] + 0.5 * near, y0, shoulder[2]],
               "beyond and below": [shoulder[0] + 0.3, y0 - 0.05, shoulder[2] - 0.7]}
    for label, target in targets.items():
        target = np.array(target)
        sols = ik.solve(target, wrist_rad=0.0)
        expected = _brute_force_miss(ik, target, 0.0)
        assert expected > 0.01, label
        for s in sols:
            assert s.status is IKStatus.UNREACHABLE, (label, s.message)
            assert s.miss_m > 0
            assert s.miss_m == pytest.approx(expected, abs=1e-6), label
            assert f"{s.miss_m:.4g} m away" in s.message
    planar = ik.solve_planar(np.array([[shoulder[0] + far + 0.25, shoulder[2]]]), 0.0)
    assert np.isnan(planar[0]).all() and not planar[1].any()
    if name != "girdle":
        assert planar[2][0] == pytest.approx(0.25, abs=1e-12)


def test_wrist_from_the_hand_orientation(variant):
    """hand_angle_rad: the hand's segment angle (shoulder + elbow + wrist) fixes the wrist; the
    round trip holds on the oblique wrist and elbow of the anatomical model."""
    name, model, ik = variant
    qs = _random_postures(model, 40, 3)
    if name == "girdle":
        qs = qs[qs[:, 1] >= 0.35]
    for q in qs:
        target = _site_position(model, q)
        hand_angle = float(np.sum(q))  # the paper's segment angle of the hand
        sols = ik.solve(target, hand_angle_rad=hand_angle)
        assert any(np.allclose(_wrapped(s.joint_angles_rad - q), 0, atol=1e-8) for s in sols)
        reached = [s for s in sols if s.status is IKStatus.REACHED]
        assert reached
        for s in reached:
            np.testing.assert_allclose(_site_position(model, s.joint_angles_rad), target,
                                       atol=1e-9)
            assert math.isclose(math.remainder(np.sum(s.joint_angles_rad) - hand_angle,
                                               2 * math.pi), 0.0, abs_tol=1e-9)


def test_bad_input(model, ik):
    with pytest.raises(ValueError, match="Unknown site"):
        ArmIK(model, "no_such_site")
    with pytest.raises(ValueError, match="hand or the forearm"):
        ArmIK(model, "arm_com")
    with pytest.raises(ValueError, match="three finite numbers"):
        ik.solve([np.nan, 0, 0])
    with pytest.raises(ValueError, match="not both"):
        ik.solve([0, 0, 0], wrist_rad=0.0, hand_angle_rad=0.0)
    with pytest.raises(TypeError, match="solve_ik_dls"):
        ArmIK(object())


def test_dls_round_trip_paper_arm(model):
    for q in _random_postures(model, 25, 4):
        target = _site_position(model, q)
        s = solve_ik_dls(model, "hand_end", target)
        assert s.status is IKStatus.REACHED, s.message
        assert s.miss_m <= 1e-6
        np.testing.assert_allclose(_site_position(model, s.joint_angles_rad), target, atol=1e-6)


def test_dls_unreachable_and_fixed_coordinates(model, ik):
    shoulder = ik.shoulder_m
    import scipy.optimize

    target = np.array([shoulder[0] + 1.0, ik.plane_y_m, shoulder[2]])
    # the nearest point of the whole workspace (any wrist angle): the closed form's distance
    # to the nearest point at each wrist angle, minimised over the wrist
    fit = scipy.optimize.minimize_scalar(lambda w: ik.solve(target, wrist_rad=w)[0].miss_m,
                                         bounds=tuple(model.joint_ranges_rad[2]),
                                         method="bounded", options={"xatol": 1e-6})
    s = solve_ik_dls(model, "hand_end", target)
    assert s.status is IKStatus.UNREACHABLE
    assert fit.fun - 1e-7 <= s.miss_m <= fit.fun + 1e-3  # DLS slows at full extension
    assert "misses the target" in s.message
    # only the elbow free: the wrist and the shoulder stay where they were fixed
    q = np.array([0.4, 1.1, 0.3])
    s = solve_ik_dls(model, "hand_end", _site_position(model, q), coordinates=["elbow"],
                     fixed={"shoulder": 0.4, "wrist": 0.3}, initial=[0.2])
    assert s.status is IKStatus.REACHED and s.joint_angles_rad == pytest.approx([1.1], abs=1e-5)
    with pytest.raises(ValueError, match="Unknown coordinate"):
        solve_ik_dls(model, "hand_end", target, coordinates=["knee"])
    with pytest.raises(ValueError, match="Unknown site"):
        solve_ik_dls(model, "nowhere", target)


@pytest.mark.parametrize("name, site, free", [
    ("myoelbow", "wrist", ["r_elbow_flex"]),
    ("myoarm", None, ["elv_angle_r", "shoulder_elv_r", "shoulder_rot_r", "elbow_flexion_r"]),
])
def test_dls_round_trip_any_model(name, site, free):
    extra = [] if site else [limbsim.SiteSpec("third_mc", "thirdmc_r", (0.0, 0.0, 0.0))]
    try:
        model = limbsim.load_model(name, sites=extra)
    except limbsim.MissingExtraError:
        pytest.skip("the myo extra brings MyoSuite's models")
    m = model.mj_model
    site = site or "third_mc"
    rng = np.random.default_rng(5)
    d = mujoco.MjData(m)
    for _ in range(4):
        posture = {}
        for c in free:
            lo, hi = model.coordinate(c).range
            posture[c] = float(rng.uniform(lo + 0.1 * (hi - lo), hi - 0.1 * (hi - lo)))
        d.qpos[:] = model.qpos(posture)
        mujoco.mj_kinematics(m, d)
        target = d.site_xpos[model.site_id(site)].copy()
        s = solve_ik_dls(model, site, target, coordinates=free)
        assert s.status is IKStatus.REACHED, s.message
        d.qpos[:] = model.qpos(dict(zip(s.coordinate_names, s.joint_angles_rad)))
        mujoco.mj_kinematics(m, d)
        np.testing.assert_allclose(d.site_xpos[model.site_id(site)], target, atol=1e-6)
    far = target + np.array([3.0, 0.0, 0.0])
    s = solve_ik_dls(model, site, far, coordinates=free)
    assert s.status is IKStatus.UNREACHABLE and s.miss_m > 2.0
    with pytest.raises(ValueError, match="Unknown site"):
        solve_ik_dls(model, "no_such_site", far, coordinates=free)


def _site_frame(model, q, site="hand_end"):
    d = mujoco.MjData(model.mj_model)
    d.qpos[:] = model.qpos(q)
    mujoco.mj_kinematics(model.mj_model, d)
    sid = model.site_id(site)
    return d.site_xpos[sid].copy(), d.site_xmat[sid].reshape(3, 3).copy()


def test_dls_with_orientation_paper_arm(model):
    for q in _random_postures(model, 10, 6):
        target, frame = _site_frame(model, q)
        s = solve_ik_dls(model, "hand_end", target, target_orientation=frame)
        assert s.status is IKStatus.REACHED, s.message
        p, r = _site_frame(model, s.joint_angles_rad)
        np.testing.assert_allclose(p, target, atol=1e-6)
        np.testing.assert_allclose(r, frame, atol=1e-5)
        assert s.miss_rad <= 1e-5
        # the hand's orientation fixes the hand's segment angle: as the closed form says
        assert math.isclose(math.remainder(np.sum(s.joint_angles_rad) - np.sum(q), 2 * math.pi),
                            0.0, abs_tol=1e-5)
    # a frame turned about X (the hinges turn about Y only) cannot be reached: the angle is
    # missed by the turn, and the quaternion form is accepted too
    # (the paper variant: the anatomical elbow's axis is 3.5 deg off Y and reaches a little of
    # such a turn)
    model = limbsim.load_model("paper")
    target, frame = _site_frame(model, [0.5, 1.0, 0.2])
    turn = np.array([[1, 0, 0], [0, math.cos(0.3), -math.sin(0.3)],
                     [0, math.sin(0.3), math.cos(0.3)]])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (turn @ frame).ravel())
    s = solve_ik_dls(model, "hand_end", target, target_orientation=quat)
    assert s.status is IKStatus.UNREACHABLE
    assert s.miss_rad == pytest.approx(0.3, abs=1e-3) and "rad of the orientation" in s.message
    with pytest.raises(ValueError, match="rotation matrix"):
        solve_ik_dls(model, "hand_end", target, target_orientation=np.ones((3, 3)))


def test_dls_with_orientation_myoarm():
    try:
        model = limbsim.load_model(
            "myoarm", sites=[limbsim.SiteSpec("third_mc", "thirdmc_r", (0.0, 0.0, 0.0))])
    except limbsim.MissingExtraError:
        pytest.skip("the myo extra brings MyoSuite's models")
    free = ["elv_angle_r", "shoulder_elv_r", "shoulder_rot_r", "elbow_flexion_r", "pro_sup_r",
            "deviation_r", "flexion_r"]
    m = model.mj_model
    d = mujoco.MjData(m)
    rng = np.random.default_rng(7)
    sid = model.site_id("third_mc")
    for _ in range(3):
        posture = {}
        for c in free:
            lo, hi = model.coordinate(c).range
            posture[c] = float(rng.uniform(lo + 0.2 * (hi - lo), hi - 0.2 * (hi - lo)))
        d.qpos[:] = model.qpos(posture)
        mujoco.mj_kinematics(m, d)
        target, frame = d.site_xpos[sid].copy(), d.site_xmat[sid].reshape(3, 3).copy()
        s = solve_ik_dls(model, "third_mc", target, coordinates=free, target_orientation=frame)
        assert s.status is IKStatus.REACHED, s.message
        d.qpos[:] = model.qpos(dict(zip(s.coordinate_names, s.joint_angles_rad)))
        mujoco.mj_kinematics(m, d)
        np.testing.assert_allclose(d.site_xpos[sid], target, atol=1e-6)
        np.testing.assert_allclose(d.site_xmat[sid].reshape(3, 3), frame, atol=1e-4)


def test_full_extension_is_on_the_edge_of_the_elbow_range(model, ik):
    """A target at full reach (elbow straight): the elbow's 0 is inside its range, not wrapped
    to 2 pi by round-off."""
    q = np.array([0.7, 0.0, 0.0])
    plus, minus = ik.solve(ik.forward(q), wrist_rad=0.0)
    assert IKStatus.REACHED in (plus.status, minus.status)
    for s in (plus, minus):
        if s.status is IKStatus.REACHED:
            np.testing.assert_allclose(s.joint_angles_rad, q, atol=1e-6)


def _model_with(tmp_path, old, new):
    """The default model's MJCF with one attribute edited (limbsim.load_model(path=...))."""
    from pathlib import Path

    src = (Path(limbsim.__file__).resolve().parents[1] / "mjcf" / "upper_limb.xml").read_text()
    assert old in src
    path = tmp_path / "edited.xml"
    path.write_text(src.replace(old, new))
    return limbsim.load_model(path=path)


ELBOW = 'joint name="elbow" axis="0.0494 -0.998108 0.0366"'


@pytest.mark.parametrize("tilt_deg", [20.0, 45.0, 70.0])
def test_any_elbow_axis_tilted_from_the_shoulders(tmp_path, tilt_deg):
    """The elbow about an axis tilted far from the shoulder's (in the x-y plane): every posture
    is found again and the round trip holds."""
    a = math.radians(tilt_deg)
    model = _model_with(tmp_path, ELBOW,
                        f'joint name="elbow" axis="{math.sin(a):.9f} {-math.cos(a):.9f} 0"')
    ik = ArmIK(model)
    np.testing.assert_allclose(ik.elbow_axis, [math.sin(a), -math.cos(a), 0.0], atol=1e-8)
    qs = _random_postures(model, 200, 8)
    t = np.array([_site_position(model, q) for q in qs])
    q, _, _ = ik.solve_planar(t[:, [0, 2]], qs[:, 2])
    assert (np.abs(_wrapped(q - qs[:, None, :])) < 1e-8).all(axis=-1).any(axis=1).all()
    found = np.isfinite(q).all(axis=-1)
    np.testing.assert_allclose(ik.forward(q[found])[:, [0, 2]],
                               np.broadcast_to(t[:, None, [0, 2]], q.shape[:2] + (2,))[found],
                               atol=1e-9)


def test_axes_the_closed_form_cannot_take_are_refused(tmp_path):
    model = _model_with(tmp_path, ELBOW, 'joint name="elbow" axis="1 0 0"')
    with pytest.raises(ValueError, match="more than one maximum over the elbow angle"):
        ArmIK(model)
    model = _model_with(tmp_path, '<joint name="shoulder" range',
                        '<joint name="shoulder" axis="1 0 0" range')
    with pytest.raises(ValueError, match="needs the shoulder about -Y"):
        ArmIK(model)
