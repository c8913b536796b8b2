"""Locomotion metrics against hand-worked answers: a synthetic gait with known stride and duty
factor (the corpus's own stepping code, pets_usd.synth.gait), a frozen pose, and a glide."""

from __future__ import annotations

import numpy as np
import pytest

from pets_usd.core.geometry.rotations import yaw_matrix
from pets_usd.core.kinematics.legs import solve_legs
from pets_usd.core.species.quad import quad_skeleton
from pets_usd.model import locomotion as L
from pets_usd.synth.behaviours import CatRig
from pets_usd.synth.gait import TROT, WALK, smootherstep, step_feet

SK = quad_skeleton()
RIG = CatRig(SK)


def straight_gait(gait, speed: float, fps: float, seconds: float = 6.0):
    """A constant-speed straight walk/trot stepped by synth.gait; returns root, so3, truth.

    Hand-worked truth: step_feet advances the gait phase at a constant rate after frame 0
    (travel + 0.3 x mean travel per frame), so phase[i] = i / (n - 1) x phase_end with
    phase_end = lead + (k - 1) + max(offsets) + swing; one stride cycle is one unit of phase,
    so the stance-to-stance period is (n - 1) / phase_end frames and the stride is speed x period.
    """
    n = int(round(seconds * fps)) + 1
    xz = np.stack([np.zeros(n), np.arange(n) * speed / fps], -1)
    yaw = np.zeros(n)
    start = np.stack([RIG.home[:, 0], np.zeros(4), RIG.home[:, 1]], -1)
    feet, contact, _ = step_feet(xz, yaw, 0.0, RIG.home, start, gait)
    root = np.repeat(np.eye(4)[None], n, 0)
    root[:, 0, 3], root[:, 2, 3], root[:, 1, 3] = xz[:, 0], xz[:, 1], -gait.crouch
    so3 = solve_legs(SK, RIG.legs, root, np.zeros((n, SK.num_joints, 3)), feet, np.repeat(yaw_matrix(yaw)[:, None], 4, 1))
    k_steps = int(np.ceil(speed * seconds * gait.duty / (2 * gait.excursion * 0.85)))
    phase_end = 0.05 + (k_steps - 1) + max(gait.offsets) + (1 - gait.duty)
    period_frames = (n - 1) / phase_end
    return root, so3, {"stride": speed * period_frames / fps, "period_frames": period_frames, "duty": float(contact.mean()),
                       "planted": float(contact.any(1).mean())}


def test_leg_height_is_the_mean_shoulder_and_hip_height_above_the_paws():
    rest = SK.rest_positions
    ix = SK.names.index
    by_hand = np.mean([rest[ix("L_shoulder"), 1] - rest[ix("L_hand"), 1], rest[ix("R_shoulder"), 1] - rest[ix("R_hand"), 1],
                       rest[ix("L_hip"), 1] - rest[ix("L_foot"), 1], rest[ix("R_hip"), 1] - rest[ix("R_foot"), 1]])
    assert L.leg_height(SK) == pytest.approx(by_hand, abs=1e-12)


@pytest.mark.parametrize("gait, speed, fps", [(WALK, 0.7, 30.0), (TROT, 1.4, 30.0), (WALK, 0.7, 120.0)])
def test_synthetic_gait_stride_duty_and_law(gait, speed, fps):
    root, so3, truth = straight_gait(gait, speed, fps)
    rep = L.analyse_motion(root, so3, fps, SK)
    h = L.leg_height(SK)
    assert rep.moving_fraction == 1.0  # Fr = v^2 / (g h) >= 0.23 on every frame
    assert len(rep.runs) == 1 and not rep.runs[0].glide
    run = rep.runs[0]
    # stride: touch-downs fall on whole frames; the mean over a paw's k strides is off by at
    # most one frame of travel spread over them
    per_paw = run.strides / 4
    assert run.stride_rel * h == pytest.approx(truth["stride"], abs=speed / fps / per_paw)
    fr = speed**2 / (9.81 * h)
    law = truth["stride"] / h / (2.3 * fr**0.3)
    assert run.law_ratio == pytest.approx(law, rel=2 * (speed / fps / per_paw) / truth["stride"])
    # duty: a swing paw travels one stride in (1 - d) of a period along the gait's ease curve,
    # so its speed is v / (1 - d) x ease'(s); where ease'(s) < 0.5 (1 - d) (both ends of the
    # swing) it is under half the body speed and reads as stance. Plus one frame per cycle of
    # quantisation.
    d = gait.duty
    s = np.linspace(0.0, 1.0, 100001)
    slow = float((np.gradient(smootherstep(s), s) < L.STANCE_SPEED_RATIO * (1 - d)).mean())
    expected = truth["duty"] + slow * (1 - truth["duty"])
    tol = 1 / truth["period_frames"]
    assert run.duty == pytest.approx(expected, abs=tol)
    # a paw down: the trot (duty 0.45, diagonal pairs half a cycle apart) has two 5 % aerial
    # phases per cycle, the walk none; the slow ends of the swings around an aerial phase read
    # as stance (above), so the share lies between the truth (less a frame per cycle) and 1
    assert truth["planted"] - tol <= rep.planted_while_moving <= 1.0


