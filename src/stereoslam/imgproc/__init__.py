"""Image filters used everywhere: Gaussian, Prewitt, Sobel, LoG, image pyramids."""
