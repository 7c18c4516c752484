"""A run's state and its checkpoint: frames, poses, fitness rows, the generator, the carried
optimiser state.

When a run starts, every ``checkpoint_every`` frames, on Ctrl-C and at the end
:meth:`RunState.save` writes ``checkpoint.npz`` by temp-file-and-rename (the state as of the
end of the last finished frame), so a kill leaves a consistent state, and
:meth:`RunState.open` with ``resume=True`` continues to the bit-identical result.  The
checkpoint holds the run's *fingerprint*: the JSON of the capture, the settings the poses
depend on (:meth:`swarmcap.track.config.RunConfig.fingerprint_dict`: the thread count and the
output settings left out) and the initial pose; a resumed run with other settings is refused,
naming them.
"""

from __future__ import annotations

import io
import json
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from swarmcap.body import N_DOF
from swarmcap.errors import InputError
from swarmcap.io.calibration import atomic_write_bytes
from swarmcap.io.runfiles import TomlValue
from swarmcap.optim.apf import APFState
from swarmcap.track.config import RunConfig

FloatArray = NDArray[np.float64]
CHECKPOINT = "checkpoint.npz"

RUN_FOLDER_MARKERS = ("run.toml", CHECKPOINT, "poses.csv", "fitness.csv")
"""Files of which one marks a folder as a swarmcap run folder (``--force`` clears only those)."""


def _rng_from_json(text: str) -> np.random.Generator:
    state = json.loads(text)
    bg = getattr(np.random, state["bit_generator"])()
    bg.state = state
    return np.random.Generator(bg)


def fingerprint(capture_root: str | Path, run: RunConfig,
                initial_pose: FloatArray | None = None) -> str:
    """JSON of everything a run's poses depend on (threads and output settings left out)."""
    return json.dumps({"capture": str(Path(capture_root).resolve()), **run.fingerprint_dict(),
                       "initial_pose": None if initial_pose is None
                       else [float(v) for v in np.asarray(initial_pose).ravel()]},
                      sort_keys=True, default=str)


