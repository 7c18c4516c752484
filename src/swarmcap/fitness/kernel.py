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
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange, types
from numba.extending import intrinsic

from swarmcap.body.kinematics import fk_pose_into

ALL_ONES = np.uint64(0xFFFFFFFFFFFFFFFF)
MAX_PX = 1.0e6
"""A cuboid with a projected corner beyond ±MAX_PX px (or NaN) is not visible in that camera."""


@intrinsic
def _ctpop(typingctx, x):  # type: ignore[no-untyped-def]
    """LLVM ``ctpop`` on a uint64 (one POPCNT instruction on x86-64 with popcnt)."""
    if not isinstance(x, types.Integer):
        return None
    sig = types.uint64(types.uint64)

    def codegen(context, builder, signature, args):  # type: ignore[no-untyped-def]
        return builder.ctpop(args[0])

    return sig, codegen


@njit(cache=True)
def popcount(x):  # type: ignore[no-untyped-def]
    """Number of set bits of a uint64 (hardware popcount via LLVM ``ctpop``)."""
    return np.int64(_ctpop(np.uint64(x)))


@njit(cache=True)
def popcount_swar(x):  # type: ignore[no-untyped-def]
    """Number of set bits of a uint64, SWAR bit tricks (portable fallback; tests compare)."""
    x = np.uint64(x)
    x = x - ((x >> np.uint64(1)) & np.uint64(0x5555555555555555))
    x = (x & np.uint64(0x3333333333333333)) + ((x >> np.uint64(2)) & np.uint64(0x3333333333333333))
    x = (x + (x >> np.uint64(4))) & np.uint64(0x0F0F0F0F0F0F0F0F)
    return np.int64((x * np.uint64(0x0101010101010101)) >> np.uint64(56))


@njit(cache=True)
def popcount_array(a):  # type: ignore[no-untyped-def]
    """Total set bits of a uint64 array (any shape)."""
    n = np.int64(0)
    for v in a.ravel():
        n += popcount(v)
    return n


@njit(cache=True)
def convex_hull_into(px, py, n, order, hx, hy):  # type: ignore[no-untyped-def]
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


@njit(cache=True)
def _sample_edges(hx, hy, nh, w, h, edist, stride, step, lut):  # type: ignore[no-untyped-def]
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
            j = i + 1 if i + 1 < nh else 0
            ax = hx[i]
            ay = hy[i]
            dx = hx[j] - ax
            dy = hy[j] - ay
            n = np.int64(np.ceil(np.sqrt(dx * dx + dy * dy) / step))
            if n < 1:
                n = 1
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
        j = i + 1 if i + 1 < nh else 0
        ax = hx[i]
        ay = hy[i]
        dx = hx[j] - ax
        dy = hy[j] - ay
        L = np.sqrt(dx * dx + dy * dy)
        n = np.int64(np.ceil(L / step))
        if n < 1:
            n = 1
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
def _or_span(bits, g, r, x0, x1):  # type: ignore[no-untyped-def]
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
def _raster_hull(hx, hy, nh, w, h, B, pa, pb, WL, WH):  # type: ignore[no-untyped-def]
    """OR the pixel spans of one convex hull into bit planes ``B[pa]`` (and ``B[pb]``, pb >= 0).

    Rows ``ceil(ymin) … floor(ymax)`` (clipped to the image) are walked top to bottom with one
    pointer on the right chain (edges with dy > 0, forward from the top vertex) and one on
    the left chain (backward); row ``r`` covers ``[ceil(x_left), floor(x_right)]``.
    ``WL``/``WH`` (H,) widen to the words touched.  Returns the first and last row that got
    pixels (``big, -1`` when none).
    """
    big = np.int64(1) << 40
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
        return big, -1
    r0 = np.int64(np.ceil(ymin))
    r1 = np.int64(np.floor(ymax))
    if r0 < 0:
        r0 = 0
    if r1 > h - 1:
        r1 = h - 1
    rr0 = big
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
        x0 = np.int64(np.ceil(xl))
        x1 = np.int64(np.floor(xr))
        if x0 < 0:
            x0 = 0
        if x1 > w - 1:
            x1 = w - 1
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
def _project_cuboid(wc, s, K, k1, k2, p1, p2, k3, Rc, tc, near, px, py):  # type: ignore[no-untyped-def]
    """Project the 8 world corners ``wc[s]`` into ``px``, ``py`` (lens distortion on).

    Returns False when the cuboid is not visible in this camera (a corner at depth
    ``<= near``, or projected beyond ±MAX_PX px / NaN); same operation order as
    :meth:`swarmcap.camera.Camera.project`."""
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
        x = xc0 / z
        y = xc1 / z
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        px[k] = K[0, 0] * xd + K[0, 1] * yd + K[0, 2]
        py[k] = K[1, 1] * yd + K[1, 2]
        if not (abs(px[k]) <= MAX_PX and abs(py[k]) <= MAX_PX):
            return False
    return True


