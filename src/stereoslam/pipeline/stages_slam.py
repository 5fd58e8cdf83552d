"""SLAM stages: FastSLAM on stereo corner observations (seed 000) and semi-dense direct VO/SLAM
(seed 004). Both keep their state across frames (and across program switches)."""

from __future__ import annotations
