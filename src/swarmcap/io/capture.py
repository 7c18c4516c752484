"""Capture folders (layout of DESIGN.md "Capture folder"): read them, and write their TOML files.

::

    capture/
      capture.toml          [capture] fps, n_frames, cameras, footage, seed, generator, version
                            [subject] height [m], mass [kg], sex, [subject.shape] overrides [m]
                            [motion] source, ...   (synthetic captures)
      calibration.toml      Pose2Sim Calib.toml (required)
      background/<cam>.png  clean plates (optional)
      images/<cam>/000000.png …   or   videos/<cam>.mp4
      initial_pose.toml     [pose] the 26 DOF by name, m / rad (optional)
      truth/                synthetic ground truth (optional): poses.csv, markers.trc/.c3d,
                            masks/<cam>/NNNNNN.png, parts/<cam>/…, shadow/<cam>/…,
                            visibility.csv, recorded_markers.trc

A real capture needs only ``calibration.toml`` and the footage; ``capture.toml`` may be missing
(then subject height 1.75 m, fps from the video or 24, cameras from the calibration) and every
``truth_*`` accessor returns None.
"""

from __future__ import annotations

import csv
import io
import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import tomli_w
from numpy.typing import NDArray

from swarmcap.body import DOF_NAMES, N_DOF, SEG, BodyShape, shape_from_height
from swarmcap.camera import Rig
from swarmcap.errors import InputError
from swarmcap.io.calibration import atomic_write_bytes
from swarmcap.io.images import FrameSource, ImageSequence, VideoFile, frame_name, read_image
from swarmcap.io.poses import read_poses_csv

if TYPE_CHECKING:
    from swarmcap.io.markers import MarkerData

FloatArray = NDArray[np.float64]

CAPTURE_TOML = "capture.toml"
CALIBRATION_TOML = "calibration.toml"
INITIAL_POSE_TOML = "initial_pose.toml"
DEFAULT_FPS = 24.0


@dataclass(frozen=True, eq=False)
class CaptureInfo:
    """What ``capture.toml`` says (defaults for a folder without one).

    Attributes
    ----------
    height : float
        Subject stature [m].
    mass : float or None
        Subject mass [kg].
    sex : str
        ``"male"`` or ``"female"`` (which anthropometric table).
    shape_overrides : mapping
        Named lengths / breadths [m] for :func:`~swarmcap.body.shape_from_height`.
    fps : float
        Frame rate [Hz].
    cameras : tuple of str
        Camera names in capture order.
    n_frames : int or None
        Number of frames, when stated.
    footage : str
        ``"images"`` or ``"videos"``.
    seed : int or None
        Generator seed (synthetic captures).
    generator, version : str
        What made the capture.
    motion_source : str
        The motion that drove a synthetic capture.
    tables : mapping
        The whole parsed file, for settings other modules own (e.g. ``[tracker]``).
    """

    height: float = 1.75
    mass: float | None = None
    sex: str = "male"
    shape_overrides: Mapping[str, float] = field(default_factory=dict)
    fps: float = DEFAULT_FPS
    cameras: tuple[str, ...] = ()
    n_frames: int | None = None
    footage: str = "images"
    seed: int | None = None
    generator: str = ""
    version: str = ""
    motion_source: str = ""
    tables: Mapping[str, Any] = field(default_factory=dict)

    def shape(self) -> BodyShape:
        """The subject's cuboid body."""
        return shape_from_height(self.height, self.mass, self.sex, dict(self.shape_overrides))


_SHAPE_KINDS = {"pelvis": "pelvis", "torso": "torso", "head": "head", "upper_arm": "upper_arm_l",
                "forearm": "forearm_l", "thigh": "thigh_l", "shin": "shin_l"}