@njit(cache=True)
def _planes(gmask, use3):  # type: ignore[no-untyped-def]
    """Bit planes of a cuboid with group mask ``gmask``: (first, second or -1).

    Planes: 0 = neither legs nor skin, 1 = legs, 2 = skin; the model of all cuboids is
    their OR."""
    if not use3:
        gmask &= 3
    pa = 1 if gmask & 2 else (2 if gmask & 4 else 0)
    pb = 2 if (gmask & 6) == 6 else -1
    return pa, pb


@njit(cache=True)
def _cuboids_into(wc, s_from_fixed, fixed, seg_groups, c, w, h, Ks, dists, Rs, ts, edist,
                  stride, step, lut, near, use2, use3, B, WL, WH, px, py, order, hx, hy,
                  seg_ns, seg_ss):  # type: ignore[no-untyped-def]
    """Rasterise the cuboids of one pose in camera ``c`` into planes ``B`` (rows ``WL``/``WH``).

    Only the cuboids with ``fixed[s] == s_from_fixed`` are drawn.  The f2 samples of cuboid
    ``s`` go to ``seg_ns[s]``, ``seg_ss[s]`` (0 when not visible).  Returns the first and
    last row that got pixels (``2**40, -1`` when none)."""
    S = wc.shape[0]
    big = np.int64(1) << 40
    K = Ks[c]
    k1 = dists[c, 0]
    k2 = dists[c, 1]
    p1 = dists[c, 2]
    p2 = dists[c, 3]
    k3 = dists[c, 4]
    Rc = Rs[c]
    tc = ts[c]
    ra = big
    rb = np.int64(-1)
    for s in range(S):
        if fixed[s] != s_from_fixed:
            continue
        seg_ns[s] = 0
        seg_ss[s] = 0.0
        if not _project_cuboid(wc, s, K, k1, k2, p1, p2, k3, Rc, tc, near, px, py):
            continue
        nh = convex_hull_into(px, py, 8, order, hx, hy)
        if use2:
            ns, ss = _sample_edges(hx, hy, nh, w, h, edist, stride, step, lut)
            seg_ns[s] = ns
            seg_ss[s] = ss
        if nh < 3:
            continue
        pa, pb = _planes(seg_groups[s], use3)
        rr0, rr1 = _raster_hull(hx, hy, nh, w, h, B, pa, pb, WL, WH)
        if rr1 >= 0:
            if rr0 < ra:
                ra = rr0
            if rr1 > rb:
                rb = rr1
    return ra, rb


@njit(cache=True)
def _corners_into(q, offsets, parents, seg_dof, seg_axis, seg_sign, corners_local, rot, pos,
                  wc):  # type: ignore[no-untyped-def]
    """World corners ``wc`` (S, 8, 3) [m] of pose ``q`` (FK into ``rot``, ``pos``)."""
    S = offsets.shape[0]
    fk_pose_into(q, offsets, parents, seg_dof, seg_axis, seg_sign, rot, pos)
    for s in range(S):
        for k in range(8):
            for r in range(3):
                acc = pos[s, r]
                for m in range(3):
                    acc += rot[s, r, m] * corners_local[s, k, m]
                wc[s, k, r] = acc


