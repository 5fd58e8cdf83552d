"""Image filters used everywhere: Gaussian, Prewitt, Sobel, LoG, image pyramids."""

from stereoslam.imgproc.gaussian import gaussian_blur, gaussian_kernel1d, gaussian_kernel2d
from stereoslam.imgproc.gradients import (
    gradient_magnitude,
    prewitt,
    prewitt_edges,
    sobel,
    sobel_edges,
)
from stereoslam.imgproc.log import laplacian_of_gaussian, log_edges, log_kernel

__all__ = [
    "gaussian_blur",
    "gaussian_kernel1d",
    "gaussian_kernel2d",
    "gradient_magnitude",
    "laplacian_of_gaussian",
    "log_edges",
    "log_kernel",
    "prewitt",
    "prewitt_edges",
    "sobel",
    "sobel_edges",
]
