"""stereoslam: stereo vision for mobile robots.

Rectified images, corner features, dense and sparse disparity, 3-D points, a trajectory and a
map from a stereo camera, in real time on an ordinary CPU, with the papers' hardware-friendly
formulations kept bit-exact so the library doubles as an FPGA reference model.

Nothing heavy is imported here: the task packages are attributes loaded on first use, so
``import stereoslam as ss; ss.stereo.compute_disparity(left, right)`` works and tab-completes, as
does ``from stereoslam.stereo import compute_disparity``.

Subpackages
-----------
errors, types, geometry
    The exception family, the frame records, SE(3)/Sim(3), triangulation and point clouds.
camera, io
    Camera models, calibration and rectification; frame sources and file formats.
imgproc, features, stereo, slam, robocup, landmarks
    The algorithms: filters, corners, dense and sparse stereo, FastSLAM and semi-dense direct SLAM,
    RoboCup colour vision, self-similar landmarks.
sim, hw
    Synthetic worlds with exact ground truth; bit-accurate models of the papers' FPGA blocks.
pipeline, bench, batch, cli
    Streaming pipelines and end-to-end runs, the benchmark suites, dataset-scale runs on Dask
    (``stereoslam batch``), the ``stereoslam`` command.
"""

import os as _os

from stereoslam._lazy import attach as _attach

# numba's OpenMP workers spin while idle by default; on a robot's CPU shared with other processes
# (and on loaded 2-core machines) that made parallel kernels several times slower. Sleeping
# workers cost microseconds per parallel region. A user's own setting wins.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__version__ = "0.1.0"

__getattr__, _dir, _public = _attach(__name__, {
    "stereoslam.types": ["StereoPair", "GroundTruth"],
    "stereoslam.camera.model": ["Camera", "StereoRig"],
    "stereoslam.io.sources": ["open_source"],
}, submodules=["errors", "types", "geometry", "camera", "io", "imgproc", "features", "stereo", "slam",
               "robocup", "landmarks", "sim", "hw", "pipeline", "bench", "batch", "cli"])
__all__ = ["__version__", *_public]


def __dir__() -> list[str]:
    return ["__version__", *_dir()]
