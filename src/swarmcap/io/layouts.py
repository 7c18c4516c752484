"""Folders as users have them: swarmcap captures, Pose2Sim trials, FreeMoCap recordings and
anipose sessions, read in place.

:func:`find_layout` looks at a folder and says where its calibration and each camera's footage
are; :func:`swarmcap.io.capture.open_capture` builds the capture from that.  Nothing in the
folder is written or renamed.

Layouts
-------
``swarmcap``
    ``calibration.toml`` beside ``images/<cam>/`` or ``videos/<cam>.<ext>`` (README "File
    formats").
``pose2sim``
    A trial folder with ``videos/`` (or ``images/`` / ``videos_*`` image folders), the
    calibration in the trial's ``calibration/`` or in the session's (``../calibration/``, and
    ``../../calibration/`` for a participant level): ``Calib*.toml`` (any Pose2Sim/anipose
    TOML), a Qualisys ``.qca.txt`` or an EasyMocap ``intri.yml`` + ``extri.yml`` pair,
    converted on the fly.  ``Config.toml`` of the trial or a
    level above gives ``frame_rate`` and ``participant_height`` when they are numbers.
``freemocap``
    A recording folder with ``synchronized_videos/`` and a ``*camera_calibration.toml``
    (in the recording, or one level up).
``anipose``
    A session folder with ``videos-raw/`` and ``calibration/calibration.toml`` (in the session
    or up to two levels above, as anipose nests them); camera names are taken from the video
    names with the project's ``cam_regex`` when its ``config.toml`` has one.

Matching videos to calibrated cameras
-------------------------------------
Exact names first (``cam01.mp4`` ↔ camera ``cam01``); then names compared without case,
spaces, ``-`` and ``_`` (``cam01`` ↔ ``cam_01``, ``Camera_000_synchronized`` ↔ ``Camera_000``)
when that pairs every camera one to one; else by sorted order, as Pose2Sim does.  Any pairing
that is not by exact name is reported with one warning that shows it.  A different number of
videos and calibrated cameras is an error.
"""

from __future__ import annotations

import os
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from swarmcap.errors import InputError
from swarmcap.io.runfiles import read_toml_file

VIDEO_EXTENSIONS = (".mp4", ".avi", ".mov", ".mkv", ".webm", ".m4v")
IMAGE_EXTENSIONS = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


class LayoutWarning(UserWarning):
    """A folder was read with an assumption worth knowing (camera pairing, calibration)."""


@dataclass(frozen=True)
class Layout:
    """Where a capture's pieces are.

    Attributes
    ----------
    kind : {"swarmcap", "pose2sim", "freemocap", "anipose"}
    root : Path
        The trial / recording / capture folder.
    calibration : Path
        The calibration file that was chosen.
    footage : tuple of (str, Path)
        Calibrated camera name → its video file or numbered-image folder, in calibration order.
    fps : float or None
        Frame rate stated by the folder's own configuration (Pose2Sim ``frame_rate``).
    height : float or None
        Subject stature [m] stated by the folder (Pose2Sim ``participant_height``).
    notes : tuple of str
        What was assumed (shown as warnings once).
    """

    kind: str
    root: Path
    calibration: Path
    footage: tuple[tuple[str, Path], ...] = ()
    fps: float | None = None
    height: float | None = None
    notes: tuple[str, ...] = field(default=())


def _norm(name: str) -> str:
    return re.sub(r"[\s_\-.]+", "", name).lower()


def _videos(folder: Path) -> list[Path]:
    """The video files of ``folder``; anything named like one that is not a folder is kept
    (a named pipe then is refused by the reader, naming it, rather than skipped)."""
    return sorted(p for p in folder.iterdir()
                  if not p.is_dir() and p.suffix.lower() in VIDEO_EXTENSIONS
                  and not p.name.startswith("."))


def _image_folders(folder: Path) -> list[Path]:
    out = []
    for p in sorted(folder.iterdir()):
        if p.is_dir() and not p.name.startswith(".") and any(
                f.suffix.lower() in IMAGE_EXTENSIONS for f in p.iterdir()):
            out.append(p)
    return out


