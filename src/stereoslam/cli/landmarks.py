"""``stereoslam landmarks make|detect``: self-similar landmarks (Scharstein-Briggs, as in the Small
Humanoid Robots paper)."""

from __future__ import annotations

from pathlib import Path

import typer

from stereoslam.cli._groups import add_group


def register(app: typer.Typer) -> None:
    lm = add_group(app, "landmarks", "Self-similar landmarks: print them, detect them, localise from them.")

    @lm.command("make")
    def make(
        landmark_id: int = typer.Option(..., "--id", help="Landmark ID (0..63 with the default layout)."),
        out: Path = typer.Option(..., "--out", help="Output PNG; an SVG with the same stem is written beside it."),
        px_per_m: float = typer.Option(2000.0, "--px-per-m", help="PNG resolution in pixels per metre."),
    ):
        """Write a printable landmark card (PNG and SVG)."""
        from stereoslam.io.images import write_image
        from stereoslam.landmarks.pattern import LandmarkSpec, landmark_svg, render_landmark

        spec = LandmarkSpec()
        img = render_landmark(landmark_id, spec, px_per_m=px_per_m)
        write_image(out, img)
        svg = Path(out).with_suffix(".svg")
        svg.write_text(landmark_svg(landmark_id, spec))
        w, h = spec.card_size
        typer.echo(f"wrote {out} and {svg} (card {w * 1000:.0f} x {h * 1000:.0f} mm, id {landmark_id})")

    @lm.command("detect")
    def detect(
        image: Path = typer.Argument(..., help="Image to search (grey or RGB)."),
        rig: Path = typer.Option(None, "--rig", help="Rig YAML: focal length for ranges (and baseline for --right)."),
        landmark_map: Path = typer.Option(None, "--map", help="Map YAML of landmark positions: localise the robot."),
        right: Path = typer.Option(None, "--right", help="Right image of a rectified pair: stereo range check."),
        json_path: Path = typer.Option(None, "--json", help="Also write the result as JSON here."),
    ):
        """Detect and decode landmarks; with --rig give ranges, with --map the robot pose (x, y, theta)."""
        import json

        from stereoslam.errors import InputError
        from stereoslam.io.images import read_image
        from stereoslam.landmarks.detect import detect_landmarks
        from stereoslam.landmarks.localise import load_landmark_map, localise, stereo_range_check

        f = cx = cy = b = None
        if rig is not None:
            from stereoslam.io.rig_yaml import read_rig

            rr = read_rig(rig)
            f, cx, cy, b = float(rr.f), float(rr.cx), float(rr.cy), float(rr.baseline)
        if landmark_map is not None and f is None:
            raise InputError("--map needs --rig (ranges need the focal length)")
        pp = (cx, cy) if f is not None else None
        img = read_image(image)
        dets = detect_landmarks(img, focal_px=f, principal_point=pp)
        result = {"image": str(image), "landmarks": [d.to_dict() for d in dets]}
        if right is not None:
            if f is None:
                raise InputError("--right needs --rig (focal length and baseline)")
            rdets = detect_landmarks(read_image(right), focal_px=f, principal_point=pp)
            result["stereo_check"] = stereo_range_check(dets, rdets, f, b)
        if landmark_map is not None:
            result["pose"] = localise(dets, load_landmark_map(landmark_map)).to_dict()
        text = json.dumps(result, indent=2, default=float)
        if json_path is not None:
            Path(json_path).write_text(text)
        typer.echo(text)