@njit(cache=True)
def _in_bounds(q, lower, upper):  # type: ignore[no-untyped-def]
    """Every DOF within its bounds (False for NaN too)."""
    for d in range(q.shape[0]):
        v = q[d]
        if not (v >= lower[d] and v <= upper[d]):
            return False
    return True


@njit(cache=True)
def shared_segments(poses, lower, upper, parents, seg_dof, fixed):  # type: ignore[no-untyped-def]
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


@njit(cache=True, parallel=True)
def evaluate_swarm(poses, lower, upper, offsets, parents, seg_dof, seg_axis,  # type: ignore[no-untyped-def]
                   seg_sign, corners_local, seg_groups, Ks, dists, Rs, ts, sizes, valid_cams,
                   cue_bits, cue_counts, edge_dist, lut, fparams, flags,
                   bits, wlo, whi, out, counts, esum, prior_idx, base):
    """Score a swarm (numba, parallel over particle chunks).

    Parameters
    ----------
    poses : (P, 26) float64
    lower, upper : (26,) float64
        Bounds; a pose outside (or non-finite) scores -inf.
    offsets, parents, seg_dof, seg_axis, seg_sign
        Kinematic tables (:func:`swarmcap.body.kinematics.kinematic_tables`).
    corners_local : (S, 8, 3) float64
        Cuboid corners in segment frames [m].
    seg_groups : (S,) int64
        Group bit mask per segment (bit 0 all, 1 legs, 2 skin).
    Ks, dists, Rs, ts, sizes : camera arrays of :meth:`Rig.packed`.
    valid_cams : (C,) bool
    cue_bits : (C, 3, H, NW) uint64
        Cue bitsets (fg, legs, skin), bit ``j`` of word ``k`` = pixel ``64 k + j``.
    cue_counts : (C, 3) int64
        ``|F|, |L|, |S|``.
    edge_dist : (C, H * W) uint8
        Edge-distance maps, rows flattened (row stride W).
    lut : (256,) float64
        Edge score per distance, ``1 − min(d, d_max) / d_max``.
    fparams : (12,) float64
        ``w1, w2, w3, part_weight, edge_trunc, edge_step, near``, then the pose prior
        (:mod:`swarmcap.fitness.priors`): ``floor_weight, floor_tolerance, floor_z,
        neutral_weight, 1 / neutral_sigma²``.
    flags : (4,) int64
        ``use_f1, use_f2, use_f3, write_counts``.
    bits : (T, 3, H, NW) uint64, zero (bit planes: other cuboids, leg group, skin group);
    wlo, whi : (T, H) int64 (wlo huge, whi -1)
        Per-chunk scratch, left in its initial state on return.
    out : (P,) float64
        Fitness.
    counts : (P, C, 7) int64;  esum : (P, C) float64
        Raw counts, written when ``flags[3]``.
    prior_idx : (2 + N,) int64
        The two shin segments (floor prior), then the DOF indices of the neutral prior.
    base : tuple
        Scratch for the cuboids shared by the whole swarm (:func:`shared_segments`), drawn
        once before the particles: ``(fixed (S,) bool, bits (C, 3, H, NW) uint64 zero,
        wlo, whi (C, H) int64, rows (C, 2) int64, ns (C, S) int64, ss (C, S) float64)``,
        left in its initial state on return.  The particles then draw only their own
        cuboids and OR the shared planes in while counting; the shared cuboids' f2 samples
        are added in the same cuboid order, so the result is bit-identical to drawing all.
    """
    T = bits.shape[0]
    fixed, bbits, bwl, bwh, brows, bns, bss = base
    C = Ks.shape[0]
    S = offsets.shape[0]
    p0 = shared_segments(poses, lower, upper, parents, seg_dof, fixed)
    n_fixed = 0
    for s in range(S):
        if fixed[s]:
            n_fixed += 1
    big = np.int64(1) << 40
    for c in range(C):
        brows[c, 0] = big
        brows[c, 1] = -1
    if n_fixed > 0:
        rot = np.empty((S, 3, 3))
        pos = np.empty((S, 3))
        wc = np.empty((S, 8, 3))
        px = np.empty(8)
        py = np.empty(8)
        order = np.empty(8, dtype=np.int64)
        hx = np.empty(16)
        hy = np.empty(16)
        stride = edge_dist.shape[1] // bits.shape[2]
        _corners_into(poses[p0], offsets, parents, seg_dof, seg_axis, seg_sign, corners_local,
                      rot, pos, wc)
        for c in range(C):
            if not valid_cams[c]:
                continue
            ra, rb = _cuboids_into(wc, True, fixed, seg_groups, c, sizes[c, 0], sizes[c, 1],
                                   Ks, dists, Rs, ts, edge_dist[c], stride, fparams[5], lut,
                                   fparams[6], flags[1] != 0, flags[2] != 0, bbits[c], bwl[c],
                                   bwh[c], px, py, order, hx, hy, bns[c], bss[c])
            brows[c, 0] = ra
            brows[c, 1] = rb
    for chunk in prange(T):
        _score_chunk(chunk, poses, lower, upper, offsets, parents, seg_dof, seg_axis, seg_sign,
                     corners_local, seg_groups, Ks, dists, Rs, ts, sizes, valid_cams, cue_bits,
                     cue_counts, edge_dist, lut, fparams, flags, bits, wlo, whi, out, counts,
                     esum, prior_idx, fixed, n_fixed, bbits, bwl, bwh, brows, bns, bss)
    if n_fixed > 0:  # leave the shared scratch as found
        for c in range(C):
            for r in range(brows[c, 0], brows[c, 1] + 1):
                for ww in range(bwl[c, r], bwh[c, r] + 1):
                    bbits[c, 0, r, ww] = np.uint64(0)
                    bbits[c, 1, r, ww] = np.uint64(0)
                    bbits[c, 2, r, ww] = np.uint64(0)
                bwl[c, r] = big
                bwh[c, r] = -1
        for s in range(S):
            fixed[s] = False