def test_frozen_pose_does_not_move():
    root = np.repeat(np.eye(4)[None], 91, 0)
    rep = L.analyse_motion(root, np.zeros((91, SK.num_joints, 3)), 30.0, SK)
    assert rep.moving_fraction == 0.0 and rep.runs == [] and rep.path_m_per_10s == 0.0 and rep.net_m_per_10s == 0.0
    assert np.isnan(rep.planted_while_moving)
    summary = L.summarise([rep, rep], n_boot=50)
    assert summary["moving_fraction"]["value"] == 0.0 and np.isnan(summary["glide_fraction"]["value"])


def test_glide_is_a_run_without_steps():
    fps, n = 30.0, 91
    root = np.repeat(np.eye(4)[None], n, 0)
    root[:, 2, 3] = np.arange(n) * 0.6 / fps  # 0.6 m/s straight, legs frozen
    rep = L.analyse_motion(root, np.zeros((n, SK.num_joints, 3)), fps, SK)
    assert rep.moving_fraction == 1.0 and len(rep.runs) == 1
    assert rep.runs[0].glide and rep.runs[0].strides == 0 and not rep.runs[0].within_law
    assert rep.planted_while_moving == 0.0
    assert rep.path_m_per_10s == pytest.approx(6.0) and rep.net_m_per_10s == pytest.approx(6.0)
    s = L.summarise([rep], n_boot=50)
    assert s["glide_fraction"]["value"] == 1.0 and s["stride_law_share"]["value"] == 0.0


def test_slow_walk_threshold_is_froude_002():
    h = L.leg_height(SK)
    v_walk = np.sqrt(0.02 * 9.81 * h)
    for factor, expected in ((0.95, False), (1.05, True)):
        root = np.repeat(np.eye(4)[None], 31, 0)
        root[:, 0, 3] = np.arange(31) * factor * v_walk / 30.0
        assert L.moving_mask(root, 30.0, h).all() == expected


def test_sole_heights_gate_stance():
    root, so3, _ = straight_gait(WALK, 0.7, 30.0)
    paws = L.paw_positions(root, so3, SK)
    speed = L.body_speed(root, 30.0)
    on = L.stance_mask(paws, speed, 30.0, np.zeros(paws.shape[:2]))
    floating = L.stance_mask(paws, speed, 30.0, np.full(paws.shape[:2], 0.06))  # 6 cm > the 5 cm contact height
    assert on.any() and not floating.any()
    assert (on == L.stance_mask(paws, speed, 30.0)).all()


def test_path_and_net_displacement_per_10s():
    fps = 10.0
    t = np.arange(201) / fps  # 20 s: 10 s out along x at 0.2 m/s, 10 s back
    x = np.where(t <= 10, 0.2 * t, 0.2 * (20 - t))
    root = np.repeat(np.eye(4)[None], len(t), 0)
    root[:, 0, 3] = x
    path, net = L.path_stats(root, fps)
    assert path == pytest.approx(2.0) and net == pytest.approx(2.0)  # each 10 s window nets 2 m
    w = L.window_paths(root, 100)
    assert np.allclose(w, [[2.0, 2.0], [2.0, 2.0]])


