"""One matcher over every scene of a dataset tree: the loop of ``stereoslam eval-stereo``,
``bench stereo`` and ``stereoslam batch``.

Scenes are found by walking ``ROOT`` (``ROOT`` itself may be one):

- a Middlebury scene is a folder with ``im0.png``, ``im1.png`` and ``disp0GT.pfm`` (or
  ``disp0.pfm``), optionally ``mask0nocc.png`` (MiddEval3: 255 = non-occluded) and ``calib.txt``
  (its ``ndisp`` bounds the search);
- a KITTI stereo 2012/2015 ``training`` folder holds ``image_2/``, ``image_3/`` and
  ``disp_occ_0/`` and/or ``disp_noc_0/``: each ``*_10.png`` with ground truth is a scene.

Each scene is evaluated over two regions: ``all`` (every pixel with ground truth; KITTI
``disp_occ_0``) and, where the dataset gives it, ``nonocc`` (Middlebury ``mask0nocc == 255``;
KITTI ``disp_noc_0``). Figures are :func:`stereoslam.stereo.metrics.evaluate_disparity`'s over
all GT pixels: *raw* counts an invalid estimate as bad; *filled* is after
:func:`stereoslam.stereo.postprocess.fill_holes_background`. ``bench stereo`` runs the same loop
(:func:`find_scenes`, :func:`evaluate_scenes`) on ``../shared/data/real``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from stereoslam._validate import check_int
from stereoslam.errors import DatasetError

#: How the searched range is chosen when --max-disparity is not given (help text and output).
MAX_DISPARITY_RULE = ("max disparity per scene: --max-disparity, else calib.txt's ndisp, else the smallest "
                      "multiple of 16 above the ground truth's maximum")

#: The figures of a row, from evaluate_disparity's "all" view (key in a row <- key there).
_RAW = {"raw_bad1.0": "bad1.0", "raw_bad2.0": "bad2.0", "raw_bad4.0": "bad4.0", "avgerr": "avgerr",
        "raw_d1": "d1", "density": "density"}
_FILLED = {"filled_bad1.0": "bad1.0", "filled_bad2.0": "bad2.0", "filled_bad4.0": "bad4.0",
           "filled_avgerr": "avgerr", "filled_d1": "d1"}
FIGURES = (*_RAW, *_FILLED, "ms")


@dataclass
class StereoScene:
    """One evaluated pair.

    Attributes
    ----------
    name : str
        Path of the scene relative to the root (KITTI: ``training/000046_10``).
    left, right : (H, W) or (H, W, 3) uint8
    regions : dict
        Region name (``"all"``, ``"nonocc"``) -> ``(gt, mask)``: ``(H, W)`` float32 disparity,
        NaN where unknown, and a bool mask or None.
    ndisp : int or None
        The dataset's bound on the disparity (Middlebury ``calib.txt`` ``ndisp``).
    """

    name: str
    left: np.ndarray
    right: np.ndarray
    regions: dict = field(default_factory=dict)
    ndisp: int | None = None


@dataclass(frozen=True)
class SceneRef:
    """A scene found by :func:`find_scenes`, read by :meth:`load` (images are read lazily)."""

    name: str
    opener: Callable[[], StereoScene]

    def load(self) -> StereoScene:
        """Read the scene's images and ground truth.

        Returns
        -------
        StereoScene
        """
        return self.opener()


def _is_scene_folder(d: Path) -> bool:
    """A Middlebury scene with ground truth, or a KITTI stereo folder with a ground-truth folder."""
    from stereoslam.io.kitti import STEREO_GT_FOLDERS
    from stereoslam.io.middlebury import ground_truth_file

    if (d / "im0.png").is_file() and (d / "im1.png").is_file():
        return ground_truth_file(d) is not None

    return any((d / g).is_dir() for pair in STEREO_GT_FOLDERS for g in pair)


def _scene(src, i: int, name: str) -> StereoScene:
    pair = src[i]
    if pair.gt is None or pair.gt.disparity is None:
        raise DatasetError(f"{name}: the scene has no ground-truth disparity")
    gt = pair.gt.disparity
    regions = {"all": (gt, None)}
    nonocc = pair.gt.extra.get("mask_nonocc")
    if nonocc is not None:  # MiddEval3 convention: 255 = non-occluded (128 occluded, 0 not evaluated)
        nonocc = np.asarray(nonocc)
        regions["nonocc"] = (gt, nonocc if nonocc.dtype == bool else nonocc == 255)
    return StereoScene(name, pair.left, pair.right, regions, getattr(src, "ndisp", None))


def find_scenes(root) -> list[SceneRef]:
    """Every Middlebury scene and KITTI stereo pair with ground truth under ``root``, in path order.

    Each scene folder is opened with :func:`stereoslam.io.sources.open_source` (the one reader of
    the layouts); its pairs are read when a scene is loaded.

    Parameters
    ----------
    root : str or Path
        A dataset tree, or one scene folder.

    Returns
    -------
    list of SceneRef
        Named by their path relative to ``root`` (``"middlebury2001/tsukuba"``,
        ``"kitti2015/training/000046_10"``; a Middlebury ``root`` that is itself the scene is
        named after its folder).

    Raises
    ------
    DatasetError
        ``root`` is not a folder, holds no scene (the message names the layouts looked for), or a
        scene folder cannot be read.
    """
    from stereoslam.io.sources import open_source

    root = Path(root)
    if not root.is_dir():
        raise DatasetError(f"dataset root not found or not a folder: {root}")
    refs = []
    todo = [root]
    while todo:
        d = todo.pop(0)
        if not _is_scene_folder(d):
            todo[:0] = sorted(p for p in d.iterdir() if p.is_dir() and not p.name.startswith("."))
            continue
        src = open_source(d)
        rel = d.relative_to(root).as_posix() if d != root else d.name
        files = getattr(src, "left_files", None)
        for i in range(len(src)):
            name = rel if len(src) == 1 and (d / "im0.png").is_file() else f"{rel}/{Path(files[i]).stem}"
            refs.append(SceneRef(name, lambda src=src, i=i, name=name: _scene(src, i, name)))
    if not refs:
        raise DatasetError(f"{root}: no stereo scene found (expected Middlebury folders with im0.png, im1.png and "
                           "disp0GT.pfm, or a KITTI training folder with image_2/, image_3/ and disp_occ_0/)")
    return refs


def scene_max_disparity(scene: StereoScene, max_disparity: int | None = None) -> tuple[int, str]:
    """The exclusive disparity bound searched on a scene, and where it came from.

    Parameters
    ----------
    scene : StereoScene
    max_disparity : int, optional
        The user's bound; wins when given.

    Returns
    -------
    (int, str)
        The bound and ``"user"``, ``"ndisp"`` (the dataset's) or ``"gt"``: the smallest multiple
        of 16 above the ground truth's maximum (so that it lies inside ``[0, max)``).
    """
    if max_disparity is not None:
        return int(max_disparity), "user"
    if scene.ndisp:
        return int(scene.ndisp), "ndisp"
    top = max(float(np.nanmax(gt)) for gt, _ in scene.regions.values())
    return 16 * (int(np.floor(top)) // 16 + 1), "gt"


def evaluate_scenes(scenes: Iterable, method: str, config=None, max_disparity: int | None = None,
                    progress=None, match=None, warmup: bool = True, repeats: int = 1) -> list[dict]:
    """Run one matcher on every scene and evaluate it: the loop of ``eval-stereo`` and ``bench stereo``.

    Parameters
    ----------
    scenes : iterable of SceneRef or StereoScene
        From :func:`find_scenes` (read one at a time) or already loaded.
    method : str
        A row of :data:`stereoslam.stereo.methods.MATCHERS`.
    config : dataclass, optional
        The method's config (``make_config``); its defaults otherwise.
    max_disparity : int, optional
        Exclusive bound for every scene; else per scene (:func:`scene_max_disparity`).
    progress : callable, optional
        ``progress(done)`` after each scene.
    match : callable, optional
        ``match(left, right, max_disparity) -> (H, W) float32`` in place of ``method`` and
        ``config``: a peer outside the package's matchers (``bench stereo`` runs Pandora so).
    warmup : bool
        Make one untimed call on the first 64 rows of the first scene before timing (compiles
        the kernels); ``bench stereo``, which calls this once per scene, warms up only once.
    repeats : int
        Timed calls per scene; ``ms`` and ``cpu_ms`` are their medians (the matchers are
        deterministic: every call gives the same disparity, the last one is evaluated).

    Returns
    -------
    list of dict
        One row per scene and region: ``scene``, ``region``, ``width``, ``height``,
        ``max_disparity``, ``max_disparity_from``, ``n_gt`` and :data:`FIGURES`: raw bad-1/2/4 and
        D1 (percent, invalid = bad), ``avgerr`` (px, over pixels with an estimate), ``density``
        (percent of GT pixels with an estimate), the same after the background fill
        (``filled_*``) and ``ms``, the matcher's wall time (after one untimed warm-up call), and
        ``cpu_ms``, its process CPU time over all threads (``time.process_time``; not one of
        :data:`FIGURES`), each the median over ``repeats`` calls.
    """
    import time

    from stereoslam.stereo import compute_disparity, make_config
    from stereoslam.stereo.metrics import evaluate_disparity
    from stereoslam.stereo.postprocess import fill_holes_background

    repeats = check_int("repeats", repeats, lo=1)
    if match is None:
        cfg = make_config(method, config)

        def match(left, right, dmax):
            return compute_disparity(left, right, method, 0, dmax, config=cfg)
    rows = []
    for i, item in enumerate(scenes):
        scene = item.load() if isinstance(item, SceneRef) else item
        dmax, source = scene_max_disparity(scene, max_disparity)
        if i == 0 and warmup:  # compile the kernels outside the timed call
            match(scene.left[:64], scene.right[:64], dmax)
        wall, cpu = [], []
        for _ in range(repeats):
            c0, t0 = time.process_time(), time.perf_counter()
            disp = match(scene.left, scene.right, dmax)
            wall.append((time.perf_counter() - t0) * 1e3)
            cpu.append((time.process_time() - c0) * 1e3)
        ms, cpu_ms = float(np.median(wall)), float(np.median(cpu))
        filled = fill_holes_background(disp)
        for region, (gt, mask) in scene.regions.items():
            raw = evaluate_disparity(disp, gt, mask=mask)
            fil = evaluate_disparity(filled, gt, mask=mask).all
            rows.append({"scene": scene.name, "region": region, "width": disp.shape[1], "height": disp.shape[0],
                         "max_disparity": dmax, "max_disparity_from": source, "n_gt": raw.n_gt,
                         **{k: raw.all[v] for k, v in _RAW.items()}, **{k: fil[v] for k, v in _FILLED.items()},
                         "ms": ms, "cpu_ms": cpu_ms})
        if progress is not None:
            progress(i + 1)
    return rows


def mean_rows(rows: list[dict]) -> list[dict]:
    """The mean of every figure over the scenes, per region.

    Parameters
    ----------
    rows : list of dict
        From :func:`evaluate_scenes`.

    Returns
    -------
    list of dict
        One row per region (``all`` first): ``region``, ``n_scenes`` and the unweighted mean of
        each of :data:`FIGURES` over the scenes that have the region.
    """
    out = []
    for region in dict.fromkeys(r["region"] for r in sorted(rows, key=lambda r: r["region"] != "all")):
        sel = [r for r in rows if r["region"] == region]
        out.append({"region": region, "n_scenes": len(sel),
                    **{k: float(np.mean([r[k] for r in sel])) for k in FIGURES}})
    return out
