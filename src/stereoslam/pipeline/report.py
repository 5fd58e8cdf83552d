"""A self-contained HTML report: inline images (base64 PNG), tables and text, no external files,
so it can be mailed or archived alone."""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path

import numpy as np

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,Roboto,sans-serif;margin:2rem auto;max-width:1200px;
color:#1d2330;background:#fff;padding:0 1rem}
h1{font-size:1.7rem;border-bottom:3px solid #2b6cb0;padding-bottom:.3rem}
h2{font-size:1.25rem;margin-top:2rem;color:#2b6cb0}
table{border-collapse:collapse;margin:.6rem 0;font-size:.9rem}
th,td{border:1px solid #cbd5e0;padding:.25rem .6rem;text-align:right}
th{background:#edf2f7}td:first-child,th:first-child{text-align:left}
figure{display:inline-block;margin:.5rem 1rem .5rem 0;vertical-align:top}
figure img{max-width:100%;border:1px solid #cbd5e0}
figcaption{font-size:.85rem;color:#4a5568;max-width:560px}
.ok{color:#276749;font-weight:600}.bad{color:#c53030;font-weight:600}
.meta{color:#4a5568;font-size:.85rem}
"""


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

    def table(self, rows: list[dict], caption: str = "", verdicts: dict | None = None) -> None:
        """Add a table of dicts (columns = union of keys).

        Parameters
        ----------
        rows : list of dict
            One dict per row.
        caption : str
        verdicts : dict, optional
            Maps a row's first value to True/False to colour it as a target met or missed.
        """
        if not rows:
            return
        cols: list[str] = []
        for r in rows:
            cols += [k for k in r if k not in cols]
        out = ["<table>"]
        if caption:
            out.append(f"<caption>{html.escape(caption)}</caption>")
        out.append("<tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in cols) + "</tr>")
        for r in rows:
            first = r.get(cols[0])
            cls = ""
            if verdicts and first in verdicts:
                cls = " class='ok'" if verdicts[first] else " class='bad'"
            out.append(f"<tr{cls}>" + "".join(f"<td>{_fmt(r.get(c, ''))}</td>" for c in cols) + "</tr>")
        out.append("</table>")
        self.parts.append("".join(out))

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

    def write(self, path) -> Path:
        """Write the page (creating the parent folders) as one UTF-8 HTML file.

        Parameters
        ----------
        path : str or Path
            Destination, usually ``report.html``; an existing file is overwritten.

        Returns
        -------
        Path
            ``path`` as a :class:`~pathlib.Path`, ready to open in a browser.
        """
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text(self.html(), encoding="utf-8")
        return p
