"""RoboCup colour vision after ChipVision2: Kender hue, segmentation, majority filter, ball and line finders, transition stereo."""
