"""The live view (swarmcap.report.live): an MJPEG stream of the tracked model on localhost."""

from __future__ import annotations

import json
import urllib.error
import urllib.request

import cv2
import numpy as np
import pytest

from swarmcap.body import shape_from_height, zero_pose
from swarmcap.camera import Rig, look_at
from swarmcap.errors import InputError
from swarmcap.report.live import LiveView


def _rig() -> Rig:
    cams = [look_at(f"c{k}", np.array([3.0 * np.cos(a), 3.0 * np.sin(a), 1.5]),
                    np.array([0.0, 0.0, 1.0]), (160, 90), 150.0)
            for k, a in enumerate((0.3, 1.9, 3.5, 5.1))]
    return Rig(tuple(cams))


def _get(url: str, timeout: float = 5.0) -> tuple[int, str, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=timeout) as r:
            return r.status, r.headers.get("Content-Type", ""), r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.headers.get("Content-Type", ""), e.read()


def test_live_view_serves_the_latest_frame_as_jpeg_and_mjpeg() -> None:
    rig, shape = _rig(), shape_from_height(1.75)
    images = [np.full((90, 160, 3), 40 * k, np.uint8) for k in range(4)]
    with LiveView(port=0) as live:
        assert live.url.startswith("http://127.0.0.1:")
        code, kind, body = _get(live.url)
        assert code == 200 and kind.startswith("text/html") and b"/stream" in body
        assert _get(live.url + "frame.jpg", timeout=10)[0] == 503  # nothing tracked yet
        pose = zero_pose(0.95)
        live.update(7, images, pose, rig, shape)
        code, kind, body = _get(live.url + "frame.jpg")
        assert code == 200 and kind == "image/jpeg"
        pic = cv2.imdecode(np.frombuffer(body, np.uint8), cv2.IMREAD_COLOR)
        assert pic is not None and pic.shape[1] == 2 * 480  # two tiles a row
        status = json.loads(_get(live.url + "status")[2])
        assert status["frame"] == 7 and status["frames_shown"] == 1
        live.update(8, [None, *images[1:]], pose, rig, shape)  # an unreadable view is black
        with urllib.request.urlopen(live.url + "stream", timeout=5) as r:
            assert r.headers["Content-Type"].startswith("multipart/x-mixed-replace")
            head = r.read(200)
        assert head.startswith(b"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: ")
        assert _get(live.url + "nothing")[0] == 404
        # a second pass tracks frame 0 again: it is still news to a stream
        seq = live.jpeg()
        assert seq is not None
        live.update(0, images, pose, rig, shape)
        got = live.jpeg(wait=1.0, newer_than=seq[0])
        assert got is not None and got[1] == 0


def test_live_view_on_a_port_in_use_is_a_clear_error() -> None:
    with LiveView(port=0) as live:
        port = int(live.url.rsplit(":", 1)[1].strip("/"))
        with pytest.raises(InputError, match=f"--live {port}: cannot listen"):
            LiveView(port=port)
