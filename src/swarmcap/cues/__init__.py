"""Image cues (paper §2.2): foreground, skin, body-part labels, edges and distance maps.

See :mod:`swarmcap.cues.extractor` for :class:`FrameCues` / :class:`CueExtractor`, and the
stage modules :mod:`~swarmcap.cues.background`, :mod:`~swarmcap.cues.skin`,
:mod:`~swarmcap.cues.parts`, :mod:`~swarmcap.cues.edges`.
"""

from swarmcap.cues.background import (
    METHODS,
    BackgroundModel,
    ForegroundConfig,
    classify,
    clean_mask,
    extract_foreground,
    grabcut_refine,
    median_background,
    plate_model,
    subtractor_model,
)
from swarmcap.cues.edges import edge_distance
from swarmcap.cues.extractor import CueConfig, CueExtractor, CueWarning, FrameCues
from swarmcap.cues.parts import (
    PART_COLOURS,
    label_parts,
    leg_mask,
)
from swarmcap.cues.skin import SkinModel, default_skin_model

__all__ = [
    "METHODS", "PART_COLOURS",
    "BackgroundModel", "CueConfig", "CueExtractor", "CueWarning", "ForegroundConfig",
    "FrameCues", "SkinModel", "classify", "clean_mask", "default_skin_model", "edge_distance",
    "extract_foreground", "grabcut_refine", "label_parts", "leg_mask",
    "median_background", "plate_model", "subtractor_model",
]
