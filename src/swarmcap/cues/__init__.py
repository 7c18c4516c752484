"""Image cues (paper §2.2): foreground, skin, body-part labels, edges and distance maps.

See :mod:`swarmcap.cues.extractor` for :class:`FrameCues` / :class:`CueExtractor`, and the
stage modules :mod:`~swarmcap.cues.background` (with :mod:`~swarmcap.cues.prior` and
:mod:`~swarmcap.cues.floor`), :mod:`~swarmcap.cues.skin`, :mod:`~swarmcap.cues.parts`,
:mod:`~swarmcap.cues.edges`.  :mod:`~swarmcap.cues.masks` holds what they share (the
"pixels at 540 rows" rule :func:`px_at_rows`, the one grabCut call); the labels of a part
image are :class:`swarmcap.body.labels.PartLabel`; :class:`CaptureLike` is what the
extractor reads from a capture.
"""

from swarmcap.cues.background import (
    METHODS,
    BackgroundModel,
    ForegroundConfig,
    classify,
    classify_levels,
    classify_levels_reference,
    clean_mask,
    extract_foreground,
    grabcut_refine,
    median_background,
    plate_model,
    subtractor_model,
)
from swarmcap.cues.edges import edge_distance
from swarmcap.cues.extractor import CueConfig, CueExtractor, CueWarning, FrameCues
from swarmcap.cues.masks import REFERENCE_ROWS, px_at_rows
from swarmcap.cues.parts import PART_COLOURS, label_parts, leg_mask
from swarmcap.cues.skin import SkinModel, default_skin_model
from swarmcap.io.protocols import CaptureLike

__all__ = [
    "METHODS",
    "PART_COLOURS",
    "REFERENCE_ROWS",
    "BackgroundModel",
    "CaptureLike",
    "CueConfig",
    "CueExtractor",
    "CueWarning",
    "ForegroundConfig",
    "FrameCues",
    "SkinModel",
    "classify",
    "classify_levels",
    "classify_levels_reference",
    "clean_mask",
    "default_skin_model",
    "edge_distance",
    "extract_foreground",
    "grabcut_refine",
    "label_parts",
    "leg_mask",
    "median_background",
    "plate_model",
    "px_at_rows",
    "subtractor_model",
]
