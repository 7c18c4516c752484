"""The lost-person checks drawn on bounding boxes (swarmcap.track.lost) equal the full-image
statement: silhouette agreement (IoU per camera) and limb support."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from conftest import gait_capture
from swarmcap.body import SEGMENTS
from swarmcap.cues import CueExtractor
from swarmcap.cues.skin import segment_masks
from swarmcap.io.capture import open_capture
from swarmcap.track.lost import LIMB_SEGMENTS, limb_support, silhouette_agreement


def _iou_full(rig, shape, cues, pose):  # type: ignore[no-untyped-def]
    out = []
    for c, cam in enumerate(rig):
        if not cues.valid[c]:
            out.append(float("nan"))
            continue
        w, h = (int(v) for v in cues.sizes[c])
        m, fg = segment_masks(cam, pose, shape, SEGMENTS)[:h, :w], cues.fg[c][:h, :w]
        union = int((m | fg).sum())
        out.append(float((m & fg).sum()) / union if union else float("nan"))
    return out


def _support_full(rig, shape, cues, pose):  # type: ignore[no-untyped-def]
    out = {}
    for limb, (distal, _) in LIMB_SEGMENTS.items():
        vals = []
        for c in np.flatnonzero(cues.valid):
            m = segment_masks(rig[int(c)], pose, shape, (distal,))
            if m.sum() >= 9:
                vals.append(float((cues.fg[int(c)][: m.shape[0], : m.shape[1]] & m).sum())
                            / int(m.sum()))
        out[limb] = float(np.mean(vals)) if vals else 1.0
    return out


def test_box_checks_equal_the_full_image_statement(tmp_path: Path) -> None:
    cap = open_capture(gait_capture(tmp_path / "cap", 4, (240, 135), 3))
    ext = CueExtractor.from_capture(cap)
    truth = cap.truth_poses()
    assert truth is not None
    rng = np.random.default_rng(0)
    for i in range(4):
        cues = ext(i, cap.frames(i), truth[i])
        for k in range(6):
            p = truth[i] + rng.normal(0.0, 0.15, 26) * (k > 0)
            p[0] += 1.5 * (k == 4)   # half out of some views
            p[1] -= 6.0 * (k == 5)   # out of every view
            np.testing.assert_array_equal(silhouette_agreement(cap.rig, cap.shape, cues, p),
                                          _iou_full(cap.rig, cap.shape, cues, p))
            assert limb_support(cap.rig, cap.shape, cues, p) == _support_full(
                cap.rig, cap.shape, cues, p)