def _flatten(d: TomlValue, prefix: str = "") -> dict[str, TomlValue]:
    if not isinstance(d, Mapping):
        return {prefix: d}
    out: dict[str, TomlValue] = {}
    for k, v in d.items():
        out.update(_flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    return out


def fingerprint_differences(old: str, new: str) -> list[str]:
    """``["tracker.seed: 0 → 1", ...]``: the settings in which two fingerprints differ."""
    try:
        a, b = _flatten(json.loads(old)), _flatten(json.loads(new))
    except (ValueError, TypeError):
        return ["(the checkpoint's settings cannot be read)"]
    diffs = []
    for k in sorted(set(a) | set(b)):
        if a.get(k) != b.get(k):
            diffs.append(f"{k}: {a.get(k, '(not set)')!r} → {b.get(k, '(not set)')!r}")
    return diffs


@dataclass
class RunState:
    """What a run has done so far, and where its checkpoint lives.

    Attributes
    ----------
    out : Path
        The run folder (``out/checkpoint.npz``).
    fingerprint : str
        See :func:`fingerprint`.
    rng : numpy.random.Generator
        The run's one generator (seeded from the config, or restored).
    frames : list of int
        Frames done, consecutive.
    poses : list of ndarray (26,)
        Their poses.
    rows : list of dict
        Their ``fitness.csv`` rows.
    carried : APFState or None
        The optimiser's carried state (:meth:`swarmcap.optim.frame.FrameOptimizer.carried`)
        as of the end of the last frame added (a copy), or as loaded.
    from_checkpoint : bool
        Loaded from a checkpoint (which may hold no frame yet).

    Notes
    -----
    :meth:`save` writes the *snapshot* taken by the last :meth:`add` (or when the state was
    made or loaded): the frames up to then, the generator's state and a copy of the carried
    optimiser state at the end of that frame.  An interrupt lands anywhere in a frame, after
    the generator and the optimiser have moved on; the checkpoint written then is the state
    after the last finished frame (before the first one: the generator as seeded or
    restored, before the automatic initial pose drew from it), so the resumed run repeats
    the unfinished frame exactly as an uninterrupted run does.
    """

    out: Path
    fingerprint: str
    rng: np.random.Generator
    frames: list[int] = field(default_factory=list)
    poses: list[FloatArray] = field(default_factory=list)
    rows: list[dict[str, float]] = field(default_factory=list)
    carried: APFState | None = None
    from_checkpoint: bool = False
    _done: int = field(default=0, init=False, repr=False)
    _rng_state: str = field(default="", init=False, repr=False)

    def __post_init__(self) -> None:
        self.carried = _copied(self.carried)
        self._snapshot()

    def _snapshot(self) -> None:
        """Take the state to save: the frames recorded so far and the generator now."""
        self._rng_state = json.dumps(self.rng.bit_generator.state)
        self._done = min(len(self.frames), len(self.poses), len(self.rows))

    @classmethod
    def open(cls, out: Path, fingerprint: str, seed: int, resume: bool) -> RunState:
        """A new state (generator seeded with ``seed``), or, with ``resume``, the state of
        ``out/checkpoint.npz``.

        Raises
        ------
        InputError
            A checkpoint made with other settings (naming up to four of them), a resume
            without a checkpoint in a non-empty folder, an unreadable checkpoint.
        """
        path = out / CHECKPOINT
        if resume and path.exists():
            state = load_checkpoint(path, out)
            if state.fingerprint != fingerprint:
                diffs = fingerprint_differences(state.fingerprint, fingerprint)
                raise InputError(f"{path}: made with other settings ("
                                 + "; ".join(diffs[:4]) + (" …" if len(diffs) > 4 else "")
                                 + "); resume with the same settings, or start again with "
                                 "--force")
            return state
        if resume and out.is_dir() and any(out.iterdir()):
            raise InputError(f"--resume: {out} has no {CHECKPOINT} to continue from (use "
                             "--force to start again there)")
        return cls(out, fingerprint, np.random.default_rng(seed))

    @property
    def resumed(self) -> bool:
        """Some frames were done before (a checkpoint was loaded)."""
        return bool(self.poses)

    def previous(self, initial: FloatArray | None = None) -> tuple[FloatArray,
                                                                     FloatArray | None]:
        """``(x̂_{t−1}, x̂_{t−2})`` for the next frame (``initial`` before the first one;
        x̂_{t−2} is None until two frames are done)."""
        if not self.poses:
            if initial is None:
                raise ValueError("no frame done and no initial pose")
            return initial, None
        return self.poses[-1], self.poses[-2] if len(self.poses) > 1 else None

    def add(self, t: int, pose: FloatArray, row: dict[str, float],
            carried: APFState | None = None) -> None:
        """Record frame ``t``, finished: its pose, its ``fitness.csv`` row and the optimiser's
        state carried to the next frame (copied); the snapshot :meth:`save` writes."""
        pose = np.array(pose, np.float64)  # copies: the caller's arrays may change
        kept = _copied(carried)
        self.frames.append(t)
        self.poses.append(pose)
        self.rows.append(row)
        self.carried = kept
        self._snapshot()

    @property
    def saved_frames(self) -> list[int]:
        """The frames :meth:`save` writes (those finished; see the class notes)."""
        return self.frames[:self._done]

    def save(self) -> None:
        """Write ``checkpoint.npz`` (temp file and rename): the state as of the end of the
        last finished frame (see the class notes), whatever has been drawn since."""
        n, carried = self._done, self.carried
        buf = io.BytesIO()
        np.savez(buf, frames=np.array(self.frames[:n], np.int64),
                 poses=np.array(self.poses[:n], np.float64).reshape(-1, N_DOF),
                 rows=np.array(json.dumps(self.rows[:n])),
                 rng=np.array(self._rng_state),
                 apf_particles=carried.particles if carried is not None
                 else np.zeros((0, N_DOF)),
                 apf_weights=carried.weights if carried is not None else np.zeros(0),
                 fingerprint=np.array(self.fingerprint))
        atomic_write_bytes(self.out / CHECKPOINT, buf.getvalue())

    def check_frames(self, start: int, stop: int, what: str) -> None:
        """Refuse a checkpoint whose frames are not ``start, start+1, …`` below ``stop``.

        Raises
        ------
        InputError
            Naming the checkpoint, its frames and the range ``what`` (e.g. ``"the capture's
            frames 0..11"``).
        """
        if not self.frames:
            return
        first, last = self.frames[0], self.frames[-1]
        if first != start or last >= stop:
            raise InputError(f"{self.out / CHECKPOINT}: holds frames {first}..{last}, expected "
                             f"frames from {start} up to {stop - 1} ({what}); resume with the "
                             "same frames, or start again with --force")


def check_checkpoints(folder: Path, start: int, stop: int, what: str) -> None:
    """Check every ``folder/*/checkpoint.npz`` (the passes' or the stature search's runs,
    continued later by ``--resume``) before anything is written: readable, finite poses,
    frames from ``start`` below ``stop`` (``what``: that range, for the message).

    Raises
    ------
    InputError
        Naming the first checkpoint refused.
    """
    if not folder.is_dir():
        return
    for path in sorted(folder.glob(f"*/{CHECKPOINT}")):
        load_checkpoint(path).check_frames(start, stop, what)


def _copied(state: APFState | None) -> APFState | None:
    if state is None:
        return None
    return APFState(np.array(state.particles, np.float64), np.array(state.weights, np.float64))


def load_checkpoint(path: Path, out: Path | None = None) -> RunState:
    """Read ``checkpoint.npz`` → the :class:`RunState` it saved (``out``: its folder).

    Raises
    ------
    InputError
        When the file is not a checkpoint this version can read (naming it).
    """
    try:
        with np.load(path, allow_pickle=False) as ck:
            frames = [int(f) for f in ck["frames"]]
            poses = [np.asarray(p, np.float64).copy() for p in ck["poses"]]
            rows: list[dict[str, Any]] = json.loads(str(ck["rows"]))
            rng = _rng_from_json(str(ck["rng"]))
            apf_p = np.asarray(ck["apf_particles"], np.float64).copy()
            apf_w = np.asarray(ck["apf_weights"], np.float64).copy()
            fp = str(ck["fingerprint"])
    except (OSError, ValueError, KeyError, TypeError, EOFError, AttributeError,
            zipfile.BadZipFile) as exc:
        raise InputError(f"{path}: not a readable checkpoint ({type(exc).__name__}: {exc}); "
                         "run without --resume (and with --force) to start again") from None
    if (len(frames) != len(poses) or len(rows) != len(frames)
            or any(p.shape != (N_DOF,) for p in poses)
            or any(b - a != 1 for a, b in zip(frames, frames[1:], strict=False))):
        raise InputError(f"{path}: inconsistent checkpoint ({len(frames)} frames, "
                         f"{len(poses)} poses, {len(rows)} rows)")
    bad = [f for f, p in zip(frames, poses, strict=True) if not np.all(np.isfinite(p))]
    if bad:
        raise InputError(f"{path}: the pose of frame {bad[0]} is not finite (NaN or inf; "
                         f"{len(bad)} such frame(s)); a checkpoint holds finite poses: start "
                         "again with --force")
    return RunState(out if out is not None else path.parent, fp, rng, frames, poses, rows,
                    APFState(apf_p, apf_w) if apf_p.shape[0] else None, from_checkpoint=True)
