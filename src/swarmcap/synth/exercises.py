"""Procedural motions other than walking: squats, jumps, arm raises, turning on the spot.

These are what users track besides gait (strength and rehabilitation exercises, jump tests,
range-of-motion checks) and what the paper's grid is run on beyond walking
(``swarmcap experiment paper``).  Each is a smooth, repeated movement built from joint-angle
profiles of the 26-DOF body plus the ankle extra DOF, with the feet on the floor as in
:func:`swarmcap.synth.motion.procedural_gait`: per frame the pelvis height puts the lowest heel
or toe point on the floor (a jump's flight adds its ballistic rise), and while the feet are on
the ground the pelvis moves so that the lowest point does not slide.

Motions (``swarmcap synth --motion NAME``):

- ``squat``: bodyweight squats, 2.4 s each, to about 80° of thigh inclination (hip 115°,
  knee 120°, pelvis forward tilt 35°, trunk flexion 20°, ankles dorsiflexed to keep the soles
  flat, arms raised forward for balance);
- ``jump``: countermovement jumps, 2.0 s each: crouch (knee ≈ 65°) with the arms swung back,
  push-off onto the toes with the arms swung up, 0.35 s of flight (≈ 15 cm), landing into a
  half crouch;
- ``arms``: arm raises, 3.0 s each, cycling through both arms forward to 170°, both arms
  sideways to 170°, the left and then the right arm overhead, with the trunk turning ±15°;
- ``turn``: turning on the spot by 90° every 1.6 s, stepping with alternate feet.

Amplitudes and durations vary by ±5 % with the seed's generator (a different subject doing
the same exercise); the angles stay inside the joint limits of
:data:`swarmcap.body.LOWER`/``UPPER``.  Conventions as in :mod:`swarmcap.body.skeleton`:
positive hip/shoulder flexion swings the limb forward, positive pelvis pitch tilts the pelvis
forward (and so swings the hanging legs back), positive ankle flexion is dorsiflexion.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from swarmcap.body import DOF, N_DOF, BodyShape, shape_from_height
from swarmcap.errors import InputError
from swarmcap.synth.contact import _contact_points, _noslip_steps, pelvis_path
from swarmcap.synth.motion_record import EXTRA, N_EXTRA, Motion

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

EXERCISES: tuple[str, ...] = ("squat", "jump", "arms", "turn")
"""Names of the procedural exercises (``swarmcap synth --motion NAME``)."""

_G = 9.81


def _ease(u: FloatArray) -> FloatArray:
    """Smooth 0→1 ramp on [0, 1] (zero slope at both ends), clipped outside."""
    v = np.clip(u, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * v)


def _seg(u: FloatArray, a: float, b: float) -> FloatArray:
    """:func:`_ease` of ``u`` between ``a`` and ``b``."""
    return _ease((u - a) / (b - a))


def _legs(q: FloatArray, e: FloatArray, side: str, hip: FloatArray, knee: FloatArray,
          ankle: FloatArray) -> None:
    q[:, DOF[f"hip_{side}_flexion"]] = hip
    q[:, DOF[f"knee_{side}_flexion"]] = knee
    e[:, EXTRA[f"ankle_{side}_flexion"]] = ankle


def _squat(u: FloatArray, T: int, amp: float) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Angles for squats; ``u`` is the phase in repetitions.  Returns ``q, e, airborne``."""
    d = amp * (0.5 - 0.5 * np.cos(2.0 * np.pi * u))       # depth 0 (standing) .. 1
    q = np.zeros((T, N_DOF))
    e = np.zeros((T, N_EXTRA))
    pitch, hip, knee = np.deg2rad(35.0) * d, np.deg2rad(115.0) * d, np.deg2rad(120.0) * d
    q[:, DOF["pelvis_pitch"]] = pitch
    q[:, DOF["torso_flexion"]] = np.deg2rad(20.0) * d
    q[:, DOF["head_flexion"]] = -np.deg2rad(35.0) * d     # eyes kept forward
    for s in "lr":
        # sole flat: dorsiflexion = forward inclination of the shin = knee − (hip − pitch)
        _legs(q, e, s, hip, knee, knee - hip + pitch)
        q[:, DOF[f"shoulder_{s}_flexion"]] = np.deg2rad(140.0) * d  # horizontal, forward
        q[:, DOF[f"elbow_{s}_flexion"]] = np.deg2rad(10.0)
        q[:, DOF[f"hip_{s}_abduction"]] = np.deg2rad(8.0) * d
    return q, e, np.zeros(T, dtype=bool)


