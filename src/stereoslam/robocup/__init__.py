"""RoboCup colour vision after ChipVision2 (seed 002).

Kender hue (:mod:`.hsi`), colour-class segmentation (:mod:`.segment`, :mod:`.colour_table`),
majority filter (:mod:`.majority`), ball finder (:mod:`.ball`), Linealyzer line finder
(:mod:`.lines`), colour-transition stereo (:mod:`.transitions`) and the programs that chain them
(:mod:`.programs`). Import the submodule you need.
"""
