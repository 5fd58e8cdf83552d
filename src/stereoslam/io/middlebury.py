"""Middlebury stereo scenes: scene folders (2001-2014) and the Motorcycle pair in scikit-image.

A scene folder holds ``im0.png`` (left), ``im1.png`` (right), ``disp0GT.pfm`` (or ``disp0.pfm``,
left disparity, ``inf`` = unknown) and, where the set has one, ``mask0nocc.png`` (MiddEval3:
255 non-occluded, 128 occluded but evaluated, 0 not evaluated). Middlebury 2014 adds
``calib.txt`` (``cam0=``, ``cam1=``, ``doffs=``, ``baseline=`` in mm, ``ndisp=``): the rig then
carries ``doffs``, so that depth is ``Z = f B / (d + doffs)``. The 2001-2006 sets have no
calibration: their folders are disparity-only sources (``rig`` None) with ground truth.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereoslam.camera.model import StereoRig
from stereoslam.errors import DatasetError, InputError
from stereoslam.io._text import number, read_text
from stereoslam.io.images import read_image
from stereoslam.io.sources import FrameSource, ListSource
from stereoslam.types import GroundTruth, StereoPair

# Middlebury 2014 Motorcycle calibration (full size 2964x2000); scikit-image ships it at 1/4 size.
_MOTORCYCLE_CALIB = {"f": 3979.911, "cx": 1244.772, "cy": 1019.507, "doffs": 124.343, "baseline_mm": 193.001}


def _parse_middlebury_calib(path: Path) -> dict:
    """``key=value`` lines: ``cam0``/``cam1`` as ``[f 0 cx; 0 f cy; 0 0 1]``, the rest numbers."""
    out = {}
    for k, line in enumerate(read_text(path, "Middlebury calib.txt").splitlines(), 1):
        if "=" not in line:
            continue
        key, val = (s.strip() for s in line.split("=", 1))
        where = f"{path}:{k}"
        if key in ("cam0", "cam1"):
            nums = val.strip().removeprefix("[").removesuffix("]").replace(";", " ").split()
            if len(nums) != 9:
                raise DatasetError(f"{where}: {key} must hold a 3x3 matrix '[f 0 cx; 0 f cy; 0 0 1]'; got {val[:60]!r}")
            K = np.array([number(x, where, f"each value of {key}") for x in nums]).reshape(3, 3)
            if K[0, 0] <= 0 or K[1, 1] <= 0 or K[1, 0] != 0 or K[2].tolist() != [0, 0, 1]:
                raise DatasetError(f"{where}: {key} must be [f 0 cx; 0 f cy; 0 0 1] with f > 0; got {val[:60]!r}")
            out[key] = K
        else:
            out[key] = number(val, where, repr(key[:20]), integer=key == "ndisp", lo=0 if key == "ndisp" else None)
    for need in ("cam0", "baseline"):
        if need not in out:
            raise DatasetError(f"{path}: missing '{need}='")
    if out["baseline"] <= 0:
        raise DatasetError(f"{path}: baseline must be > 0 (millimetres); got {out['baseline']:g}")
    return out


def _read_mask(path: Path, shape) -> np.ndarray:
    mask = read_image(path, mode="gray")
    if mask.shape != tuple(shape):
        raise DatasetError(f"{path}: mask is {mask.shape[1]}x{mask.shape[0]} but the images are {shape[1]}x{shape[0]}")
    odd = np.setdiff1d(np.unique(mask), [0, 128, 255])
    if odd.size:
        raise DatasetError(f"{path}: a MiddEval3 mask holds 0, 128 and 255 only; found {odd[:5].tolist()}")
    return mask


def ground_truth_file(folder) -> Path | None:
    """A Middlebury scene's ground-truth disparity: ``disp0GT.pfm``, else ``disp0.pfm``, else None.

    Parameters
    ----------
    folder : str or Path
        The scene folder.

    Returns
    -------
    Path or None
    """
    for name in ("disp0GT.pfm", "disp0.pfm"):
        if (Path(folder) / name).is_file():
            return Path(folder) / name
    return None


class MiddleburySource(ListSource):
    """A Middlebury scene folder: ``im0.png``, ``im1.png``, ``disp0GT.pfm``, optional
    ``mask0nocc.png`` and ``calib.txt`` (see the module docstring).

    With ``calib.txt`` the rig is cam0's intrinsics, the baseline and ``doffs`` (``cx1 - cx0``),
    and ``pair.gt.extra["doffs"]`` repeats ``doffs``. Without it (2001-2006 sets) ``rig`` is None
    and :attr:`rig_note` says why. The mask, where present, is ``pair.gt.extra["mask_nonocc"]``,
    ``(H, W)`` uint8 0/128/255.

    Parameters
    ----------
    folder : str or Path
    """

    def __init__(self, folder):
        folder = Path(folder)
        left, right = folder / "im0.png", folder / "im1.png"
        gt = ground_truth_file(folder)
        super().__init__([left], [right], name=str(folder), gt_disparity_files=None if gt is None else [gt])
        mask = folder / "mask0nocc.png"
        self.mask_file = mask if mask.is_file() else None
        calib_file = folder / "calib.txt"
        self.doffs = self.ndisp = None
        if not calib_file.is_file():
            self.rig_note = (f"{folder} is a Middlebury scene without calib.txt (the 2001-2006 sets have no "
                             "calibration): disparity only, no depth or 3-D")
            return
        calib = _parse_middlebury_calib(calib_file)
        K = calib["cam0"]
        self.doffs = calib.get("doffs", calib["cam1"][0, 2] - K[0, 2] if "cam1" in calib else 0.0)
        self.ndisp = calib.get("ndisp", 0) or None
        h, w = read_image(left, mode="gray").shape
        try:
            self.rig = StereoRig.from_rectified(K[0, 0], K[0, 2], K[1, 2], calib["baseline"] / 1000.0, (w, h),
                                                doffs=self.doffs)
        except InputError as exc:
            raise DatasetError(f"{calib_file}: not a rectified rig: {exc}") from None

    def __getitem__(self, i):
        pair = super().__getitem__(i)
        if pair.gt is None:
            pair.gt = GroundTruth()
        if self.doffs is not None:
            pair.gt.extra["doffs"] = self.doffs
        if self.mask_file is not None:
            pair.gt.extra["mask_nonocc"] = _read_mask(self.mask_file, pair.shape)
        return pair


class MotorcycleSource(FrameSource):
    """``middlebury:motorcycle``: the quarter-size (741x500) Motorcycle pair from scikit-image,
    with its ground-truth disparity (NaN where unknown) and its rig, ``doffs`` included
    (``pair.gt.extra["doffs"]`` repeats it)."""

    name = "middlebury:motorcycle"

    def __init__(self):
        c, s = _MOTORCYCLE_CALIB, 0.25
        self.doffs = c["doffs"] * s
        self.rig = StereoRig.from_rectified(c["f"] * s, c["cx"] * s, c["cy"] * s, c["baseline_mm"] / 1000.0,
                                            (741, 500), doffs=self.doffs)

    def __len__(self):
        return 1

    def __iter__(self):
        from skimage import data

        left, right, disp = data.stereo_motorcycle()
        gt = GroundTruth(disparity=np.where(np.isfinite(disp), disp, np.nan).astype(np.float32),
                         extra={"doffs": self.doffs})
        yield StereoPair(np.ascontiguousarray(left), np.ascontiguousarray(right), 0.0, self.rig, gt, 0,
                         "motorcycle")
