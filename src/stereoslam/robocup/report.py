"""Files the ``stereoslam robocup`` command writes: JSON detections, overlays, the colour table."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from stereoslam.errors import InputError
from stereoslam.robocup.colour_table import ColourTable, load_colour_table
from stereoslam.robocup.programs import PROGRAMS, RoboCupConfig, ball_lines, harris_program, stereo_transitions


def colourise_classes(cls: np.ndarray, table: ColourTable) -> np.ndarray:
    """(H, W) class IDs -> (H, W, 3) uint8 display image (colours by class name)."""
    by_name = {"background": (60, 60, 60), "white": (255, 255, 255), "black": (0, 0, 0), "red": (220, 30, 30),
               "orange": (255, 140, 0), "green": (30, 150, 40), "yellow": (240, 220, 20),
               "light_blue": (80, 170, 255), "magenta": (220, 40, 200)}
    lut = np.zeros((16, 3), np.uint8)
    for cid, name in table.names().items():
        lut[cid] = by_name.get(name, (128, 128, 128))
    return lut[cls]


def draw_ball_lines(rgb: np.ndarray, ball, lines) -> np.ndarray:
    """Overlay: ball box in magenta, lines in red with start (cyan) and end (yellow) markers."""
    import cv2

    img = np.ascontiguousarray(rgb.copy())
    if ball.found:
        cv2.rectangle(img, (ball.min_x, ball.min_y), (ball.max_x, ball.max_y), (255, 0, 255), 1)
    for s, e in zip(lines.start_uv.tolist(), lines.end_uv.tolist(), strict=True):
        cv2.line(img, tuple(s), tuple(e), (255, 0, 0), 1)
        cv2.circle(img, tuple(s), 3, (0, 255, 255), 1)
        cv2.circle(img, tuple(e), 3, (255, 255, 0), 1)
    return img


def run_robocup_cli(left: Path, right: Path | None, program: str, colour_table: Path | None, rig: Path | None,
                    out: Path) -> Path:
    """Body of ``stereoslam robocup``; returns the JSON path."""
    from stereoslam.io.images import read_image, write_image

    if program not in PROGRAMS:
        raise InputError(f"unknown program {program!r}; expected one of {', '.join(PROGRAMS)}")
    table = load_colour_table(colour_table) if colour_table is not None else ColourTable()
    cfg = RoboCupConfig(table=table)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "colour_table.toml").write_text(table.to_toml())
    lrgb = read_image(left, mode="rgb")
    rrgb = read_image(right, mode="rgb") if right is not None else None
    result: dict = {"program": program, "left": str(left), "right": None if right is None else str(right)}
    if program == "ball-lines":
        r = ball_lines(lrgb, cfg)
        result.update({"ball": r.ball.to_dict(), "lines": r.lines.to_list()})
        write_image(out / "classes.png", colourise_classes(r.classes, table))
        write_image(out / "overlay.png", draw_ball_lines(lrgb, r.ball, r.lines))
    elif program == "stereo-transitions":
        if rrgb is None:
            raise InputError("the stereo-transitions program needs a RIGHT image")
        f = b = None
        if rig is not None:
            from stereoslam.io.rig_yaml import read_rig

            rr = read_rig(rig)
            f, b = float(rr.f), float(rr.baseline)
        r = stereo_transitions(lrgb, rrgb, cfg, focal_px=f, baseline_m=b)
        result.update({"ball": r.ball.to_dict(), "ball_disparity_px": None if r.ball_disparity != r.ball_disparity
                       else r.ball_disparity, "ball_depth_m": None if r.ball_depth_m != r.ball_depth_m
                       else r.ball_depth_m, "matches": r.matches.to_list(table.names())})
        write_image(out / "classes_left.png", colourise_classes(r.classes_left, table))
        write_image(out / "classes_right.png", colourise_classes(r.classes_right, table))
        ov = lrgb.copy()
        if len(r.matches):
            d = r.matches.disparity.astype(np.float64)
            g = np.clip(255 * d / max(1.0, d.max()), 0, 255).astype(np.uint8)
            ov[r.matches.row, np.clip(r.matches.x_left, 0, ov.shape[1] - 1)] = np.stack([g, 255 - g, g * 0], 1)
        write_image(out / "overlay.png", ov)
    else:
        corners = harris_program(lrgb, rrgb)
        result.update({k: v.tolist() for k, v in corners.items()})
        import cv2

        ov = np.ascontiguousarray(lrgb.copy())
        for u, v in corners["left"]:
            cv2.circle(ov, (int(round(u)), int(round(v))), 2, (255, 0, 0), 1)
        write_image(out / "overlay.png", ov)
    path = out / "detections.json"
    path.write_text(json.dumps(result, indent=2))
    return path
