"""Hardware-faithful streaming models: line buffers, fixed point, resource estimates, HDL vectors."""
