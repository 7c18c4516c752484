"""Synthetic body surface, renderer and backgrounds: exact truth, determinism, speed kernels."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from swarmcap.body import DOF, MARKER_NAMES, shape_from_height, zero_pose
from swarmcap.body.labels import PartLabel
from swarmcap.camera import Camera, Rig, look_at
from swarmcap.synth.background import PHOTOS_WITH_PEOPLE, list_photos, make_backgrounds
from swarmcap.synth.intersect import intersect_primitive
from swarmcap.synth.render import (
    Box,
    RenderCache,
    RenderSettings,
    camera_rays,
    render_frame,
    render_reference,
)
from swarmcap.synth.render import _ref_cone_t as ref_cone_t
from swarmcap.synth.surface import (
    EXTRA,
    EXTRA_DOFS,
    KIND_CONE,
    KIND_ELLIPSOID,
    Appearance,
    _marker_specs,
    build_surface,
    piece_frames,
    random_appearance,
    surface_markers,
)

PHOTOS = Path(__file__).resolve().parents[2] / "shared" / "data" / "backgrounds"
SHAPE = shape_from_height(1.75)
GREEN = (0, 255, 0)    # background colour no body colour of APPEAR can reach when shaded
APPEAR = Appearance(shirt=(60, 60, 170), trousers=(120, 80, 50), shoes=(30, 30, 30),
                    skin=(120, 160, 215), hair=(30, 40, 50), sleeve=0.5)
EXACT = RenderSettings(noise_sigma=0.0, blur_sigma=0.0, shadows=False, return_depth=True)


def small_rig(size=(160, 90), n=4) -> Rig:
    """Paper-like rig (corners of a 6 × 5 m room, 2.5 m high), lens distortion, small images."""
    f = 1000.0 * size[0] / 960
    corners = [(2.8, 2.3), (-2.8, 2.3), (-2.8, -2.3), (2.8, -2.3)][:n]
    return Rig(tuple(look_at(f"c{i}", (x, y, 2.5), (0.0, 0.0, 1.0), size, f,
                             (-0.08, 0.02, 0.001, -0.001, 0.0))
                     for i, (x, y) in enumerate(corners)))


def walking_pose(phase: float, yaw: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    q = zero_pose(SHAPE.standing_pelvis_height() - 0.01)
    q[DOF["pelvis_tx"]] = 0.3 * np.cos(phase)
    q[DOF["pelvis_yaw"]] = yaw
    for side, sg in (("l", 1.0), ("r", -1.0)):
        q[DOF[f"hip_{side}_flexion"]] = 0.4 * sg * np.sin(phase)
        q[DOF[f"knee_{side}_flexion"]] = 0.6 * max(0.0, sg * np.sin(phase - 1.2)) + 0.05
        q[DOF[f"shoulder_{side}_flexion"]] = -0.35 * sg * np.sin(phase)
        q[DOF[f"shoulder_{side}_abduction"]] = 0.08
        q[DOF[f"elbow_{side}_flexion"]] = 0.35
    q[DOF["torso_flexion"]] = 0.05
    e = np.zeros(len(EXTRA_DOFS))
    e[EXTRA["ankle_l_flexion"]] = 0.25 * np.sin(phase)
    e[EXTRA["ankle_r_flexion"]] = -0.25 * np.sin(phase)
    e[EXTRA["wrist_l_flexion"]] = 0.2
    e[EXTRA["wrist_r_flexion"]] = 0.3
    e[EXTRA["spine_bend"]] = 0.1
    e[EXTRA["neck_bend"]] = 0.15
    return q, e


def plates(rig: Rig, colour=GREEN) -> list[np.ndarray]:
    return [np.full((c.height, c.width, 3), colour, np.uint8) for c in rig]


# --------------------------------------------------------------------------- surface
def test_extra_dofs_and_surface_shapes():
    assert EXTRA_DOFS == ("ankle_l_flexion", "ankle_r_flexion", "wrist_l_flexion",
                          "wrist_r_flexion", "spine_bend", "neck_bend", "spine_lateral_bend")
    q, e = walking_pose(0.3)
    s = build_surface(SHAPE, q, e, APPEAR)
    n = len(s)
    assert s.p0.shape == (n, 3) and s.axes.shape == (n, 3, 3) and s.color.shape == (n, 2, 3)
    assert {KIND_CONE, KIND_ELLIPSOID} == set(s.kind.tolist())
    for name in ("neck", "hand_l", "hand_r", "foot_l", "foot_r", "abdomen", "chest", "hair"):
        assert name in s.names
    with pytest.raises(ValueError, match="26"):
        build_surface(SHAPE, q[:10], e, APPEAR)
    with pytest.raises(ValueError, match="extra"):
        build_surface(SHAPE, q, e[:3], APPEAR)
    with pytest.raises(ValueError, match="sleeve"):
        Appearance(sleeve=1.5)


def test_extra_dofs_bend_the_right_pieces():
    q = zero_pose(SHAPE.standing_pelvis_height())
    base = piece_frames(SHAPE, q, np.zeros(7))
    for name, piece, moves_toward in (("ankle_l_flexion", "foot_l", 2),      # toes up
                                      ("wrist_r_flexion", "hand_r", 0),      # fingers forward
                                      ("neck_bend", "head", 0),              # head forward
                                      ("spine_bend", "torso_up", 0),         # chest forward
                                      ("spine_lateral_bend", "head", 1)):    # to the left
        e = np.zeros(7)
        e[EXTRA[name]] = 0.4
        F = piece_frames(SHAPE, q, e)
        tip = {"foot_l": (0.2, 0, 0), "hand_r": (0, 0, -0.1), "head": (0, 0, 0.2),
               "torso_up": (0, 0, 0.2)}[piece]
        p0 = base[piece][:3, :3] @ tip + base[piece][:3, 3]
        p1 = F[piece][:3, :3] @ tip + F[piece][:3, 3]
        assert p1[moves_toward] > p0[moves_toward] + 0.02, name
        # the tracker's own segments below the joint do not move
        assert np.allclose(F["pelvis"], base["pelvis"])
        assert np.allclose(F["thigh_r"], base["thigh_r"])


def test_lateral_bend_is_the_ik_bodys():
    """The renderer's trunk side bend is the IK's ``spine_lateral_bend``: same frames."""
    from swarmcap.body import N_DOF
    from swarmcap.ik.markersets import IK_SEG
    from swarmcap.ik.model import N_Q, SPINE_LATERAL, ik_fk, lengths_of

    rng = np.random.default_rng(4)
    for _ in range(5):
        q = np.zeros(N_Q)
        q[:N_DOF] = rng.uniform(-0.4, 0.4, N_DOF)
        q[SPINE_LATERAL] = rng.uniform(-0.6, 0.6)
        fk = ik_fk(q[None], lengths_of(SHAPE))
        e = np.zeros(len(EXTRA_DOFS))
        e[EXTRA["spine_lateral_bend"]] = q[SPINE_LATERAL]
        F = piece_frames(SHAPE, q[:N_DOF], e)
        for seg, piece in (("torso", "torso_low"), ("head", "head"), ("upper_arm_l", "upper_arm_l"),
                           ("hand_r", "hand_r"), ("shin_l", "shin_l")):
            assert np.allclose(fk.R[0, IK_SEG[seg]], F[piece][:3, :3], atol=1e-12), seg
            assert np.allclose(fk.pos[0, IK_SEG[seg]], F[piece][:3, 3], atol=1e-12), seg


def test_random_appearance_is_plausible_and_seeded():
    a = random_appearance(np.random.default_rng(5))
    b = random_appearance(np.random.default_rng(5))
    assert a == b
    for k in range(20):
        ap = random_appearance(np.random.default_rng(k))
        assert 0.0 <= ap.sleeve <= 1.0
        b_, g_, r_ = ap.skin
        assert r_ >= g_ - 10 and r_ >= b_ - 10     # real skin tones are red-dominant


def test_surface_markers_sit_where_plug_in_gait_puts_them():
    q = zero_pose(SHAPE.standing_pelvis_height())
    m = surface_markers(SHAPE, q, np.zeros(7))
    assert m.shape == (len(MARKER_NAMES), 3)
    M = {n: m[i] for i, n in enumerate(MARKER_NAMES)}
    for s in "LR":
        assert M[f"{s}HEE"][0] < M[f"{s}ANK"][0] < M[f"{s}TOE"][0]        # heel - ankle - toe
        assert M[f"{s}HEE"][2] < 0.08 and M[f"{s}TOE"][2] < 0.12          # on the foot
        assert M[f"{s}FIN"][2] < M[f"{s}WRA"][2] < M[f"{s}ELB"][2] < M[f"{s}SHO"][2]
    assert M["LASI"][0] > M["LPSI"][0] + 0.1          # ASIS on the front of the pelvis
    assert M["LANK"][1] > 0.05 and M["RANK"][1] < -0.05   # lateral malleoli
    assert M["STRN"][0] > M["T10"][0] + 0.1
    # markers lie on the surface: the ray that placed them stops on it, so each marker is at
    # distance ~0 from the first hit of a ray shot at it along its own direction
    s = build_surface(SHAPE, q, np.zeros(7), APPEAR)
    prm = s.packed()
    F = piece_frames(SHAPE, q, np.zeros(7))
    for k, (_, frame, _, direction, pieces) in enumerate(_marker_specs(SHAPE)):
        d = F[frame][:3, :3] @ direction
        ts = [intersect_primitive(prm[s.index(p)], m[k] + 0.3 * d, -d)[0] for p in pieces]
        assert abs(min(t for t in ts if t >= 0) - 0.3) < 1e-9


def test_cone_intersection_matches_union_of_spheres():
    rng = np.random.default_rng(0)
    for _ in range(4):
        a = rng.normal(0, 0.2, 3)
        b = a + rng.normal(0, 0.3, 3)
        ra, rb = rng.uniform(0.02, 0.1, 2)
        row = np.zeros(24)
        row[0:3], row[3:6], row[6:8], row[23] = a, b, (ra, rb), KIND_CONE
        row[9:18] = np.eye(3).ravel()
        o = rng.normal(0, 0.1, (300, 3)) + np.array([2.0, 0.5, 0.3])
        target = a + rng.uniform(0, 1, (300, 1)) * (b - a) + rng.normal(0, 0.1, (300, 3))
        d = target - o
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        ref = ref_cone_t(o, d, a, b, ra, rb)
        fast = np.array([intersect_primitive(row, o[i], d[i])[0] for i in range(300)])
        assert np.isfinite(ref).sum() > 20
        assert np.array_equal(np.isfinite(ref), np.isfinite(fast))
        ok = np.isfinite(ref)
        assert np.allclose(fast[ok], ref[ok], atol=1e-8)


# --------------------------------------------------------------------------- renderer
def test_pixel_rays_are_consistent_with_camera_project():
    cam = small_rig((160, 90), n=1)[0]
    rays = camera_rays(cam)
    v, u = np.mgrid[0:90:7, 0:160:9]
    X = cam.center + 3.0 * rays[v, u]
    uv = cam.project(X)
    assert np.abs(uv[..., 0] - u).max() < 1e-6 and np.abs(uv[..., 1] - v).max() < 1e-6


def test_fast_kernels_equal_reference_on_tiny_images():
    rig = small_rig((80, 60), n=2)
    q, e = walking_pose(1.0, yaw=0.6)
    s = build_surface(SHAPE, q, e, Appearance(sleeve=0.7))
    occ = (Box((1.0, 0.7, 0.0), (1.4, 1.1, 1.1)),)      # hides the legs from camera 0
    st = RenderSettings(noise_sigma=0.0, blur_sigma=0.0, occluders=occ, return_depth=True)
    fr = render_frame(rig, s, plates(rig), st, np.random.default_rng(0))
    masks, parts, shadow, depth = render_reference(rig, s, st)
    assert masks.sum() > 300 and shadow.sum() > 20
    assert np.array_equal(fr.masks, masks)
    assert np.array_equal(fr.parts, parts)
    assert np.array_equal(fr.shadow, shadow)
    assert fr.depth is not None
    assert np.allclose(fr.depth[masks], depth[masks], atol=1e-5)
    free = render_frame(rig, s, plates(rig), RenderSettings(noise_sigma=0.0, blur_sigma=0.0),
                        np.random.default_rng(0))
    assert (free.masks & ~fr.masks).sum() > 10          # the box really hides some body


def test_cameras_of_different_sizes():
    big = small_rig((160, 90), n=1)[0]
    small = small_rig((96, 64), n=2)[1]
    rig = Rig((big, small))
    q, e = walking_pose(0.2)
    s = build_surface(SHAPE, q, e, APPEAR)
    st = RenderSettings(noise_sigma=1.0, blur_sigma=0.5)
    fr = render_frame(rig, s, plates(rig), st, np.random.default_rng(0))
    assert fr.images[0].shape == (90, 160, 3) and fr.images[1].shape == (64, 96, 3)
    assert fr.masks.shape == (2, 90, 160) and not fr.masks[1, 64:].any()
    alone = render_frame(Rig((small,)), s, plates(Rig((small,))), st, np.random.default_rng(0))
    assert np.array_equal(alone.masks[0], fr.masks[1, :64, :96])
    assert np.array_equal(alone.shadow[0], fr.shadow[1, :64, :96])


def test_truth_mask_is_exactly_the_body_pixels():
    rig = small_rig((160, 90))
    q, e = walking_pose(0.7, yaw=0.3)
    s = build_surface(SHAPE, q, e, APPEAR)
    fr = render_frame(rig, s, plates(rig), EXACT, np.random.default_rng(0))
    changed = np.stack([np.any(im != GREEN, axis=-1) for im in fr.images])
    assert fr.masks.sum() > 2000
    assert np.array_equal(fr.masks, changed)
    assert np.array_equal(fr.parts > 0, fr.masks)
    # shadows never touch body pixels; the body's pixels are the same with or without them
    sh = render_frame(rig, s, plates(rig), RenderSettings(noise_sigma=0.0, blur_sigma=0.0),
                      np.random.default_rng(0))
    assert np.array_equal(sh.masks, fr.masks)
    assert not np.any(sh.shadow & sh.masks)
    for k in range(len(rig)):
        assert np.array_equal(sh.images[k][fr.masks[k]], fr.images[k][fr.masks[k]])


def _visible(s, cam: Camera, marker: np.ndarray, own: tuple[str, ...]) -> bool:
    """No piece outside the marker's own part lies between the camera and the marker."""
    prm = s.packed()
    o = cam.center
    d = marker - o
    dist = np.linalg.norm(d)
    for i, name in enumerate(s.names):
        if name in own:
            continue
        t = intersect_primitive(prm[i], o, d)[0]
        if 0.0 < t < dist - 0.01:
            return False
    return True


