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
        out: Path = typer.Option(..., "--out", "-o",
                                 help="Output PNG; an SVG with the same stem is written beside it."),
        px_per_m: float = typer.Option(2000.0, "--px-per-m", help="PNG resolution in pixels per metre."),
    ):
        """Write a printable landmark card (PNG and SVG)."""
        from stereoslam._validate import check_output_file, writing
        from stereoslam.io.images import IMAGE_SUFFIXES, write_image
        from stereoslam.landmarks.pattern import LandmarkSpec, landmark_svg, render_landmark

        check_output_file(out, "--out", IMAGE_SUFFIXES)
        svg = check_output_file(Path(out).with_suffix(".svg"), "--out (its SVG)")
        spec = LandmarkSpec()
        img = render_landmark(landmark_id, spec, px_per_m=px_per_m)
        write_image(out, img)
        with writing(svg):
            svg.write_text(landmark_svg(landmark_id, spec))
        w, h = spec.card_size
        typer.echo(f"wrote {out} and {svg} (card {w * 1000:.0f} x {h * 1000:.0f} mm, id {landmark_id})")

    @lm.command("detect")
    def detect(
        image: Path = typer.Argument(..., help="Image to search (grey or RGB)."),
        rig: Path = typer.Option(None, "--rig", help="Rig YAML: focal length for ranges (and baseline for --right)."),
        landmark_map: Path = typer.Option(None, "--map", help="Map YAML of landmark positions: localise the robot."),
        right: Path = typer.Option(None, "--right", help="Right image of a rectified pair: stereo range check."),
        as_json: bool = typer.Option(False, "--json", help="Print the result as JSON instead of lines."),
        out: Path = typer.Option(None, "--out", "-o", help="Also write the result as JSON here."),
    ):
        """Detect and decode landmarks; with --rig give ranges, with --map the robot pose (x, y, theta)."""
        from stereoslam._validate import check_output_file
        from stereoslam.errors import InputError
        from stereoslam.io.images import read_image
        from stereoslam.landmarks.detect import detect_landmarks
        from stereoslam.landmarks.localise import load_landmark_map, localise, stereo_range_check

        if out is not None:
            check_output_file(out, "--out")

        f = cx = cy = b = None
        if rig is not None:
            from stereoslam.io.rig_yaml import read_rig

            rr = read_rig(rig)
            f, cx, cy, b = float(rr.f), float(rr.cx), float(rr.cy), float(rr.baseline)
            doffs = float(rr.doffs)
        if landmark_map is not None and f is None:
            raise InputError("--map needs --rig (ranges need the focal length)")
        pp = (cx, cy) if f is not None else None
        img = read_image(image)
        if rig is not None:
            from stereoslam.types import check_rig_size

            check_rig_size(rr, img.shape, str(image))
        dets = detect_landmarks(img, focal_px=f, principal_point=pp)
        result = {"image": str(image), "landmarks": [d.to_dict() for d in dets]}
        if right is not None:
            if f is None:
                raise InputError("--right needs --rig (focal length and baseline)")
            rdets = detect_landmarks(read_image(right), focal_px=f, principal_point=pp)
            result["stereo_check"] = stereo_range_check(dets, rdets, f, b, doffs_px=doffs)
        if landmark_map is not None:
            result["pose"] = localise(dets, load_landmark_map(landmark_map)).to_dict()
        if out is not None:
            from stereoslam.io.jsonfile import write_json

            write_json(out, result)
        if as_json:
            from stereoslam.cli._console import echo_json

            echo_json(result)
            return
        _print_detections(result)


def _print_detections(result: dict) -> None:
    """One line per landmark, per stereo check and for the pose (``--json`` has every field)."""

    def metres(v) -> str:
        return "?" if v is None or v != v else f"{v:.3f} m"

    typer.echo(f"{len(result['landmarks'])} landmark(s) in {result['image']}")
    for d in result["landmarks"]:
        u, v = d["centre_uv"]
        typer.echo(f"  id {d['id']}: centre ({u:.1f}, {v:.1f}) px, range {metres(d['depth_m'])}")
    for c in result.get("stereo_check", ()):
        typer.echo(f"  id {c['id']} stereo: disparity {c['disparity_px']:.2f} px, range "
                   f"{metres(c['depth_stereo_m'])} (stripes {metres(c['depth_stripe_m'])})")
    if "pose" in result:
        p = result["pose"]
        typer.echo(f"pose: x {p['x']:.3f} m, y {p['y']:.3f} m, theta {p['theta_deg']:.2f} deg "
                   f"(rms {metres(p['rms_m'])}, landmarks {', '.join(map(str, p['used_ids']))})")
