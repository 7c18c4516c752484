"""Building blocks of the fitness kernel: popcount, row packing, convex hull."""

from __future__ import annotations

import numpy as np
from numba import njit

from swarmcap.fitness.engine import pack_rows
from swarmcap.fitness.kernel import convex_hull_into, popcount, popcount_array, popcount_swar
from swarmcap.fitness.reference import convex_hull


@njit(cache=True)
def _both(a):  # type: ignore[no-untyped-def]
    out = np.empty((a.size, 2), dtype=np.int64)
    for i in range(a.size):
        out[i, 0] = popcount(a[i])
        out[i, 1] = popcount_swar(a[i])
    return out


def test_popcount_intrinsic_and_swar_agree_with_python() -> None:
    rng = np.random.default_rng(0)
    vals = rng.integers(0, 2**63, size=500, dtype=np.uint64) * np.uint64(2) + rng.integers(
        0, 2, size=500, dtype=np.uint64)
    vals = np.concatenate([vals, np.array([0, 1, 2**63, 2**64 - 1], dtype=np.uint64)])
    got = _both(vals)
    want = np.array([bin(int(v)).count("1") for v in vals])
    np.testing.assert_array_equal(got[:, 0], want)
    np.testing.assert_array_equal(got[:, 1], want)
    assert popcount_array(vals) == want.sum()


def test_pack_rows_bit_layout() -> None:
    rng = np.random.default_rng(1)
    m = rng.random((3, 5, 130)) < 0.3
    bits = pack_rows(m, 3)
    assert bits.shape == (3, 5, 3) and bits.dtype == np.uint64
    for idx in np.ndindex(m.shape):
        c, r, x = idx
        assert bool((int(bits[c, r, x // 64]) >> (x % 64)) & 1) == m[idx]
    # padding bits (x >= 130) are zero
    assert int(bits[..., 2].max()) < (1 << (130 - 128))


def test_hull_kernel_matches_reference_hull() -> None:
    rng = np.random.default_rng(2)
    order = np.empty(8, dtype=np.int64)
    hx = np.empty(16)
    hy = np.empty(16)
    for _ in range(200):
        pts = rng.normal(size=(8, 2)) * rng.uniform(1, 300)
        if rng.random() < 0.2:  # duplicated and collinear points
            pts[3] = pts[2]
            pts[5] = 0.5 * (pts[0] + pts[1])
        n = convex_hull_into(pts[:, 0].copy(), pts[:, 1].copy(), 8, order, hx, hy)
        ref = convex_hull(pts)
        np.testing.assert_array_equal(np.stack([hx[:n], hy[:n]], axis=1), ref)
        # counter-clockwise (algebraic): every point on the inner side of every edge
        for i in range(n):
            a, b = ref[i], ref[(i + 1) % n]
            cross = (b[0] - a[0]) * (pts[:, 1] - a[1]) - (b[1] - a[1]) * (pts[:, 0] - a[0])
            assert np.all(cross >= -1e-9 * np.abs(pts).max() ** 2)


def test_cue_packing_kernel_equals_the_numpy_packing() -> None:
    """``pack_cues`` (numba) against ``cue_masks`` + ``pack_rows``: cameras of other sizes
    (padding), widths not a multiple of 64, labels outside the foreground ignored."""
    from types import SimpleNamespace

    from swarmcap.fitness.engine import pack_cues, pack_cues_reference

    rng = np.random.default_rng(4)
    for C, H, W in ((1, 5, 64), (3, 17, 130), (2, 40, 200)):
        fg = rng.random((C, H + 2, W + 3)) < 0.4
        parts = rng.integers(0, 4, (C, H + 2, W + 3)).astype(np.uint8)
        sizes = np.array([[W - 7 * c, H - c] for c in range(C)], dtype=np.int64)
        cues = SimpleNamespace(fg=fg, parts=parts, sizes=sizes)
        nw = (W + 63) // 64 + 1
        a, b = pack_cues(cues, H, W, nw), pack_cues_reference(cues, H, W, nw)
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[1], b[1])
