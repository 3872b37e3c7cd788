"""What the feet play on the full kit (``--kit full``): the pedals' chain and the hi-hat's open notes."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robot_drummer.music.chain import ContactChain


@dataclass(frozen=True)
class FeetPart:
    """What the feet play on the full kit.

    Attributes:
        chain: the kicks and hi-hat chicks, a chain over PEDALS (its own contact steps) at the stick chain's
            rate and length.
        hihat_open: ``[T]`` bool, the stick chain's hi-hat targets to strike open (pedal up); the others closed.
    """

    chain: ContactChain
    hihat_open: np.ndarray
