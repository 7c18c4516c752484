"""Live view of a tracking run: an MJPEG stream of the fitted model over every view.

``swarmcap track … --live PORT`` serves, on ``http://127.0.0.1:PORT/`` while it tracks:

- ``/``: a page that shows the stream (any browser);
- ``/stream``: ``multipart/x-mixed-replace`` JPEG frames (MJPEG: browsers, VLC, ffplay,
  OpenCV's ``VideoCapture("http://…/stream")``);
- ``/frame.jpg``: the latest frame alone; ``/status``: JSON ``{"frame", "frames_shown",
  "tracked_fps"}``.

The tracker only hands over references (:meth:`LiveView.update`: no drawing, no copy); a
picture is drawn and encoded in the server's thread, when a client asks and at most
``max_fps`` times a second, so a view nobody watches costs nothing and one being watched
does not hold up the tracking thread beyond the CPU it takes on the machine.  The server
listens on the loopback interface only unless another ``host`` is given.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from types import TracebackType

import cv2
import numpy as np
from numpy.typing import NDArray

from swarmcap.body import BodyShape
from swarmcap.camera import Rig
from swarmcap.config import check_range
from swarmcap.errors import InputError

PORTS = (0, 65535)
"""TCP ports (0: any free one)."""

PAGE = b"""<!doctype html><html><head><meta charset="utf-8"><title>swarmcap live</title>
<style>body{background:#111;color:#ddd;font:14px sans-serif;margin:0;text-align:center}
img{max-width:100%;max-height:95vh}</style></head><body>
<div>swarmcap &mdash; live view (<span id="s">connecting</span>)</div>
<img src="/stream" alt="live view">
<script>setInterval(()=>fetch('/status').then(r=>r.json()).then(j=>{
document.getElementById('s').textContent='frame '+j.frame+', '+j.tracked_fps.toFixed(1)+
' frames/s tracked'}).catch(()=>{}),1000)</script></body></html>"""


@dataclass(frozen=True)
class _Frame:
    seq: int  # update count: passes on rebuilt plates track frame 0 … again
    t: int
    images: Sequence[NDArray[np.uint8] | None]
    pose: NDArray[np.float64]
    rig: Rig
    shape: BodyShape


class LiveView:
    """An MJPEG server of the latest tracked frame (see the module docstring).

    Parameters
    ----------
    port : int
        TCP port (0: any free one; :attr:`url` says which).
    host : str
        Interface to listen on (default the loopback only).
    max_fps : float
        Most pictures drawn per second, per stream.
    tile_width : int
        Width [px] of each view in the mosaic.
    quality : int
        JPEG quality 1–100.

    Raises
    ------
    InputError
        When the port cannot be opened (in use, not allowed).
    """

    def __init__(self, port: int = 8080, host: str = "127.0.0.1", max_fps: float = 15.0,
                 tile_width: int = 480, quality: int = 80) -> None:
        self.max_fps, self.tile_width, self.quality = float(max_fps), int(tile_width), int(quality)
        self._lock = threading.Condition()
        self._latest: _Frame | None = None
        self._jpeg: tuple[int, int, bytes] | None = None  # (seq, frame, JPEG)
        self._seq = 0
        self._times: list[float] = []
        self.frames_shown = 0
        self._closed = False
        view = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, format: str, *args: object) -> None:  # quiet
                return None

            def do_GET(self) -> None:  # noqa: N802 - http.server's name
                path = self.path.split("?", 1)[0]
                if path == "/":
                    self._send(200, "text/html; charset=utf-8", PAGE)
                elif path == "/status":
                    self._send(200, "application/json", json.dumps(view.status()).encode())
                elif path == "/frame.jpg":
                    got = view.jpeg(wait=0.5)
                    if got is None:
                        self._send(503, "text/plain", b"no frame tracked yet\n")
                    else:
                        self._send(200, "image/jpeg", got[2])
                elif path == "/stream":
                    self._stream()
                else:
                    self._send(404, "text/plain", b"not found: try / or /stream\n")

            def _send(self, code: int, kind: str, body: bytes) -> None:
                self.send_response(code)
                self.send_header("Content-Type", kind)
                self.send_header("Content-Length", str(len(body)))
                self.send_header("Cache-Control", "no-store")
                self.end_headers()
                self.wfile.write(body)

            def _stream(self) -> None:
                self.send_response(200)
                self.send_header("Content-Type", "multipart/x-mixed-replace; boundary=frame")
                self.send_header("Cache-Control", "no-store")
                self.end_headers()
                last = 0
                try:
                    while not view._closed:
                        t0 = time.monotonic()
                        got = view.jpeg(wait=1.0, newer_than=last)
                        if got is None:
                            continue
                        last, _, data = got
                        self.wfile.write(b"--frame\r\nContent-Type: image/jpeg\r\n"
                                         + f"Content-Length: {len(data)}\r\n\r\n".encode()
                                         + data + b"\r\n")
                        self.wfile.flush()
                        pause = 1.0 / view.max_fps - (time.monotonic() - t0)
                        if pause > 0:
                            time.sleep(pause)
                except (BrokenPipeError, ConnectionResetError):
                    return

        check_range("port", port, PORTS, option="--live", integer=True)
        try:
            self._server = ThreadingHTTPServer((host, int(port)), Handler)
        except OSError as exc:
            why = exc.strerror or str(exc)
            raise InputError(f"--live {port}: cannot listen on {host}:{port} ({why}); choose "
                             "another port") from None
        self._server.daemon_threads = True
        self._thread = threading.Thread(target=self._server.serve_forever,
                                        name="swarmcap-live", daemon=True)
        self._thread.start()

    @property
    def url(self) -> str:
        """``http://host:port/`` of the page."""
        host, port = self._server.server_address[:2]
        name = host.decode() if isinstance(host, bytes) else str(host)
        return f"http://{name}:{int(port)}/"

    def update(self, t: int, images: Sequence[NDArray[np.uint8] | None],
               pose: NDArray[np.float64], rig: Rig, shape: BodyShape) -> None:
        """Frame ``t`` was tracked: its images (``rig`` order, None where unreadable), pose
        ``(26,)`` [m, rad], the cameras of those images and the body.  Keeps references only
        (the caller must not modify them)."""
        with self._lock:
            self._seq += 1
            self._latest = _Frame(self._seq, int(t), images, pose, rig, shape)
            self._times = [*self._times[-29:], time.monotonic()]
            self._lock.notify_all()

    def status(self) -> dict[str, float | int]:
        """``frame`` (latest tracked, −1 before any), ``frames_shown`` (pictures drawn) and
        ``tracked_fps`` (over the last 30 frames)."""
        with self._lock:
            ts = list(self._times)
            t = self._latest.t if self._latest is not None else -1
        fps = (len(ts) - 1) / (ts[-1] - ts[0]) if len(ts) >= 2 and ts[-1] > ts[0] else 0.0
        return {"frame": t, "frames_shown": self.frames_shown, "tracked_fps": fps}

    def jpeg(self, wait: float = 0.0, newer_than: int = 0) -> tuple[int, int, bytes] | None:
        """``(update, frame, JPEG bytes)`` of the latest tracked frame, drawn now if not yet;
        waits up to ``wait`` s for an update after number ``newer_than`` (updates count from
        1, across passes); None when there is none."""
        deadline = time.monotonic() + wait
        with self._lock:
            while (self._latest is None or self._latest.seq <= newer_than) and not self._closed:
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._lock.wait(left)
            if self._latest is None or self._latest.seq <= newer_than:
                return None
            latest = self._latest
            cached = self._jpeg
        if cached is not None and cached[0] == latest.seq:
            return cached
        data = self._draw(latest)
        with self._lock:
            self._jpeg = (latest.seq, latest.t, data)
            self.frames_shown += 1
        return latest.seq, latest.t, data

    def _draw(self, f: _Frame) -> bytes:
        from swarmcap.report.overlay import overlay_views

        imgs = [im if im is not None else np.zeros((cam.height, cam.width, 3), np.uint8)
                for im, cam in zip(f.images, f.rig, strict=True)]
        mosaic = overlay_views(imgs, f.rig, f.shape, np.asarray(f.pose, np.float64),
                               tile_width=self.tile_width, label=f"#{f.t}", crop=False)
        ok, enc = cv2.imencode(".jpg", mosaic, [cv2.IMWRITE_JPEG_QUALITY, self.quality])
        return enc.tobytes() if ok else b""

    def close(self) -> None:
        """Stop the server (open streams end)."""
        with self._lock:
            self._closed = True
            self._lock.notify_all()
        self._server.shutdown()
        self._server.server_close()

    def __enter__(self) -> LiveView:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()
