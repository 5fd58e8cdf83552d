"""Vision stages: rectify, enhance, features, disparity, sparse, consistency, triangulate, cloud.

Each wraps one public library function; the stage adds the result to the frame record.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stereoslam.errors import ConfigError, InputError
from stereoslam.pipeline.record import FrameRecord
from stereoslam.pipeline.stage import Stage, register_stage


@register_stage
class RectifyStage(Stage):
    """Undistort and rectify both images (Fusiello-Trucco-Verri by default); a rectified rig
    passes through untouched."""

    name = "rectify"
    requires = ("left", "right", "rig")
    provides = ("rectified", "rig")

    @dataclass(frozen=True)
    class Params:
        method: str = "fusiello"
        alpha: float = 0.0

        def __post_init__(self):
            if self.method not in ("fusiello", "opencv"):
                raise ConfigError(f"rectify.method must be 'fusiello' or 'opencv'; got {self.method!r}")
            if not 0.0 <= self.alpha <= 1.0:
                raise ConfigError(f"rectify.alpha must be in [0, 1]; got {self.alpha}")

    def __init__(self, params=None):
        super().__init__(params)
        self._rect = None
        self._for_rig = None

    def process(self, rec: FrameRecord) -> FrameRecord:
        rig = rec.rig
        if rig.rectified:
            rec["rectified"] = True
            return rec
        if self._rect is None or self._for_rig is not rig:
            from stereoslam.camera.rectify import rectify_stereo

            self._rect = rectify_stereo(rig, method=self.params.method, alpha=self.params.alpha)
            self._for_rig = rig
        left, right = self._rect.apply(rec["left"], rec["right"])
        rec.replace_images(left, right)
        rec["rig"] = self._rect.rig
        rec["rectified"] = True
        gt = rec.gt
        if gt is not None and gt.T_world_cam is not None:
            # The rectified left camera is the raw one turned by R1: its true pose turns too, and
            # the truth of the raw images (disparity, depth) no longer applies.
            from stereoslam.types import GroundTruth

            rec["gt"] = GroundTruth(T_world_cam=np.asarray(gt.T_world_cam, np.float64) @ self._rect.T_cam_rect,
                                    extra=gt.extra)
        return rec


@register_stage
class EnhanceStage(Stage):
    """Gaussian enhancement of both images ("Real-Time 3D Environment Perception: An Application for
    Small Humanoid Robots"), turning them grey."""

    name = "enhance"
    requires = ("left", "right")
    provides = ("enhanced",)

    @dataclass(frozen=True)
    class Params:
        sigma: float = 1.0

        def __post_init__(self):
            if not self.sigma > 0:
                raise ConfigError(f"enhance.sigma must be > 0; got {self.sigma}")

    def process(self, rec: FrameRecord) -> FrameRecord:
        from stereoslam.imgproc.gaussian import gaussian_blur

        # gaussian_blur returns float32; the matchers take uint8
        left, right = (np.clip(np.rint(gaussian_blur(rec.gray(side), self.params.sigma)), 0, 255).astype(np.uint8)
                       for side in ("left", "right"))
        rec.replace_images(left, right)
        rec["enhanced"] = (left, right)
        return rec


@register_stage
class FeaturesStage(Stage):
    """Corner features in both images: Prewitt-AND (Kalomiros and Lygouras), Harris
    (ChipVision2) or Shi-Tomasi ("Stereo Calculation of Significant Points Using a FPGA")."""

    name = "features"
    requires = ("left", "right")
    provides = ("features_left", "features_right")

    @dataclass(frozen=True)
    class Params:
        detector: str = "prewitt"
        max_corners: int = 500
        params: dict = field(default_factory=dict)

        def __post_init__(self):
            if self.detector not in ("prewitt", "harris", "shi-tomasi"):
                raise ConfigError(
                    f"features.detector must be one of prewitt, harris, shi-tomasi; got {self.detector!r}"
                )
            if self.max_corners < 1:
                raise ConfigError(f"features.max_corners must be >= 1; got {self.max_corners}")

    def process(self, rec: FrameRecord) -> FrameRecord:
        from stereoslam.features import detect_corners

        p = self.params
        for side in ("left", "right"):
            rec[f"features_{side}"] = detect_corners(
                rec.gray(side), detector=p.detector, max_corners=p.max_corners, **p.params
            )
        return rec


@register_stage
class DisparityStage(Stage):
    """Dense left disparity by any method of :func:`stereoslam.stereo.compute_disparity`."""

    name = "disparity"
    requires = ("left", "right")
    provides = ("disparity",)

    @dataclass(frozen=True)
    class Params:
        method: str = "sgm"
        min_disparity: int = 0
        max_disparity: int = 64
        params: dict = field(default_factory=dict)

        def __post_init__(self):
            from stereoslam.stereo.methods import METHODS  # the matcher table

            if self.method not in METHODS:
                raise ConfigError(f"disparity.method must be one of {', '.join(METHODS)}; got {self.method!r}")
            if self.max_disparity <= self.min_disparity:
                raise ConfigError(
                    f"disparity.max_disparity must exceed min_disparity; got {self.max_disparity} "
                    f"<= {self.min_disparity}"
                )

    def process(self, rec: FrameRecord) -> FrameRecord:
        from stereoslam.stereo import compute_disparity

        p = self.params
        rec["disparity"] = compute_disparity(
            rec.gray("left"), rec.gray("right"), method=p.method, min_disparity=p.min_disparity,
            max_disparity=p.max_disparity, **p.params,
        )
        return rec


@register_stage
class SparseStage(Stage):
    """Sparse stereo of significant points by census/Hamming along the scanline ("Stereo
    Calculation of Significant Points Using a FPGA")."""

    name = "sparse"
    requires = ("left", "right")
    provides = ("sparse", "observations")

    @dataclass(frozen=True)
    class Params:
        detector: str = "shi-tomasi"
        min_disparity: int = 0
        max_disparity: int = 64
        params: dict = field(default_factory=dict)

    def process(self, rec: FrameRecord) -> FrameRecord:
        from stereoslam.stereo.sparse import match_sparse

        p = self.params
        feats = rec.get("features_left")
        m = match_sparse(rec.gray("left"), rec.gray("right"), features_left=feats, detector=p.detector,
                         min_disparity=p.min_disparity, max_disparity=p.max_disparity, **p.params)
        rec["sparse"] = m
        rec["observations"] = np.column_stack([m.uv.astype(np.float64), m.disparity.astype(np.float64)])
        return rec


@register_stage
class ConsistencyStage(Stage):
    """Kalomiros and Lygouras's left-right feature check: keep a left corner only where the right image has a
    corner at ``u - d(u, v)``; emits the surviving corners with their disparities."""

    name = "consistency"
    requires = ("features_left", "features_right", "disparity")
    provides = ("consistent", "observations")

    @dataclass(frozen=True)
    class Params:
        tol: float = 1.0

        def __post_init__(self):
            if not self.tol >= 0:
                raise ConfigError(f"consistency.tol must be >= 0; got {self.tol}")

    def process(self, rec: FrameRecord) -> FrameRecord:
        from stereoslam.features.consistency import check_feature_consistency

        res = check_feature_consistency(rec["features_left"], rec["features_right"], rec["disparity"],
                                        tol=self.params.tol)
        disp = res.disparity.astype(np.float64)
        ok = res.mask & np.isfinite(disp) & (disp > 0)
        feats = rec["features_left"]
        rec["consistent"] = feats.subset(ok)
        rec["observations"] = np.column_stack([feats.uv[ok].astype(np.float64), disp[ok]])
        return rec


@register_stage
class TriangulateStage(Stage):
    """(u, v, d) observations to 3-D points in the left camera frame: Z = fB/(d + doffs).

    ``points`` holds the observations with a valid disparity and ``0 < Z < max_depth`` (metres);
    ``point_index`` the row of ``observations`` each of them came from."""

    name = "triangulate"
    requires = ("observations", "rig")
    provides = ("points", "point_index")

    @dataclass(frozen=True)
    class Params:
        max_depth: float = 20.0

    def process(self, rec: FrameRecord) -> FrameRecord:
        from stereoslam.geometry.triangulation import triangulate

        obs = rec["observations"]
        if not rec.rig.rectified:
            raise InputError("triangulate needs a rectified rig; put a 'rectify' stage before it")
        xyz = np.asarray(triangulate(obs[:, :2], obs[:, 2], rec.rig), dtype=np.float32).reshape(-1, 3)
        keep = np.isfinite(xyz).all(1) & (xyz[:, 2] > 0) & (xyz[:, 2] < self.params.max_depth)
        rec["points"] = xyz[keep]
        rec["point_index"] = np.flatnonzero(keep)  # the observation of each point, for write_features
        return rec


@register_stage
class CloudStage(Stage):
    """Dense disparity to a coloured point cloud in the left camera frame."""

    name = "cloud"
    requires = ("disparity", "rig")
    provides = ("points", "point_colors")

    @dataclass(frozen=True)
    class Params:
        step: int = 2
        max_depth: float = 10.0

        def __post_init__(self):
            if self.step < 1:
                raise ConfigError(f"cloud.step must be >= 1; got {self.step}")

    def process(self, rec: FrameRecord) -> FrameRecord:
        from stereoslam.geometry.pointcloud import disparity_to_points

        if not rec.rig.rectified:
            raise InputError("cloud needs a rectified rig; put a 'rectify' stage before it")
        d = rec["disparity"]
        mask = np.zeros(d.shape, bool)
        mask[:: self.params.step, :: self.params.step] = True  # subsample the grid, not the image
        cloud = disparity_to_points(d, rec.rig, rec["left"], mask=mask, max_depth=self.params.max_depth)
        rec["points"] = np.asarray(cloud.xyz, dtype=np.float32)
        rec["point_colors"] = cloud.rgb
        return rec
