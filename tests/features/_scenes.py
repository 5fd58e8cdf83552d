"""Synthetic images with exactly known corners for the detector tests."""

from __future__ import annotations

import numpy as np


def rectilinear_scene(seed: int = 0, size=(160, 240)):
    """Rectangles and L / T / U shaped rectilinear polygons, axis-aligned, on a flat background.

    Returns ``(image uint8 (H, W), corners (K, 2) float64)``. Shapes are unions of pixel blocks;
    a geometric corner lies on the pixel grid *between* pixels, i.e. at half-integer ``(u, v)``.
    Every shape has arms at least 8 px wide, is at least 6 px from any other shape and from the
    image border, and contrasts by >= 80 grey levels with the background.
    """
    rng = np.random.default_rng(seed)
    h, w = size
    img = np.full((h, w), 40, np.uint8)
    occupied = np.zeros((h, w), bool)
    corners: list[tuple[float, float]] = []
    templates = {
        "rect": [(0, 0, 3, 2)],
        "L": [(0, 0, 1, 3), (0, 2, 3, 3)],
        "T": [(0, 0, 3, 1), (1, 1, 2, 3)],
        "U": [(0, 0, 1, 3), (2, 0, 3, 3), (0, 2, 3, 3)],
    }
    for _ in range(60):
        name = list(templates)[rng.integers(len(templates))]
        cell = int(rng.integers(8, 13))
        ox = int(rng.integers(6, w - 3 * cell - 6))
        oy = int(rng.integers(6, h - 3 * cell - 6))
        mask = np.zeros((h, w), bool)
        for x0, y0, x1, y1 in templates[name]:
            mask[oy + y0 * cell : oy + y1 * cell, ox + x0 * cell : ox + x1 * cell] = True
        grown = np.zeros_like(mask)
        ys, xs = np.nonzero(mask)
        grown[max(ys.min() - 6, 0) : ys.max() + 7, max(xs.min() - 6, 0) : xs.max() + 7] = True
        if (grown & occupied).any():
            continue
        occupied |= mask
        img[mask] = int(rng.integers(120, 256))
        # geometric corners: grid points where the 2x2 pixel block around them is not uniform
        # and not a straight edge (exactly 1 or 3 inside pixels)
        pad = np.pad(mask, 1)
        blocks = pad[:-1, :-1].astype(int) + pad[:-1, 1:] + pad[1:, :-1] + pad[1:, 1:]
        gy, gx = np.nonzero((blocks == 1) | (blocks == 3))
        corners += [(x - 0.5, y - 0.5) for x, y in zip(gx, gy, strict=True)]
    return img, np.asarray(corners, dtype=np.float64)


def blobs_scene(seed: int = 0, size=(96, 128)):
    """"Dead leaves" texture: 150 random overlapping rectangles and discs, lightly blurred, plus
    noise; uint8. Rich in corners, T-junctions and curved edges, for map comparisons."""
    import cv2

    rng = np.random.default_rng(seed)
    h, w = size
    img = np.full((h, w), 128.0, np.float32)
    for _ in range(150):
        c = float(rng.integers(0, 256))
        if rng.random() < 0.5:
            x0, y0 = int(rng.integers(-10, w)), int(rng.integers(-10, h))
            cv2.rectangle(img, (x0, y0), (x0 + int(rng.integers(4, 30)), y0 + int(rng.integers(4, 30))), c, -1)
        else:
            cv2.circle(img, (int(rng.integers(0, w)), int(rng.integers(0, h))), int(rng.integers(3, 14)), c, -1)
    img = cv2.GaussianBlur(img, (0, 0), 0.7) + rng.normal(0, 3, size).astype(np.float32)
    return np.clip(img, 0, 255).astype(np.uint8)