def _jump(u: FloatArray, T: int, amp: float) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Countermovement jumps; phase ``u`` in repetitions (2.0 s each at the nominal pace)."""
    p = (u % 1.0) * 2.0                                    # seconds into the repetition
    crouch = 0.6 * amp * (_seg(p, 0.35, 0.85) - _seg(p, 0.85, 1.1)) \
        + 0.4 * amp * (_seg(p, 1.45, 1.6) - _seg(p, 1.6, 1.95))
    toes = _seg(p, 0.9, 1.1) - _seg(p, 1.1, 1.45)          # plantar flexion at push-off
    tuck = np.clip(np.sin(np.pi * (p - 1.1) / 0.35), 0.0, None) * ((p > 1.1) & (p < 1.45))
    q = np.zeros((T, N_DOF))
    e = np.zeros((T, N_EXTRA))
    pitch, hip = np.deg2rad(30.0) * crouch, np.deg2rad(95.0) * crouch + np.deg2rad(15.0) * tuck
    knee = np.deg2rad(110.0) * crouch + np.deg2rad(25.0) * tuck
    q[:, DOF["pelvis_pitch"]] = pitch
    q[:, DOF["torso_flexion"]] = np.deg2rad(25.0) * crouch
    q[:, DOF["head_flexion"]] = -np.deg2rad(30.0) * crouch
    swing = -np.deg2rad(45.0) * _seg(p, 0.35, 0.85) + np.deg2rad(190.0) * _seg(p, 0.85, 1.15) \
        - np.deg2rad(145.0) * _seg(p, 1.3, 1.9)             # back, up, down
    for s in "lr":
        _legs(q, e, s, hip, knee, (knee - hip + pitch) * (1.0 - toes) - np.deg2rad(35.0) * toes)
        q[:, DOF[f"shoulder_{s}_flexion"]] = swing
        q[:, DOF[f"elbow_{s}_flexion"]] = np.deg2rad(15.0) + np.deg2rad(25.0) * crouch
    air = (p > 1.1) & (p < 1.45)
    return q, e, air


def _arms(u: FloatArray, T: int, amp: float) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Arm raises (four kinds, one per repetition), the trunk turning ±15°."""
    k = np.floor(u).astype(np.int64) % 4
    r = amp * (0.5 - 0.5 * np.cos(2.0 * np.pi * u))       # 0 down .. 1 overhead
    up = np.deg2rad(170.0) * r
    q = np.zeros((T, N_DOF))
    e = np.zeros((T, N_EXTRA))
    q[:, DOF["shoulder_l_flexion"]] = np.where((k == 0) | (k == 2), up, 0.0)
    q[:, DOF["shoulder_r_flexion"]] = np.where((k == 0) | (k == 3), up, 0.0)
    q[:, DOF["shoulder_l_abduction"]] = np.where(k == 1, up, np.deg2rad(5.0))
    q[:, DOF["shoulder_r_abduction"]] = np.where(k == 1, up, np.deg2rad(5.0))
    for s in "lr":
        q[:, DOF[f"elbow_{s}_flexion"]] = np.deg2rad(8.0)
        q[:, DOF[f"knee_{s}_flexion"]] = np.deg2rad(4.0)
        q[:, DOF[f"hip_{s}_flexion"]] = np.deg2rad(2.0)
    q[:, DOF["torso_twist"]] = np.deg2rad(15.0) * np.sin(np.pi * u / 2.0)
    q[:, DOF["head_twist"]] = -0.5 * q[:, DOF["torso_twist"]]
    return q, e, np.zeros(T, dtype=bool)


def _turn(u: FloatArray, T: int, amp: float) -> tuple[FloatArray, FloatArray, BoolArray]:
    """Turning on the spot, 90° per repetition, one step of each foot per repetition."""
    q = np.zeros((T, N_DOF))
    e = np.zeros((T, N_EXTRA))
    frac = u % 1.0
    lift = {"l": np.sin(np.pi * np.clip(frac / 0.45, 0, 1)) ** 2,
            "r": np.sin(np.pi * np.clip((frac - 0.5) / 0.45, 0, 1)) ** 2}
    for s in "lr":
        _legs(q, e, s, np.deg2rad(30.0) * amp * lift[s], np.deg2rad(55.0) * amp * lift[s],
              np.deg2rad(-10.0) * lift[s])
        q[:, DOF[f"hip_{s}_rotation"]] = np.deg2rad(12.0) * lift[s] * (1.0 if s == "l" else -1.0)
        q[:, DOF[f"elbow_{s}_flexion"]] = np.deg2rad(20.0)
        q[:, DOF[f"shoulder_{s}_abduction"]] = np.deg2rad(8.0)
    # the yaw advances while a foot is lifted (a step turns the body), smooth in between
    q[:, DOF["pelvis_yaw"]] = np.deg2rad(90.0) * (np.floor(u) + _ease(frac))
    q[:, DOF["torso_twist"]] = np.deg2rad(8.0) * np.sin(2.0 * np.pi * frac)
    return q, e, np.zeros(T, dtype=bool)


