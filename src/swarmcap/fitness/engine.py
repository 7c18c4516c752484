"""The fast fitness engine: cue bitsets packed once per frame, a swarm scored in one call."""

from __future__ import annotations

import numba
import numpy as np
from numpy.typing import NDArray

from swarmcap.body.kinematics import kinematic_tables
from swarmcap.body.shape import BodyShape, local_corners
from swarmcap.body.skeleton import DOF, LOWER, SEG, UPPER, check_poses
from swarmcap.camera.model import Rig
from swarmcap.errors import InputError
from swarmcap.fitness.config import (
    MODES,
    N_COUNTS,
    N_GROUPS,
    FitnessConfig,
    FrameCuesLike,
    RawCounts,
    edge_score_lut,
)
from swarmcap.fitness.kernel import (
    EMPTY_LO,
    BodyArrays,
    CameraArrays,
    FitnessParams,
    FrameArrays,
    Outputs,
    Scratch,
    SharedScratch,
    evaluate_swarm,
    pack_cue_kernel,
)
from swarmcap.fitness.priors import FOOT_SEGMENTS
from swarmcap.fitness.reference import cue_masks
from swarmcap.threads import numba_threads

FloatArray = NDArray[np.float64]


def pack_rows(masks: NDArray[np.bool_], n_words: int) -> NDArray[np.uint64]:
    """Pack boolean rows into uint64 bitsets.

    Parameters
    ----------
    masks : ndarray, shape (..., W), bool
    n_words : int
        Words per row, at least ``ceil(W / 64)``.

    Returns
    -------
    ndarray, shape (..., n_words), uint64
        Bit ``j`` of word ``k`` is pixel ``64 k + j`` (padding bits 0).
    """
    m = np.asarray(masks, dtype=bool)
    packed = np.packbits(m, axis=-1, bitorder="little")  # (..., ceil(W / 8)), zero-padded
    if packed.shape[-1] > 8 * n_words:
        raise ValueError(f"pack_rows: {m.shape[-1]} px do not fit in {n_words} words")
    out = np.zeros(m.shape[:-1] + (8 * n_words,), dtype=np.uint8)
    out[..., : packed.shape[-1]] = packed
    return out.view("<u8").astype(np.uint64, copy=False)


def pack_cues(cues: FrameCuesLike, H: int, W: int, n_words: int
              ) -> tuple[NDArray[np.uint64], NDArray[np.int64]]:
    """The cue bitsets of one frame (numba): ``bits`` (C, 3, H, n_words) of the foreground,
    leg and skin masks (:func:`~swarmcap.fitness.reference.cue_masks`, padding cleared) packed
    by :func:`pack_rows`' layout, and their pixel counts ``(C, 3)``; equal to
    :func:`pack_cues_reference`."""
    fg = np.ascontiguousarray(np.asarray(cues.fg)[:, :H, :W], dtype=np.bool_)
    parts = np.ascontiguousarray(np.asarray(cues.parts)[:, :H, :W], dtype=np.uint8)
    sizes = np.ascontiguousarray(np.minimum(np.asarray(cues.sizes, dtype=np.int64),
                                            np.array([W, H], dtype=np.int64)))
    C = fg.shape[0]
    bits = np.empty((C, N_GROUPS, H, n_words), dtype=np.uint64)
    rows = np.empty((C, N_GROUPS, H), dtype=np.int64)
    pack_cue_kernel(fg, parts, sizes, bits, rows)
    return bits, rows.sum(axis=2)


def pack_cues_reference(cues: FrameCuesLike, H: int, W: int, n_words: int
                        ) -> tuple[NDArray[np.uint64], NDArray[np.int64]]:
    """:func:`pack_cues` in numpy (:func:`cue_masks` then :func:`pack_rows`)."""
    masks = cue_masks(cues)[:, :, :H, :W]  # (C, 3, H, W), padding cleared
    bits = np.ascontiguousarray(pack_rows(masks, n_words))
    counts = np.ascontiguousarray(np.bitwise_count(bits).sum(axis=(2, 3)), dtype=np.int64)
    return bits, counts