@njit(cache=True, inline="always")
def _count_row(B, BB, shared, r, lo, hi, CF, CL, CS):  # type: ignore[no-untyped-def]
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
def _score_chunk(chunk, poses, lower, upper, offsets, parents, seg_dof,  # type: ignore[no-untyped-def]
                 seg_axis, seg_sign, corners_local, seg_groups, Ks, dists, Rs, ts, sizes,
                 valid_cams, cue_bits, cue_counts, edge_dist, lut, fparams, flags, bits, wlo,
                 whi, out, counts, esum, prior_idx, fixed, n_fixed, bbits, bwl, bwh, brows,
                 bns, bss):
    """Score the particles ``chunk, chunk + T, …`` with scratch slot ``chunk`` (serial)."""
    P = poses.shape[0]
    S = offsets.shape[0]
    C = Ks.shape[0]
    T = bits.shape[0]
    stride = edge_dist.shape[1] // bits.shape[2]  # padded width W = (H * W) / H
    w1 = fparams[0]
    w2 = fparams[1]
    w3 = fparams[2]
    pw = fparams[3]
    step = fparams[5]
    near = fparams[6]
    use1 = flags[0] != 0
    use2 = flags[1] != 0
    use3 = flags[2] != 0
    write = flags[3] != 0
    n_valid = 0
    for c in range(C):
        if valid_cams[c]:
            n_valid += 1
    rot = np.empty((S, 3, 3))
    pos = np.empty((S, 3))
    wc = np.empty((S, 8, 3))
    px = np.empty(8)
    py = np.empty(8)
    order = np.empty(8, dtype=np.int64)
    hx = np.empty(16)
    hy = np.empty(16)
    cnt = np.empty(6, dtype=np.int64)
    seg_ns = np.zeros(S, dtype=np.int64)
    seg_ss = np.zeros(S)
    B = bits[chunk]
    WL = wlo[chunk]
    WH = whi[chunk]
    for p in range(chunk, P, T):
        q = poses[p]
        if not _in_bounds(q, lower, upper):
            out[p] = -np.inf
            if write:
                for c in range(C):
                    for k in range(7):
                        counts[p, c, k] = 0
                    esum[p, c] = 0.0
            continue
        _corners_into(q, offsets, parents, seg_dof, seg_axis, seg_sign, corners_local, rot,
                      pos, wc)
        total = 0.0
        for c in range(C):
            if not valid_cams[c]:
                if write:
                    for k in range(7):
                        counts[p, c, k] = 0
                    esum[p, c] = 0.0
                continue
            ra, rb = _cuboids_into(wc, False, fixed, seg_groups, c, sizes[c, 0], sizes[c, 1],
                                   Ks, dists, Rs, ts, edge_dist[c], stride, step, lut, near,
                                   use2, use3, B, WL, WH, px, py, order, hx, hy, seg_ns,
                                   seg_ss)
            # f2 samples summed in cuboid order, shared cuboids included (bit-identical to
            # drawing every cuboid here)
            n_samp = 0
            s_samp = 0.0
            for s in range(S):
                if fixed[s]:
                    n_samp += bns[c, s]
                    s_samp += bss[c, s]
                else:
                    n_samp += seg_ns[s]
                    s_samp += seg_ss[s]
            # popcounts (and clearing of the scratch); the shared planes OR-ed in
            n0 = np.int64(0)
            i0 = np.int64(0)
            n1 = np.int64(0)
            i1 = np.int64(0)
            n2 = np.int64(0)
            i2 = np.int64(0)
            CF = cue_bits[c, 0]
            CL = cue_bits[c, 1]
            CS = cue_bits[c, 2]
            BB = bbits[c]
            shared = n_fixed > 0
            if shared:
                if brows[c, 0] < ra:
                    ra = brows[c, 0]
                if brows[c, 1] > rb:
                    rb = brows[c, 1]
            for r in range(ra, rb + 1):
                lo = WL[r]
                hi = WH[r]
                if shared:
                    lo = min(lo, bwl[c, r])
                    hi = max(hi, bwh[c, r])
                a0, a1, a2, a3, a4, a5 = _count_row(B, BB, shared, r, lo, hi, CF, CL, CS)
                n0 += a0
                i0 += a1
                n1 += a2
                i1 += a3
                n2 += a4
                i2 += a5
                WL[r] = np.int64(1) << 40
                WH[r] = -1
            cnt[0] = n0
            cnt[1] = i0
            cnt[2] = n1
            cnt[3] = i1
            cnt[4] = n2
            cnt[5] = i2
            fc = 0.0
            if use1:
                ov0 = 0.0
                ov1 = 0.0
                if cue_counts[c, 0] > 0:
                    ov0 += cnt[1] / cue_counts[c, 0]
                if cnt[0] > 0:
                    ov0 += cnt[1] / cnt[0]
                if cue_counts[c, 1] > 0:
                    ov1 += cnt[3] / cue_counts[c, 1]
                if cnt[2] > 0:
                    ov1 += cnt[3] / cnt[2]
                fc += w1 * ((1.0 - pw) * (0.5 * ov0) + pw * (0.5 * ov1))
            if use2 and n_samp > 0:
                fc += w2 * (s_samp / n_samp)
            if use3:
                ov2 = 0.0
                if cue_counts[c, 2] > 0:
                    ov2 += cnt[5] / cue_counts[c, 2]
                if cnt[4] > 0:
                    ov2 += cnt[5] / cnt[4]
                fc += w3 * (0.5 * ov2)
            total += fc
            if write:
                for k in range(6):
                    counts[p, c, k] = cnt[k]
                counts[p, c, 6] = n_samp
                esum[p, c] = s_samp
        pen = 0.0
        if fparams[7] != 0.0:                 # floor: lowest shin corner below the floor
            zmin = np.inf
            for j in range(2):
                sj = prior_idx[j]
                for k in range(8):
                    if wc[sj, k, 2] < zmin:
                        zmin = wc[sj, k, 2]
            gap = fparams[9] - fparams[8] - zmin
            if gap > 0.0:
                pen += fparams[7] * gap
        if fparams[10] != 0.0:                # neutral pull of the flat DOF
            acc = 0.0
            for j in range(2, prior_idx.shape[0]):
                v = q[prior_idx[j]]
                acc += v * v
            pen += fparams[10] * acc * fparams[11]
        out[p] = (total / n_valid if n_valid > 0 else 0.0) - pen