def test_markers_on_unoccluded_parts_project_inside_the_mask():
    """'Inside' = the marker's pixel (rounded) is within 1 px (3×3) of a mask pixel."""
    rig = small_rig((240, 135))
    specs = _marker_specs(SHAPE)
    inside = total = 0
    poses = [walking_pose(ph, yaw) for ph, yaw in ((0.0, 0.0), (1.3, 0.8), (2.5, -1.2),
                                                   (4.0, 2.5), (5.2, 0.3))]
    poses.append((zero_pose(SHAPE.standing_pelvis_height()), np.zeros(7)))
    for q, e in poses:
        s = build_surface(SHAPE, q, e, APPEAR)
        m = surface_markers(SHAPE, q, e)
        fr = render_frame(rig, s, plates(rig), EXACT, np.random.default_rng(0))
        for c, cam in enumerate(rig):
            uv = cam.project(m)
            H, W = cam.height, cam.width
            pad = np.pad(fr.masks[c, :H, :W], 1)
            near = np.zeros_like(pad)
            for dv in (-1, 0, 1):
                for du in (-1, 0, 1):
                    near |= np.roll(np.roll(pad, dv, 0), du, 1)
            for k, (_, _, _, _, own) in enumerate(specs):
                u, v = np.round(uv[k]).astype(int)
                if not (0 <= u < W and 0 <= v < H) or not _visible(s, cam, m[k], own):
                    continue
                total += 1
                inside += bool(near[v + 1, u + 1])
    assert total > 500
    assert inside / total >= 0.99, (inside, total)