def shape_overrides(shape: BodyShape, sex: str = "male", mass: float | None = None,
                    ) -> dict[str, float]:
    """The overrides that rebuild ``shape`` with :func:`shape_from_height` (only differences).

    Raises
    ------
    ValueError
        If ``shape`` cannot be expressed as height + overrides (custom cuboid offsets).
    """
    ref = shape_from_height(shape.height, mass, sex)
    out: dict[str, float] = {}
    for k, v in shape.lengths.items():
        if not math.isclose(float(v), float(ref.lengths[k]), rel_tol=0, abs_tol=1e-12):
            out[k] = float(v)
    ext = shape.box_hi - shape.box_lo
    ref_ext = ref.box_hi - ref.box_lo
    for kind, seg in _SHAPE_KINDS.items():
        i = SEG[seg]
        if abs(ext[i, 1] - ref_ext[i, 1]) > 1e-12:
            out[f"{kind}_breadth"] = float(ext[i, 1])
        if abs(ext[i, 0] - ref_ext[i, 0]) > 1e-12:
            out[f"{kind}_depth"] = float(ext[i, 0])
    back = shape_from_height(shape.height, mass, sex, out)
    if not (np.allclose(back.offsets, shape.offsets, atol=1e-9)
            and np.allclose(back.box_lo, shape.box_lo, atol=1e-9)
            and np.allclose(back.box_hi, shape.box_hi, atol=1e-9)):
        raise ValueError("body shape is not expressible as height + shape overrides")
    return out


def capture_toml_text(info: CaptureInfo, sections: Mapping[str, Mapping[str, Any]] | None = None,
                      ) -> str:
    """Text of a ``capture.toml`` for ``info`` plus further tables (``[motion]``, ``[render]``)."""
    cap: dict[str, Any] = {"fps": float(info.fps), "cameras": list(info.cameras),
                           "footage": info.footage}
    if info.n_frames is not None:
        cap["n_frames"] = int(info.n_frames)
    if info.seed is not None:
        cap["seed"] = int(info.seed)
    if info.generator:
        cap["generator"] = info.generator
    if info.version:
        cap["version"] = info.version
    subj: dict[str, Any] = {"height": float(info.height), "sex": info.sex}
    if info.mass is not None:
        subj["mass"] = float(info.mass)
    if info.shape_overrides:
        subj["shape"] = {k: float(v) for k, v in sorted(info.shape_overrides.items())}
    data: dict[str, Any] = {"capture": cap, "subject": subj}
    motion = dict((sections or {}).get("motion", {}))
    if info.motion_source and "source" not in motion:
        motion["source"] = info.motion_source
    if motion:
        data["motion"] = motion
    for k, v in (sections or {}).items():
        if k != "motion":
            data[k] = dict(v)
    head = ("# swarmcap capture: subject height/mass in m/kg, shape overrides in m, fps in Hz\n")
    return head + tomli_w.dumps(data)


def write_capture_toml(path: str | os.PathLike[str], info: CaptureInfo,
                       sections: Mapping[str, Mapping[str, Any]] | None = None) -> None:
    """Write ``capture.toml`` atomically."""
    atomic_write_bytes(path, capture_toml_text(info, sections).encode("utf-8"))


def initial_pose_text(pose: FloatArray, comment: str = "") -> str:
    """``initial_pose.toml`` text: ``[pose]`` with the 26 DOF by name and unit comments."""
    from swarmcap.body import DOFS

    q = np.asarray(pose, dtype=np.float64).reshape(-1)
    if q.shape != (N_DOF,):
        raise ValueError(f"initial pose must have shape ({N_DOF},), got {q.shape}")
    lines = ["# initial pose: the tracker's 26 DOF (pelvis translation in m, angles in rad)"]
    if comment:
        lines.append(f"# {comment}")
    lines.append("[pose]")
    for d, v in zip(DOFS, q, strict=True):
        lines.append(f"{d.name} = {float(v)!r}  # {d.unit}")
    return "\n".join(lines) + "\n"


