"""Image filters used everywhere: Gaussian, Prewitt, Sobel, LoG, image pyramids.

Modules
-------
gaussian
    Gaussian smoothing (the "image enhancement" of "Real-Time 3D Environment Perception") and
    sampled Gaussian kernels.
gradients
    3x3 Prewitt and Sobel gradients, edge maps, gradient magnitude.
log
    Laplacian of Gaussian and its zero-crossing edges.
pyramid
    Mean-2x2 image pyramids, their intrinsics, central gradients.

References
----------
.. [1] "Real-Time 3D Environment Perception: An Application for Small Humanoid Robots"
   (Gaussian enhancement, LoG edges with sigma 0.7 in a 3x3 window).
.. [2] "ChipVision2 - A Stereo Vision System for Robots Based on Reconfigurable Hardware"
   (3x3 derivative masks, Gaussian window).
.. [3] J. Kalomiros and J. Lygouras, dense stereo on reconfigurable hardware for robotic mapping and
   localization, ReconFig 2009 / Int. J. Reconfigurable Computing 2010 (Prewitt masks).
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "gaussian": ["gaussian_blur", "gaussian_kernel1d", "gaussian_kernel2d"],
    "gradients": ["gradient_magnitude", "prewitt", "prewitt_edges", "sobel", "sobel_edges"],
    "log": ["laplacian_of_gaussian", "log_edges", "log_kernel"],
    "pyramid": ["downsample_mean2", "build_pyramid", "pyramid_intrinsics", "central_gradients",
                "max_gradient_3x3"],
}, submodules=["gaussian", "gradients", "log", "pyramid"])