def test_same_seed_same_bytes_different_seed_differs():
    rig = small_rig((160, 90), n=2)
    q, e = walking_pose(2.0)
    s = build_surface(SHAPE, q, e, random_appearance(np.random.default_rng(3)))
    bgs = make_backgrounds(rig, np.random.default_rng(1), None)
    a = render_frame(rig, s, bgs, RenderSettings(), np.random.default_rng(7))
    b = render_frame(rig, s, bgs, RenderSettings(), np.random.default_rng(7))
    c = render_frame(rig, s, bgs, RenderSettings(), np.random.default_rng(8))
    for k in range(len(rig)):
        assert a.images[k].tobytes() == b.images[k].tobytes()
        assert a.images[k].tobytes() != c.images[k].tobytes()
    assert np.array_equal(a.masks, c.masks)          # truth does not depend on the noise
    # the noise has the asked standard deviation
    quiet = render_frame(rig, s, bgs, RenderSettings(noise_sigma=0.0),
                         np.random.default_rng(7))
    diff = a.images[0].astype(float) - quiet.images[0]
    assert abs(diff.std() - 2.0) < 0.1 and abs(diff.mean()) < 0.1


def test_render_cache_changes_nothing_but_the_time():
    rig = small_rig((160, 90), n=2)
    q, e = walking_pose(1.0)
    s = build_surface(SHAPE, q, e, random_appearance(np.random.default_rng(3)))
    cache = RenderCache()
    bgs = make_backgrounds(rig, np.random.default_rng(1), None, cache)
    assert bgs[1].tobytes() == make_backgrounds(rig, np.random.default_rng(1), None)[1].tobytes()
    st = RenderSettings(occluders=(Box((0.8, -0.3, 0.0), (1.2, 0.3, 1.0)),))
    fresh = render_frame(rig, s, bgs, st, np.random.default_rng(7))
    for _ in range(2):                               # cold, then warm
        kept = render_frame(rig, s, bgs, st, np.random.default_rng(7), cache=cache)
        for k in range(len(rig)):
            assert kept.images[k].tobytes() == fresh.images[k].tobytes()
        assert np.array_equal(kept.masks, fresh.masks)
        assert np.array_equal(kept.shadow, fresh.shadow)
    assert cache.rays(rig[0]) is cache.rays(rig[0])
    np.testing.assert_array_equal(cache.rays(rig[1]), camera_rays(rig[1]))