def read_initial_pose(path: str | os.PathLike[str]) -> FloatArray:
    """Read ``initial_pose.toml`` → ``(26,)`` (m, rad); every DOF must be present."""
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: not valid TOML: {exc}") from exc
    tbl = data.get("pose", data)
    q = np.empty(N_DOF)
    for i, name in enumerate(DOF_NAMES):
        if name not in tbl:
            raise InputError(f"{p}: field {name!r} missing in [pose]")
        try:
            q[i] = float(tbl[name])
        except (TypeError, ValueError) as exc:
            raise InputError(f"{p}: field {name!r}: expected a number, got {tbl[name]!r}") from exc
    if not np.all(np.isfinite(q)):
        raise InputError(f"{p}: NaN or infinite value in [pose]")
    return q


class Capture:
    """A capture folder (see the module docstring).

    Attributes
    ----------
    root : Path
    info : CaptureInfo
    rig : Rig
        Cameras in ``info.cameras`` order.
    shape : BodyShape
    n_frames : int
    """

    def __init__(self, root: Path, info: CaptureInfo, rig: Rig, sources: list[FrameSource]):
        self.root = root
        self.info = info
        self.rig = rig
        self.shape = info.shape()
        self._sources = sources
        self.n_frames = sources[0].n_frames

    # -------------------------------------------------------------- footage
    def _cam(self, cam: int | str) -> int:
        if isinstance(cam, str):
            try:
                return self.rig.names.index(cam)
            except ValueError:
                raise InputError(f"{self.root}: no camera {cam!r}; cameras are "
                                 f"{self.rig.names}") from None
        if not (0 <= int(cam) < len(self.rig)):
            raise InputError(f"{self.root}: camera index {cam} out of range 0..{len(self.rig) - 1}")
        return int(cam)

    def frame(self, cam: int | str, i: int) -> NDArray[np.uint8]:
        """Frame ``i`` of camera ``cam`` (index or name) → ``(H, W, 3)`` uint8 BGR."""
        c = self._cam(cam)
        img = self._sources[c].read(int(i))
        w, h = self.rig[c].size
        if img.shape[:2] != (h, w):
            raise InputError(f"{self.root}: camera {self.rig[c].name!r} frame {i}: image is "
                             f"{img.shape[1]}×{img.shape[0]}, calibration says {w}×{h}")
        return img

    def frames(self, i: int) -> list[NDArray[np.uint8]]:
        """Frame ``i`` of every camera, in rig order."""
        return [self.frame(c, i) for c in range(len(self.rig))]

    def background(self, cam: int | str) -> NDArray[np.uint8] | None:
        """Clean plate of camera ``cam`` (``background/<cam>.png``), or None."""
        c = self._cam(cam)
        p = self.root / "background" / f"{self.rig[c].name}.png"
        if not p.is_file():
            return None
        img = read_image(p)
        w, h = self.rig[c].size
        if img.shape[:2] != (h, w):
            raise InputError(f"{p}: background is {img.shape[1]}×{img.shape[0]}, calibration "
                             f"says {w}×{h}")
        return img

    @cached_property
    def initial_pose(self) -> FloatArray | None:
        """``initial_pose.toml`` → (26,) (m, rad), or None."""
        p = self.root / INITIAL_POSE_TOML
        return read_initial_pose(p) if p.is_file() else None

    # -------------------------------------------------------------- truth
    def truth_poses(self) -> FloatArray | None:
        """``truth/poses.csv`` → (T, 26) (m, rad), or None."""
        p = self.root / "truth" / "poses.csv"
        return read_poses_csv(p)[1] if p.is_file() else None

    def truth_extra(self) -> FloatArray | None:
        """The ``extra_*`` columns of ``truth/poses.csv`` → (T, 6) (rad), or None."""
        p = self.root / "truth" / "poses.csv"
        return read_poses_csv(p)[2] if p.is_file() else None

    def truth_markers(self) -> MarkerData | None:
        """The 39 Plug-in Gait virtual markers on the true body (``truth/markers.trc``)."""
        from swarmcap.io.markers import read_c3d, read_trc

        trc = self.root / "truth" / "markers.trc"
        if trc.is_file():
            return read_trc(trc)
        c3d = self.root / "truth" / "markers.c3d"
        return read_c3d(c3d) if c3d.is_file() else None

    def recorded_markers(self) -> MarkerData | None:
        """The markers that drove a marker-driven synthetic capture, or None."""
        from swarmcap.io.markers import read_trc

        p = self.root / "truth" / "recorded_markers.trc"
        return read_trc(p) if p.is_file() else None

    def _truth_image(self, kind: str, cam: int | str, i: int) -> NDArray[np.uint8] | None:
        c = self._cam(cam)
        p = self.root / "truth" / kind / self.rig[c].name / frame_name(int(i))
        if not p.is_file():
            return None
        img = read_image(p, grey=True)
        w, h = self.rig[c].size
        if img.shape != (h, w):
            raise InputError(f"{p}: {kind} image is {img.shape[1]}×{img.shape[0]}, calibration "
                             f"says {w}×{h}")
        return img

    def truth_mask(self, cam: int | str, i: int) -> NDArray[np.bool_] | None:
        """True body pixels ``(H, W)`` bool of camera ``cam``, frame ``i``, or None."""
        img = self._truth_image("masks", cam, i)
        return None if img is None else img > 127

    def truth_parts(self, cam: int | str, i: int) -> NDArray[np.uint8] | None:
        """True part labels ``(H, W)`` uint8 (0 bg, 1 legs, 2 skin, 3 rest), or None."""
        return self._truth_image("parts", cam, i)

    def truth_shadow(self, cam: int | str, i: int) -> NDArray[np.bool_] | None:
        """True cast-shadow pixels ``(H, W)`` bool, or None."""
        img = self._truth_image("shadow", cam, i)
        return None if img is None else img > 127

    def truth_visibility(self) -> NDArray[np.bool_] | None:
        """``truth/visibility.csv`` → ``(T, C)`` bool, True where the person is fully in view."""
        p = self.root / "truth" / "visibility.csv"
        if not p.is_file():
            return None
        rows = list(csv.reader(io.StringIO(p.read_text(encoding="utf-8"))))
        header = rows[0]
        cols = [header.index(n) for n in self.rig.names]
        return np.array([[r[c].strip() == "1" for c in cols] for r in rows[1:] if r], dtype=bool)

    def close(self) -> None:
        for s in self._sources:
            s.close()

    def __repr__(self) -> str:
        return (f"Capture({str(self.root)!r}, cameras={self.rig.names}, "
                f"n_frames={self.n_frames}, fps={self.info.fps:g})")


