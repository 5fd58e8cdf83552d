"""SE(3)/Sim(3) Lie algebra, triangulation (Z = fB/d) and point clouds."""