def test_seam_jumps_find_the_clip_boundary():
    fps, period = 30.0, 64
    root = np.repeat(np.eye(4)[None], 3 * period + 1, 0)
    v = np.where(np.arange(3 * period) < period, 0.5, 0.1)  # speed drops at the first seam only
    root[1:, 2, 3] = np.cumsum(v) / fps
    seam, inside = L.seam_jumps(root, fps, period)
    assert len(seam) == 2 and seam[0] == pytest.approx(0.4) and seam[1] == pytest.approx(0.0) and np.allclose(inside, 0.0)


def test_bootstrap_ci_is_seeded_and_covers_the_mean():
    x = list(np.random.default_rng(3).normal(1.0, 0.5, 40))
    a = L.bootstrap_ci(x, seed=1)
    assert a == L.bootstrap_ci(x, seed=1)
    # the mean of 40 draws has standard error 0.5 / sqrt(40) = 0.079; a 95 % interval spans about 4 of them
    assert a[0] < np.mean(x) < a[1] and 0.2 < a[1] - a[0] < 0.45


def test_sway_on_planted_paws_is_a_glide_too():
    """The body rocks 4 cm to and fro twice a second on planted paws (legs solved to keep them):
    the body moves faster than a slow walk, every paw is in stance all along, no step is taken."""
    fps, n = 30.0, 91
    t = np.arange(n) / fps
    root = np.repeat(np.eye(4)[None], n, 0)
    root[:, 0, 3], root[:, 1, 3] = 0.04 * np.sin(2 * np.pi * 2 * t), -0.03
    feet = np.repeat(np.stack([RIG.home[:, 0], np.zeros(4), RIG.home[:, 1]], -1)[None], n, 0)
    so3 = solve_legs(SK, RIG.legs, root, np.zeros((n, SK.num_joints, 3)), feet, np.repeat(np.eye(3)[None, None], n, 0).repeat(4, 1))
    rep = L.analyse_motion(root, so3, fps, SK)
    assert len(rep.runs) >= 1 and all(r.glide and r.duty == 1.0 for r in rep.runs)
    assert rep.planted_while_moving == 1.0


def test_one_planted_moment_is_not_a_step():
    """A glide in which one paw stops for 4 frames once (a touch-down, a lift-off, no second
    touch-down): still no complete stride, so still a glide; its duty is that paw's 4 frames."""
    fps, n = 30.0, 61
    root = np.repeat(np.eye(4)[None], n, 0)
    root[:, 2, 3], root[:, 1, 3] = np.arange(n) * 0.6 / fps, -0.03
    home = np.stack([RIG.home[:, 0], np.zeros(4), RIG.home[:, 1]], -1)
    feet = home[None] + root[:, None, :3, 3] * [1, 0, 1]  # every paw carried along with the body
    feet[30:34, 0] = feet[30, 0]  # ... but the left fore stops for 4 frames
    so3 = solve_legs(SK, RIG.legs, root, np.zeros((n, SK.num_joints, 3)), feet, np.repeat(np.eye(3)[None, None], n, 0).repeat(4, 1))
    rep = L.analyse_motion(root, so3, fps, SK)
    assert len(rep.runs) == 1 and rep.runs[0].glide and rep.runs[0].strides == 0
    # 4 stopped frames give 3 or 4 stance frames (central differences see the stop's two edges)
    assert 2 / (4 * n) <= rep.runs[0].duty <= 4 / (4 * n)


def test_seam_jumps_with_a_fractional_period():
    """64 model steps at 30 fps resampled to 24 fps: seams every 51.2 frames, at 51, 102 and 154."""
    n = 160
    v = np.ones(n - 1)
    for k, seam in enumerate((51, 102, 154)):
        v[seam:] += 0.1 * (k + 1)  # the step into each seam is faster than the one before it
    root = np.repeat(np.eye(4)[None], n, 0)
    root[1:, 0, 3] = np.cumsum(v)
    seam, inside = L.seam_jumps(root, 1.0, 64 * 24 / 30)
    assert seam.tolist() == pytest.approx([0.1, 0.2, 0.3]) and np.allclose(inside, 0.0)
