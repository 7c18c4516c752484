"""Body-part labels of the part images (truth and cues alike).

One label per pixel, uint8: the renderer writes them as the truth ``parts``
(:mod:`swarmcap.synth.surface` assigns one to each piece of clothing or skin), the cue
extractor estimates them (:mod:`swarmcap.cues.parts`), and the fitness compares the model's
legs and skin segments with the pixels labelled :attr:`PartLabel.LEGS` and
:attr:`PartLabel.SKIN` (:func:`swarmcap.fitness.reference.cue_masks`).
"""

from __future__ import annotations

from enum import IntEnum


class PartLabel(IntEnum):
    """Value of a pixel of a part image (uint8)."""

    BACKGROUND = 0
    """Not the person."""
    LEGS = 1
    """Thighs, shins and feet (trousers and shoes in the synthetic captures)."""
    SKIN = 2
    """Face, hands, bare forearms (a bare torso or upper arms when they are bare)."""
    REST = 3
    """Every other pixel of the person (shirt, hair)."""
