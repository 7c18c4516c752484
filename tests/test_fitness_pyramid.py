"""The coarse level of the fitness (swarmcap.fitness.pyramid): cues binned 2 × 2."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from swarmcap.fitness.pyramid import half_cues, half_cues_reference


def _cues(seed: int, C: int = 3, H: int = 37, W: int = 70) -> SimpleNamespace:
    rng = np.random.default_rng(seed)
    fg = rng.random((C, H, W)) < 0.5
    parts = np.where(fg, rng.integers(1, 4, (C, H, W)), 0).astype(np.uint8)
    edge = rng.integers(0, 256, (C, H, W)).astype(np.uint8)
    sizes = np.array([[W, H], [W - 5, H - 3], [W - 1, H]][:C], dtype=np.int64)
    return SimpleNamespace(fg=fg, parts=parts, edge_dist=edge, sizes=sizes,
                           valid=np.array([True, False, True][:C]))


def test_numba_binning_equals_the_reference() -> None:
    for seed in range(5):
        cues = _cues(seed)
        a, b = half_cues(cues), half_cues_reference(cues)
        for k in ("fg", "parts", "edge_dist", "sizes", "valid"):
            np.testing.assert_array_equal(getattr(a, k), getattr(b, k), err_msg=k)
        assert a.fg.shape == (3, 18, 35)


def test_binning_rule() -> None:
    """Two of four pixels make a coarse pixel (legs before skin); the edge distance is the
    smallest of the four, in fine pixels; padding is background at distance 255."""
    fg = np.zeros((1, 4, 6), bool)
    parts = np.zeros((1, 4, 6), np.uint8)
    fg[0, 0:2, 0:2] = [[True, True], [False, False]]    # 2 of 4 → foreground
    parts[0, 0:2, 0:2] = [[1, 2], [0, 0]]                 # 1 leg, 1 skin → rest (3)
    fg[0, 0:2, 2:4] = [[True, False], [False, False]]   # 1 of 4 → background
    fg[0, 2:4, 0:2] = True
    parts[0, 2:4, 0:2] = [[2, 2], [1, 1]]                 # 2 legs and 2 skin → legs
    edge = np.full((1, 4, 6), 40, np.uint8)
    edge[0, 3, 1] = 7
    cues = SimpleNamespace(fg=fg, parts=parts, edge_dist=edge,
                           sizes=np.array([[5, 4]]), valid=np.array([True]))
    h = half_cues(cues)
    np.testing.assert_array_equal(h.fg[0], [[True, False, False], [True, False, False]])
    np.testing.assert_array_equal(h.parts[0], [[3, 0, 0], [1, 0, 0]])
    np.testing.assert_array_equal(h.edge_dist[0], [[40, 40, 255], [7, 40, 255]])
    np.testing.assert_array_equal(h.sizes, [[2, 2]])