_BUILDERS = {"squat": (_squat, 2.4), "jump": (_jump, 2.0), "arms": (_arms, 3.0),
             "turn": (_turn, 1.6)}


def procedural_exercise(name: str, n_frames: int, fps: float, *, height: float = 1.75,
                        start: tuple[float, float] = (0.0, 0.0), heading: float = 0.0,
                        rng: np.random.Generator | None = None,
                        shape: BodyShape | None = None) -> Motion:
    """One of :data:`EXERCISES`, repeated for ``n_frames`` frames.

    Parameters
    ----------
    name : str
        ``"squat"``, ``"jump"``, ``"arms"`` or ``"turn"``.
    n_frames : int
        Frames, ≥ 1.
    fps : float
        Frame rate [Hz].
    height : float
        Stature [m] of the subject (shape from :func:`~swarmcap.body.shape_from_height`).
    start : (float, float)
        Pelvis position (x, y) [m] at frame 0 (world, Z up).
    heading : float
        Facing direction at frame 0 [rad] (0 = world +X).
    rng : numpy.random.Generator, optional
        Varies amplitudes and pace by ±5 % (clipped at ±12 %).
    shape : BodyShape, optional
        Use this body instead of the one derived from ``height``.

    Returns
    -------
    Motion
        ``poses (T, 26)``, ``extra (T, 7)`` (ankle flexion; the rest 0), standing at frame 0.
    """
    from swarmcap.body import LOWER, UPPER

    key = str(name).strip().lower()
    if key not in _BUILDERS:
        raise InputError(f"unknown exercise {name!r} (expected one of {', '.join(EXERCISES)})")
    n = int(n_frames)
    if n < 1 or not float(fps) > 0:
        raise InputError(f"exercise {key}: need n_frames ≥ 1 and fps > 0, got {n_frames}, {fps}")
    try:
        body = shape if shape is not None else shape_from_height(height)
    except ValueError as exc:
        raise InputError(f"exercise {key}: {exc}") from exc
    amp, pace = 1.0, 1.0
    if rng is not None:
        amp = float(np.clip(rng.normal(1.0, 0.05), 0.88, 1.0))   # never past the nominal depth
        pace = float(np.clip(rng.normal(1.0, 0.05), 0.88, 1.12))
    build, period = _BUILDERS[key]
    t = np.arange(n) / float(fps)
    u = t / (period * pace)
    q, e, air = build(u, n, amp)
    q = np.clip(q, LOWER + 1e-6, UPPER - 1e-6)
    q[:, DOF["pelvis_tz"]] = 0.0                    # contact points relative to the pelvis
    pts = _contact_points(q, e[:, :2], body)
    pelvis_z, dxy = _noslip_steps(pts)
    if np.any(air):
        # ballistic rise over each flight phase, from take-off to landing at the same height
        edges = np.flatnonzero(np.diff(np.r_[0, air.astype(np.int8), 0]))
        for k, j in zip(edges[::2], edges[1::2], strict=True):
            dur = (j - k + 1) / float(fps)
            tt = np.arange(1, j - k + 1) / float(fps)
            pelvis_z[k:j] += 0.5 * _G * tt * (dur - tt)
        dxy[air[1:] | air[:-1]] = 0.0
    if key == "turn":
        dxy[:] = 0.0                        # turning keeps the pelvis over the spot
    q[:, DOF["pelvis_tz"]] = pelvis_z
    yaw = q[:, DOF["pelvis_yaw"]] + float(heading)
    q[:, DOF["pelvis_yaw"]] = yaw
    xy = pelvis_path(start, yaw, dxy)
    q[:, DOF["pelvis_tx"]] = xy[:, 0]
    q[:, DOF["pelvis_ty"]] = xy[:, 1]
    src = (f"procedural {key} (height {body.height:g} m, amplitude {amp:.3f}, "
           f"{period * pace:.2f} s a repetition)")
    return Motion(poses=q, extra=e, fps=float(fps), shape=body, markers=None, source=src)
