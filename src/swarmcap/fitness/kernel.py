# numba kernels: numpy-scalar arithmetic that mypy cannot follow
# mypy: disable-error-code="assignment, call-arg, arg-type, return-value"
"""The numba fitness kernel: a whole swarm, all cameras, in one call.

Design (``docs/CONVENTIONS.md``, "Fitness"): per particle, FK (:func:`fk_pose_into`) gives the
11 cuboids; per camera the 8 corners of each cuboid are projected with lens distortion, their
convex hull (monotone chain) covers one x-span per image row, and spans are OR-ed into per-row
``uint64`` bitsets, over only the rows and words the body touches.  Each cuboid goes into one
bit plane (leg group, skin group, or the others; both groups for a cuboid in both), and the
model of all cuboids is the OR of the planes, formed word by word while popcounting against
the cue bitsets (foreground, legs, skin) packed once per frame.  Popcounts give the
overlaps; f2 samples the hull outlines in the edge-distance map.  The pixel rule and the
terms are those of :mod:`swarmcap.fitness.reference` and :mod:`swarmcap.fitness.config`;
tests hold this kernel to the reference exactly.

Scratch (bitsets, row bounds) is allocated once by the engine, one slot per particle chunk
(= thread), and is left all-zero / reset after every camera, so no per-call clearing of whole
frames is needed.

Interface: :func:`evaluate_swarm` reads named bundles (numba-typed ``NamedTuple`` s) — the body
(:class:`BodyArrays`), the cameras (:class:`CameraArrays`), one frame's packed cues
(:class:`FrameArrays`), the fitness definition of one mode (:class:`FitnessParams`), the two
scratch sets (:class:`Scratch`, :class:`SharedScratch`) and the outputs (:class:`Outputs`);
the engine builds them (:mod:`swarmcap.fitness.engine`).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from llvmlite.ir import IRBuilder, Value
from numba import njit, prange, types
from numba.core.base import BaseContext
from numba.core.typing.context import BaseContext as TypingContext
from numba.core.typing.templates import Signature
from numba.extending import intrinsic
from numpy.typing import NDArray

from swarmcap.body.kinematics import fk_pose_into
from swarmcap.camera.projection import distorted_pixel

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]
WordArray = NDArray[np.uint64]

ALL_ONES = np.uint64(0xFFFFFFFFFFFFFFFF)
MAX_PX = 1.0e6
"""A cuboid with a projected corner beyond ±MAX_PX px (or NaN) is not visible in that camera."""

EMPTY_LO = 1 << 40
"""Low end of an empty row or word range (``EMPTY_LO, -1``): above any row or word index, so
that ``min`` with a real index gives the index; scratch row bounds rest at this value."""


class BodyArrays(NamedTuple):
    """The body model as the kernel reads it (built once per engine).

    Attributes
    ----------
    lower, upper : (26,) float64
        Pose bounds; a pose outside (or non-finite) scores -inf.
    offsets : (S, 3) float64
        Segment offsets [m] (:attr:`BodyShape.offsets`).
    parents, seg_dof, seg_axis : (S,), (S, 3), (S, 3) int64
    seg_sign : (S, 3) float64
        Kinematic tables (:func:`swarmcap.body.kinematics.kinematic_tables`).
    corners : (S, 8, 3) float64
        Cuboid corners in segment frames [m].
    groups : (S,) int64
        Group bit mask per segment (bit 0 all, 1 legs, 2 skin).
    """

    lower: FloatArray
    upper: FloatArray
    offsets: FloatArray
    parents: IntArray
    seg_dof: IntArray
    seg_axis: IntArray
    seg_sign: FloatArray
    corners: FloatArray
    groups: IntArray


class CameraArrays(NamedTuple):
    """The rig as the kernel reads it (:meth:`swarmcap.camera.Rig.packed`).

    Attributes
    ----------
    K : (C, 3, 3) float64
    dist : (C, 5) float64
        OpenCV ``(k1, k2, p1, p2, k3)``.
    R : (C, 3, 3) float64;  t : (C, 3) float64
        World → camera, ``x_cam = R X + t`` [m].
    size : (C, 2) int64
        ``(width, height)`` [px].
    """

    K: FloatArray
    dist: FloatArray
    R: FloatArray
    t: FloatArray
    size: IntArray


class FrameArrays(NamedTuple):
    """One frame's cues, packed (:meth:`FitnessEngine.set_frame`).

    Attributes
    ----------
    valid : (C,) bool
        Cameras that count.
    bits : (C, 3, H, NW) uint64
        Cue bitsets (fg, legs, skin), bit ``j`` of word ``k`` = pixel ``64 k + j``.
    counts : (C, 3) int64
        ``|F|, |L|, |S|``.
    edge_dist : (C, H * W) uint8
        Edge-distance maps, rows flattened (row stride W).
    """

    valid: BoolArray
    bits: WordArray
    counts: IntArray
    edge_dist: NDArray[np.uint8]


class FitnessParams(NamedTuple):
    """The fitness definition for one mode (:class:`~swarmcap.fitness.FitnessConfig`).

    Attributes
    ----------
    use_f1, use_f2, use_f3 : bool
        The terms that count in this mode (:meth:`FitnessConfig.terms`).
    w1, w2, w3, part_weight : float
        Term weights.
    edge_step : float
        f2 sample spacing along the outlines [px].
    lut : (256,) float64
        f2 score per edge distance, ``1 − min(d, d_max) / d_max``.
    near : float
        Near-plane depth [m].
    floor_weight, floor_tolerance, floor_z : float
        Floor prior (:mod:`swarmcap.fitness.priors`) [1/m, m, m].
    foot_segments : (2,) int64
        The shin segments whose corners the floor prior tests.
    neutral_weight, neutral_inv_var : float
        Neutral prior: weight and ``1 / neutral_sigma²`` [1/rad²].
    neutral_dofs : (N,) int64
        DOF indices of the neutral prior.
    """

    use_f1: bool
    use_f2: bool
    use_f3: bool
    w1: float
    w2: float
    w3: float
    part_weight: float
    edge_step: float
    lut: FloatArray
    near: float
    floor_weight: float
    floor_tolerance: float
    floor_z: float
    foot_segments: IntArray
    neutral_weight: float
    neutral_inv_var: float
    neutral_dofs: IntArray


class Scratch(NamedTuple):
    """Per-worker scratch, one slot per worker thread of a call; all-zero / empty between
    calls.

    Attributes
    ----------
    bits : (T, 3, H, NW) uint64
        Bit planes of the particle's own cuboids (other, leg group, skin group), zero.
    wlo, whi : (T, H) int64
        Words touched per row, ``EMPTY_LO`` / -1.
    """

    bits: WordArray
    wlo: IntArray
    whi: IntArray


class SharedScratch(NamedTuple):
    """Scratch for the cuboids shared by the whole swarm (:func:`shared_segments`), drawn
    once before the particles; in its initial state between calls.

    Attributes
    ----------
    fixed : (S,) bool
        False.
    bits : (C, 3, H, NW) uint64
        Zero.
    wlo, whi : (C, H) int64
        ``EMPTY_LO`` / -1.
    rows : (C, 2) int64
        First and last row drawn.
    ns : (C, S) int64;  ss : (C, S) float64
        f2 samples of the shared cuboids.
    """

    fixed: BoolArray
    bits: WordArray
    wlo: IntArray
    whi: IntArray
    rows: IntArray
    ns: IntArray
    ss: FloatArray


class Outputs(NamedTuple):
    """What :func:`evaluate_swarm` writes.

    Attributes
    ----------
    fitness : (P,) float64
    counts : (P, C, 7) int64;  edge_score : (P, C) float64
        Raw counts, written only when ``write_counts``.
    write_counts : bool
    """

    fitness: FloatArray
    counts: IntArray
    edge_score: FloatArray
    write_counts: bool


@intrinsic
def _fetch_add(typingctx: TypingContext, counter: types.Type,
               value: types.Type) -> tuple[Signature, Callable[..., Value]] | None:
    """Atomic ``old = counter[0]; counter[0] += value; return old`` on an int64 array
    (LLVM ``atomicrmw add``, sequentially consistent): the worker threads of
    :func:`evaluate_swarm` take particle chunks from one counter."""
    if not (isinstance(counter, types.Array) and counter.dtype == types.int64
            and isinstance(value, types.Integer)):
        return None
    sig = types.int64(counter, types.int64)

    def codegen(context: BaseContext, builder: IRBuilder, signature: Signature,
                args: tuple[Value, ...]) -> Value:
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        return builder.atomic_rmw("add", ary.data, args[1], "seq_cst")

    return sig, codegen


@njit(cache=True)
def fetch_add(counter: IntArray, value: int) -> int:
    """:func:`_fetch_add` (callable from numba code; tests use it)."""
    return _fetch_add(counter, np.int64(value))


@intrinsic
def _ctpop(typingctx: TypingContext,
           x: types.Type) -> tuple[Signature, Callable[..., Value]] | None:
    """LLVM ``ctpop`` on a uint64 (one POPCNT instruction on x86-64 with popcnt)."""
    if not isinstance(x, types.Integer):
        return None
    sig = types.uint64(types.uint64)

    def codegen(context: BaseContext, builder: IRBuilder, signature: Signature,
                args: tuple[Value, ...]) -> Value:
        return builder.ctpop(args[0])

    return sig, codegen


@njit(cache=True)
def popcount(x: int) -> int:
    """Number of set bits of a uint64 (hardware popcount via LLVM ``ctpop``)."""
    return np.int64(_ctpop(np.uint64(x)))


@njit(cache=True)
def popcount_swar(x: int) -> int:
    """Number of set bits of a uint64, SWAR bit tricks (portable fallback; tests compare)."""
    x = np.uint64(x)
    x = x - ((x >> np.uint64(1)) & np.uint64(0x5555555555555555))
    x = (x & np.uint64(0x3333333333333333)) + ((x >> np.uint64(2)) & np.uint64(0x3333333333333333))
    x = (x + (x >> np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
    return np.int64((x * np.uint64(0x0101010101010101)) >> np.uint64(56))


@njit(cache=True)
def popcount_array(a: WordArray) -> int:
    """Total set bits of a uint64 array (any shape)."""
    n = np.int64(0)
    for v in a.ravel():
        n += popcount(v)
    return n


@njit(cache=True, parallel=True)
def pack_cue_kernel(fg: NDArray[np.bool_], parts: NDArray[np.uint8], sizes: NDArray[np.int64],
                     bits: NDArray[np.uint64], row_counts: NDArray[np.int64]
                     ) -> None:
    """Pack ``fg``, ``fg & parts == LEGS`` and ``fg & parts == SKIN`` of every camera into
    ``bits`` (C, 3, H, n_words) (bit j of word k = pixel 64 k + j; pixels outside a camera's
    ``sizes`` (w, h) are 0) and their popcounts per row into ``row_counts`` (C, 3, H)
    (:func:`swarmcap.fitness.engine.pack_cues`; held to ``pack_cues_reference``)."""
    C, _, H, nw = bits.shape
    for k in prange(C * H):
        c = k // H
        r = k % H
        w = sizes[c, 0] if r < sizes[c, 1] else 0
        n0 = 0
        n1 = 0
        n2 = 0
        for q in range(nw):
            x0 = 64 * q
            x1 = min(x0 + 64, w)
            a = np.uint64(0)
            b = np.uint64(0)
            d = np.uint64(0)
            for x in range(x0, x1):
                j = np.uint64(x - x0)
                if fg[c, r, x]:
                    p = parts[c, r, x]
                    a |= np.uint64(1) << j
                    if p == 1:
                        b |= np.uint64(1) << j
                    elif p == 2:
                        d |= np.uint64(1) << j
            bits[c, 0, r, q] = a
            bits[c, 1, r, q] = b
            bits[c, 2, r, q] = d
            n0 += popcount(a)
            n1 += popcount(b)
            n2 += popcount(d)
        row_counts[c, 0, r] = n0
        row_counts[c, 1, r] = n1
        row_counts[c, 2, r] = n2


@njit(cache=True)
def convex_hull_into(px: FloatArray, py: FloatArray, n: int, order: IntArray, hx: FloatArray,
                     hy: FloatArray) -> int:
    """Andrew's monotone chain on ``n`` points; hull (collinear points dropped) into hx, hy.

    The hull is counter-clockwise in the algebraic sense: ``cross(b − a, p − a) >= 0`` for
    every edge ``a → b`` and every point ``p`` inside (image axes u right, v down).
    ``order`` (n,) int64 and ``hx``/``hy`` (2n,) float64 are scratch/outputs.  Returns the
    number of hull vertices (0 for n == 0).  Same algorithm and tie rules as
    :func:`swarmcap.fitness.reference.convex_hull`.
    """
    for i in range(n):
        order[i] = i
    # insertion sort by (x, y)
    for i in range(1, n):
        k = order[i]
        j = i - 1
        while j >= 0 and (px[order[j]] > px[k] or (px[order[j]] == px[k] and py[order[j]] > py[k])):
            order[j + 1] = order[j]
            j -= 1
        order[j + 1] = k
    if n < 3:
        for i in range(n):
            hx[i] = px[order[i]]
            hy[i] = py[order[i]]
        return n
    m = 0
    for i in range(n):  # lower hull
        k = order[i]
        while m >= 2 and ((hx[m - 1] - hx[m - 2]) * (py[k] - hy[m - 2])
                          - (hy[m - 1] - hy[m - 2]) * (px[k] - hx[m - 2])) <= 0.0:
            m -= 1
        hx[m] = px[k]
        hy[m] = py[k]
        m += 1
    lo = m + 1
    for i in range(n - 2, -1, -1):  # upper hull
        k = order[i]
        while m >= lo and ((hx[m - 1] - hx[m - 2]) * (py[k] - hy[m - 2])
                           - (hy[m - 1] - hy[m - 2]) * (px[k] - hx[m - 2])) <= 0.0:
            m -= 1
        hx[m] = px[k]
        hy[m] = py[k]
        m += 1
    return m - 1  # last point repeats the first


@njit(cache=True, inline="always")
def _pixel_span(lo: float, hi: float, n: int) -> tuple[int, int]:
    """Pixel centres ``ceil(lo) … floor(hi)`` clipped to ``0 … n − 1`` (empty when a > b)."""
    a = np.int64(np.ceil(lo))
    b = np.int64(np.floor(hi))
    if a < 0:
        a = 0
    if b > n - 1:
        b = n - 1
    return a, b


@njit(cache=True, inline="always")
def _hull_edge(hx: FloatArray, hy: FloatArray, i: int, nh: int,
               step: float) -> tuple[float, float, float, float, int]:
    """Edge ``i → i + 1`` (cyclic) of a hull: start ``(ax, ay)``, vector ``(dx, dy)`` [px] and
    its number of f2 samples ``n = max(1, ceil(len / step))``."""
    j = i + 1 if i + 1 < nh else 0
    ax = hx[i]
    ay = hy[i]
    dx = hx[j] - ax
    dy = hy[j] - ay
    n = np.int64(np.ceil(np.sqrt(dx * dx + dy * dy) / step))
    if n < 1:
        n = 1
    return ax, ay, dx, dy, n


@njit(cache=True)
def _sample_edges(hx: FloatArray, hy: FloatArray, nh: int, w: int, h: int,
                  edist: NDArray[np.uint8], stride: int, step: float,
                  lut: FloatArray) -> tuple[int, float]:
    """f2 samples along the hull outline: (number of samples, sum of scores).

    ``edist`` is one camera's edge-distance map flattened, rows ``stride`` pixels apart.

    Edge ``a → b`` is split into ``n = max(1, ceil(len / step))`` samples
    ``a + k · ((b − a) / n)``; only the samples that can fall inside the image (Liang-Barsky
    on the image widened by 1 px, plus one sample each side) are visited, the rest score 0.
    A hull whose bounding box lies in ``[0, w − 1] × [0, h − 1]`` takes a fast path without
    clipping or bounds checks (every sample rounds to a pixel inside).
    """
    n_tot = 0
    s_tot = 0.0
    xmin = hx[0]
    xmax = hx[0]
    ymin = hy[0]
    ymax = hy[0]
    for i in range(1, nh):
        xmin = min(xmin, hx[i])
        xmax = max(xmax, hx[i])
        ymin = min(ymin, hy[i])
        ymax = max(ymax, hy[i])
    if xmin >= 0.0 and ymin >= 0.0 and xmax <= w - 1.0 and ymax <= h - 1.0:
        for i in range(nh):
            ax, ay, dx, dy, n = _hull_edge(hx, hy, i, nh, step)
            n_tot += n
            sx = dx / n
            sy = dy / n
            kf = 0.0  # float(k), exactly
            s_odd = 0.0  # two accumulators: the adds need not wait on each other
            for k in range(n):
                ix = np.int64(np.floor(ax + kf * sx + 0.5))
                iy = np.int64(np.floor(ay + kf * sy + 0.5))
                kf += 1.0
                v = lut[edist[iy * stride + ix]]
                if k & 1:
                    s_odd += v
                else:
                    s_tot += v
            s_tot += s_odd
        return n_tot, s_tot
    for i in range(nh):
        ax, ay, dx, dy, n = _hull_edge(hx, hy, i, nh, step)
        n_tot += n
        t0 = 0.0
        t1 = 1.0
        ok = True
        for axis in range(2):
            if axis == 0:
                p0 = ax
                d = dx
                hi = w + 0.5
            else:
                p0 = ay
                d = dy
                hi = h + 0.5
            if d == 0.0:
                if p0 < -1.5 or p0 > hi:
                    ok = False
            else:
                ta = (-1.5 - p0) / d
                tb = (hi - p0) / d
                if ta > tb:
                    ta, tb = tb, ta
                if ta > t0:
                    t0 = ta
                if tb < t1:
                    t1 = tb
        if not ok or t0 > t1:
            continue
        k0 = np.int64(np.floor(t0 * n)) - 1
        k1 = np.int64(np.ceil(t1 * n)) + 1
        if k0 < 0:
            k0 = 0
        if k1 > n - 1:
            k1 = n - 1
        sx = dx / n
        sy = dy / n
        for k in range(k0, k1 + 1):
            ix = np.int64(np.floor(ax + k * sx + 0.5))
            iy = np.int64(np.floor(ay + k * sy + 0.5))
            if ix >= 0 and ix < w and iy >= 0 and iy < h:
                s_tot += lut[edist[iy * stride + ix]]
    return n_tot, s_tot


@njit(cache=True)
def _or_span(bits: WordArray, g: int, r: int, x0: int, x1: int) -> None:
    """OR pixels ``x0 … x1`` (inclusive) of row ``r`` into ``bits[g]`` (branch-light)."""
    w0 = x0 >> 6
    w1 = x1 >> 6
    m0 = ALL_ONES << np.uint64(x0 & 63)
    m1 = ALL_ONES >> np.uint64(63 - (x1 & 63))
    if w0 == w1:
        a = m0 & m1
        b = a
    else:
        a = m0
        b = m1
    bits[g, r, w0] |= a
    for ww in range(w0 + 1, w1):
        bits[g, r, ww] = ALL_ONES
    bits[g, r, w1] |= b


@njit(cache=True)
def _raster_hull(hx: FloatArray, hy: FloatArray, nh: int, w: int, h: int, B: WordArray,
                 pa: int, pb: int, WL: IntArray, WH: IntArray) -> tuple[int, int]:
    """OR the pixel spans of one convex hull into bit planes ``B[pa]`` (and ``B[pb]``, pb >= 0).

    Rows ``ceil(ymin) … floor(ymax)`` (clipped to the image) are walked top to bottom with one
    pointer on the right chain (edges with dy > 0, forward from the top vertex) and one on
    the left chain (backward); row ``r`` covers ``[ceil(x_left), floor(x_right)]``.
    ``WL``/``WH`` (H,) widen to the words touched.  Returns the first and last row that got
    pixels (``EMPTY_LO, -1`` when none).
    """
    itop = 0
    ibot = 0
    xmin = hx[0]
    xmax = hx[0]
    for i in range(1, nh):
        if hy[i] < hy[itop]:
            itop = i
        if hy[i] > hy[ibot]:
            ibot = i
        xmin = min(xmin, hx[i])
        xmax = max(xmax, hx[i])
    ymin = hy[itop]
    ymax = hy[ibot]
    if not (ymax > ymin) or xmax < 0.0 or xmin > w - 1.0 or ymax < 0.0 or ymin > h - 1.0:
        return np.int64(EMPTY_LO), np.int64(-1)
    r0, r1 = _pixel_span(ymin, ymax, h)
    rr0 = np.int64(EMPTY_LO)
    rr1 = np.int64(-1)
    ra = itop
    rb = itop + 1 if itop + 1 < nh else 0
    la = itop
    lb = itop - 1 if itop > 0 else nh - 1
    rs = 0.0
    ls = 0.0
    rdirty = True
    ldirty = True
    wlast = w - 1.0
    rf = float(r0) - 1.0  # float(r), exactly (integers are exact in float64)
    for r in range(r0, r1 + 1):
        rf += 1.0
        g = 0
        while (hy[rb] < rf or hy[rb] == hy[ra]) and g < nh:
            ra = rb
            rb = rb + 1 if rb + 1 < nh else 0
            rdirty = True
            g += 1
        g = 0
        while (hy[lb] < rf or hy[lb] == hy[la]) and g < nh:
            la = lb
            lb = lb - 1 if lb > 0 else nh - 1
            ldirty = True
            g += 1
        if rdirty:
            rs = (hx[rb] - hx[ra]) / (hy[rb] - hy[ra])
            rdirty = False
        if ldirty:
            ls = (hx[lb] - hx[la]) / (hy[lb] - hy[la])
            ldirty = False
        xr = hx[ra] + (rf - hy[ra]) * rs
        xl = hx[la] + (rf - hy[la]) * ls
        if xr < 0.0 or xl > wlast:
            continue
        x0, x1 = _pixel_span(xl, xr, w)
        if x0 > x1:
            continue
        if r < rr0:
            rr0 = r
        rr1 = r
        _or_span(B, pa, r, x0, x1)
        if pb >= 0:
            _or_span(B, pb, r, x0, x1)
        wa = x0 >> 6
        wb = x1 >> 6
        if wa < WL[r]:
            WL[r] = wa
        if wb > WH[r]:
            WH[r] = wb
    return rr0, rr1


@njit(cache=True)
def _project_cuboid(wc: FloatArray, s: int, K: FloatArray, dist: FloatArray, Rc: FloatArray,
                    tc: FloatArray, near: float, px: FloatArray, py: FloatArray) -> bool:
    """Project the 8 world corners ``wc[s]`` into ``px``, ``py`` (lens distortion on).

    Returns False when the cuboid is not visible in this camera (a corner at depth
    ``<= near``, or projected beyond ±MAX_PX px / NaN); same operation order as
    :meth:`swarmcap.camera.Camera.project` (:func:`~swarmcap.camera.projection.distorted_pixel`)."""
    for k in range(8):
        X0 = wc[s, k, 0]
        X1 = wc[s, k, 1]
        X2 = wc[s, k, 2]
        # same operation order as Camera.to_camera (X @ R.T + t)
        xc0 = X0 * Rc[0, 0] + X1 * Rc[0, 1] + X2 * Rc[0, 2] + tc[0]
        xc1 = X0 * Rc[1, 0] + X1 * Rc[1, 1] + X2 * Rc[1, 2] + tc[1]
        z = X0 * Rc[2, 0] + X1 * Rc[2, 1] + X2 * Rc[2, 2] + tc[2]
        if not (z > near):
            return False
        u, v = distorted_pixel(xc0, xc1, z, K, dist)
        px[k] = u
        py[k] = v
        if not (abs(u) <= MAX_PX and abs(v) <= MAX_PX):
            return False
    return True


@njit(cache=True)
def _planes(gmask: int, use3: bool) -> tuple[int, int]:
    """Bit planes of a cuboid with group mask ``gmask``: (first, second or -1).

    Planes: 0 = neither legs nor skin, 1 = legs, 2 = skin; the model of all cuboids is
    their OR."""
    if not use3:
        gmask &= 3
    pa = 1 if gmask & 2 else (2 if gmask & 4 else 0)
    pb = 2 if (gmask & 6) == 6 else -1
    return pa, pb


@njit(cache=True)
def _cuboids_into(wc: FloatArray, drawn_shared: bool, fixed: BoolArray, groups: IntArray,
                  cams: CameraArrays, c: int, edist: NDArray[np.uint8], stride: int,
                  params: FitnessParams, B: WordArray, WL: IntArray, WH: IntArray,
                  px: FloatArray, py: FloatArray, order: IntArray, hx: FloatArray,
                  hy: FloatArray, seg_ns: IntArray, seg_ss: FloatArray) -> tuple[int, int]:
    """Rasterise the cuboids of one pose in camera ``c`` into planes ``B`` (rows ``WL``/``WH``).

    Only the cuboids with ``fixed[s] == drawn_shared`` are drawn.  The f2 samples of cuboid
    ``s`` go to ``seg_ns[s]``, ``seg_ss[s]`` (0 when not visible).  Returns the first and
    last row that got pixels (``EMPTY_LO, -1`` when none)."""
    S = wc.shape[0]
    w = cams.size[c, 0]
    h = cams.size[c, 1]
    K = cams.K[c]
    dist = cams.dist[c]
    Rc = cams.R[c]
    tc = cams.t[c]
    ra = np.int64(EMPTY_LO)
    rb = np.int64(-1)
    for s in range(S):
        if fixed[s] != drawn_shared:
            continue
        seg_ns[s] = 0
        seg_ss[s] = 0.0
        if not _project_cuboid(wc, s, K, dist, Rc, tc, params.near, px, py):
            continue
        nh = convex_hull_into(px, py, 8, order, hx, hy)
        if params.use_f2:
            ns, ss = _sample_edges(hx, hy, nh, w, h, edist, stride, params.edge_step,
                                   params.lut)
            seg_ns[s] = ns
            seg_ss[s] = ss
        if nh < 3:
            continue
        pa, pb = _planes(groups[s], params.use_f3)
        rr0, rr1 = _raster_hull(hx, hy, nh, w, h, B, pa, pb, WL, WH)
        if rr1 >= 0:
            if rr0 < ra:
                ra = rr0
            if rr1 > rb:
                rb = rr1
    return ra, rb


@njit(cache=True)
def _corners_into(q: FloatArray, body: BodyArrays, rot: FloatArray, pos: FloatArray,
                  wc: FloatArray) -> None:
    """World corners ``wc`` (S, 8, 3) [m] of pose ``q`` (FK into ``rot``, ``pos``)."""
    S = body.offsets.shape[0]
    corners_local = body.corners
    fk_pose_into(q, body.offsets, body.parents, body.seg_dof, body.seg_axis, body.seg_sign, rot,
                 pos)
    for s in range(S):
        for k in range(8):
            for r in range(3):
                acc = pos[s, r]
                for m in range(3):
                    acc += rot[s, r, m] * corners_local[s, k, m]
                wc[s, k, r] = acc


@njit(cache=True)
def _in_bounds(q: FloatArray, lower: FloatArray, upper: FloatArray) -> bool:
    """Every DOF within its bounds (False for NaN too)."""
    for d in range(q.shape[0]):
        v = q[d]
        if not (v >= lower[d] and v <= upper[d]):
            return False
    return True


@njit(cache=True)
def shared_segments(poses: FloatArray, lower: FloatArray, upper: FloatArray, parents: IntArray,
                    seg_dof: IntArray, fixed: BoolArray) -> int:
    """Mark in ``fixed`` (S,) the cuboids that are the same for every valid pose of a swarm.

    A cuboid's corners depend on the root translation ``q[0:3]`` and the rotational DOF of
    the segment and its ancestors; when all of those are equal across the valid poses its
    corners are bit-identical, so it can be rasterised once for the whole call (the local
    stages of GLPSO move the legs or the arms only).  Returns the index of the first valid
    pose (-1: fewer than 2 valid poses, nothing marked)."""
    P = poses.shape[0]
    D = poses.shape[1]
    S = parents.shape[0]
    for s in range(S):
        fixed[s] = False
    p0 = -1
    n_ok = 0
    same = np.ones(D, dtype=np.bool_)
    for p in range(P):
        if not _in_bounds(poses[p], lower, upper):
            continue
        n_ok += 1
        if p0 < 0:
            p0 = p
            continue
        for d in range(D):
            if poses[p, d] != poses[p0, d]:
                same[d] = False
    if n_ok < 2:
        return -1
    for s in range(S):  # parents come before their children
        ok = same[0] and same[1] and same[2] if parents[s] < 0 else fixed[parents[s]]
        for k in range(seg_dof.shape[1]):
            d = seg_dof[s, k]
            if d >= 0 and not same[d]:
                ok = False
        fixed[s] = ok
    return p0


@njit(cache=True)
def _pose_work(S: int) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray,
                                IntArray, FloatArray, FloatArray]:
    """Work arrays for drawing one pose of ``S`` cuboids: FK ``rot`` (S, 3, 3), ``pos``
    (S, 3), world corners ``wc`` (S, 8, 3), projected corners ``px``, ``py`` (8,), hull
    ``order`` (8,) int64 and hull ``hx``, ``hy`` (16,)."""
    return (np.empty((S, 3, 3)), np.empty((S, 3)), np.empty((S, 8, 3)), np.empty(8),
            np.empty(8), np.empty(8, dtype=np.int64), np.empty(16), np.empty(16))


@njit(cache=True, parallel=True)
def evaluate_swarm(poses: FloatArray, body: BodyArrays, cams: CameraArrays, frame: FrameArrays,
                   params: FitnessParams, scratch: Scratch, shared: SharedScratch,
                   result: Outputs, threads: int, chunk: int, counter: IntArray) -> None:
    """Score a swarm (numba, parallel over particle chunks).

    Parameters
    ----------
    poses : (P, 26) float64
    body : BodyArrays
    cams : CameraArrays
    frame : FrameArrays
    params : FitnessParams
    scratch : Scratch
        One slot per worker (at least ``threads``).
    shared : SharedScratch
        The cuboids shared by every valid pose (:func:`shared_segments`) are drawn once into
        it before the particles; the particles then draw only their own cuboids and OR the
        shared planes in while counting; the shared cuboids' f2 samples are added in the same
        cuboid order, so the result is bit-identical to drawing all.
    result : Outputs
        Fitness ``(P,)`` (``-inf`` for invalid poses), and the raw counts when asked.
    threads : int
        Workers (``prange`` iterations, one per numba thread: at most the calling thread's
        ``numba.get_num_threads()``, which the caller checks), at most the scratch slots and
        the particles; 0: one.  (The thread count is not set in here: numba's thread
        functions would make the kernel uncachable.)
    chunk : int
        Particles per chunk (0: about 8 chunks per worker).  The workers take chunks
        ``0, 1, …`` from ``counter`` (an atomic add) until none is left, so a worker that
        the machine slows down (image decoding, the cue threads) holds up one small chunk,
        not a fixed share of the swarm.
    counter : (1,) int64
        The chunk counter (overwritten).

    Both scratch bundles are left in their initial state on return; every particle's
    fitness is computed alone, so results do not depend on ``threads`` or ``chunk``.
    """
    T = scratch.bits.shape[0]
    C = cams.K.shape[0]
    S = body.offsets.shape[0]
    fixed = shared.fixed
    p0 = shared_segments(poses, body.lower, body.upper, body.parents, body.seg_dof, fixed)
    n_fixed = 0
    for s in range(S):
        if fixed[s]:
            n_fixed += 1
    for c in range(C):
        shared.rows[c, 0] = EMPTY_LO
        shared.rows[c, 1] = -1
    if n_fixed > 0:
        rot, pos, wc, px, py, order, hx, hy = _pose_work(S)
        stride = frame.edge_dist.shape[1] // scratch.bits.shape[2]
        _corners_into(poses[p0], body, rot, pos, wc)
        for c in range(C):
            if not frame.valid[c]:
                continue
            ra, rb = _cuboids_into(wc, True, fixed, body.groups, cams, c, frame.edge_dist[c],
                                   stride, params, shared.bits[c], shared.wlo[c],
                                   shared.whi[c], px, py, order, hx, hy, shared.ns[c],
                                   shared.ss[c])
            shared.rows[c, 0] = ra
            shared.rows[c, 1] = rb
    P = poses.shape[0]
    n_work = max(1, min(threads, T, P))
    size = chunk if chunk > 0 else max(1, -(-P // (8 * n_work)))
    n_chunks = -(-P // size)
    counter[0] = 0
    for w in prange(n_work):
        _score_worker(w, size, n_chunks, counter, poses, body, cams, frame, params, scratch,
                      shared, n_fixed > 0, result)
    if n_fixed > 0:  # leave the shared scratch as found
        bbits = shared.bits
        bwl = shared.wlo
        bwh = shared.whi
        for c in range(C):
            for r in range(shared.rows[c, 0], shared.rows[c, 1] + 1):
                for ww in range(bwl[c, r], bwh[c, r] + 1):
                    bbits[c, 0, r, ww] = np.uint64(0)
                    bbits[c, 1, r, ww] = np.uint64(0)
                    bbits[c, 2, r, ww] = np.uint64(0)
                bwl[c, r] = EMPTY_LO
                bwh[c, r] = -1
        for s in range(S):
            fixed[s] = False


@njit(cache=True, inline="always")
def _count_row(B: WordArray, BB: WordArray, shared: bool, r: int, lo: int, hi: int,
               CF: WordArray, CL: WordArray, CS: WordArray
               ) -> tuple[int, int, int, int, int, int]:
    """Popcounts of row ``r``, words ``lo … hi``, of the particle's planes ``B`` (OR the
    shared planes ``BB`` when ``shared``) against the cue rows: ``|M|, |M∩F|, |M_L|,
    |M_L∩L|, |M_S|, |M_S∩S|``; clears those words of ``B``."""
    n0 = np.int64(0)
    i0 = np.int64(0)
    n1 = np.int64(0)
    i1 = np.int64(0)
    n2 = np.int64(0)
    i2 = np.int64(0)
    for ww in range(lo, hi + 1):
        b0 = B[0, r, ww]
        b1 = B[1, r, ww]
        b2 = B[2, r, ww]
        if shared:
            b0 |= BB[0, r, ww]
            b1 |= BB[1, r, ww]
            b2 |= BB[2, r, ww]
        m = b0 | b1 | b2
        if m != 0:
            n0 += popcount(m)
            i0 += popcount(m & CF[r, ww])
            n1 += popcount(b1)
            i1 += popcount(b1 & CL[r, ww])
            n2 += popcount(b2)
            i2 += popcount(b2 & CS[r, ww])
            B[0, r, ww] = np.uint64(0)
            B[1, r, ww] = np.uint64(0)
            B[2, r, ww] = np.uint64(0)
    return n0, i0, n1, i1, n2, i2


@njit(cache=True)
def _count_camera(B: WordArray, WL: IntArray, WH: IntArray, ra: int, rb: int,
                  shared: SharedScratch, use_shared: bool, c: int, frame: FrameArrays,
                  cnt: IntArray) -> None:
    """Pixel counts of one pose in camera ``c`` into ``cnt`` (6,): ``|M|, |M∩F|, |M_L|,
    |M_L∩L|, |M_S|, |M_S∩S|`` over rows ``ra … rb`` of the particle's planes ``B`` (words
    ``WL``/``WH``), the shared planes OR-ed in when ``use_shared``; leaves ``B``, ``WL``,
    ``WH`` cleared."""
    n0 = np.int64(0)
    i0 = np.int64(0)
    n1 = np.int64(0)
    i1 = np.int64(0)
    n2 = np.int64(0)
    i2 = np.int64(0)
    CF = frame.bits[c, 0]
    CL = frame.bits[c, 1]
    CS = frame.bits[c, 2]
    BB = shared.bits[c]
    bwl = shared.wlo
    bwh = shared.whi
    if use_shared:
        if shared.rows[c, 0] < ra:
            ra = shared.rows[c, 0]
        if shared.rows[c, 1] > rb:
            rb = shared.rows[c, 1]
    for r in range(ra, rb + 1):
        lo = WL[r]
        hi = WH[r]
        if use_shared:
            lo = min(lo, bwl[c, r])
            hi = max(hi, bwh[c, r])
        a0, a1, a2, a3, a4, a5 = _count_row(B, BB, use_shared, r, lo, hi, CF, CL, CS)
        n0 += a0
        i0 += a1
        n1 += a2
        i1 += a3
        n2 += a4
        i2 += a5
        WL[r] = EMPTY_LO
        WH[r] = -1
    cnt[0] = n0
    cnt[1] = i0
    cnt[2] = n1
    cnt[3] = i1
    cnt[4] = n2
    cnt[5] = i2


@njit(cache=True)
def _half_overlap(inter: int, cue: int, model: int) -> float:
    """``½ (|M∩I| / |I| + |M∩I| / |M|)``, a ratio with an empty denominator counting 0
    (``_ratio`` of :func:`swarmcap.fitness.config.fitness_from_counts`)."""
    ov = 0.0
    if cue > 0:
        ov += inter / cue
    if model > 0:
        ov += inter / model
    return 0.5 * ov


@njit(cache=True)
def _camera_fitness(cnt: IntArray, cue: IntArray, n_samp: int, s_samp: float,
                    params: FitnessParams) -> float:
    """The fitness of one pose in one camera (:func:`~swarmcap.fitness.config.fitness_from_counts`).

    ``cnt`` (6,) are ``|M|, |M∩F|, |M_L|, |M_L∩L|, |M_S|, |M_S∩S|``, ``cue`` (3,) ``|F|, |L|,
    |S|``; ``n_samp``, ``s_samp`` the f2 samples and the sum of their scores."""
    f = 0.0
    if params.use_f1:
        ov0 = _half_overlap(cnt[1], cue[0], cnt[0])
        ov1 = _half_overlap(cnt[3], cue[1], cnt[2])
        pw = params.part_weight
        f += params.w1 * ((1.0 - pw) * ov0 + pw * ov1)
    if params.use_f2 and n_samp > 0:
        f += params.w2 * (s_samp / n_samp)
    if params.use_f3:
        f += params.w3 * _half_overlap(cnt[5], cue[2], cnt[4])
    return f


@njit(cache=True)
def _pose_penalty(q: FloatArray, wc: FloatArray, params: FitnessParams) -> float:
    """Floor and neutral priors of pose ``q`` with world corners ``wc`` (S, 8, 3)
    (:func:`swarmcap.fitness.priors.pose_penalty`)."""
    pen = 0.0
    if params.floor_weight != 0.0:  # floor: lowest shin corner below the floor
        zmin = np.inf
        for s in params.foot_segments:
            for k in range(8):
                if wc[s, k, 2] < zmin:
                    zmin = wc[s, k, 2]
        gap = params.floor_z - params.floor_tolerance - zmin
        if gap > 0.0:
            pen += params.floor_weight * gap
    if params.neutral_weight != 0.0:  # neutral pull of the flat DOF
        acc = 0.0
        for d in params.neutral_dofs:
            v = q[d]
            acc += v * v
        pen += params.neutral_weight * acc * params.neutral_inv_var
    return pen


@njit(cache=True)
def _clear_counts(result: Outputs, p: int, c: int) -> None:
    """Zero the raw counts of pose ``p`` in camera ``c``."""
    for k in range(7):
        result.counts[p, c, k] = 0
    result.edge_score[p, c] = 0.0


@njit(cache=True)
def _score_worker(slot: int, size: int, n_chunks: int, counter: IntArray, poses: FloatArray,
                  body: BodyArrays, cams: CameraArrays, frame: FrameArrays,
                  params: FitnessParams, scratch: Scratch, shared: SharedScratch,
                  use_shared: bool, result: Outputs) -> None:
    """One worker of :func:`evaluate_swarm` (serial): take chunks of ``size`` particles from
    ``counter`` until all ``n_chunks`` are taken, and score them with scratch slot ``slot``."""
    P = poses.shape[0]
    S = body.offsets.shape[0]
    C = cams.K.shape[0]
    stride = frame.edge_dist.shape[1] // scratch.bits.shape[2]  # padded width W = (H * W) / H
    write = result.write_counts
    fixed = shared.fixed
    n_valid = 0
    for c in range(C):
        if frame.valid[c]:
            n_valid += 1
    rot, pos, wc, px, py, order, hx, hy = _pose_work(S)
    cnt = np.empty(6, dtype=np.int64)
    seg_ns = np.zeros(S, dtype=np.int64)
    seg_ss = np.zeros(S)
    B = scratch.bits[slot]
    WL = scratch.wlo[slot]
    WH = scratch.whi[slot]
    while True:
        k: int = _fetch_add(counter, np.int64(1))
        if k >= n_chunks:
            break
        for p in range(k * size, min(P, (k + 1) * size)):
            q = poses[p]
            if not _in_bounds(q, body.lower, body.upper):
                result.fitness[p] = -np.inf
                if write:
                    for c in range(C):
                        _clear_counts(result, p, c)
                continue
            _corners_into(q, body, rot, pos, wc)
            total = 0.0
            for c in range(C):
                if not frame.valid[c]:
                    if write:
                        _clear_counts(result, p, c)
                    continue
                ra, rb = _cuboids_into(wc, False, fixed, body.groups, cams, c,
                                       frame.edge_dist[c], stride, params, B, WL, WH, px, py,
                                       order, hx, hy, seg_ns, seg_ss)
                # f2 samples summed in cuboid order, shared cuboids included (bit-identical
                # to drawing every cuboid here)
                n_samp = 0
                s_samp = 0.0
                for s in range(S):
                    if fixed[s]:
                        n_samp += shared.ns[c, s]
                        s_samp += shared.ss[c, s]
                    else:
                        n_samp += seg_ns[s]
                        s_samp += seg_ss[s]
                _count_camera(B, WL, WH, ra, rb, shared, use_shared, c, frame, cnt)
                total += _camera_fitness(cnt, frame.counts[c], n_samp, s_samp, params)
                if write:
                    for kk in range(6):
                        result.counts[p, c, kk] = cnt[kk]
                    result.counts[p, c, 6] = n_samp
                    result.edge_score[p, c] = s_samp
            pen = _pose_penalty(q, wc, params)
            result.fitness[p] = (total / n_valid if n_valid > 0 else 0.0) - pen