def _read_info(root: Path) -> CaptureInfo | None:
    p = root / CAPTURE_TOML
    if not p.is_file():
        return None
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{p}: not valid TOML: {exc}") from exc
    cap = data.get("capture", {})
    subj = data.get("subject", {})

    def num(tbl: Mapping[str, Any], key: str, table: str, default: Any) -> Any:
        v = tbl.get(key, default)
        if v is None:
            return None
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise InputError(f"{p}: field {table}.{key}: expected a number, got {v!r}")
        return v

    try:
        overrides = {str(k): float(v) for k, v in dict(subj.get("shape", {})).items()}
    except (TypeError, ValueError) as exc:
        raise InputError(f"{p}: field subject.shape: expected numbers in m: {exc}") from exc
    cams = cap.get("cameras", [])
    if not isinstance(cams, list) or not all(isinstance(c, str) for c in cams):
        raise InputError(f"{p}: field capture.cameras: expected a list of names, got {cams!r}")
    n_frames = num(cap, "n_frames", "capture", None)
    seed = num(cap, "seed", "capture", None)
    footage = str(cap.get("footage", ""))
    info = CaptureInfo(
        height=float(num(subj, "height", "subject", 1.75)),
        mass=None if subj.get("mass") is None else float(num(subj, "mass", "subject", None)),
        sex=str(subj.get("sex", "male")),
        shape_overrides=overrides,
        fps=float(num(cap, "fps", "capture", DEFAULT_FPS)),
        cameras=tuple(cams),
        n_frames=None if n_frames is None else int(n_frames),
        footage=footage,
        seed=None if seed is None else int(seed),
        generator=str(cap.get("generator", "")),
        version=str(cap.get("version", "")),
        motion_source=str(data.get("motion", {}).get("source", "")),
        tables=data,
    )
    if not info.fps > 0:
        raise InputError(f"{p}: field capture.fps must be positive, got {info.fps}")
    try:
        info.shape()
    except ValueError as exc:
        raise InputError(f"{p}: [subject]: {exc}") from exc
    return info


