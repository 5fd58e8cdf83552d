"""CNES Pandora + libSGM, the optional SGM peer of ``bench stereo`` (the ``pandora`` extra).

Pandora is CNES's stereo framework in Python (the reference SGM toolbox of that community); its
SGM optimisation is the libSGM plugin in C++. The bench runs it with the pipeline of its own
documented example ``data_samples/json_conf_files/a_semi_global_matching.json``: census 5x5,
libSGM with 8 paths and P1 8 / P2 32 (constant), winner-take-all, V-fit subpixel, a 3x3 median,
the accurate left-right cross-check (threshold 1) and a second 3x3 median. Only the disparity
range is ours: ``[-(D - 1), 0]`` in Pandora's convention ``x_right = x_left + d``.

It is a peer, never a dependency: ``pip install 'stereoslam[pandora]'`` installs it for the bench.
"""

from __future__ import annotations

import copy
import tempfile
from pathlib import Path

import numpy as np

from stereoslam.errors import require_extra
from stereoslam.stereo._common import check_pair_range

#: Pandora's documented SGM example pipeline (``a_semi_global_matching.json``), unchanged.
PANDORA_EXAMPLE_PIPELINE = {
    "matching_cost": {"matching_cost_method": "census", "window_size": 5, "subpix": 1},
    "optimization": {"optimization_method": "sgm", "overcounting": False,
                     "penalty": {"penalty_method": "sgm_penalty", "P1": 8, "P2": 32, "p2_method": "constant"}},
    "disparity": {"disparity_method": "wta", "invalid_disparity": "NaN"},
    "refinement": {"refinement_method": "vfit"},
    "filter": {"filter_method": "median", "filter_size": 3},
    "validation": {"validation_method": "cross_checking_accurate", "cross_checking_threshold": 1},
    "filter.this_time_after_validation": {"filter_method": "median", "filter_size": 3},
}


def pandora_available() -> bool:
    """True when Pandora and its libSGM plugin can be imported.

    Returns
    -------
    bool
    """
    try:
        import pandora  # noqa: F401
        import pandora_plugin_libsgm  # noqa: F401
    except ImportError:
        return False
    return True


def pandora_disparity(left, right, max_disparity: int) -> np.ndarray:
    """Left-referenced disparity from Pandora's documented SGM pipeline.

    Parameters
    ----------
    left, right : (H, W) or (H, W, 3) uint8
        Rectified images; RGB is made grey as :func:`~stereoslam.stereo.compute_disparity` does.
    max_disparity : int
        Exclusive bound: ``0 <= d < max_disparity``.

    Returns
    -------
    (H, W) float32
        ``x_right = x_left - d``; NaN where Pandora marks the pixel invalid (its border, its
        cross-check's occlusions and mismatches).

    Raises
    ------
    MissingExtraError
        Pandora or its libSGM plugin is not installed (the ``pandora`` extra).
    InputError
        What :func:`~stereoslam.stereo.compute_disparity` refuses: a bad pair or range.
    """
    left, right, _, max_disparity = check_pair_range(left, right, 0, max_disparity)  # grey as every matcher has it
    require_extra("pandora", "pandora")
    require_extra("pandora_plugin_libsgm", "pandora")
    import cv2
    import pandora
    from pandora.check_configuration import check_conf
    from pandora.constants import Criteria
    from pandora.img_tools import create_dataset_from_inputs
    from pandora.state_machine import PandoraMachine

    with tempfile.TemporaryDirectory() as tmp:
        paths = [str(Path(tmp) / name) for name in ("left.tif", "right.tif")]
        for path, image in zip(paths, (left, right), strict=True):
            cv2.imwrite(path, np.ascontiguousarray(image))
        user = {"input": {"left": {"img": paths[0], "disp": [-(int(max_disparity) - 1), 0]},
                          "right": {"img": paths[1]}},
                "pipeline": copy.deepcopy(PANDORA_EXAMPLE_PIPELINE)}
        pandora.import_plugin()
        machine = PandoraMachine()
        cfg = check_conf(user, machine)
        img_left = create_dataset_from_inputs(input_config=cfg["input"]["left"])
        img_right = create_dataset_from_inputs(input_config=cfg["input"]["right"])
        out, _ = pandora.run(machine, img_left, img_right, cfg)
    disp = -np.asarray(out["disparity_map"].values, np.float32)
    invalid = (np.asarray(out["validity_mask"].values) & int(Criteria.PANDORA_MSK_PIXEL_INVALID)) != 0
    disp[invalid | ~np.isfinite(disp)] = np.nan
    return disp
