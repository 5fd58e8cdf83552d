"""Targets of the ChipVision2 programs on seeded synthetic fields (stereoslam.sim.robocup_field)."""

import numpy as np
import pytest

from stereoslam.robocup.programs import RoboCupConfig, ball_lines, stereo_transitions
from stereoslam.sim.robocup_field import FieldCamera, render_field


@pytest.mark.parametrize("dist", [1.0, 2.5, 4.0])
def test_ball_centre_and_distance(dist):
    """Ball centre within 2 px; distance from colour-transition stereo within 5 % at 1-4 m."""
    cam = FieldCamera(x=-1.0, y=0.0, yaw=0.05, pitch=0.2, height=0.45)
    sc = render_field(cam, ball_xy=(-1.0 + dist, 0.2), seed=int(10 * dist))
    res = stereo_transitions(sc.left, sc.right, focal_px=cam.focal_px, baseline_m=cam.baseline)
    u, v = res.ball.centre
    assert np.hypot(u - sc.ball_uv[0], v - sc.ball_uv[1]) <= 2.0
    assert abs(res.ball_depth_m / sc.ball_cam[2] - 1.0) <= 0.05
    one = ball_lines(sc.left)
    assert one.ball == res.ball


SCENES = [
    (FieldCamera(x=-1.5, y=-1.0, yaw=0.0, pitch=0.45, height=0.6), (0.0, -0.7)),
    (FieldCamera(x=-1.0, y=-1.6, yaw=0.15, pitch=0.5, height=0.6), (0.5, -1.3)),
    (FieldCamera(x=1.6, y=-1.0, yaw=0.0, pitch=0.5, height=0.6), (3.1, -0.7)),
    (FieldCamera(x=-2.0, y=0.5, yaw=-0.1, pitch=0.4, height=0.6), (-0.5, 0.8)),
]


@pytest.mark.parametrize("k", range(len(SCENES)))
def test_line_endpoints_within_3px(k):
    cam, ball = SCENES[k]
    sc = render_field(cam, ball_xy=ball, seed=k)
    res = ball_lines(sc.left, RoboCupConfig())
    checked = 0
    for (s, e) in sc.lines_uv:
        rows = e[1] - s[1]
        if rows < 24 or abs(e[0] - s[0]) > 2.5 * rows:  # the Linealyzer's domain: non-horizontal, >= 24 rows
            continue
        errs = [max(np.abs(ds - s).max(), np.abs(de - e).max()) for ds, de in zip(res.lines.start_uv, res.lines.end_uv,
                                                                                 strict=True)]
        assert errs and min(errs) <= 3.0, (s, e, res.lines.to_list())
        checked += 1
    assert checked >= 1
    u, v = res.ball.centre
    assert np.hypot(u - sc.ball_uv[0], v - sc.ball_uv[1]) <= 2.0


def test_harris_program_on_both_images():
    from stereoslam.robocup.programs import harris_program

    cam = FieldCamera(x=-1.0, y=0.0, yaw=0.05, pitch=0.2, height=0.45, size=(320, 240), focal_px=262.5)
    sc = render_field(cam, ball_xy=(1.0, 0.2), seed=4)
    out = harris_program(sc.left, sc.right)
    assert out["left"].shape[1] == 2 and len(out["left"]) > 5 and len(out["right"]) > 5
