"""Capture folders (``docs/CONVENTIONS.md``, "Capture folder"): read them, write their TOML.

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
from swarmcap.io.text import given, parse_toml, read_text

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
    height_source : str
        Where ``height`` comes from: ``"capture.toml"``, ``"Config.toml"`` (Pose2Sim's
        ``participant_height``), another file (e.g. PARSEC's ``BodyShapeParameters.txt``),
        ``"given"`` (set in code: the default) or ``"default"``: nobody stated it, and only
        then the tracker estimates the body from the footage
        (:mod:`swarmcap.track.body_size`).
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
    height_source: str = "given"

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


def _did_you_mean(key: str, known: Any) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``known``, or ``""``."""
    import difflib

    close = difflib.get_close_matches(str(key), [str(k) for k in known], n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _load_toml(p: Path, what: str) -> dict[str, Any]:
    """Parse a TOML file; every failure (unreadable, not UTF-8, bad syntax) is an InputError."""
    return parse_toml(p, what)


_INITIAL_POSE_TOLERANCE = 1e-6
"""How far [m or rad] an ``initial_pose.toml`` value may lie outside its DOF's bounds (it is
clipped onto the bound); further out is an error."""


def read_initial_pose(path: str | os.PathLike[str]) -> FloatArray:
    """Read ``initial_pose.toml`` → ``(26,)`` (m, rad).

    The file holds a ``[pose]`` table (or top-level keys) with every one of the 26 DOF by name
    (:data:`swarmcap.body.DOF_NAMES`), pelvis translation in metres and angles in radians.

    Raises
    ------
    InputError
        Unreadable or invalid TOML; a missing or unknown DOF name (with a did-you-mean); a
        value that is not a number (booleans included), not finite, or outside the DOF's
        bounds (:data:`swarmcap.body.LOWER` / :data:`~swarmcap.body.UPPER`) by more than
        ``_INITIAL_POSE_TOLERANCE`` (1e-6 m or rad) (the message gives the bound and unit).
    """
    from swarmcap.body import DOFS

    p = Path(path)
    data = _load_toml(p, "initial pose")
    if "pose" in data:
        tbl = data["pose"]
        if not isinstance(tbl, dict):
            raise InputError(f"{p}: [pose] must be a table of the {N_DOF} DOF by name, got "
                             f"{type(tbl).__name__}")
        others = [k for k in data if k != "pose"]
        if others:
            raise InputError(f"{p}: unknown top-level key {others[0]!r} (an initial pose file "
                             f"holds only [pose]){_did_you_mean(others[0], ['pose'])}")
        where = f"{p}: [pose]"
    else:
        tbl, where = data, f"{p}:"
    for key in tbl:
        if key not in DOF_NAMES:
            raise InputError(f"{where} unknown DOF {key!r}{_did_you_mean(key, DOF_NAMES)}")
    missing = [n for n in DOF_NAMES if n not in tbl]
    if missing:
        raise InputError(f"{where} missing DOF {', '.join(missing[:6])}"
                         f"{' ...' if len(missing) > 6 else ''} (all {N_DOF} are needed)")
    q = np.empty(N_DOF)
    for i, d in enumerate(DOFS):
        v = tbl[d.name]
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise InputError(f"{where} {d.name}: expected a number in {d.unit}, got {v!r}")
        try:
            x = float(v)
        except OverflowError:
            x = math.inf
        if not math.isfinite(x):
            raise InputError(f"{where} {d.name}: expected a finite number in {d.unit}, "
                             f"got {v!r}")
        if not d.lower - _INITIAL_POSE_TOLERANCE <= x <= d.upper + _INITIAL_POSE_TOLERANCE:
            rng = f"{d.lower:.6g} to {d.upper:.6g} {d.unit}"
            if d.unit == "rad":
                rng += f" ({math.degrees(d.lower):.4g}° to {math.degrees(d.upper):.4g}°)"
            raise InputError(f"{where} {d.name} = {x:.6g} {d.unit} is outside its bounds "
                             f"{rng}")
        q[i] = min(max(x, d.lower), d.upper)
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
        self.layout: Any = None  # swarmcap.io.layouts.Layout, set by open_capture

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
        """Clean plate of camera ``cam`` (``background/<cam>.png``), or None without one.

        Raises
        ------
        InputError
            The plate is there but cannot be read (empty, not an image, not a regular file)
            or is not of the camera's size.
        """
        c = self._cam(cam)
        p = self.root / "background" / f"{self.rig[c].name}.png"
        if not given(p):
            return None
        try:
            img = read_image(p)
        except InputError as exc:
            raise InputError(f"camera {self.rig[c].name!r}: clean plate {exc} (remove it to "
                             "track without a plate)") from None
        w, h = self.rig[c].size
        if img.shape[:2] != (h, w):
            raise InputError(f"{p}: camera {self.rig[c].name!r}: clean plate is "
                             f"{img.shape[1]}×{img.shape[0]}, calibration says {w}×{h}")
        return img

    @cached_property
    def initial_pose(self) -> FloatArray | None:
        """``initial_pose.toml`` → (26,) (m, rad), or None."""
        p = self.root / INITIAL_POSE_TOML
        return read_initial_pose(p) if given(p) else None

    # -------------------------------------------------------------- truth
    def truth_poses(self) -> FloatArray | None:
        """``truth/poses.csv`` → (T, 26) (m, rad), or None."""
        p = self.root / "truth" / "poses.csv"
        return read_poses_csv(p)[1] if given(p) else None

    def truth_extra(self) -> FloatArray | None:
        """The renderer's extra freedoms from ``truth/poses.csv`` → (T, 7) (rad), or None.

        Columns in the order of :data:`swarmcap.synth.motion_record.EXTRA_DOFS`, found by
        name; one a file lacks is 0 (captures written before ``spine_lateral_bend`` existed
        carry six).
        """
        from swarmcap.synth.motion_record import EXTRA_DOFS

        p = self.root / "truth" / "poses.csv"
        if not given(p):
            return None
        _, poses, extra, names = read_poses_csv(p)
        out = np.zeros((poses.shape[0], len(EXTRA_DOFS)))
        for j, n in enumerate(names):
            if n in EXTRA_DOFS and extra is not None:
                out[:, EXTRA_DOFS.index(n)] = extra[:, j]
        return out

    def truth_markers(self) -> MarkerData | None:
        """The 39 Plug-in Gait virtual markers on the true body (``truth/markers.trc``)."""
        from swarmcap.io.markers import read_c3d, read_trc

        trc = self.root / "truth" / "markers.trc"
        if given(trc):
            return read_trc(trc)
        c3d = self.root / "truth" / "markers.c3d"
        return read_c3d(c3d) if given(c3d) else None

    def recorded_markers(self) -> MarkerData | None:
        """The markers that drove a marker-driven synthetic capture, or None."""
        from swarmcap.io.markers import read_trc

        p = self.root / "truth" / "recorded_markers.trc"
        return read_trc(p) if given(p) else None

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
        if not given(p):
            return None
        text = read_text(p, "visibility table")
        try:
            rows = list(csv.reader(io.StringIO(text)))
            header = rows[0]
            cols = [header.index(n) for n in self.rig.names]
            return np.array([[r[c].strip() == "1" for c in cols] for r in rows[1:] if r],
                            dtype=bool)
        except (OSError, UnicodeDecodeError, csv.Error, IndexError, ValueError) as exc:
            raise InputError(f"{p}: not a visibility table (a 'frame' column and one 0/1 column "
                             f"per camera {self.rig.names}): {type(exc).__name__}") from None

    def close(self) -> None:
        for s in self._sources:
            s.close()

    def __repr__(self) -> str:
        return (f"Capture({str(self.root)!r}, cameras={self.rig.names}, "
                f"n_frames={self.n_frames}, fps={self.info.fps:g})")


_INFO_KEYS: dict[str, tuple[str, ...]] = {
    "capture": ("fps", "cameras", "n_frames", "footage", "seed", "generator", "version"),
    "subject": ("height", "sex", "mass", "shape"),
}
"""The keys ``capture.toml``'s own tables may hold (what :func:`capture_toml_text` writes)."""
_OTHER_TABLES = ("motion", "render", "not_in_view", "tracker")
"""``capture.toml`` tables owned by other modules (kept in ``CaptureInfo.tables``, unchecked)."""


def _shape_override_keys() -> list[str]:
    lengths = sorted(shape_from_height(1.75).lengths)
    return lengths + [f"{k}_{w}" for k in _SHAPE_KINDS for w in ("breadth", "depth")]


def _info_number(p: Path, tbl: Mapping[str, Any], table: str, key: str, *, integer: bool = False,
                 lo: float | None = None, hi: float | None = None, unit: str = "") -> Any:
    """``tbl[key]`` checked as a number (None when absent)."""
    if key not in tbl:
        return None
    v = tbl[key]
    kind = "a whole number" if integer else "a number"
    ok = isinstance(v, int) if integer else isinstance(v, int | float)
    if isinstance(v, bool) or not ok:
        raise InputError(f"{p}: [{table}] {key}: expected {kind}{f' in {unit}' if unit else ''}"
                         f", got {v!r}")
    if not integer and not math.isfinite(float(v)):
        raise InputError(f"{p}: [{table}] {key}: expected a finite number, got {v!r}")
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        rng = (f"between {lo:g} and {hi:g}" if lo is not None and hi is not None
               else f"at least {lo:g}" if lo is not None else f"at most {hi:g}")
        raise InputError(f"{p}: [{table}] {key} must be {rng}{f' {unit}' if unit else ''}, "
                         f"got {v!r}")
    return v


def _read_info(root: Path) -> CaptureInfo | None:
    """``root/capture.toml`` → :class:`CaptureInfo` (None without the file).

    Raises
    ------
    InputError
        Naming the file, table and key: invalid TOML; an unknown table or key (with a
        did-you-mean; the tables other modules own, ``[motion]``, ``[render]``,
        ``[not_in_view]`` and ``[tracker]``, are not checked);
        wrong types; ``fps`` not positive; ``height`` outside 0.5-2.5 m; ``mass`` outside
        10-300 kg; ``sex`` not male/female; ``footage`` not images/videos; bad shape
        overrides.
    """
    p = root / CAPTURE_TOML
    if not p.exists():
        return None
    if not p.is_file():
        raise InputError(f"{p}: is not a file (a capture folder may hold a capture.toml "
                         "file, or none)")
    data = _load_toml(p, "capture info")
    known_tables = (*_INFO_KEYS, *_OTHER_TABLES)
    for key, val in data.items():
        if key not in known_tables:
            raise InputError(f"{p}: unknown {'table' if isinstance(val, dict) else 'key'} "
                             f"{'[' + key + ']' if isinstance(val, dict) else repr(key)} at the "
                             f"top level{_did_you_mean(key, known_tables)} (tables: "
                             f"{', '.join('[' + t + ']' for t in known_tables)})")
        if not isinstance(val, dict):
            raise InputError(f"{p}: [{key}] must be a table, got {key} = {val!r}")
    tabs: dict[str, dict[str, Any]] = {t: data.get(t, {}) for t in _INFO_KEYS}
    for table, keys in _INFO_KEYS.items():
        for key in tabs[table]:
            if key not in keys:
                raise InputError(f"{p}: [{table}] unknown key {key!r}"
                                 f"{_did_you_mean(key, keys)}")
    cap, subj = tabs["capture"], tabs["subject"]

    shape_tbl = subj.get("shape", {})
    if not isinstance(shape_tbl, dict):
        raise InputError(f"{p}: [subject] shape must be a table of lengths in m, got "
                         f"{shape_tbl!r}")
    known_shape = _shape_override_keys()
    overrides: dict[str, float] = {}
    for key in shape_tbl:
        if key not in known_shape:
            raise InputError(f"{p}: [subject.shape] unknown key {key!r}"
                             f"{_did_you_mean(key, known_shape)}")
        v = _info_number(p, shape_tbl, "subject.shape", key, unit="m")
        if not 0.0 < float(v) < 2.5:
            raise InputError(f"{p}: [subject.shape] {key} must be a length in m between 0 and "
                             f"2.5, got {v!r}")
        overrides[str(key)] = float(v)
    cams = cap.get("cameras", [])
    if not isinstance(cams, list) or not all(isinstance(c, str) and c.strip() for c in cams):
        raise InputError(f"{p}: [capture] cameras: expected a list of names, got {cams!r}")
    dup = sorted({c for c in cams if cams.count(c) > 1})
    if dup:
        raise InputError(f"{p}: [capture] cameras: {dup[0]!r} is listed twice")
    fps = _info_number(p, cap, "capture", "fps", lo=1e-9, hi=1e5, unit="Hz")
    n_frames = _info_number(p, cap, "capture", "n_frames", integer=True, lo=1)
    seed = _info_number(p, cap, "capture", "seed", integer=True)
    strings: dict[str, str] = {}
    for table, key in (("capture", "footage"), ("capture", "generator"),
                       ("capture", "version"), ("subject", "sex")):
        v = tabs[table].get(key)
        if v is not None and not isinstance(v, str):
            raise InputError(f"{p}: [{table}] {key}: expected text, got {v!r}")
        strings[key] = v or ""
    footage = strings["footage"]
    if footage and footage not in ("images", "videos"):
        raise InputError(f"{p}: [capture] footage must be 'images' or 'videos', got "
                         f"{footage!r}{_did_you_mean(footage, ('images', 'videos'))}")
    sex = strings["sex"].strip().lower() or "male"
    if sex not in ("male", "female"):
        raise InputError(f"{p}: [subject] sex must be 'male' or 'female', got "
                         f"{strings['sex']!r}")
    height = _info_number(p, subj, "subject", "height", lo=0.5, hi=2.5, unit="m")
    mass = _info_number(p, subj, "subject", "mass", lo=10.0, hi=300.0, unit="kg")
    motion = data.get("motion", {})
    info = CaptureInfo(
        height=1.75 if height is None else float(height),
        mass=None if mass is None else float(mass),
        sex=sex,
        shape_overrides=overrides,
        fps=DEFAULT_FPS if fps is None else float(fps),
        cameras=tuple(cams),
        n_frames=None if n_frames is None else int(n_frames),
        footage=footage,
        seed=None if seed is None else int(seed),
        generator=strings["generator"],
        version=strings["version"],
        motion_source=str(motion.get("source", "")),
        tables=data,
        height_source="default" if height is None else "capture.toml",
    )
    try:
        info.shape()
    except ValueError as exc:
        raise InputError(f"{p}: [subject]: {exc}") from exc
    return info


def open_capture(path: str | os.PathLike[str],
                 calibration: str | os.PathLike[str] | None = None) -> Capture:
    """Open a capture folder as users have it, in place, and check it.

    ``path`` is our capture folder, a Pose2Sim trial, a FreeMoCap recording or an anipose
    session (:mod:`swarmcap.io.layouts`; nothing in it is written).  Checks: the calibration
    is present and valid; every camera has its footage; the first frame of every camera can
    be read and its size matches the calibration (within 1 %, with one warning: then the
    camera takes the footage's size, intrinsics unchanged); all cameras have the same number
    of frames (and ``capture.toml``'s ``n_frames`` when stated).

    Parameters
    ----------
    path : path-like
    calibration : path-like, optional
        Calibration file to use instead of the one the folder's layout points to.

    Raises
    ------
    InputError
        Naming the file, camera and frame that is wrong.
    """
    import warnings

    from swarmcap.io.calibration import load_rig
    from swarmcap.io.layouts import LayoutWarning, find_layout, footage_in, match_cameras

    root = Path(path)
    layout = find_layout(root, calibration)
    calib = layout.calibration
    if not calib.is_file():
        raise InputError(f"{calib}: calibration file missing (a capture folder needs "
                         f"{CALIBRATION_TOML})")
    rig = load_rig(calib)
    info = _read_info(root) if layout.kind == "swarmcap" else None
    names = list(info.cameras) if info is not None and info.cameras else rig.names
    unknown = [n for n in names if n not in rig.names]
    if unknown:
        raise InputError(f"{root / CAPTURE_TOML}: camera {unknown[0]!r} is not in {calib} "
                         f"(cameras there: {rig.names})")
    rig = rig.subset(names)
    footage: dict[str, Path] = dict(layout.footage)
    notes = list(layout.notes)
    if layout.kind == "swarmcap":
        for cam in rig:
            folder = root / "images" / cam.name
            vids = (sorted((root / "videos").glob(f"{cam.name}.*"))
                    if (root / "videos").is_dir() else [])
            if folder.is_dir():
                footage[cam.name] = folder
            elif vids:
                footage[cam.name] = vids[0]
        if not footage and footage_in(root):  # footage named otherwise: pair it
            pairs, note = match_cameras(rig.names, footage_in(root), str(root))
            footage = dict(pairs)
            notes += [note] if note else []
    for note in notes:
        warnings.warn(note, LayoutWarning, stacklevel=2)
    sources: list[FrameSource] = []
    cams = []
    for cam in rig:
        fp = footage.get(cam.name)
        if fp is None:
            raise InputError(f"{root}: camera {cam.name!r}: no footage (expected "
                             f"images/{cam.name}/000000.png … or videos/{cam.name}.mp4)")
        src: FrameSource = (ImageSequence(fp, f"camera {cam.name!r}") if fp.is_dir()
                            else VideoFile(fp, f"camera {cam.name!r}"))
        try:
            first = src.read(0)
        except InputError as exc:
            raise InputError(f"camera {cam.name!r} frame 0: {exc} (the first frame of every "
                             "camera must be readable)") from None
        if isinstance(src, VideoFile):
            src.check_complete()  # a video cut short is refused, not tracked as empty cues
        h, w = first.shape[:2]
        cams.append(_fit_size(cam, (w, h), fp, calib))
        sources.append(src)
    from swarmcap.camera import Rig

    rig = Rig(tuple(cams), rig.source)
    counts = [s.n_frames for s in sources]
    if len(set(counts)) > 1:
        detail = ", ".join(f"{n}: {c}" for n, c in zip(rig.names, counts, strict=True))
        raise InputError(f"{root}: cameras have different frame counts ({detail})")
    if info is not None and info.n_frames is not None and info.n_frames != counts[0]:
        raise InputError(f"{root / CAPTURE_TOML}: n_frames = {info.n_frames}, but camera "
                         f"{rig.names[0]!r} has {counts[0]} frames")
    if info is None:
        fps = DEFAULT_FPS
        if layout.fps is not None:
            fps = layout.fps
        elif isinstance(sources[0], VideoFile) and sources[0].fps > 0:
            fps = sources[0].fps
        footage_kind = "videos" if isinstance(sources[0], VideoFile) else "images"
        info = CaptureInfo(height=layout.height or CaptureInfo.height,
                           height_source="default" if layout.height is None else "Config.toml",
                           fps=fps,
                           cameras=tuple(rig.names), n_frames=counts[0], footage=footage_kind)
    cap = Capture(root, info, rig, sources)
    cap.layout = layout
    for c in range(len(rig)):  # a plate that is there must be usable: read it now
        cap.background(c)
    return cap


def _fit_size(cam: Any, size: tuple[int, int], footage: Path, calib: Path) -> Any:
    """The camera, with the footage's size when it is within 1 % of the calibration's."""
    from swarmcap.camera import CalibrationError, Camera
    from swarmcap.io.calibration import SIZE_TOLERANCE

    w, h = size
    if (w, h) == cam.size:
        return cam
    ok = (abs(w - cam.width) <= SIZE_TOLERANCE * cam.width
          and abs(h - cam.height) <= SIZE_TOLERANCE * cam.height)
    if not ok:
        raise InputError(f"{footage}: camera {cam.name!r} frame 0: image is {w}×{h}, "
                         f"calibration {calib.name} says {cam.width}×{cam.height}")
    import warnings

    from swarmcap.io.calibration import CalibrationWarning

    warnings.warn(f"{footage}: camera {cam.name!r}: footage is {w}×{h} px, the calibration "
                  f"{calib.name} is for {cam.width}×{cam.height}; within 1 %, the calibration "
                  "is used as is", CalibrationWarning, stacklevel=3)
    try:
        return Camera(cam.name, (w, h), cam.K, cam.dist, cam.R, cam.t)
    except CalibrationError as exc:  # pragma: no cover - principal point outside the image
        raise InputError(f"{calib}: camera {cam.name!r}: {exc}") from None
