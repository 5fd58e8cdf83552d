"""Robot-vision stages: RoboCup colour programs (seed 002) and self-similar landmarks (seed 003)."""

from __future__ import annotations
