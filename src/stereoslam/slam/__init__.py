"""SLAM: FastSLAM 1.0/2.0 with stereo point landmarks, and semi-dense direct VO/SLAM."""