def match_cameras(names: Sequence[str], files: Sequence[Path], where: str,
                  regex: str | None = None, what: str = "video(s) or image folder(s)",
                  ) -> tuple[list[tuple[str, Path]], str | None]:
    """Pair calibrated cameras with footage files (see the module docstring).

    Returns
    -------
    pairs : list of (camera name, path)
        In the order of ``names``.
    note : str or None
        The pairing, when it was not by exact name (for a warning).
    """
    if len(files) != len(names):
        raise InputError(f"{where}: {len(files)} {what} "
                         f"({', '.join(p.name for p in files) or 'none'}) for {len(names)} "
                         f"calibrated camera(s) ({', '.join(names)})")
    stems = [p.stem if p.suffix.lower() in VIDEO_EXTENSIONS else p.name for p in files]
    if regex:
        keyed = {}
        for p, s in zip(files, stems, strict=True):
            m = re.search(regex, s)
            if m:
                keyed[m.group(1) if m.groups() else m.group(0)] = p
        if set(keyed) == set(names):
            return [(n, keyed[n]) for n in names], None
    exact = {s: p for s, p in zip(stems, files, strict=True)}
    if set(exact) == set(names):
        return [(n, exact[n]) for n in names], None
    how = "by name"
    pairs: list[tuple[str, Path]] | None = None
    by_norm = {_norm(s): p for s, p in zip(stems, files, strict=True)}
    if len(by_norm) == len(files) and {_norm(n) for n in names} == set(by_norm):
        pairs = [(n, by_norm[_norm(n)]) for n in names]
    else:  # each camera name contained in exactly one file name
        hits = {n: [p for p, s in zip(files, stems, strict=True) if _norm(n) in _norm(s)]
                for n in names}
        if all(len(v) == 1 for v in hits.values()) and len({v[0] for v in hits.values()}) == len(
                names):
            pairs = [(n, hits[n][0]) for n in names]
    if pairs is None:
        how = "by sorted order, as Pose2Sim does"
        pairs = list(zip(sorted(names), sorted(files), strict=True))
        order = {n: i for i, n in enumerate(names)}
        pairs.sort(key=lambda t: order[t[0]])
    note = (f"{where}: {what.split('(')[0].strip()} names differ from the calibration's camera "
            "names; paired "
            f"{how}: " + ", ".join(f"{p.name} → {n}" for n, p in pairs))
    return pairs, note


def _calibrations_in(folder: Path) -> list[Path]:
    if not folder.is_dir():
        return []
    tomls = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix.lower() == ".toml"
                   and p.name.lower().startswith("calib"))
    qcas = sorted(p for p in folder.iterdir() if p.is_file()
                  and p.name.lower().endswith(".qca.txt"))
    pair = [p for p in (folder / f"{n}{e}" for n in ("intri", "extri") for e in (".yml", ".yaml"))
            if p.is_file()][:1]  # EasyMocap: the reader finds (or names the missing) other file
    return tomls + qcas + pair


def _pick_calibration(cands: list[Path], where: str) -> Path:
    tomls = [p for p in cands if p.suffix.lower() == ".toml"]
    qcas = [p for p in cands if p.name.lower().endswith(".qca.txt")]
    if len(tomls) == 1:
        return tomls[0]
    if len(tomls) > 1:
        raise InputError(f"{where}: several calibrations ({', '.join(p.name for p in tomls)}); "
                         "choose one with --calibration FILE")
    if len(qcas) == 1:
        return qcas[0]
    if len(qcas) > 1:
        raise InputError(f"{where}: several Qualisys calibrations "
                         f"({', '.join(p.name for p in qcas)}); choose one with --calibration")
    if cands:  # an EasyMocap intri.yml/extri.yml
        return cands[0]
    raise InputError(f"{where}: no calibration found")


def _pose2sim_config(root: Path) -> tuple[float | None, float | None]:
    """``frame_rate`` and ``participant_height`` from the nearest Config.toml stating them."""
    fps = height = None
    for d in (root, root.parent, root.parent.parent):
        cfg = d / "Config.toml"
        if not cfg.is_file():
            continue
        proj = read_toml_file(cfg, "Pose2Sim Config.toml").get("project", {})
        if not isinstance(proj, dict):
            continue
        fr, ph = proj.get("frame_rate"), proj.get("participant_height")
        if fps is None and isinstance(fr, int | float) and not isinstance(fr, bool) and fr > 0:
            fps = float(fr)
        if height is None and isinstance(ph, int | float) and not isinstance(ph, bool):
            if not 0.5 <= float(ph) <= 2.5:
                raise InputError(f"{cfg}: participant_height = {ph}: expected 0.5..2.5 m")
            height = float(ph)
    return fps, height


def footage_in(trial: Path) -> list[Path]:
    """Videos (or numbered-image folders) of a trial: in ``videos/``, ``videos_raw/``,
    ``videos-raw/``, ``synchronized_videos/`` or ``images/``."""
    for name in ("videos", "videos_raw", "videos-raw", "synchronized_videos"):
        d = trial / name
        if d.is_dir():
            vids = _videos(d)
            if vids:
                return vids
            imgs = _image_folders(d)
            if imgs:
                return imgs
    d = trial / "images"
    if d.is_dir():
        return _image_folders(d)
    return []


