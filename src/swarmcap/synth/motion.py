"""Motions that drive synthetic captures: the :class:`Motion` record, procedural gait, resampling.

A :class:`Motion` is a sequence of 26-DOF tracker poses plus seven extra freedoms the renderer's
body has and the tracker's cuboids lack (:data:`EXTRA_DOFS`), for a subject of a given
:class:`~swarmcap.body.BodyShape`.  Sources:

- :func:`procedural_gait`: normal level walking built from published mean joint curves;
- :func:`motion_from_file`: BVH, C3D or TRC files (via :mod:`swarmcap.synth.motion_files`,
  which solves inverse kinematics for marker files), resampled to the capture's frame rate.

Procedural gait — sources and method
------------------------------------
The sagittal joint curves are the normal free-speed adult means of Perry & Burnfield,
*Gait Analysis: Normal and Pathological Function* (2nd ed., SLACK, 2010), ch. 4-7 (hip:
≈ +30° flexion at initial contact, ≈ -10° at terminal stance, ≈ +33° peak in late swing;
knee: ≈ 5° at initial contact, 15-20° loading-response flexion, ≈ 60° swing peak at ≈ 72 %
of the cycle; ankle: ≈ -5° plantar flexion in loading response, ≈ +10° dorsiflexion in
terminal stance, ≈ -15° plantar flexion just after toe-off, neutral in mid-swing), checked
against Winter's normative data (Winter, *Biomechanics and Motor Control of Human Movement*,
4th ed., Wiley 2009, App. A; *The Biomechanics and Motor Control of Human Gait*, 1991).  The
coronal and transverse curves (pelvic obliquity ±4-5°, pelvic rotation ±4°, pelvic tilt ±1.5°
at twice the stride frequency, hip ab/adduction ≈ -6…+5°, hip rotation ±4°) are Perry's
ranges with the same timing.

Each mean curve was read off the published figures as the key points in
:data:`GAIT_KEYPOINTS` (percent of the gait cycle from the side's own heel strike, degrees).
These were interpolated by a periodic cubic spline, sampled at 200 points per cycle and
reduced to their first six Fourier harmonics (``numpy.fft.rfft``); the coefficients are
:data:`GAIT_FOURIER` (degrees): ``θ(p) = a0 + Σ_k a_k cos(2πkp) + b_k sin(2πkp)`` with ``p`` the
phase in cycles.  The series reproduces every key point within 0.7° (tested).

The left side runs half a cycle behind the right.  Arms swing opposite to the legs on the
same side (shoulder flexion ≈ ±16° about +2°, elbow 25 ± 8°), the thorax counter-rotates
against the pelvis, and the head is kept facing the walking direction.

Feet: the tracker's shin cuboid stands for lower leg and foot, so contact is taken on a
small rigid foot attached at the ankle joint: heel 0.2 foot-lengths behind it as in the
renderer's foot, forefoot rocker at the metatarsal heads 0.65 in front (the renderer's rigid
toes reach 0.8 and may dip about a centimetre into the floor at push-off), sole at ankle
height below it, turned by the ankle's extra DOF.  Per frame the pelvis height is set so
that the lowest heel/toe point touches the floor (z = 0); the shin cuboid's bottom corners
may dip up to about 1.2 cm below it when the shin is inclined.  The vertical oscillation of
the pelvis (≈ 2 cm) follows from the leg kinematics.  While a foot is flat the pelvis
moves so that this foot's heel stays put, in the forefoot rocker so that its toe stays put
(which also gives the lateral sway towards the stance leg); around heel strike it moves at
the requested speed along the heading, so some slip remains there.  The hip flexion
amplitude is scaled about its mean until one cycle of this walking advances one stride, so
the mean speed is the requested one.
In mid-stance the ankle keeps the sole level, in late swing the toes above the heel (see
:func:`_gait_pose`).

Pose conventions are those of :mod:`swarmcap.body.skeleton`.  Extra DOF signs: ankle flexion
positive = dorsiflexion (toes up); wrist flexion positive = palmar flexion; spine and neck
bend positive = forward.
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarmcap.body import (
    DOF,
    N_DOF,
    PELVIS_XY,
    BodyShape,
    forward_kinematics,
    shape_from_height,
)
from swarmcap.body.skeleton import SEG
from swarmcap.errors import InputError
from swarmcap.io.text import check_regular_file, given
from swarmcap.synth.contact import _contact_points, _noslip_steps, pelvis_path
from swarmcap.synth.exercises import EXERCISES, procedural_exercise
from swarmcap.synth.motion_record import EXTRA, N_EXTRA, Motion
from swarmcap.synth.motion_record import EXTRA_DOFS as EXTRA_DOFS  # re-exported

FloatArray = NDArray[np.float64]

MOTION_FILE_TYPES = (".bvh", ".c3d", ".trc")


# ----------------------------------------------------------------------------- gait curves
GAIT_KEYPOINTS: dict[str, tuple[tuple[float, float], ...]] = {
    "hip_flexion": ((0, 30), (10, 26), (20, 17), (30, 8), (40, -2), (50, -10), (55, -8),
                    (60, 0), (65, 10), (70, 19), (75, 26), (80, 31), (87, 33), (93, 32),
                    (100, 30)),
    "knee_flexion": ((0, 5), (5, 11), (13, 18), (20, 14), (30, 7), (40, 4), (45, 6), (50, 12),
                     (55, 22), (60, 38), (65, 52), (71, 61), (76, 58), (80, 50), (85, 36),
                     (90, 20), (95, 9), (100, 5)),
    "ankle_flexion": ((0, 0), (7, -5), (15, 0), (25, 5), (35, 8), (45, 10), (50, 7), (55, -2),
                      (62, -15), (67, -11), (75, -2), (82, 2), (90, 2), (100, 0)),
    "hip_abduction": ((0, -1), (12, -6), (20, -6), (35, -3), (50, 0), (60, 4), (67, 5),
                      (75, 3), (85, 0), (100, -1)),
    "hip_rotation": ((0, 2), (15, 4), (40, 0), (55, -4), (70, -2), (85, 2), (100, 2)),
    "pelvis_obliquity": ((0, 0), (10, -3.5), (17, -4.5), (30, -2), (40, -0.5), (50, 0),
                         (60, 3.5), (67, 4.5), (80, 2), (90, 0.5), (100, 0)),
    "pelvis_rotation": ((0, 4), (12.5, 2.8), (25, 0), (37.5, -2.8), (50, -4), (62.5, -2.8),
                        (75, 0), (87.5, 2.8), (100, 4)),
    "pelvis_tilt": ((0, 0), (12, -1.5), (25, 0), (37, 1.5), (50, 0), (62, -1.5), (75, 0),
                    (87, 1.5), (100, 0)),
}
"""Published mean curves read as key points: (percent of the cycle from the right heel strike
for pelvis curves, from the side's own heel strike for leg curves; degrees).  Signs: flexion,
dorsiflexion, abduction, internal rotation positive; pelvic obliquity positive = left side
up; pelvic rotation positive = right side forward (yaw to the left); tilt positive = anterior."""

GAIT_FOURIER: dict[str, tuple[float, tuple[float, ...], tuple[float, ...]]] = {
    "hip_flexion": (15.145, (19.140, -4.637, 0.882, -0.535, 0.033, 0.003),
                    (-5.752, -1.252, 1.275, -0.105, 0.216, -0.122)),
    "knee_flexion": (22.749, (-2.167, -12.965, -0.440, -1.100, -0.515, -0.126),
                     (-21.352, 7.756, 3.468, 0.173, 0.249, -0.141)),
    "ankle_flexion": (0.528, (-0.961, 0.481, -2.512, 2.002, -0.306, 0.523),
                      (4.882, -6.766, 1.039, -0.879, -0.623, 0.267)),
    "hip_abduction": (-0.911, (-1.739, 0.250, 1.119, 0.146, 0.108, 0.017),
                      (-4.333, 0.366, -0.294, -0.103, 0.007, 0.019)),
    "hip_rotation": (0.635, (2.848, -1.086, -0.273, -0.108, -0.008, 0.001),
                     (2.098, -0.744, 0.065, -0.012, 0.017, -0.003)),
    "pelvis_obliquity": (0.0, (-1.252, 0.0, 1.068, 0.0, 0.146, 0.0),
                         (-3.322, 0.0, -0.053, 0.0, 0.015, 0.0)),
    "pelvis_rotation": (0.0, (3.977, 0.0, 0.018, 0.0, 0.002, 0.0),
                        (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)),
    "pelvis_tilt": (0.0, (0.0, -0.004, 0.0, 0.0, 0.0, 0.005),
                    (0.0, -1.481, 0.0, 0.0, 0.0, 0.018)),
}
"""Fourier coefficients (a0, a1..a6, b1..b6) in degrees of each :data:`GAIT_KEYPOINTS` curve."""


def gait_curve(name: str, phase: FloatArray | float) -> FloatArray:
    """Evaluate one mean gait curve.

    Parameters
    ----------
    name : str
        A key of :data:`GAIT_FOURIER`.
    phase : array_like
        Gait phase in cycles (0 = heel strike; any real, periodic with period 1).

    Returns
    -------
    ndarray
        Angle in degrees, same shape as ``phase``.
    """
    a0, a, b = GAIT_FOURIER[name]
    p = np.asarray(phase, dtype=np.float64)
    out = np.full(p.shape, a0)
    for k, (ak, bk) in enumerate(zip(a, b, strict=True), start=1):
        w = 2.0 * np.pi * k * p
        out = out + ak * np.cos(w) + bk * np.sin(w)
    return out


# ----------------------------------------------------------------------------- gait synthesis
def _smooth_noise(rng: np.random.Generator, n: int, fps: float, sigma: float,
                  period_s: float = 2.0) -> FloatArray:
    """Smooth random signal ``(n,)``: cubic-interpolated normal knots every ``period_s``."""
    n_knots = max(2, int(np.ceil(n / (fps * period_s))) + 2)
    knots = rng.normal(0.0, sigma, n_knots)
    x = np.arange(n) / (fps * period_s)
    from scipy.interpolate import CubicSpline

    return np.asarray(CubicSpline(np.arange(n_knots), knots)(x), dtype=np.float64)


_PELVIS_TILT = 10.0
"""Mean anterior pelvic tilt [deg] (Perry & Burnfield 2010: ≈ 10°, ±2° over the cycle)."""
_TRUNK_LEAN = 3.0
"""Mean forward lean of the trunk in the world [deg]; the lumbar joint takes up the tilt."""


def _gait_angles(pR: FloatArray, hip_scale: float, amp: dict[str, float], arm_swing: float,
                 ) -> tuple[FloatArray, FloatArray]:
    """Poses ``(T, 26)`` (pelvis at the origin, yaw = oscillation only) and extra ``(T, 7)``."""
    n = pR.shape[0]
    pL = pR + 0.5
    q = np.zeros((n, N_DOF))
    e = np.zeros((n, N_EXTRA))
    rad = np.deg2rad
    hip_mean = GAIT_FOURIER["hip_flexion"][0]
    for side, p in (("r", pR), ("l", pL)):
        hip = hip_mean + hip_scale * (gait_curve("hip_flexion", p) - hip_mean)
        q[:, DOF[f"hip_{side}_flexion"]] = rad(hip)
        q[:, DOF[f"knee_{side}_flexion"]] = rad(amp["knee"] * gait_curve("knee_flexion", p))
        q[:, DOF[f"hip_{side}_abduction"]] = rad(amp["coronal"] * gait_curve("hip_abduction", p))
        q[:, DOF[f"hip_{side}_rotation"]] = rad(amp["coronal"] * gait_curve("hip_rotation", p))
        e[:, EXTRA[f"ankle_{side}_flexion"]] = rad(amp["ankle"] * gait_curve("ankle_flexion", p))
        # arm opposite to the same-side leg: right arm fully back at right heel strike
        swing = -np.cos(2.0 * np.pi * (p - 0.03))
        q[:, DOF[f"shoulder_{side}_flexion"]] = rad(2.0 + 16.0 * arm_swing * amp["arm"] * swing)
        q[:, DOF[f"shoulder_{side}_abduction"]] = rad(6.0)
        q[:, DOF[f"elbow_{side}_flexion"]] = rad(25.0 + 8.0 * arm_swing * amp["arm"] * swing)
        e[:, EXTRA[f"wrist_{side}_flexion"]] = rad(5.0)
    rot = rad(amp["pelvis"] * gait_curve("pelvis_rotation", pR))
    tilt = rad(_PELVIS_TILT + amp["pelvis"] * gait_curve("pelvis_tilt", pR))
    q[:, DOF["pelvis_yaw"]] = rot
    q[:, DOF["pelvis_pitch"]] = tilt
    q[:, DOF["pelvis_roll"]] = rad(amp["pelvis"] * gait_curve("pelvis_obliquity", pR))
    # thorax counter-rotates (≈ 1.6× the pelvis, relative), trunk nearly upright
    q[:, DOF["torso_twist"]] = -1.6 * rot
    osc = tilt - rad(_PELVIS_TILT)
    q[:, DOF["torso_flexion"]] = rad(_TRUNK_LEAN - _PELVIS_TILT) - 0.6 * osc
    q[:, DOF["head_twist"]] = 0.6 * rot             # head faces the walking direction
    q[:, DOF["head_flexion"]] = rad(4.0) - 0.4 * osc
    e[:, EXTRA["spine_bend"]] = 0.3 * osc
    return q, e


def _window(p: FloatArray, a: float, b: float, c: float, d: float) -> FloatArray:
    """Smooth 0→1→0 window over the cycle phase (fraction): rises a→b, holds, falls c→d."""
    x = np.mod(p, 1.0)

    def ramp(v: FloatArray) -> FloatArray:
        v = np.clip(v, 0.0, 1.0)
        return v * v * (3.0 - 2.0 * v)

    return ramp((x - a) / (b - a)) * (1.0 - ramp((x - c) / (d - c)))


def _gait_pose(pR: FloatArray, hip_scale: float, amp: dict[str, float], arm_swing: float,
               body: BodyShape) -> tuple[FloatArray, FloatArray]:
    """:func:`_gait_angles`, with the ankles keeping the foot flat in mid-stance.

    Between ≈ 8 % and ≈ 32 % of each side's cycle (foot flat, Perry's mid-stance) the ankle
    angle is blended towards the one that keeps the sole level, since the published mean
    ankle and shank curves need not agree exactly for this body; in late swing (≈ 70-95 %) it
    is at least that angle, so that the toes clear the floor."""
    q, e = _gait_angles(pR, hip_scale, amp, arm_swing)
    T = forward_kinematics(q, body)
    for k, (seg, p) in enumerate((("shin_l", pR + 0.5), ("shin_r", pR))):
        R = T[:, SEG[seg], :3, :3]
        flat = -np.arctan2(R[:, 2, 0], R[:, 2, 2])
        w = _window(p, 0.04, 0.10, 0.30, 0.40)
        e[:, k] = (1.0 - w) * e[:, k] + w * flat
        # late swing: the toes do not point below the heel (toe clearance)
        w = _window(p, 0.66, 0.76, 0.90, 0.99)
        e[:, k] = e[:, k] + w * np.maximum(flat - e[:, k], 0.0)
    return q, e


def _horizontal(pR: FloatArray, pts: FloatArray, step: float) -> FloatArray:
    """Pelvis displacement per frame interval ``(T-1, 2)`` in the body frame [m].

    Heel fixed while a foot is flat (4-40 % of its cycle), toe fixed in the forefoot rocker
    (30-56 %), ``step`` metres straight ahead otherwise, with smooth blends between."""
    n = pR.shape[0]
    d = np.zeros((max(n - 1, 0), 2))
    if n < 2:
        return d
    pm = 0.5 * (pR[:-1] + pR[1:])
    w_sum = np.zeros(n - 1)
    for k, p_side in ((0, pm + 0.5), (1, pm)):
        for j, win in ((0, (0.04, 0.10, 0.30, 0.40)), (1, (0.30, 0.40, 0.50, 0.56))):
            w = _window(p_side, *win)
            d += w[:, None] * -np.diff(pts[:, k, j, :2], axis=0)
            w_sum += w
    d[:, 0] += np.clip(1.0 - w_sum, 0.0, 1.0) * step
    return d


def procedural_gait(
    n_frames: int,
    fps: float,
    *,
    height: float = 1.75,
    speed: float = 1.3,
    cadence: float = 110.0,
    step_length: float | None = None,
    arm_swing: float = 1.0,
    turn_deg: float = 0.0,
    start: tuple[float, float] = (0.0, 0.0),
    heading: float = 0.0,
    rng: np.random.Generator | None = None,
    shape: BodyShape | None = None,
) -> Motion:
    """Normal level walking, from published mean gait curves (see the module docstring).

    Parameters
    ----------
    n_frames : int
        Number of frames, ≥ 1.
    fps : float
        Frame rate [Hz].
    height : float
        Subject stature [m] (shape from :func:`~swarmcap.body.shape_from_height`).
    speed : float
        Mean walking speed [m/s], 0.2 to 3.
    cadence : float
        Steps per minute (one step = one heel strike), 40 to 200.
    step_length : float, optional
        Step length [m]; by default ``speed / (cadence / 60)``.  When given, the cadence is
        derived from it instead: ``cadence = 60 * speed / step_length``.
    arm_swing : float
        Arm swing amplitude factor (0 = arms still, 1 = normal).
    turn_deg : float
        Total heading change over the clip [deg], positive = to the left; the turning rate
        follows a smooth ``sin²`` profile (straight at both ends).
    start : (float, float)
        Pelvis position (x, y) [m] at frame 0.
    heading : float
        Walking direction at frame 0 [rad] (0 = world +X, counter-clockwise from above).
    rng : numpy.random.Generator, optional
        When given, adds small natural variability (amplitudes ±5 %, cadence drift ±2 %).
    shape : BodyShape, optional
        Use this body instead of the one derived from ``height``.

    Returns
    -------
    Motion
        ``poses`` (T, 26), ``extra`` (T, 7) with the ankle dorsiflexion curves; right heel
        strike at frame 0.
    """
    n = int(n_frames)
    if n < 1:
        raise InputError(f"procedural gait: n_frames must be ≥ 1, got {n_frames}")
    if not (float(fps) > 0):
        raise InputError(f"procedural gait: fps must be positive, got {fps}")
    if not (0.2 <= float(speed) <= 3.0):
        raise InputError(f"procedural gait: speed must be 0.2 to 3 m/s, got {speed}")
    if step_length is not None:
        if not (0.1 <= float(step_length) <= 1.5):
            raise InputError("procedural gait: step_length must be 0.1 to 1.5 m, "
                             f"got {step_length}")
        cadence = 60.0 * float(speed) / float(step_length)
    if not (40.0 <= float(cadence) <= 200.0):
        raise InputError(f"procedural gait: cadence must be 40 to 200 steps/min, got {cadence}")
    try:
        body = shape if shape is not None else shape_from_height(height)
    except ValueError as exc:
        raise InputError(f"procedural gait: {exc}") from exc
    fps = float(fps)
    stride_hz = float(cadence) / 120.0

    amp = {"knee": 1.0, "coronal": 1.0, "ankle": 1.0, "arm": 1.0, "pelvis": 1.0}
    t = np.arange(n) / fps
    rate_mod = np.zeros(n)
    if rng is not None:
        for k in amp:
            amp[k] = float(np.clip(rng.normal(1.0, 0.05), 0.85, 1.15))
        rate_mod = np.clip(_smooth_noise(rng, n, fps, 0.02), -0.05, 0.05)
    # phase of the right leg (cycles); left leg half a cycle behind
    dphase = stride_hz * (1.0 + rate_mod) / fps
    pR = np.concatenate([[0.0], np.cumsum(dphase[:-1])])

    # hip amplitude so that one cycle of the (mostly no-slip) walking of _horizontal
    # advances one stride, i.e. the mean speed is the requested one
    m = 240
    pc = np.arange(m + 1) / m

    def foot_speed(scale: float) -> float:
        qc, ec = _gait_pose(pc, scale, amp, arm_swing, body)
        dc = _horizontal(pc, _contact_points(qc, ec[:, :2], body), float(speed) / (m * stride_hz))
        return float(dc[:, 0].sum() * stride_hz)

    s0, s1 = 1.0, 1.2
    f0, f1 = foot_speed(s0) - speed, foot_speed(s1) - speed
    for _ in range(8):
        if abs(f1) < 1e-5 or f1 == f0:
            break
        s2 = float(np.clip(s1 - f1 * (s1 - s0) / (f1 - f0), 0.2, 2.0))
        s0, f0, s1, f1 = s1, f1, s2, foot_speed(s2) - speed
    hip_scale = s1

    q, e = _gait_pose(pR, hip_scale, amp, arm_swing, body)
    pts = _contact_points(q, e[:, :2], body)
    pelvis_z, _ = _noslip_steps(pts)
    q[:, DOF["pelvis_tz"]] = pelvis_z

    # horizontal motion (body frame, per frame interval): while a foot is flat in mid-stance
    # the pelvis moves so that its heel stays put; elsewhere (double support, rockers) at the
    # walking speed straight ahead.  Lateral sway (towards the stance leg) follows from this.
    d = _horizontal(pR, pts, float(speed) / fps)

    # heading: smooth turn with zero rate at both ends
    u = t / t[-1] if n > 1 else np.zeros(1)
    head = float(heading) + np.deg2rad(float(turn_deg)) * (
        u - np.sin(2.0 * np.pi * u) / (2.0 * np.pi))
    xy = pelvis_path(start, head, d)
    q[:, DOF["pelvis_tx"]] = xy[:, 0]
    q[:, DOF["pelvis_ty"]] = xy[:, 1]
    q[:, DOF["pelvis_yaw"]] += head
    src = (f"procedural gait (height {body.height:g} m, speed {float(speed):g} m/s, "
           f"cadence {float(cadence):g}/min, turn {float(turn_deg):g} deg)")
    return Motion(poses=q, extra=e, fps=fps, shape=body, markers=None, source=src)


# ----------------------------------------------------------------------------- utilities
def resample(motion: Motion, fps: float) -> Motion:
    """The motion at another frame rate, by linear interpolation in time.

    Angles are interpolated as they are (joint angles do not wrap); pelvis yaw is unwrapped
    first.  Recorded markers are resampled too (NaN where a neighbour is missing).  The new
    clip covers ``[0, motion.duration]``; frame 0 stays frame 0.

    Parameters
    ----------
    motion : Motion
    fps : float
        Target frame rate [Hz].
    """
    fps = float(fps)
    if not fps > 0:
        raise InputError(f"resample: fps must be positive, got {fps}")
    if abs(fps - motion.fps) < 1e-9 * fps:
        return motion
    n_new = int(math.floor(motion.duration * fps + 1e-9)) + 1
    src_t = np.arange(motion.n_frames) / motion.fps
    new_t = np.arange(n_new) / fps
    q = motion.poses.copy()
    q[:, DOF["pelvis_yaw"]] = np.unwrap(q[:, DOF["pelvis_yaw"]])
    poses = _interp(src_t, q, new_t)
    extra = _interp(src_t, motion.extra, new_t)
    markers = motion.markers
    if markers is not None:
        mk_t = np.arange(markers.xyz.shape[0]) / float(markers.fps)
        xyz = _interp(mk_t, markers.xyz.reshape(markers.xyz.shape[0], -1), new_t)
        markers = dataclasses.replace(markers, xyz=xyz.reshape(n_new, *markers.xyz.shape[1:]),
                                      fps=fps)
    return dataclasses.replace(motion, poses=poses, extra=extra, fps=fps, markers=markers)


def _interp(src_t: FloatArray, values: FloatArray, new_t: FloatArray) -> FloatArray:
    """Linear interpolation of ``values (T, K)`` sampled at ``src_t`` to ``new_t`` (NaN-aware)."""
    if values.shape[0] == 1:
        return np.repeat(values, new_t.shape[0], axis=0)
    pos = np.clip(np.interp(new_t, src_t, np.arange(src_t.shape[0])), 0, src_t.shape[0] - 1)
    i0 = np.minimum(np.floor(pos).astype(np.int64), src_t.shape[0] - 2)
    w = (pos - i0)[:, None]
    return (1.0 - w) * values[i0] + w * values[i0 + 1]


def clip_frames(motion: Motion, n_frames: int, start: int = 0) -> Motion:
    """Frames ``start .. start + n_frames - 1`` of a motion (markers too)."""
    a, b = int(start), int(start) + int(n_frames)
    markers = motion.markers
    if markers is not None:
        markers = dataclasses.replace(markers, xyz=markers.xyz[a:b],
                                      first_frame=markers.first_frame + a)
    return dataclasses.replace(motion, poses=motion.poses[a:b], extra=motion.extra[a:b],
                               markers=markers)


def translate(motion: Motion, dx: float, dy: float) -> Motion:
    """The motion moved horizontally by ``(dx, dy)`` metres (poses and markers)."""
    q = motion.poses.copy()
    q[:, DOF["pelvis_tx"]] += dx
    q[:, DOF["pelvis_ty"]] += dy
    markers = motion.markers
    if markers is not None:
        xyz = markers.xyz.copy()
        xyz[..., 0] += dx
        xyz[..., 1] += dy
        markers = dataclasses.replace(markers, xyz=xyz)
    return dataclasses.replace(motion, poses=q, markers=markers)


def motion_from_file(path: str | os.PathLike[str], fps: float, n_frames: int | None = None,
                     start: float = 0.0, **kw: Any) -> Motion:
    """Load a motion file (``.bvh``, ``.c3d``, ``.trc``) and resample it to ``fps``.

    Parameters
    ----------
    path : path-like
        Motion file; BVH joint angles, or C3D/TRC markers (inverse kinematics).
    fps : float
        Target frame rate [Hz].
    n_frames : int, optional
        Wanted number of frames.  A longer motion is cut; a shorter one is kept whole with a
        :class:`UserWarning` (the caller can compare ``motion.n_frames``).
    start : float
        Seconds into the file where the motion starts (after resampling to ``fps``).
    **kw
        Passed to :func:`swarmcap.synth.motion_files.load_motion_file` (only the keywords it
        accepts).

    Raises
    ------
    InputError
        Missing file or unknown file type.
    """
    p = Path(path)
    if p.suffix.lower() not in MOTION_FILE_TYPES:
        raise InputError(f"{p}: unknown motion file type {p.suffix!r} "
                         f"(supported: {', '.join(MOTION_FILE_TYPES)})")
    check_regular_file(p, "motion file")
    from swarmcap.synth.motion_files import load_motion_file

    params = inspect.signature(load_motion_file).parameters
    if not any(v.kind == inspect.Parameter.VAR_KEYWORD for v in params.values()):
        kw = {k: v for k, v in kw.items() if k in params}
    motion = resample(load_motion_file(p, **kw), fps)
    k0 = int(round(float(start) * fps))
    if k0 > 0:
        if k0 >= motion.n_frames:
            raise InputError(f"{p}: --start {start:g} s is past the motion's end "
                             f"({motion.n_frames / fps:.2f} s)")
        motion = clip_frames(motion, motion.n_frames - k0, start=k0)
    if n_frames is not None:
        if motion.n_frames < int(n_frames):
            warnings.warn(f"{p}: motion has only {motion.n_frames} frames at {fps:g} fps, "
                          f"{int(n_frames)} asked; using {motion.n_frames}", stacklevel=2)
        else:
            motion = clip_frames(motion, int(n_frames))
    return motion


def build_motion(spec: str, frames: int, fps: float, *, height: float | None = None,
                 speed: float = 1.3, turn: float = 0.0, seed: int = 0,
                 start: float = 0.0) -> Motion:
    """The motion ``swarmcap synth --motion SPEC`` renders, centred on the capture area.

    Parameters
    ----------
    spec : str
        ``"gait"`` (procedural walking through the capture centre along +X), an exercise of
        :data:`swarmcap.synth.exercises.EXERCISES` (``squat``, ``jump``, ``arms``, ``turn``:
        on the spot at the capture centre) or a motion file (.bvh, .c3d, .trc), whose path is
        re-centred on the capture centre.
    frames : int
        Frames wanted (a shorter file gives a warning and what exists).
    fps : float
        Frame rate [Hz].
    height : float, optional
        Subject stature [m] (gait default 1.75; files: their own unless given).
    speed, turn : float
        Gait walking speed [m/s] and total heading change [deg].
    seed : int
        Seeds the gait's (or exercise's) natural variability.
    start : float
        Motion files: seconds into the file to start from (default 0).

    Raises
    ------
    InputError
        ``spec`` is neither ``gait`` nor a path with a motion-file suffix
        (``--motion 'walkk': not 'gait' and not a file (expected gait or a .bvh, .c3d or .trc
        file)``), the file does not exist (``file not found``), or it cannot be read.
    """
    from swarmcap.synth.rigs import CAPTURE_CENTRE

    if isinstance(frames, bool) or not isinstance(frames, int | np.integer) or frames < 1:
        raise InputError(f"--frames: expected a whole number ≥ 1, got {frames!r}")
    if isinstance(fps, bool) or not isinstance(fps, int | float) or not (
            math.isfinite(float(fps)) and fps > 0):
        raise InputError(f"--fps: expected a positive number of frames per second, got {fps!r}")
    if height is not None and height and not (isinstance(height, int | float)
                                              and 0.5 <= float(height) <= 2.5):
        raise InputError(f"--height: expected a stature in metres between 0.5 and 2.5, got "
                         f"{height!r}")
    if not isinstance(spec, str) or not spec.strip():
        raise InputError(f"--motion: expected gait or a motion file, got {spec!r}")
    rng = np.random.default_rng(seed)
    if spec.strip().lower() == "gait":
        h = height if height else 1.75
        dist = speed * (frames - 1) / fps
        origin = (CAPTURE_CENTRE[0] - dist / 2.0, CAPTURE_CENTRE[1])
        mot = procedural_gait(frames, fps, height=h, speed=speed, turn_deg=turn, start=origin,
                              heading=0.0, rng=rng)
        if not turn:
            return mot
    elif spec.strip().lower() in EXERCISES:
        mot = procedural_exercise(spec, frames, fps, height=height if height else 1.75,
                                  start=(CAPTURE_CENTRE[0], CAPTURE_CENTRE[1]), rng=rng)
    else:
        path = Path(spec)
        if path.suffix.lower() not in MOTION_FILE_TYPES:
            kinds = ", ".join(MOTION_FILE_TYPES[:-1]) + f" or {MOTION_FILE_TYPES[-1]}"
            what = ("but a folder" if path.is_dir() else "and not a motion file"
                    if path.exists() else "and not a file")
            raise InputError(f"--motion {spec!r}: not 'gait' or an exercise ("
                             f"{', '.join(EXERCISES)}) {what} (expected one of those or a "
                             f"{kinds} file)")
        if not given(path):
            raise InputError(f"--motion {spec!r}: file not found")
        try:
            check_regular_file(path, "motion file")
        except InputError as exc:
            raise InputError(f"--motion {spec!r}: {exc}") from None
        kw = {"height": height} if height else {}
        if not (math.isfinite(float(start)) and start >= 0):
            raise InputError(f"--start: expected seconds ≥ 0, got {start!r}")
        mot = motion_from_file(path, fps, frames, start=start, **kw)
    xy = mot.poses[:, PELVIS_XY]
    c = 0.5 * (xy.min(axis=0) + xy.max(axis=0))
    return translate(mot, CAPTURE_CENTRE[0] - c[0], CAPTURE_CENTRE[1] - c[1])
