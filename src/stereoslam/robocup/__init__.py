"""RoboCup colour vision after ChipVision2.

Kender hue (:mod:`.hsi`), colour-class segmentation (:mod:`.segment`, :mod:`.colour_table`),
majority filter (:mod:`.majority`), ball finder (:mod:`.ball`), Linealyzer line finder
(:mod:`.lines`), colour-transition stereo (:mod:`.transitions`; its match range is the
project's half-open ``min_disparity <= d < max_disparity``, by default the paper's 150 px read as
``0 <= d <= 150``) and the programs that chain them (:mod:`.programs`).

References
----------
.. [1] "ChipVision2 – A Stereo Vision System for Robots Based on Reconfigurable Hardware".
.. [2] J. R. Kender, "Saturation, hue and normalized color: calculation, digitization effects, and use",
   Technical report, Carnegie-Mellon University, 1976.
"""

from stereoslam._lazy import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "hsi": ["check_rgb", "hexcone_hue_deg", "hue_table_error", "kender_hue", "kender_hue_numpy", "rgb_to_hsi_exact"],
    "colour_table": ["ColourClass", "ColourTable", "load_colour_table"],
    "segment": ["segment_colours"],
    "majority": ["MajorityConfig", "majority_filter"],
    "ball": ["BallDetection", "BallFinderConfig", "BallFinderStream", "find_ball"],
    "lines": ["Lines", "LinealyzerConfig", "LinealyzerStream", "find_lines"],
    "transitions": ["TransitionMatches", "TransitionStereoConfig", "TransitionStereoStream", "ball_disparity",
                    "match_transitions"],
    "programs": ["PROGRAMS", "BallLinesResult", "RoboCupConfig", "StereoTransitionsResult", "ball_lines", "classify",
                 "harris_program", "stereo_transitions"],
}, submodules=["hsi", "colour_table", "segment", "majority", "ball", "lines", "transitions", "programs", "display"])