def _rig_names(calibration: Path) -> list[str]:
    from swarmcap.io.calibration import load_rig

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return list(load_rig(calibration).names)


def find_layout(path: str | os.PathLike[str], calibration: str | os.PathLike[str] | None = None,
                ) -> Layout:
    """Say what kind of folder ``path`` is and where its calibration and footage are.

    Parameters
    ----------
    path : path-like
        A swarmcap capture, a Pose2Sim trial, a FreeMoCap recording or an anipose session.
    calibration : path-like, optional
        The calibration file to use (``--calibration``), overriding the search.

    Raises
    ------
    InputError
        Not a folder of a known layout, no or several calibrations, videos that do not pair
        with the calibrated cameras; the message names the folder and what was expected.
    """
    root = Path(path)
    if not root.is_dir():
        raise InputError(f"{root}: capture folder not found")
    chosen = Path(calibration) if calibration is not None else None
    if chosen is not None and not chosen.is_file():
        raise InputError(f"--calibration {chosen}: file not found")
    if (root / "calibration.toml").is_file():  # ours; footage paired by open_capture
        return Layout("swarmcap", root, chosen or root / "calibration.toml")

    kind = ""
    if (root / "synchronized_videos").is_dir():
        kind = "freemocap"
    elif (root / "videos-raw").is_dir():
        kind = "anipose"
    elif (root / "videos").is_dir() or (root / "images").is_dir():
        kind = "pose2sim"
    if not kind:
        trials = [d.name for d in sorted(root.iterdir()) if d.is_dir() and (d / "videos").is_dir()]
        hint = (f"; it holds trials ({', '.join(trials[:6])}): give one of them"
                if trials else "")
        raise InputError(f"{root}: not a capture folder (expected calibration.toml with images/ "
                         "or videos/, a Pose2Sim trial with videos/, a FreeMoCap recording with "
                         f"synchronized_videos/ or an anipose session with videos-raw/){hint}")

    fps = height = None
    regex = None
    if kind == "pose2sim":
        if chosen is None:
            for d in (root / "calibration", root.parent / "calibration",
                      root.parent.parent / "calibration", root):
                cands = _calibrations_in(d)
                if cands:
                    chosen = _pick_calibration(cands, str(d))
                    break
        fps, height = _pose2sim_config(root)
        if chosen is None and (root / "capture.toml").is_file():
            raise InputError(f"{root / 'calibration.toml'}: calibration file missing (a "
                             "capture folder needs calibration.toml)")
        if chosen is None:
            raise InputError(f"{root}: no calibration found (expected calibration.toml, or as "
                             "in a Pose2Sim trial Calib*.toml, *.qca.txt or EasyMocap "
                             "intri.yml + extri.yml in calibration/ of "
                             "the trial or of the levels above; or give --calibration FILE)")
    elif kind == "freemocap":
        if chosen is None:
            cands = [p for d in (root, root.parent) for p in sorted(d.glob("*camera_calibration"
                                                                          "*.toml"))]
            if not cands:
                raise InputError(f"{root}: FreeMoCap recording without a "
                                 "*camera_calibration.toml (or give --calibration FILE)")
            if len(cands) > 1 and cands[0].parent == cands[1].parent:
                raise InputError(f"{root}: several calibrations ({', '.join(p.name for p in cands)}"
                                 "); choose one with --calibration FILE")
            chosen = cands[0]
    else:  # anipose
        for d in (root, root.parent, root.parent.parent):
            if chosen is None and (d / "calibration" / "calibration.toml").is_file():
                chosen = d / "calibration" / "calibration.toml"
            cfg = d / "config.toml"
            if regex is None and cfg.is_file():
                doc = read_toml_file(cfg, "anipose config.toml")
                if isinstance(doc.get("triangulation"), dict):
                    doc = {**doc, **doc["triangulation"]}
                r = doc.get("cam_regex")
                regex = r if isinstance(r, str) else None
        if chosen is None:
            raise InputError(f"{root}: anipose session without calibration/calibration.toml "
                             "(in the session or up to two levels above; or give --calibration)")
    files = footage_in(root)
    if not files:
        raise InputError(f"{root}: no videos or image folders found")
    names = _rig_names(chosen)
    pairs, note = match_cameras(names, files, str(root), regex)
    return Layout(kind, root, chosen, tuple(pairs), fps, height, (note,) if note else ())
