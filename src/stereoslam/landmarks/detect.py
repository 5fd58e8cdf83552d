"""Detector of self-similar landmarks (after Scharstein & Briggs 2001).

Exact definition implemented (the original paper is not available; see
:mod:`stereoslam.landmarks.pattern` for the pattern):

1. **Scanline self-similarity test.** On every ``row_step``-th row and for every candidate
   centre c, the tests at offsets t = t_min, t_min + k, ..., <= w (the search interval w, so w/k
   tests per candidate and O(n w / k) work for n pixels, the cost the humanoid-perception paper quotes) compare, on
   each side, a = I(c +- t), b = I(c +- round(sqrt(2) t)), e = I(c +- 2t): the pattern satisfies
   f(2x) = f(x) and f(sqrt(2) x) = 1 - f(x), so a test passes when
   ``|a - b| >= min_contrast`` and ``2 |a - e| < |a - b|`` on both sides. The comparison is
   between pixels of the same neighbourhood, so it is unaffected by a brightness gain, and is a
   statement about ratios of distances, so it holds at every scale. A candidate's score is the
   number of passing tests in its best run of passing offsets (bridging up to ``max_gap``
   consecutive failures); a candidate with score >= ``min_tests`` is accepted and the midpoint
   of each run of accepted neighbouring centres is the row's centre estimate.
2. **Vertical grouping.** Row centres on successive scanned rows within ``centre_tol`` px (up to
   ``max_row_gap`` missing rows bridged) form a group (a row centre joins the group whose last
   centre is nearest); a group of >= ``min_rows`` rows is a landmark hypothesis (the stripes are
   vertical, so their centre line is a column).
3. **Geometry.** On the mean profile of the group's middle rows, the outer pattern edges are the
   dark-to-light crossings at distance x from the centre that are confirmed by the self-similar
   structure (a dark-to-light crossing near x/2 and a light-to-dark crossing near x/sqrt 2, within
   ``structure_tol``). Every stripe boundary found (x = +-R 2**(-j/2)) then fixes, by least
   squares, the 1-D projective map from landmark x to image u (rms <= 1 px required); its value
   at x = 0 is the refined centre (the symmetric scanline test is biased under perspective). On
   columns through the outermost black stripes (x = +-0.854 R) the top and bottom pattern edges
   are found to sub-pixel precision: this is the *stripe length*.
4. **Bar code.** The cells below the pattern are sampled through the 1-D projective map fixed
   by the three points x = -R, 0, R -> (left edge, centre, right edge) and the top/bottom edge
   lines; a cell is black when darker than the mid level between the outer black stripe and the
   white stripe inside it; a cell within ``bit_margin`` of the mid level, bad guards or a CRC
   failure reject the hypothesis. Before decoding, the geometry is verified: the stripes the
   map predicts (those >= 3 px wide, at least two per side) are on the right side of the mid
   level on the middle row, and the white gap above and the white margin below every bar-code cell are light.
5. **Range.** With a focal length f (px), the depth of each measured column is f H / L; the
   centre's depth is their mean (depth is linear across a planar card), and the centre's camera
   coordinates follow from the centre pixel.
6. **Scale.** The scan's offsets end at ``w``, which bounds the half width R a level can find
   (about 2.5 (2 w + 1) px, the outer-edge search of step 3; beyond it the self-similar stripes
   are taken for the half-size pattern and the aspect check rejects them). While the image is
   wider than twice that bound, steps 1-5 also run on 2x2-averaged halvings, and their results
   are scaled back to full-resolution pixels: a card close to the camera, or a card file rendered
   at print resolution (``stereoslam landmarks make``), is found on a coarser level.

References
----------
.. [1] D. Scharstein and A. J. Briggs, "Real-time recognition of self-similar landmarks", Image and
   Vision Computing 19 (2001) 763-772.
.. [2] "Real-Time 3D Environment Perception: An Application for Small Humanoid Robots".
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam._validate import as_gray_u8, check_float, check_int
from stereoslam.errors import InputError
from stereoslam.landmarks import _kernels as K
from stereoslam.landmarks.pattern import LandmarkSpec, decode_bits

INV_SQRT2 = 2.0 ** -0.5
STRIPE_COL = (1.0 + INV_SQRT2) / 2.0  # middle of the outermost black stripe, as a fraction of R


@dataclass(frozen=True)
class DetectorConfig:
    """Parameters of the detector (module docstring); units are pixels and grey levels."""

    t_min: int = 3
    w: int = 64
    k: int = 1
    min_contrast: int = 10
    max_gap: int = 1
    min_tests: int = 4
    row_step: int = 1
    centre_tol: int = 3
    max_row_gap: int = 4
    min_rows: int = 8
    structure_tol: float = 0.25
    max_pairs: int = 2
    bit_margin: float = 0.15
    max_per_row: int = 64

    def __post_init__(self):
        t_min = check_int("t_min", self.t_min, 1)
        check_int("w (>= t_min)", self.w, t_min)
        check_int("k", self.k, 1)
        check_int("min_tests", self.min_tests, 1)
        check_int("max_gap", self.max_gap, 0)
        check_int("min_contrast", self.min_contrast, 1)
        check_int("row_step", self.row_step, 1)
        check_int("min_rows", self.min_rows, 2)
        check_int("centre_tol", self.centre_tol, 0)
        check_int("max_row_gap", self.max_row_gap, 0)
        check_float("structure_tol", self.structure_tol, 0.0, 0.5, lo_open=True, hi_open=True)
        check_float("bit_margin", self.bit_margin, 0.0, 0.5, hi_open=True)
        check_int("max_pairs", self.max_pairs, 0)
        check_int("max_per_row", self.max_per_row, 1)


@dataclass(frozen=True)
class LandmarkDetection:
    """One decoded landmark.

    Attributes
    ----------
    landmark_id : int
    centre_uv : (2,) float64
        Image position of the pattern centre (u on the self-similarity centre line, v midway
        between the top and bottom edges), pixels.
    left_u, right_u : float
        Outer pattern edges on the middle rows (px).
    stripe_length_px : (2,) float64
        Stripe length measured on the left and right outermost black stripes (px).
    columns_u : (2,) float64
        Columns where the stripe lengths were measured.
    rows : int
        Scanlines in the vertical group, in full-resolution rows (a group found on a 2x halving
        counts 2 per scanline).
    depth_m : float
        Depth Z of the centre from the stripe length (NaN without a focal length).
    centre_cam : (3,) float64
        Centre in the camera frame (m), NaN without a focal length.
    """

    landmark_id: int
    centre_uv: np.ndarray
    left_u: float
    right_u: float
    stripe_length_px: np.ndarray
    columns_u: np.ndarray
    rows: int
    depth_m: float
    centre_cam: np.ndarray

    def to_dict(self) -> dict:
        return {
            "id": self.landmark_id,
            "centre_uv": [float(v) for v in self.centre_uv],
            "left_u": float(self.left_u),
            "right_u": float(self.right_u),
            "stripe_length_px": [float(v) for v in self.stripe_length_px],
            "rows": int(self.rows),
            "depth_m": None if not np.isfinite(self.depth_m) else float(self.depth_m),
            "centre_cam": None if not np.all(np.isfinite(self.centre_cam)) else [float(v) for v in self.centre_cam],
        }


def _as_grey(image) -> np.ndarray:
    arr = as_gray_u8(image, "image")
    if arr.shape[0] < 16 or arr.shape[1] < 16:
        raise InputError(f"image must be at least 16x16; got {arr.shape}")
    return arr


def scan_candidates(image, config: DetectorConfig | None = None) -> np.ndarray:
    """Step 1 only: (N, 5) int64 rows (y, centre u, t_lo, t_hi, score) of accepted row centres."""
    c = config or DetectorConfig()
    img = _as_grey(image)
    return K.scan_image(img, c.row_step, c.t_min, c.w, c.k, c.min_contrast, c.max_gap, c.min_tests, c.max_per_row)


def group_candidates(cands: np.ndarray, config: DetectorConfig | None = None) -> list[np.ndarray]:
    """Step 2: vertical groups (each an (M, 5) array sorted by row) of >= min_rows rows."""
    c = config or DetectorConfig()
    if len(cands) == 0:
        return []
    cands = np.ascontiguousarray(cands, np.int64)
    labels = K.group_rows(cands, c.row_step * (1 + c.max_row_gap), c.centre_tol, 4096)
    order = np.argsort(labels, kind="stable")
    lab = labels[order]
    cuts = np.flatnonzero(np.diff(lab)) + 1
    return [g for g in np.split(cands[order], cuts) if len(g) >= c.min_rows]


def _crossings(p: np.ndarray, thr: float):
    """Sub-pixel positions where the profile crosses ``thr``: (positions, +1 rising / -1 falling)."""
    s = p >= thr
    idx = np.flatnonzero(s[1:] != s[:-1])
    pos = idx + (thr - p[idx]) / (p[idx + 1] - p[idx])
    sign = np.where(s[idx + 1], 1, -1)
    return pos, sign


def _outer_edges(dist: np.ndarray, sign: np.ndarray, r0: float, tol: float) -> list[float]:
    """Dark->light (outward) crossing distances x in [0.4 r0, 2.5 r0] confirmed by the
    self-similar structure (dark->light near x/2, light->dark near x/sqrt2), largest first."""
    out = []
    rise = dist[sign > 0]
    fall = dist[sign < 0]
    for x in np.sort(rise)[::-1]:
        if not 0.4 * r0 <= x <= 2.5 * r0:
            continue
        ok_half = np.any(np.abs(rise - x / 2) <= tol * x / 2)
        ok_sq = np.any(np.abs(fall - x * INV_SQRT2) <= tol * x * INV_SQRT2)
        if ok_half and ok_sq:
            out.append(float(x))
    return out


def _match_boundaries(pos, sign, predict, tol, min_px):
    """(xn, u) pairs: each stripe boundary xn = +-2**(-j/2) matched to the nearest crossing of the
    right direction within tol x (local distance to the centre) of its predicted u."""
    xs, us = [], []
    for side in (1.0, -1.0):
        j = 0
        while j < 24:
            xn = side * 2.0 ** (-j / 2.0)
            pu = predict(xn)
            pc = predict(0.0)
            span = abs(pu - pc)
            if span < min_px:
                break
            want = (1 if j % 2 == 0 else -1) * side
            cand = np.flatnonzero((sign == want) & (np.abs(pos - pu) <= max(1.0, tol * span)))
            if cand.size:
                k = cand[np.argmin(np.abs(pos[cand] - pu))]
                xs.append(xn)
                us.append(float(pos[k]))
            j += 1
    return np.asarray(xs), np.asarray(us)


def _solve_projective(xs, us):
    A = np.stack([xs, np.ones_like(xs), -xs * us], axis=1)
    sol, *_ = np.linalg.lstsq(A, us, rcond=None)
    X, q, Y = sol
    res = (X * xs + q) / (Y * xs + 1.0) - us
    return float(X), float(Y), float(q), res


def _fit_projective(pos, sign, cu, x_l, x_r, tol, min_px: float = 2.5):
    """Least-squares 1-D projective map u = (X xn + q) / (Y xn + 1) from landmark xn = x / R to
    image u through the stripe boundaries xn = +-2**(-j/2) (outward dark->light for even j,
    light->dark for odd j): matched first against the affine guess from the outer edges, then
    against the fitted map; the worst points are trimmed (at most a third) until rms <= 0.7 px.
    q is the refined centre. Returns (X, Y, q, n_right, n_left, rms) or None (fewer than 6
    points, rms > 1 px)."""

    def affine(xn):
        return cu + xn * (x_r if xn >= 0 else x_l)

    predict = affine
    fit = None
    for _ in range(2):
        xs, us = _match_boundaries(pos, sign, predict, tol, min_px)
        if xs.size < 6:
            return None
        keep = np.ones(xs.size, bool)
        while True:
            X, Y, q, res = _solve_projective(xs[keep], us[keep])
            rms = float(np.sqrt(np.mean(res ** 2)))
            if rms <= 0.7 or keep.sum() <= max(6, int(np.ceil(2 * xs.size / 3))):
                break
            idx = np.flatnonzero(keep)
            keep[idx[np.argmax(np.abs(res))]] = False
        if not np.isfinite(rms) or rms > 1.0 or abs(Y) > 0.9:
            return None
        xk = xs[keep]
        fit = (X, Y, q, int(np.sum(xk > 0)), int(np.sum(xk < 0)), rms)

        def predict(xn, X=X, Y=Y, q=q):
            return (X * xn + q) / (Y * xn + 1.0)

    return fit


def _bilinear(img: np.ndarray, u: float, v: float) -> float:
    h, w = img.shape
    u = min(max(u, 0.0), w - 1.001)
    v = min(max(v, 0.0), h - 1.001)
    x0, y0 = int(u), int(v)
    fx, fy = u - x0, v - y0
    a = img[y0, x0] * (1 - fx) + img[y0, x0 + 1] * fx
    b = img[y0 + 1, x0] * (1 - fx) + img[y0 + 1, x0 + 1] * fx
    return float(a * (1 - fy) + b * fy)


def _box_mean(img, u, v, du, dv) -> float:
    return float(np.mean([_bilinear(img, u + a * du, v + b * dv) for a in (-1, 0, 1) for b in (-1, 0, 1)]))


def _column_edges(imgf, u, v_mid, thr, max_len):
    """Sub-pixel top and bottom edges (crossings of ``thr``) of the dark stripe through column u,
    walking up and down from row ``v_mid`` (inside the stripe) at most ``max_len`` rows; NaN when
    an edge is not found."""
    h, w = imgf.shape
    u0 = int(round(u))
    v0 = int(round(v_mid))
    if u0 < 1 or u0 >= w - 1 or not 0 <= v0 < h:
        return np.nan, np.nan
    col = imgf[:, u0 - 1:u0 + 2].mean(axis=1)
    if col[v0] >= thr:
        return np.nan, np.nan
    i = v0
    while i > 0 and col[i] < thr and v0 - i < max_len:
        i -= 1
    j = v0
    while j < h - 1 and col[j] < thr and j - v0 < max_len:
        j += 1
    if col[i] < thr or col[j] < thr:
        return np.nan, np.nan
    top = i + (thr - col[i]) / (col[i + 1] - col[i])
    bot = j - 1 + (thr - col[j - 1]) / (col[j] - col[j - 1])
    return float(top), float(bot)


def _measure(img: np.ndarray, group: np.ndarray, spec: LandmarkSpec, c: DetectorConfig):
    imgf = img.astype(np.float64)
    h, w = img.shape
    ys = group[:, 0]
    cu = float(np.median(group[:, 1]))
    t_hi = float(np.median(group[:, 3]))
    r0 = 2.0 * t_hi + 1.0
    n = len(group)
    mid_rows = ys[n // 4: max(n // 4 + 1, 3 * n // 4)]
    u_lo = max(0, int(cu - 2.6 * r0) - 2)
    u_hi = min(w - 1, int(cu + 2.6 * r0) + 2)
    prof = imgf[mid_rows][:, u_lo:u_hi + 1].mean(axis=0)
    seg = prof[max(0, int(cu - 1.2 * r0) - u_lo):int(cu + 1.2 * r0) - u_lo + 1]
    if seg.size < 4:
        return "short profile"
    thr = 0.5 * (float(seg.min()) + float(seg.max()))
    pos, sign = _crossings(prof, thr)
    pos = pos + u_lo
    right = pos > cu
    cand_r = _outer_edges(pos[right] - cu, sign[right], r0, c.structure_tol)
    cand_l = _outer_edges(cu - pos[~right], -sign[~right], r0, c.structure_tol)
    pairs = sorted(((xl + xr, xl, xr) for xl in cand_l for xr in cand_r if max(xl, xr) <= 1.45 * min(xl, xr)),
                   reverse=True)
    if not pairs:
        return "no outer edges"
    fits = []
    for _, x_l, x_r in pairs[:12]:
        fit = _fit_projective(pos, sign, cu, x_l, x_r, c.structure_tol)
        if fit is None:
            continue
        X, Y, q, n_r, n_l, rms = fit
        if min(n_r, n_l) < 3 or abs(q - cu) > max(3.0, 0.15 * min(x_l, x_r)):
            continue
        fits.append((-(n_r + n_l), rms, X, Y, q))
    if not fits:
        return "projective fit"
    fits.sort()
    reason = "no fit"
    for _, _, X, Y, q in fits[:c.max_pairs]:
        out = _measure_pair(img, imgf, ys, X, Y, q, spec, c)
        if not isinstance(out, str):
            return out
        reason = out
    return reason


def _measure_pair(img, imgf, ys, X, Y, cu, spec, c):
    """Steps 3-4 for one projective map of the stripes; a result tuple or the failed check's name."""
    h, w = img.shape
    n = len(ys)

    def u_of(xn):  # landmark x / R -> image u
        return (X * xn + cu) / (Y * xn + 1.0)

    u_l, u_r = u_of(-1.0), u_of(1.0)
    x_l, x_r = cu - u_l, u_r - cu
    col_l, col_r = u_of(-STRIPE_COL), u_of(STRIPE_COL)
    v_a, v_b = int(ys[0]), int(ys[-1])
    v_mid = float(np.median(ys))
    wcol = (INV_SQRT2 + 0.5) / 2.0  # middle of the white stripe inside the outermost black one
    max_len = 4 * (v_b - v_a) + 4 * (x_l + x_r)
    edges = []
    for sgn, colu in ((-1.0, col_l), (1.0, col_r)):
        dark = _box_mean(imgf, colu, v_mid, 0.3, 1.0)
        light = _box_mean(imgf, u_of(sgn * wcol), v_mid, 0.3, 1.0)
        if light - dark < c.min_contrast:
            return "column contrast"
        edges.extend(_column_edges(imgf, colu, v_mid, 0.5 * (light + dark), max_len))
    tl, bl, tr, br = edges
    if not np.all(np.isfinite(edges)):
        return "column edges"
    len_l, len_r = bl - tl, br - tr
    if min(len_l, len_r) < 0.5 * (v_b - v_a):
        return "stripe too short"
    # expected aspect: stripe length / half width = H / R (within the foreshortening of the view)
    ratio = 0.5 * (len_l + len_r) / (0.5 * (x_l + x_r)) * spec.half_width / spec.pattern_height
    if not 0.7 <= ratio <= 2.2:
        return "aspect ratio"

    def top_at(u):
        return tl + (tr - tl) * (u - col_l) / (col_r - col_l)

    def bot_at(u):
        return bl + (br - bl) * (u - col_l) / (col_r - col_l)

    H = spec.pattern_height
    yb = (spec.bar_centre_y + H / 2) / H  # fraction of the stripe length below the top edge
    n_cells = spec.n_cells
    vals = []
    for i in range(n_cells):
        xn = -1.0 + (i + 0.5) * 2.0 / n_cells
        u = u_of(xn)
        v = top_at(u) + yb * (bot_at(u) - top_at(u))
        du = 0.22 * abs(u_of(xn + 1.0 / n_cells) - u_of(xn - 1.0 / n_cells)) / 2.0
        dv = 0.22 * (bot_at(u) - top_at(u)) * spec.bar_height / H
        if not (1 <= u < w - 2 and 1 <= v < h - 2):
            return "bar code outside image"
        vals.append(_box_mean(imgf, u, v, du, dv))
    # references: outermost black stripe and the white stripe inside it, on the middle rows
    vm = 0.5 * (top_at(cu) + bot_at(cu))
    dvm = 0.2 * (bot_at(cu) - top_at(cu))
    black = 0.5 * (_box_mean(imgf, u_of(-STRIPE_COL), vm, 0.3, dvm) + _box_mean(imgf, u_of(STRIPE_COL), vm, 0.3, dvm))
    white = 0.5 * (_box_mean(imgf, u_of(-wcol), vm, 0.3, dvm) + _box_mean(imgf, u_of(wcol), vm, 0.3, dvm))
    contrast = white - black
    if contrast < c.min_contrast:
        return "low contrast"
    mid = 0.5 * (white + black)
    vals = np.asarray(vals)
    if np.any(np.abs(vals - mid) < c.bit_margin * contrast):
        return "ambiguous cell"
    # verification of the geometry: the stripes predicted by the map have the right colours on the
    # middle row, and the white gap above and the white margin below the bar code are light
    hi = mid + c.bit_margin * contrast
    j = 0
    while j < 2 * spec.octaves:
        xa, xb = 2.0 ** (-j / 2.0), 2.0 ** (-(j + 1) / 2.0)
        if abs(u_of(xa) - u_of(xb)) < 3.0 or abs(u_of(-xa) - u_of(-xb)) < 3.0:
            break
        for sgn in (-1.0, 1.0):
            val = _box_mean(imgf, u_of(sgn * 0.5 * (xa + xb)), vm, 0.3, dvm)
            if (j % 2 == 0 and val >= mid) or (j % 2 == 1 and val <= mid):
                return "stripe verification"
        j += 1
    if j < 2:
        return "stripe verification"
    y_gap = (H / 2 + spec.gap / 2 + H / 2) / H
    y_margin = (spec.bar_centre_y + spec.bar_height / 2 + spec.margin / 2 + H / 2) / H
    for i in range(n_cells):
        u = u_of(-1.0 + (i + 0.5) * 2.0 / n_cells)
        for yf in (y_gap, y_margin):
            v = top_at(u) + yf * (bot_at(u) - top_at(u))
            if not (0 <= v < h - 1) or _bilinear(imgf, u, v) < hi:
                return "gap verification"
    ident = decode_bits((vals < mid).astype(int), spec)
    if ident is None:
        return "bar code check"
    centre = np.array([cu, 0.5 * (top_at(cu) + bot_at(cu))])
    return ident, centre, u_l, u_r, np.array([len_l, len_r]), np.array([col_l, col_r]), n


