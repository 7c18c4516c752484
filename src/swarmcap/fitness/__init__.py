"""The fitness of a pose against one frame's cues (paper §2.3): fast engine and reference.

See :mod:`swarmcap.fitness.config` for the definition of the terms and modes,
:mod:`swarmcap.fitness.reference` for the pixel rule, :mod:`swarmcap.fitness.kernel` for the
scanline-bitset kernel.
"""

from swarmcap.fitness.config import MODES, FitnessConfig, FrameCuesLike, RawCounts
from swarmcap.fitness.engine import FitnessEngine
from swarmcap.fitness.reference import fitness_reference, raw_counts_reference
from swarmcap.threads import numba_threads

__all__ = ["MODES", "FitnessConfig", "FitnessEngine", "FrameCuesLike", "RawCounts",
           "fitness_reference", "numba_threads", "raw_counts_reference"]
