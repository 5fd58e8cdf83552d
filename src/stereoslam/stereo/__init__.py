"""Dense and sparse stereo matching, left-right checks, subpixel refinement, hole filling, metrics."""