def open_capture(path: str | os.PathLike[str]) -> Capture:
    """Open a capture folder and check it.

    Checks: ``calibration.toml`` present and valid; every camera has its footage
    (``images/<cam>/`` or ``videos/<cam>.<ext>``); all cameras have the same number of frames
    (and ``capture.toml``'s ``n_frames`` when stated); frame sizes match the calibration.

    Raises
    ------
    InputError
        Naming the file, camera and frame that is wrong.
    """
    root = Path(path)
    if not root.is_dir():
        raise InputError(f"{root}: capture folder not found")
    calib = root / CALIBRATION_TOML
    if not calib.is_file():
        raise InputError(f"{calib}: calibration file missing (a capture folder needs "
                         f"{CALIBRATION_TOML})")
    from swarmcap.io.calibration import load_rig

    rig = load_rig(calib)
    info = _read_info(root)
    names = list(info.cameras) if info is not None and info.cameras else rig.names
    unknown = [n for n in names if n not in rig.names]
    if unknown:
        raise InputError(f"{root / CAPTURE_TOML}: camera {unknown[0]!r} is not in {calib} "
                         f"(cameras there: {rig.names})")
    rig = rig.subset(names)
    sources: list[FrameSource] = []
    for cam in rig:
        folder = root / "images" / cam.name
        vids = sorted((root / "videos").glob(f"{cam.name}.*")) if (root / "videos").is_dir() else []
        src: FrameSource
        if folder.is_dir():
            src = ImageSequence(folder, f"camera {cam.name!r}")
        elif vids:
            src = VideoFile(vids[0], f"camera {cam.name!r}")
        else:
            raise InputError(f"{root}: camera {cam.name!r}: no footage (expected "
                             f"images/{cam.name}/000000.png … or videos/{cam.name}.mp4)")
        w, h = src.size()
        if (w, h) != cam.size:
            raise InputError(f"{getattr(src, 'folder', getattr(src, 'path', root))}: camera "
                             f"{cam.name!r} frame 0: image is {w}×{h}, calibration says "
                             f"{cam.width}×{cam.height}")
        sources.append(src)
    counts = [s.n_frames for s in sources]
    if len(set(counts)) > 1:
        detail = ", ".join(f"{n}: {c}" for n, c in zip(rig.names, counts, strict=True))
        raise InputError(f"{root}: cameras have different frame counts ({detail})")
    if info is not None and info.n_frames is not None and info.n_frames != counts[0]:
        raise InputError(f"{root / CAPTURE_TOML}: n_frames = {info.n_frames}, but camera "
                         f"{rig.names[0]!r} has {counts[0]} frames")
    if info is None:
        fps = DEFAULT_FPS
        if isinstance(sources[0], VideoFile) and sources[0].fps > 0:
            fps = sources[0].fps
        footage = "videos" if isinstance(sources[0], VideoFile) else "images"
        info = CaptureInfo(fps=fps, cameras=tuple(rig.names), n_frames=counts[0],
                           footage=footage)
    return Capture(root, info, rig, sources)
