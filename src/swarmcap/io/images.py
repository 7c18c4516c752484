"""Image sequences and videos: deterministic PNG writing, cached frame reading.

- :func:`encode_png` / :func:`write_png`: OpenCV PNG encoding (deterministic for equal
  pixels and compression level) written atomically;
- :func:`read_image`: one image file → array, with an :class:`InputError` naming the file;
- :class:`ImageSequence` (``<dir>/000000.png`` …) and :class:`VideoFile` (``.mp4`` etc. via
  ``cv2.VideoCapture``; sequential reads are cheap, random access seeks);
- :class:`VideoWriter`: mp4v video written to a temporary file and renamed on close.

Images are OpenCV arrays: ``(H, W, 3) uint8 BGR`` colour or ``(H, W) uint8`` grey.
"""

from __future__ import annotations

import os
import re
import tempfile
from collections import OrderedDict
from pathlib import Path

import cv2
import numpy as np
from numpy.typing import NDArray

from swarmcap.errors import InputError
from swarmcap.io.calibration import atomic_write_bytes
from swarmcap.io.text import check_regular_file, read_bytes

U8 = NDArray[np.uint8]

_FRAME_RE = re.compile(r"^(\d+)\.(png|jpe?g|bmp|tiff?)$", re.IGNORECASE)


def frame_name(i: int, ext: str = ".png") -> str:
    """Zero-based, 6-digit frame file name: ``frame_name(7) == "000007.png"``."""
    return f"{int(i):06d}{ext}"


def encode_png(image: U8, level: int = 1) -> bytes:
    """PNG bytes of a uint8 image (``(H, W)`` or ``(H, W, 3)`` BGR), zlib ``level`` 0-9.

    Huffman-only deflate: as fast as level 1 and smaller on noisy camera images."""
    img = np.ascontiguousarray(image)
    if img.dtype != np.uint8:
        raise ValueError(f"encode_png: expected uint8, got {img.dtype}")
    ok, buf = cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, int(level),
                                         cv2.IMWRITE_PNG_STRATEGY,
                                         cv2.IMWRITE_PNG_STRATEGY_HUFFMAN_ONLY])
    if not ok:  # pragma: no cover - OpenCV failure
        raise RuntimeError(f"PNG encoding failed for an image of shape {img.shape}")
    return buf.tobytes()


def write_png(path: str | os.PathLike[str], image: U8, level: int = 1) -> None:
    """Write ``image`` as PNG at ``path`` atomically (temp file + rename)."""
    atomic_write_bytes(path, encode_png(image, level))


def read_image(path: str | os.PathLike[str], grey: bool = False) -> U8:
    """Read an image file → ``(H, W, 3)`` BGR (or ``(H, W)`` when ``grey``) uint8.

    Raises
    ------
    InputError
        Missing, not a regular file, empty or not a decodable image (the message names it).
    """
    p = Path(path)
    data = np.frombuffer(read_bytes(p, "image"), dtype=np.uint8)
    if data.size == 0:
        raise InputError(f"{p}: not a readable image (the file is empty: 0 bytes)")
    try:
        img = cv2.imdecode(data, cv2.IMREAD_GRAYSCALE if grey else cv2.IMREAD_COLOR)
    except cv2.error:  # e.g. a header that promises more than OpenCV will allocate
        img = None
    if img is None:
        raise InputError(f"{p}: not a readable image")
    return np.asarray(img, dtype=np.uint8)


class ImageSequence:
    """Numbered images ``<folder>/NNNNNN.<ext>`` (zero-based, contiguous).

    Parameters
    ----------
    folder : path-like
    what : str
        Name used in messages (e.g. the camera).
    """

    def __init__(self, folder: str | os.PathLike[str], what: str = "") -> None:
        self.folder = Path(folder)
        self.what = what or str(self.folder)
        if not self.folder.is_dir():
            raise InputError(f"{self.folder}: image folder not found ({self.what})")
        found: dict[int, Path] = {}
        for f in self.folder.iterdir():
            m = _FRAME_RE.match(f.name)
            if m:
                found.setdefault(int(m.group(1)), f)
        if not found:
            raise InputError(f"{self.folder}: no numbered frames (000000.png …) ({self.what})")
        n = max(found) + 1
        missing = [i for i in range(n) if i not in found]
        if missing:
            raise InputError(f"{self.folder}: frame {missing[0]:06d} missing "
                             f"({len(missing)} of {n} missing) ({self.what})")
        self.files = [found[i] for i in range(n)]

    @property
    def n_frames(self) -> int:
        return len(self.files)

    def size(self) -> tuple[int, int]:
        """(width, height) of the first frame [px]."""
        h, w = self.read(0).shape[:2]
        return w, h

    def read(self, i: int) -> U8:
        """Frame ``i`` as ``(H, W, 3)`` BGR uint8."""
        if not (0 <= i < len(self.files)):
            raise InputError(f"{self.folder}: frame {i} out of range 0..{len(self.files) - 1} "
                             f"({self.what})")
        return read_image(self.files[i])

    def close(self) -> None:
        pass


COUNT_SLACK = 2
"""Frames a video's stated count may exceed the frames that decode (an estimate of the
container's) before :meth:`VideoFile.check_complete` takes it for a truncated file."""


