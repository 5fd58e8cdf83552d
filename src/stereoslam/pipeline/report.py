"""A self-contained HTML report: inline images (base64 PNG), tables and text, so it can be mailed
or archived alone; beside the run's folder it also links the run's trajectories and clouds and
gives the evo commands that reproduce its trajectory figures.

Pages people can read: tables take human headers with units (:data:`HEADERS`, or a readable form
of any other field name) and fit the page width; disparity pictures carry a colour bar in pixels
(:meth:`Report.disparity`); "raw" and "filled" figures are explained where they first appear
(:data:`FILLED_NOTE`)."""

from __future__ import annotations

import base64
import copy
import html
import io
import re
from pathlib import Path

import numpy as np

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:2rem auto;max-width:1200px;
color:#1d2330;background:#fff;padding:0 1rem}
h1{font-size:1.7rem;border-bottom:3px solid #2b6cb0;padding-bottom:.3rem}
h2{font-size:1.25rem;margin-top:2rem;color:#2b6cb0}
table{border-collapse:collapse;margin:.6rem 0;font-size:.9rem;display:block;max-width:100%;overflow-x:auto}
caption{caption-side:top;text-align:left;font-weight:600;padding:.2rem 0}
th,td{border:1px solid #cbd5e0;padding:.25rem .6rem;text-align:right}
th{background:#edf2f7;vertical-align:bottom;max-width:10rem}
td{white-space:nowrap}td:first-child,th:first-child{text-align:left;white-space:normal}
.note{color:#4a5568;font-size:.85rem;max-width:60rem}
pre{background:#f7fafc;border:1px solid #cbd5e0;padding:.4rem .6rem;overflow-x:auto;white-space:pre-wrap}
figure{display:inline-block;margin:.5rem 1rem .5rem 0;vertical-align:top}
figure img{max-width:100%;border:1px solid #cbd5e0}
figcaption{font-size:.85rem;color:#4a5568;max-width:560px}
.ok{color:#276749;font-weight:600}.bad{color:#c53030;font-weight:600}
.meta{color:#4a5568;font-size:.85rem}
"""


#: Column headers with units for the field names the runs put in their tables; other names get
#: :func:`header`'s readable form.
HEADERS = {
    "ate_best_cm": "ATE RMSE, best particle [cm]",
    "ate_pct_of_path": "ATE [% of path]",
    "path_m": "path length [m]",
    "rpe_cm_per_frame": "RPE [cm/frame]",
    "fps": "frames/s",
    "updates_per_s": "particle updates/s",
    "ms": "time [ms]",
    "p90_ms": "90th percentile [ms]",
    "share_pct": "share of time [%]",
}
_UNITS = {"pct": "%", "px": "px", "cm": "cm", "m": "m", "ms": "ms", "s": "s", "deg": "deg"}
_WORDS = {"ate": "ATE", "rpe": "RPE", "rmse": "RMSE", "avgerr": "mean error", "d1": "D1"}

#: What "raw" and "filled" mean in a disparity table or caption; added under the first one.
FILLED_NOTE = ("raw: the matcher's output as it is, only its valid pixels (invalid pixels, black in the "
               "pictures, count as errors in bad-N over all ground-truth pixels); filled: after "
               "stereoslam.stereo.fill_holes_background, which gives each run of invalid pixels on a row "
               "the smaller (farther) of the valid disparities at its ends, so that every pixel has a "
               "value. Density is that of the raw output.")


def header(key: str) -> str:
    """A table header people can read for a field name.

    Parameters
    ----------
    key : str
        A field name such as ``"room_bad2_pct"`` or ``"mean_ms"``.

    Returns
    -------
    str
        :data:`HEADERS`'s entry, else the words of ``key`` with known abbreviations spelled out
        and a unit suffix in brackets (``"room bad-2 [%]"``, ``"mean [ms]"``).
    """
    if key in HEADERS:
        return HEADERS[key]
    words = key.split("_")
    unit = _UNITS.get(words[-1]) if len(words) > 1 else None
    if unit:
        words = words[:-1]
    text = " ".join(_WORDS.get(w, re.sub(r"^bad(\d+(?:\.\d+)?)$", r"bad-\1", w).removesuffix(".0"))
                    for w in words)
    return f"{text} [{unit}]" if unit else text


def evo_commands(trajectory: str, groundtruth: str = "groundtruth.tum") -> list[str]:
    """The evo commands that give the package's ATE and RPE of a TUM trajectory.

    Parameters
    ----------
    trajectory : str
        The estimate's TUM file, as named in the folder the command runs in.
    groundtruth : str
        The reference TUM file (the runs write ``groundtruth.tum`` beside the estimate).

    Returns
    -------
    list of str
        ``evo_ape ... -a``: RMSE of positions after the rigid (rotation and translation, no
        scale: stereo is metric) Umeyama alignment, as
        :func:`stereoslam.geometry.trajectory.trajectory_error`; ``evo_rpe``: translation RMSE of
        the relative poses one frame apart, its RPE.
    """
    return [f"evo_ape tum {groundtruth} {trajectory} -a",
            f"evo_rpe tum {groundtruth} {trajectory} --delta 1 --delta_unit f"]


def _png_bytes(image) -> bytes:
    import cv2

    arr = np.asarray(image)
    if arr.dtype != np.uint8:
        raise TypeError(f"report images must be uint8; got {arr.dtype}")
    if arr.ndim == 3:
        arr = cv2.cvtColor(arr, cv2.COLOR_RGB2BGR)
    ok, buf = cv2.imencode(".png", arr)
    if not ok:  # pragma: no cover - cv2 encodes any uint8 image
        raise ValueError("could not encode image")
    return buf.tobytes()


def _fmt(v) -> str:
    if isinstance(v, float):
        return "nan" if v != v else f"{v:.4g}"
    return html.escape(str(v))


class Report:
    """Build an HTML page piece by piece, then :meth:`write` it."""

    def __init__(self, title: str, subtitle: str = ""):
        self.title = title
        self.parts: list[str] = [f"<h1>{html.escape(title)}</h1>"]
        if subtitle:
            self.parts.append(f"<p class='meta'>{html.escape(subtitle)}</p>")
        self._filled_explained = False

    def _explain_filled(self, *texts: str) -> None:
        """Add :data:`FILLED_NOTE` after the first table or figure that speaks of filled figures."""
        if not self._filled_explained and any("filled" in t.lower() for t in texts):
            self.parts.append(f"<p class='note'>{html.escape(FILLED_NOTE)}</p>")
            self._filled_explained = True

    def heading(self, text: str) -> None:
        """Add a section heading (an ``<h2>``) that starts a new part of the page.

        Parameters
        ----------
        text : str
            The heading's words, HTML-escaped, so ``<`` or ``&`` show literally.
        """
        self.parts.append(f"<h2>{html.escape(text)}</h2>")

    def text(self, text: str) -> None:
        """Add a paragraph of prose below the last heading, table or figure.

        Parameters
        ----------
        text : str
            One ``<p>`` of plain text; HTML is escaped, not interpreted.
        """
        self.parts.append(f"<p>{html.escape(text)}</p>")

    def table(self, rows: list[dict], caption: str = "", verdicts: dict | None = None,
              headers: dict | None = None) -> None:
        """Add a table of dicts (columns = union of keys) that fits the page width.

        Parameters
        ----------
        rows : list of dict
            One dict per row.
        caption : str
        verdicts : dict, optional
            Maps a row's first value to True/False to colour it as a target met or missed.
        headers : dict, optional
            Column header per key; other keys get :func:`header` (human words and units).
        """
        if not rows:
            return
        cols: list[str] = []
        for r in rows:
            cols += [k for k in r if k not in cols]
        out = ["<table>"]
        if caption:
            out.append(f"<caption>{html.escape(caption)}</caption>")
        names = [(headers or {}).get(c) or header(c) for c in cols]
        # non-breaking hyphens: "bad-2" stays on one line of a narrow header
        out.append("<tr>" + "".join(f"<th>{html.escape(n).replace('-', '&#8209;')}</th>" for n in names) + "</tr>")
        for r in rows:
            first = r.get(cols[0])
            cls = ""
            if verdicts and first in verdicts:
                cls = " class='ok'" if verdicts[first] else " class='bad'"
            out.append(f"<tr{cls}>" + "".join(f"<td>{_fmt(r.get(c, ''))}</td>" for c in cols) + "</tr>")
        out.append("</table>")
        self.parts.append("".join(out))
        self._explain_filled(caption, *cols)

    def image(self, image, caption: str = "", width: int | None = None) -> None:
        """Inline an image (base64, so the page stays one self-contained file).

        Parameters
        ----------
        image : ndarray, bytes, str or Path
            A uint8 image array (grey or RGB), PNG bytes, or a PNG/JPEG file path.
        caption : str
        width : int, optional
            Display width in CSS pixels.
        """
        if isinstance(image, str | Path):
            data = Path(image).read_bytes()
        elif isinstance(image, bytes | bytearray):
            data = bytes(image)
        else:
            data = _png_bytes(image)
        mime = "image/jpeg" if data[:2] == b"\xff\xd8" else "image/png"
        b64 = base64.b64encode(data).decode("ascii")
        style = f" style='width:{int(width)}px'" if width else ""
        self.parts.append(
            f"<figure><img alt='{html.escape(caption or 'image')}' src='data:{mime};base64,{b64}'{style}>"
            f"<figcaption>{html.escape(caption)}</figcaption></figure>"
        )
        self._explain_filled(caption)

    def disparity(self, disparity, caption: str = "", vmin=None, vmax=None, width: int | None = None) -> None:
        """Inline a disparity map in colour with its colour bar ("disparity [px]", ticks, black =
        invalid).

        Parameters
        ----------
        disparity : (H, W) float
            Disparity in pixels, NaN where invalid.
        caption : str
        vmin, vmax : float, optional
            Colour-map limits in pixels (:func:`stereoslam.io.colormap.colorize_disparity`); use
            the same for pictures that are compared.
        width : int, optional
            Display width in CSS pixels.
        """
        from stereoslam.io.colormap import disparity_picture

        self.image(disparity_picture(disparity, vmin, vmax), caption, width)

    def figure(self, fig, caption: str = "", dpi: int = 100) -> None:
        """Inline a matplotlib figure as PNG (the figure is closed afterwards).

        Parameters
        ----------
        fig : matplotlib.figure.Figure
        caption : str
        dpi : int
        """
        import matplotlib.pyplot as plt

        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
        plt.close(fig)
        self.image(buf.getvalue(), caption)

    def html(self) -> str:
        """The whole page.

        Returns
        -------
        str
            A self-contained HTML document.
        """
        return ("<!doctype html><html lang='en'><head><meta charset='utf-8'>"
                f"<title>{html.escape(self.title)}</title><style>{_CSS}</style></head><body>"
                + "\n".join(self.parts) + "</body></html>\n")

    def link_files(self, folder) -> None:
        """Add a "Files" section: relative links to the TUM trajectories and PLY clouds under
        ``folder`` and, for each estimated trajectory, the evo commands that reproduce its ATE
        and RPE (:func:`evo_commands`), run in the trajectory's folder against the
        ``groundtruth.tum`` beside it. Nothing is added when there are no such files.

        Parameters
        ----------
        folder : str or Path
            The run's folder, where the page is written (links are relative to it).
        """
        root = Path(folder)
        tums = sorted(root.rglob("*.tum"))
        plys = sorted(root.rglob("*.ply"))
        if not tums and not plys:
            return
        rel = [f.relative_to(root).as_posix() for f in tums + plys]
        items = "".join(f"<li><a href='{html.escape(r)}'>{html.escape(r)}</a></li>" for r in rel)
        self.heading("Files")
        self.parts.append(f"<p>Trajectories are TUM files (time [s], position [m], quaternion x y z w of "
                          f"T_world_cam); clouds and maps are PLY, in metres.</p><ul>{items}</ul>")
        cmds = []
        for f in tums:
            if f.name == "groundtruth.tum":
                continue
            where = f.parent.relative_to(root).as_posix()
            gt = "" if (f.parent / "groundtruth.tum").is_file() else "  # groundtruth.tum: not written by this run"
            cd = "" if where == "." else f"cd {where} && "
            cmds += [cd + c + gt for c in evo_commands(f.name)]
        if cmds:
            self.parts.append("<p>The ATE figures above are the RMSE of positions after a rigid Umeyama "
                              "alignment (no scale: stereo is metric), the RPE that of relative poses one "
                              "frame apart; evo (<code>pip install evo</code>) gives the same figures, "
                              "run from this folder:</p>"
                              f"<pre>{html.escape(chr(10).join(cmds))}</pre>")

    def write(self, path, link_files: bool = True) -> Path:
        """Write the page (creating the parent folders) as one UTF-8 HTML file.

        Parameters
        ----------
        path : str or Path
            Destination, usually ``report.html``; an existing file is overwritten.
        link_files : bool
            Append :meth:`link_files` of the page's folder (the run's trajectories and clouds,
            with their evo commands) when it holds any.

        Returns
        -------
        Path
            ``path`` as a :class:`~pathlib.Path`, ready to open in a browser.
        """
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        page = self
        if link_files:  # on a copy, so that writing twice does not add the section twice
            page = copy.copy(self)
            page.parts = list(self.parts)
            page.link_files(p.parent)
        p.write_text(page.html(), encoding="utf-8")
        return p
