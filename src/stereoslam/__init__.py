"""stereoslam: stereo vision for mobile robots.

Rectified images, corner features, dense and sparse disparity, 3-D points, a trajectory and a
map from a stereo camera, in real time on an ordinary CPU, with the papers' hardware-friendly
formulations kept bit-exact so the library doubles as an FPGA reference model.

Nothing heavy is imported here; import the task package you need, e.g.
``from stereoslam.stereo import compute_disparity``.
"""

import os as _os
from importlib import import_module as _import_module

# numba's OpenMP workers spin while idle by default; on a robot's CPU shared with other processes
# (and on loaded 2-core machines) that made parallel kernels several times slower. Sleeping
# workers cost microseconds per parallel region. A user's own setting wins.
_os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

__version__ = "0.1.0"

_LAZY = {
    "StereoPair": "stereoslam.types",
    "GroundTruth": "stereoslam.types",
    "Camera": "stereoslam.camera.model",
    "StereoRig": "stereoslam.camera.model",
    "open_source": "stereoslam.io.sources",
}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(_import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'stereoslam' has no attribute {name!r}")


__all__ = ["__version__", *_LAZY]