def _pyramid(img: np.ndarray, c: DetectorConfig):
    """(scale, image) levels of step 6: the image, then halvings while a pattern too wide for the
    previous level could still fit in it."""
    import cv2

    max_half_width = 2.5 * (2 * c.w + 1)
    scale, level = 1, img
    yield scale, level
    while level.shape[1] > 2 * max_half_width and min(level.shape) >= 64:
        level = cv2.resize(level, (level.shape[1] // 2, level.shape[0] // 2), interpolation=cv2.INTER_AREA)
        scale *= 2
        yield scale, level


def detect_landmarks(image, spec: LandmarkSpec | None = None, config: DetectorConfig | None = None, *,
                     focal_px: float | None = None, principal_point: tuple[float, float] | None = None
                     ) -> list[LandmarkDetection]:
    """Detect and decode self-similar landmarks in an image.

    Parameters
    ----------
    image : (H, W) uint8 or (H, W, 3) uint8
        Grey, or RGB as scikit-image (converted to grey with the ITU-R 601 weights of every image
        door of the package); convert OpenCV's BGR with ``cv2.cvtColor(img, cv2.COLOR_BGR2RGB)``.
    spec : LandmarkSpec
        Physical layout of the landmarks searched for.
    config : DetectorConfig
    focal_px : float, optional
        Focal length (px) of a rectified/undistorted camera; enables ``depth_m`` and ``centre_cam``.
    principal_point : (cx, cy), optional
        Defaults to the image centre ((W-1)/2, (H-1)/2).

    Returns
    -------
    list of LandmarkDetection
        Sorted by u. Of hypotheses that overlap in the image or share an ID, the one with most
        scanlines is kept.
    """
    spec = spec or LandmarkSpec()
    c = config or DetectorConfig()
    img = _as_grey(image)
    if focal_px is not None and not (np.isfinite(focal_px) and focal_px > 0):
        raise InputError(f"focal_px must be a positive number; got {focal_px}")
    h, w = img.shape
    cx, cy = principal_point if principal_point is not None else ((w - 1) / 2.0, (h - 1) / 2.0)
    dets: list[LandmarkDetection] = []
    for scale, level in _pyramid(img, c):
        cands = K.scan_image(level, c.row_step, c.t_min, c.w, c.k, c.min_contrast, c.max_gap, c.min_tests,
                             c.max_per_row)
        for g in group_candidates(cands, c):
            m = _measure(level, g, spec, c)
            if isinstance(m, str):  # rejected hypothesis (the string names the failed check)
                continue
            ident, centre, u_l, u_r, lengths, cols, rows = m
            # level pixel -> full-resolution pixel (a level pixel averages scale x scale of them)
            centre, u_l, u_r, cols = (scale * np.asarray(u, np.float64) + (scale - 1) / 2.0
                                      for u in (centre, u_l, u_r, cols))
            u_l, u_r, lengths = float(u_l), float(u_r), scale * np.asarray(lengths, np.float64)
            if focal_px is not None:
                z = float(np.mean(focal_px * spec.pattern_height / lengths))
                cam = np.array([(centre[0] - cx) * z / focal_px, (centre[1] - cy) * z / focal_px, z])
            else:
                z, cam = float("nan"), np.full(3, np.nan)
            dets.append(LandmarkDetection(ident, centre, u_l, u_r, lengths, cols, rows * scale, z, cam))
    # one landmark per image region and per ID: the hypothesis with most scanlines wins
    kept: list[LandmarkDetection] = []
    for det in sorted(dets, key=lambda d: -d.rows):
        clash = any(k.landmark_id == det.landmark_id or (
            k.left_u <= det.centre_uv[0] <= k.right_u and abs(k.centre_uv[1] - det.centre_uv[1])
            <= 0.5 * (k.stripe_length_px.mean() + det.stripe_length_px.mean())) for k in kept)
        if not clash:
            kept.append(det)
    return sorted(kept, key=lambda d: d.centre_uv[0])
