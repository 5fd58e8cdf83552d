"""n x n majority ("median" in ChipVision2, section 3.4) noise filter of a class image.

References
----------
.. [1] "ChipVision2 – A Stereo Vision System for Robots Based on Reconfigurable Hardware",
   section 3.4, where the filter follows colour segmentation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import check_odd
from stereoslam.errors import InputError
from stereoslam.robocup import _kernels as K


@dataclass(frozen=True)
class MajorityConfig:
    """n: odd window size (ChipVision2 leaves n open; 3 keeps the 640x480 pipeline under 10 ms)."""

    n: int = 3

    def __post_init__(self):
        object.__setattr__(self, "n", check_odd("n", self.n, 1, 15))  # the majority window side


def check_classes(cls, name: str = "classes") -> np.ndarray:
    """Validate a class image.

    Parameters
    ----------
    cls : array_like
        Expected ``(H, W)`` uint8 class IDs 0..15.
    name : str
        Name used in error messages.

    Returns
    -------
    (H, W) uint8
        C-contiguous.

    Raises
    ------
    InputError
        Another dtype or shape, an empty image or IDs above 15.
    """
    arr = np.asarray(cls)
    if arr.dtype != np.uint8 or arr.ndim != 2:
        raise InputError(f"{name} must be an (H, W) uint8 class-ID image; got {arr.dtype} {arr.shape}")
    if arr.size == 0:
        raise InputError(f"{name} is empty")
    if arr.max() > 15:
        raise InputError(f"{name} holds class IDs up to {int(arr.max())}; expected 4-bit IDs 0..15")
    return np.ascontiguousarray(arr)


def majority_filter(cls, config: MajorityConfig | None = None) -> np.ndarray:
    """Give every pixel the most frequent class of its n x n neighbourhood.

    Parameters
    ----------
    cls : (H, W) uint8
        Class IDs 0..15.
    config : MajorityConfig

    Returns
    -------
    (H, W) uint8
        Filtered class IDs. The window is clipped at the image border (only in-image pixels
        count). Ties: the centre pixel keeps its class if it is among the most frequent,
        otherwise the smallest tied class ID wins.
    """
    config = config or MajorityConfig()
    return K.majority(check_classes(cls), config.n)
