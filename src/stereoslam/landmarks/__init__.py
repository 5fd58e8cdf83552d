"""Scharstein-Briggs self-similar landmarks (seed 003).

Pattern, bar code and printable cards (:mod:`.pattern`), the scanline detector
(:mod:`.detect`) and range / self-localisation / stereo check (:mod:`.localise`). Import the
submodule you need.
"""