def test_shadow_on_off_and_darker():
    rig = small_rig((160, 90))
    q, e = walking_pose(0.4)
    s = build_surface(SHAPE, q, e, APPEAR)
    base = dict(noise_sigma=0.0, blur_sigma=0.0)
    on = render_frame(rig, s, plates(rig), RenderSettings(shadows=True, **base),
                      np.random.default_rng(0))
    off = render_frame(rig, s, plates(rig), RenderSettings(shadows=False, **base),
                       np.random.default_rng(0))
    assert on.shadow.sum() > 100
    assert not off.shadow.any()
    for k in range(len(rig)):
        sh = on.shadow[k]
        if not sh.any():
            continue
        lum_on = on.images[k][sh].astype(int).sum(axis=1)
        lum_off = off.images[k][sh].astype(int).sum(axis=1)
        assert np.all(lum_on < lum_off)
        assert lum_on.mean() < 0.75 * lum_off.mean()


def test_part_labels_legs_low_skin_on_face_and_hands():
    rig = small_rig((240, 135))
    q, e = walking_pose(1.1, yaw=0.4)
    s = build_surface(SHAPE, q, e, Appearance(sleeve=1.0))      # long sleeves: skin = face,
    fr = render_frame(rig, s, plates(rig), EXACT, np.random.default_rng(0))   # neck, hands
    F = piece_frames(SHAPE, q, e)
    head = F["head"][:3, 3] + F["head"][:3, 2] * 0.1
    hands = [F[f"hand_{x}"][:3, :3] @ (0, 0, -0.09) + F[f"hand_{x}"][:3, 3] for x in "lr"]
    assert fr.depth is not None
    seen_face = seen_hand = False
    for c, cam in enumerate(rig):
        rays = camera_rays(cam)
        dep = fr.depth[c, : cam.height, : cam.width]
        lab = fr.parts[c, : cam.height, : cam.width]
        X = cam.center + dep[..., None] * rays
        legs = X[lab == PartLabel.LEGS]
        assert legs.size and np.all(legs[:, 2] < q[DOF["pelvis_tz"]] + 0.09)
        skin = X[lab == PartLabel.SKIN]
        d_head = np.linalg.norm(skin - head, axis=1)
        d_hand = np.min([np.linalg.norm(skin - h, axis=1) for h in hands], axis=0)
        assert np.all((d_head < 0.2) | (d_hand < 0.15))
        seen_face |= bool(np.any(d_head < 0.2))
        seen_hand |= bool(np.any(d_hand < 0.15))
        assert np.any(lab == PartLabel.REST)
    assert seen_face and seen_hand


# --------------------------------------------------------------------------- backgrounds
def test_procedural_room_backgrounds():
    rig = small_rig((160, 90), n=2)
    a = make_backgrounds(rig, np.random.default_rng(4), None)
    b = make_backgrounds(rig, np.random.default_rng(4), Path("/nonexistent/photos"))
    assert [x.shape for x in a] == [(90, 160, 3)] * 2
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    assert all(x.std() > 5 for x in a)                      # textured, not flat


@pytest.mark.skipif(not PHOTOS.is_dir(), reason=f"shared background photos absent ({PHOTOS})")
def test_photo_backgrounds_exclude_people_and_differ_per_camera():
    names = {p.name for p in list_photos(PHOTOS)}
    assert names and not (names & PHOTOS_WITH_PEOPLE)
    assert "basketball1.png" not in names
    rig = small_rig((320, 180))
    bgs = make_backgrounds(rig, np.random.default_rng(0), PHOTOS)
    assert [x.shape for x in bgs] == [(180, 320, 3)] * 4
    for i in range(4):
        for j in range(i + 1, 4):
            assert not np.array_equal(bgs[i], bgs[j])
