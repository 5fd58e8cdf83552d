"""Opening a run's frame source with its calibration: the one way every run that takes
``--source`` and ``--rig`` does it (``stereoslam vo``, ``slam``, ``fastslam`` and ``run``).

:func:`open_with_rig` opens the spec, puts the rig file's calibration on every pair, and, where
that rig is not rectified, rectifies the pairs with :func:`stereoslam.camera.rectify.rectify_stereo`
(the same call and defaults as the pipeline's ``rectify`` stage), so that the direct VO and the
FastSLAM image chain, which need a rectified rig, run on bags, folders and cameras alike.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereoslam.camera.model import StereoRig
from stereoslam.errors import InputError
from stereoslam.io.sources import FrameSource
from stereoslam.types import GroundTruth, StereoPair

__all__ = ["RigSource", "frame_total", "open_with_rig"]


class RigSource(FrameSource):
    """``source`` with every pair's rig set to ``rig``; when ``rectify`` and ``rig`` is not
    rectified, the pairs come out undistorted and rectified, with the rectified rig.

    Other attributes (``odometry``, ``path``, ...) are those of the wrapped source. Rectifying
    turns the left camera by ``R1``; ground-truth camera poses and the mount ``T_base_cam``
    follow it, and the ground-truth disparity and depth, which belong to the raw images, are
    dropped.

    Parameters
    ----------
    source : FrameSource or iterable of StereoPair
    rig : StereoRig
        The calibration of the raw pairs.
    rectify : bool
        Rectify an unrectified ``rig``.
    """

    def __init__(self, source, rig: StereoRig, rectify: bool = True):
        self.source = source
        self.name = getattr(source, "name", "source")
        self.rectification = None
        if rectify and not rig.rectified:
            from stereoslam.camera.rectify import rectify_stereo

            self.rectification = rectify_stereo(rig)
        self.rig = rig if self.rectification is None else self.rectification.rig
        # the rectified left camera in the raw left camera
        self._T_cam_rect = np.eye(4) if self.rectification is None else self.rectification.T_cam_rect

    def __getattr__(self, name):
        if name == "source":  # not set yet: no recursion while unpickling or half-built
            raise AttributeError(name)
        return getattr(self.source, name)

    @property
    def T_base_cam(self):
        """The camera mount of the wrapped source (``None`` without one), for the rectified camera."""
        T = getattr(self.source, "T_base_cam", None)
        return None if T is None else np.asarray(T, dtype=np.float64) @ self._T_cam_rect

    def __len__(self) -> int:
        return len(self.source)

    def _convert(self, pair: StereoPair) -> StereoPair:
        if self.rectification is None:
            pair.rig = self.rig
            return pair
        left, right = self.rectification.apply(pair.left, pair.right)
        gt = pair.gt
        if gt is not None:
            T = gt.T_world_cam
            gt = GroundTruth(T_world_cam=None if T is None else np.asarray(T, np.float64) @ self._T_cam_rect,
                             extra=gt.extra)
        return StereoPair(left, right, pair.timestamp, self.rig, gt, pair.index, pair.name)

    @property
    def seekable(self) -> bool:
        """Whether the wrapped source can give pair ``i`` directly (``--resume`` needs it)."""
        return hasattr(type(self.source), "__getitem__") and hasattr(type(self.source), "__len__")

    def __getitem__(self, i: int) -> StereoPair:
        """Pair ``i`` of a seekable source, converted as in iteration."""
        return self._convert(self.source[i])

    def __iter__(self):
        for pair in self.source:
            yield self._convert(pair)

    def close(self) -> None:
        """Close the wrapped source."""
        if hasattr(self.source, "close"):
            self.source.close()


def _no_rig_message(spec, source) -> str:
    note = getattr(source, "rig_note", "")  # why a dataset reader found none (Middlebury 2001-2006: no calib.txt)
    if note:
        return f"{note}; give a calibration with --rig FILE"
    name = getattr(source, "name", None) or str(spec)
    return f"source {name!r} has no calibration (a stereo rig is needed); give one with --rig FILE"


def open_with_rig(spec, rig=None, *, rectify: bool = True, need_rig: bool = True):
    """Open ``spec`` with the calibration in ``rig`` (see the module docstring).

    Parameters
    ----------
    spec : str, Path or FrameSource
        A spec for :func:`~stereoslam.io.sources.open_source`, or a source already opened.
    rig : str, Path or StereoRig, optional
        A rig file for :func:`~stereoslam.io.rig_yaml.read_rig` (or a rig), replacing the
        source's own calibration.
    rectify : bool
        Rectify the pairs when the rig is not rectified; off where a ``rectify`` stage follows
        (``stereoslam run``).
    need_rig : bool
        Refuse a source that ends up without a rig.

    Returns
    -------
    FrameSource
        The opened source, a :class:`RigSource` around it when a rig file was given or the
        pairs are rectified here.

    Raises
    ------
    InputError
        ``need_rig`` and neither the source nor ``rig`` gives a calibration; the message names
        the source and ``--rig`` (and, for a Middlebury 2001-2006 folder, that it has no
        ``calib.txt``).
    """
    from stereoslam.io.sources import open_source

    src = open_source(spec) if isinstance(spec, str | Path) else spec
    if rig is not None and not isinstance(rig, StereoRig):
        from stereoslam.io.rig_yaml import read_rig

        rig = read_rig(rig)
    rig = rig if rig is not None else getattr(src, "rig", None)
    if rig is None:
        if need_rig:
            raise InputError(_no_rig_message(spec, src))
        return src
    if rig is getattr(src, "rig", None) and (rig.rectified or not rectify):
        return src
    return RigSource(src, rig, rectify)


def frame_total(source, max_frames: int | None = None) -> int | None:
    """Frames a run over ``source`` will process, for a progress bar.

    Parameters
    ----------
    source : FrameSource or iterable
    max_frames : int, optional
        The run's cap.

    Returns
    -------
    int or None
        ``min(len(source), max_frames)``; ``max_frames`` (or ``None``) when the length is unknown.
    """
    try:
        n = len(source)
    except TypeError:
        return max_frames
    return n if max_frames is None else min(n, max_frames)
