"""Semi-dense direct visual odometry and SLAM after LSD-SLAM: tracking, depth filter, keyframes, pose graph."""
