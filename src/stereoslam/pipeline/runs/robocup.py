"""The ``stereoslam robocup`` run: one image or a rectified pair through a ChipVision2 program.

Files written into ``out``: ``detections.json`` (the program's results), ``colour_table.toml``
(the exact table used), and overlay / class-map PNGs (RGB).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stereoslam._validate import check_output_dir, writing
from stereoslam.errors import InputError
from stereoslam.io.commit import RunFolder
from stereoslam.io.images import read_image, write_image
from stereoslam.io.jsonfile import write_json
from stereoslam.robocup.colour_table import ColourTable, load_colour_table
from stereoslam.robocup.display import colourise_classes, draw_ball_lines
from stereoslam.robocup.programs import PROGRAMS, RoboCupConfig, ball_lines, harris_program, stereo_transitions

__all__ = ["run_robocup_to_dir"]


def run_robocup_to_dir(left: Path, right: Path | None, program: str, colour_table: Path | None, rig: Path | None,
                       out: Path) -> Path:
    """Body of ``stereoslam robocup``.

    Parameters
    ----------
    left, right : Path
        RGB image, and the right image of a rectified pair (None for one image).
    program : str
        One of :data:`stereoslam.robocup.programs.PROGRAMS`.
    colour_table, rig : Path or None
        Colour table TOML; rig YAML (focal length and baseline for the ball distance).
    out : Path
        Output folder.

    Returns
    -------
    Path
        The ``detections.json`` written.

    Raises
    ------
    InputError
        An unknown program, or an ``out`` folder that cannot be written (a file, under a file,
        no permission), checked before anything is read, or that another run holds.
    """
    if program not in PROGRAMS:
        raise InputError(f"unknown program {program!r}; expected one of {', '.join(PROGRAMS)}")
    out = check_output_dir(out, "out")
    table = load_colour_table(colour_table) if colour_table is not None else ColourTable()
    cfg = RoboCupConfig(table=table)
    with RunFolder(out):  # locked: a second run into the same folder refuses
        with writing(out, folder=True):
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
            doffs = 0.0
            if rig is not None:
                from stereoslam.io.rig_yaml import read_rig
                from stereoslam.types import check_rig_size

                rr = read_rig(rig)
                check_rig_size(rr, lrgb.shape, str(left))
                f, b, doffs = float(rr.f), float(rr.baseline), float(rr.doffs)
            r = stereo_transitions(lrgb, rrgb, cfg, focal_px=f, baseline_m=b, doffs_px=doffs)
            result.update({"ball": r.ball.to_dict(), "ball_disparity_px": r.ball_disparity,
                           "ball_depth_m": r.ball_depth_m,
                           "matches": r.matches.to_list(table.names())})  # NaN: null in the file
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
        write_json(path, result)
    return path
