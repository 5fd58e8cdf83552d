"""The structured result every corner detector returns."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam.errors import InputError


@dataclass(frozen=True)
class Features:
    """Point features of one image.

    Attributes
    ----------
    uv : (N, 2) float32
        Pixel coordinates ``(u, v)`` = (column, row), pixel centres at integers.
    score : (N,) float32
        Detector strength (Harris response, minimum eigenvalue, Prewitt corner strength);
        larger is stronger. Detectors return features sorted by descending score.
    descriptor : (N,) uint64 or None
        Orientation-free descriptor, here the census code at the point (see
        :func:`stereoslam.features.census.census_transform`), or None.
    detector : str
        Name of the detector that produced the features ("" when unknown).
    """

    uv: np.ndarray
    score: np.ndarray
    descriptor: np.ndarray | None = None
    detector: str = ""

    def __post_init__(self):
        uv = np.ascontiguousarray(self.uv, dtype=np.float32)
        if uv.size == 0:
            uv = uv.reshape(0, 2)
        if uv.ndim != 2 or uv.shape[1] != 2:
            raise InputError(f"Features.uv must have shape (N, 2); got {uv.shape}")
        score = np.ascontiguousarray(self.score, dtype=np.float32).reshape(-1)
        if score.shape[0] != uv.shape[0]:
            raise InputError(f"Features.score must have shape ({uv.shape[0]},); got {score.shape}")
        desc = self.descriptor
        if desc is not None:
            desc = np.ascontiguousarray(desc, dtype=np.uint64).reshape(-1)
            if desc.shape[0] != uv.shape[0]:
                raise InputError(
                    f"Features.descriptor must have shape ({uv.shape[0]},); got {desc.shape}"
                )
        object.__setattr__(self, "uv", uv)
        object.__setattr__(self, "score", score)
        object.__setattr__(self, "descriptor", desc)

    def __len__(self) -> int:
        return int(self.uv.shape[0])

    @property
    def u(self) -> np.ndarray:
        """(N,) float32 columns."""
        return self.uv[:, 0]

    @property
    def v(self) -> np.ndarray:
        """(N,) float32 rows."""
        return self.uv[:, 1]

    def subset(self, index) -> Features:
        """Features selected by a boolean mask or an integer index array."""
        index = np.asarray(index)
        if index.dtype == bool and index.shape != (len(self),):
            raise InputError(f"mask must have shape ({len(self)},); got {index.shape}")
        return Features(
            uv=self.uv[index],
            score=self.score[index],
            descriptor=None if self.descriptor is None else self.descriptor[index],
            detector=self.detector,
        )

    def with_descriptor(self, descriptor) -> Features:
        """A copy carrying ``descriptor`` ((N,) uint64)."""
        return Features(self.uv, self.score, descriptor, self.detector)

    @classmethod
    def empty(cls, detector: str = "") -> Features:
        return cls(np.zeros((0, 2), np.float32), np.zeros(0, np.float32), None, detector)

    def __eq__(self, other) -> bool:
        if not isinstance(other, Features):
            return NotImplemented
        same_desc = (self.descriptor is None and other.descriptor is None) or (
            self.descriptor is not None
            and other.descriptor is not None
            and np.array_equal(self.descriptor, other.descriptor)
        )
        return (
            np.array_equal(self.uv, other.uv)
            and np.array_equal(self.score, other.score)
            and same_desc
            and self.detector == other.detector
        )

    __hash__ = None