class VideoFile:
    """A video read frame by frame with ``cv2.VideoCapture``.

    Reading frame ``i`` right after ``i - 1`` decodes one frame; other jumps seek (and fall
    back to reading forward from the start when seeking is unreliable).  The last few
    decoded frames are kept in a small cache.
    """

    def __init__(self, path: str | os.PathLike[str], what: str = "", cache: int = 4) -> None:
        self.path = Path(path)
        self.what = what or str(self.path)
        check_regular_file(self.path, f"video ({self.what})")
        if self.path.stat().st_size == 0:
            raise InputError(f"{self.path}: cannot open video: the file is empty, 0 bytes "
                             f"({self.what})")
        self._cap = cv2.VideoCapture(str(self.path))
        if not self._cap.isOpened():
            raise InputError(f"{self.path}: cannot open video: its container cannot be read "
                             "(damaged, not a video, or cut short: an MP4 copied or recorded "
                             f"only in part lacks its index, the 'moov' atom) ({self.what})")
        self._next = 0
        self._cache: OrderedDict[int, U8] = OrderedDict()
        self._cache_n = max(1, int(cache))
        n = int(self._cap.get(cv2.CAP_PROP_FRAME_COUNT))
        if n <= 0:  # some containers do not say: count by decoding
            n = 0
            while self._cap.grab():
                n += 1
            self._reopen()
        if n <= 0:
            raise InputError(f"{self.path}: cannot establish the number of frames: the "
                             f"container does not say and no frame decodes ({self.what})")
        self._n = n
        self.fps = float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)

    def check_complete(self) -> None:
        """Check that the video can be read to its end: its last frame decodes.

        A video cut short whose container states the frame count up front (an MP4 with its
        index first) opens, and its first frames decode; without this check the frames past
        the cut would be tracked as empty cues, each with a warning.  One seek and one
        decode; sequential reading then starts again from frame 0.  Containers that estimate
        their frame count from the duration (Matroska, WebM) may promise one or two frames
        too many: when one of the :data:`COUNT_SLACK` frames before the last decodes, the
        count is cut there, with a warning.

        Raises
        ------
        InputError
            Naming the file, the camera, the frame count and the last frame.
        """
        import warnings

        n = self._n
        for last in range(n - 1, max(-1, n - 2 - COUNT_SLACK), -1):
            try:
                self.read(last)
            except InputError:
                continue
            if last < n - 1:
                warnings.warn(f"{self.path}: the video says it has {n} frames, the last "
                              f"{n - 1 - last} do not decode; using its {last + 1} frames "
                              f"({self.what})", stacklevel=2)
                self._n = last + 1
            self._reopen()
            return
        raise InputError(f"{self.path}: the video says it has {n} frames, but its last frame "
                         f"({n - 1}) cannot be decoded: the file is truncated or damaged "
                         f"({self.what})")

    def _reopen(self) -> None:
        self._cap.release()
        self._cap = cv2.VideoCapture(str(self.path))
        self._next = 0

    @property
    def n_frames(self) -> int:
        return self._n

    def size(self) -> tuple[int, int]:
        """(width, height) [px] as the container says."""
        return (int(self._cap.get(cv2.CAP_PROP_FRAME_WIDTH)),
                int(self._cap.get(cv2.CAP_PROP_FRAME_HEIGHT)))

    def read(self, i: int) -> U8:
        """Frame ``i`` as ``(H, W, 3)`` BGR uint8."""
        i = int(i)
        if not (0 <= i < self._n):
            raise InputError(f"{self.path}: frame {i} out of range 0..{self._n - 1} ({self.what})")
        if i in self._cache:
            self._cache.move_to_end(i)
            return self._cache[i]
        if i != self._next:
            if i > self._next and i - self._next < 32:
                while self._next < i:
                    self._cap.grab()
                    self._next += 1
            else:
                self._cap.set(cv2.CAP_PROP_POS_FRAMES, i)
                if int(self._cap.get(cv2.CAP_PROP_POS_FRAMES)) != i:
                    self._reopen()
                    while self._next < i:
                        self._cap.grab()
                        self._next += 1
                self._next = i
        ok, raw = self._cap.read()
        if not ok or raw is None:
            raise InputError(f"{self.path}: cannot decode frame {i} ({self.what})")
        self._next = i + 1
        img: U8 = np.asarray(raw, dtype=np.uint8)
        self._cache[i] = img
        while len(self._cache) > self._cache_n:
            self._cache.popitem(last=False)
        return np.asarray(img, dtype=np.uint8)

    def close(self) -> None:
        self._cap.release()


FrameSource = ImageSequence | VideoFile


class VideoWriter:
    """Write BGR frames to an ``mp4v`` MP4 file, atomically (temp file renamed on close).

    MP4 is lossy: frames read back differ from the written ones by compression noise.
    """

    def __init__(self, path: str | os.PathLike[str], fps: float, size: tuple[int, int]) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.stem}.", suffix=self.path.suffix,
                                   dir=self.path.parent)
        os.close(fd)
        self._tmp = Path(tmp)
        self.size = (int(size[0]), int(size[1]))
        fourcc = cv2.VideoWriter.fourcc("m", "p", "4", "v")
        self._w = cv2.VideoWriter(str(self._tmp), fourcc, float(fps), self.size)
        if not self._w.isOpened():
            self._tmp.unlink(missing_ok=True)
            raise RuntimeError(f"{self.path}: OpenCV cannot write mp4v video here")

    def write(self, image: U8) -> None:
        h, w = image.shape[:2]
        if (w, h) != self.size:
            raise ValueError(f"{self.path}: frame size {(w, h)} differs from {self.size}")
        self._w.write(np.ascontiguousarray(image))

    def close(self) -> None:
        self._w.release()
        os.replace(self._tmp, self.path)

    def abort(self) -> None:
        self._w.release()
        self._tmp.unlink(missing_ok=True)

