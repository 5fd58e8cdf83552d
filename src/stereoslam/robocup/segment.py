"""Colour-class segmentation (ChipVision2, section 3.3) into 4-bit class IDs.

Per pixel, in this order: I > white -> ``white_id``; I < black -> ``black_id``;
max - min < min_chroma -> background 0; else the class whose hue range holds the integer hue
(:mod:`stereoslam.robocup.hsi`), background 0 if none does. The result is an (H, W) uint8 image
with values 0..15 ("a picture matrix with 16 grey levels").

References
----------
.. [1] "ChipVision2 – A Stereo Vision System for Robots Based on Reconfigurable Hardware".
"""

from __future__ import annotations

import numpy as np

from stereoslam.robocup import _kernels as K
from stereoslam.robocup.colour_table import ColourTable
from stereoslam.robocup.hsi import check_rgb, variant_code


def segment_colours(rgb, table: ColourTable | None = None) -> np.ndarray:
    """Segment an RGB image into class IDs.

    Parameters
    ----------
    rgb : (H, W, 3) uint8
        RGB image (a grey image raises :class:`~stereoslam.errors.InputError`).
    table : ColourTable, optional
        Thresholds and hue ranges; :class:`ColourTable` defaults when omitted.

    Returns
    -------
    (H, W) uint8
        Class IDs (0 = background); names via ``table.names()``.

    Examples
    --------
    >>> import numpy as np
    >>> img = np.array([[[250, 110, 20], [240, 240, 240], [40, 140, 50]]], np.uint8)
    >>> segment_colours(img).tolist()
    [[4, 1, 5]]
    """
    table = table or ColourTable()
    img = check_rgb(rgb, "rgb")
    return K.segment(img, variant_code(table.hue_variant), table.white, table.black, table.min_chroma,
                     table.white_id, table.black_id, table.hue_lut())