def fitness_params(config: FitnessConfig, mode: str) -> FitnessParams:
    """The kernel's :class:`~swarmcap.fitness.kernel.FitnessParams` of ``config`` in ``mode``."""
    t1, t2, t3 = config.terms(mode)
    return FitnessParams(
        use_f1=bool(t1), use_f2=bool(t2), use_f3=bool(t3),
        w1=float(config.w1), w2=float(config.w2), w3=float(config.w3),
        part_weight=float(config.part_weight), edge_step=float(config.edge_step),
        lut=edge_score_lut(config.edge_trunc), near=float(config.near),
        floor_weight=float(config.floor_weight), floor_tolerance=float(config.floor_tolerance),
        floor_z=float(config.floor_z),
        foot_segments=np.array([SEG[s] for s in FOOT_SEGMENTS], dtype=np.int64),
        neutral_weight=float(config.neutral_weight),
        neutral_inv_var=float(1.0 / np.deg2rad(config.neutral_sigma_deg) ** 2),
        neutral_dofs=np.array([DOF[d] for d in config.neutral_dofs], dtype=np.int64))


class FitnessEngine:
    """Scores swarms of poses against one frame's cues (paper §2.3).

    The definition of the fitness (terms, modes, invalid poses, visibility) is in
    :mod:`swarmcap.fitness.config`; the pixel rule in :mod:`swarmcap.fitness.reference`.
    Invalid poses (NaN or outside ``LOWER``/``UPPER``) score ``-inf``.  Results do not
    depend on the thread count or the batch size.  One engine holds one set of scratch
    buffers: do not call one engine from several Python threads at once.

    Parameters
    ----------
    rig : Rig
        Calibrated cameras; sizes may differ (cues are padded to the largest).
    shape : BodyShape
        The subject's cuboid body.
    config : FitnessConfig, optional
    threads : int, optional
        numba threads used by :meth:`evaluate` (clamped to 1 … ``NUMBA_NUM_THREADS``);
        default: ``numba.get_num_threads()`` at the time of each call; a call with fewer
        poses runs on as many threads (the caller's setting is restored).  One worker per
        thread takes small chunks of poses as it finishes them
        (:func:`~swarmcap.fitness.kernel.evaluate_swarm`).
    """

    def __init__(self, rig: Rig, shape: BodyShape, config: FitnessConfig | None = None,
                 threads: int | None = None) -> None:
        self.rig = rig
        self.shape = shape
        self.config = config or FitnessConfig()
        self._max_threads = max(1, int(getattr(numba.config, "NUMBA_NUM_THREADS", 1)))
        self.threads = (None if threads is None
                        else max(1, min(int(threads), self._max_threads)))
        self._counter = np.zeros(1, dtype=np.int64)
        # counts and edge sums when not asked for (the kernel does not write them)
        self._no_counts = (np.zeros((1, 1, N_COUNTS), dtype=np.int64), np.zeros((1, 1)))
        K, dist, R, t, size = rig.packed()
        self._sizes = np.ascontiguousarray(size, dtype=np.int64)
        self._cams = CameraArrays(np.ascontiguousarray(K), np.ascontiguousarray(dist),
                                  np.ascontiguousarray(R), np.ascontiguousarray(t), self._sizes)
        self.W = int(size[:, 0].max())
        self.H = int(size[:, 1].max())
        self.n_words = (self.W + 63) // 64
        parents, seg_dof, seg_axis, seg_sign = kinematic_tables()
        self._body = BodyArrays(
            lower=np.ascontiguousarray(LOWER, dtype=np.float64),
            upper=np.ascontiguousarray(UPPER, dtype=np.float64),
            offsets=np.ascontiguousarray(shape.offsets), parents=parents, seg_dof=seg_dof,
            seg_axis=seg_axis, seg_sign=seg_sign,
            corners=np.ascontiguousarray(local_corners(shape)),
            groups=np.ascontiguousarray(self.config.segment_groups()))
        self._params = {mode: fitness_params(self.config, mode) for mode in MODES}
        self._scratch: Scratch | None = None
        C, S = len(rig), len(SEG)
        # cuboids shared by a whole swarm (GLPSO's local stages), drawn once per call
        self._shared = SharedScratch(
            fixed=np.zeros(S, dtype=np.bool_),
            bits=np.zeros((C, N_GROUPS, self.H, self.n_words), dtype=np.uint64),
            wlo=np.full((C, self.H), EMPTY_LO, dtype=np.int64),
            whi=np.full((C, self.H), -1, dtype=np.int64),
            rows=np.zeros((C, 2), dtype=np.int64), ns=np.zeros((C, S), dtype=np.int64),
            ss=np.zeros((C, S), dtype=np.float64))
        self._frame: FrameArrays | None = None

    # ------------------------------------------------------------------ frame
    def set_frame(self, cues: FrameCuesLike) -> None:
        """Pack one frame's cues into row bitsets (call once per frame).

        Raises
        ------
        InputError
            If the cue arrays do not match the rig (camera count, sizes, padding).
        """
        C = len(self.rig)
        for name in ("fg", "parts", "edge_dist"):
            a = np.asarray(getattr(cues, name))
            if a.ndim != 3 or a.shape[0] != C or a.shape[1] < self.H or a.shape[2] < self.W:
                raise InputError(f"fitness cues: field {name} has shape {a.shape}; expected "
                                 f"({C}, >= {self.H}, >= {self.W}) for cameras {self.rig.names}")
        sizes = np.asarray(cues.sizes, dtype=np.int64)
        if sizes.shape != (C, 2) or np.any(sizes != self._sizes):
            raise InputError(f"fitness cues: field sizes {sizes.tolist()} differs from the "
                             f"rig's camera sizes {self._sizes.tolist()} ({self.rig.names})")
        valid = np.asarray(cues.valid, dtype=bool).reshape(-1)
        if valid.shape != (C,):
            raise InputError(f"fitness cues: field valid has shape {valid.shape}, expected ({C},)")
        bits, counts = pack_cues(cues, self.H, self.W, self.n_words)
        edist = np.ascontiguousarray(np.asarray(cues.edge_dist)[:, : self.H, : self.W],
                                     dtype=np.uint8).reshape(C, self.H * self.W)
        self._frame = FrameArrays(valid=np.ascontiguousarray(valid), bits=bits, counts=counts,
                                  edge_dist=edist)

    # ------------------------------------------------------------------ scoring
    def _get_scratch(self) -> Scratch:
        """Per-worker scratch, one slot per thread numba started with (made once)."""
        if self._scratch is None:
            H, n = self.H, self._max_threads
            self._scratch = Scratch(
                bits=np.zeros((n, N_GROUPS, H, self.n_words), dtype=np.uint64),
                wlo=np.full((n, H), EMPTY_LO, dtype=np.int64),
                whi=np.full((n, H), -1, dtype=np.int64),
            )
        return self._scratch

    def _run(self, poses: FloatArray, mode: str, write_counts: bool
             ) -> tuple[FloatArray, NDArray[np.int64], FloatArray]:
        if self._frame is None:
            raise RuntimeError("FitnessEngine.set_frame(cues) must be called before evaluate")
        q = np.ascontiguousarray(check_poses(poses), dtype=np.float64)
        params = self._params.get(mode)
        if params is None:
            params = fitness_params(self.config, mode)  # raises ValueError: unknown mode
        P, C = q.shape[0], len(self.rig)
        out = np.empty(P)
        if write_counts:
            counts = np.zeros((P, C, N_COUNTS), dtype=np.int64)
            esum = np.zeros((P, C))
        else:
            counts, esum = self._no_counts
        if P == 0:
            return out, counts, esum
        # one worker per numba thread, each taking chunks of particles from one counter; the
        # thread count is set (and restored) only when the call needs another than the
        # caller's: every thread of a parallel region waits at its end, also one without work
        current = numba.get_num_threads()
        workers = max(1, min(self.threads or current, P, self._max_threads))
        args = (q, self._body, self._cams, self._frame, params, self._get_scratch(),
                self._shared, Outputs(out, counts, esum, bool(write_counts)), workers, 0,
                self._counter)
        if workers != current:
            with numba_threads(workers):
                evaluate_swarm(*args)
        else:
            evaluate_swarm(*args)
        return out, counts, esum

    def evaluate(self, poses: FloatArray, mode: str = "full") -> FloatArray:
        """Fitness of every pose (larger is better).

        Parameters
        ----------
        poses : ndarray, shape (P, 26) or (26,)
            Pose vectors (m, rad).
        mode : {"full", "legs", "arms"}
            Which terms count (:mod:`swarmcap.fitness.config`).

        Returns
        -------
        ndarray, shape (P,), float64
            ``-inf`` for invalid poses.
        """
        return self._run(poses, mode, False)[0]

    def raw_counts(self, poses: FloatArray, mode: str = "full") -> RawCounts:
        """Raw pixel and sample counts of every pose and camera (same layout as the reference)."""
        _, counts, esum = self._run(poses, mode, True)
        assert self._frame is not None
        return RawCounts(pixels=counts[:, :, :6].copy(), samples=counts[:, :, 6].copy(),
                         edge_score=esum, cue_pixels=self._frame.counts.copy())
