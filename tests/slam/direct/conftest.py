"""A ray-cast textured box room with exact depth, for the direct VO/SLAM tests.

The room is the box [-2, 2] x [-1.2, 1.2] x [-2.5, 2.5] m (world y down) with smooth
multi-octave value-noise texture on every wall; images are rendered with 2x2 supersampling.
"""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.camera.model import StereoRig
from stereoslam.types import GroundTruth, StereoPair

BOX = np.array([[-2.0, 2.0], [-1.2, 1.2], [-2.5, 2.5]])


class Room:
    def __init__(self, seed: int = 7, cell: float = 0.12):
        rng = np.random.default_rng(seed)
        self.cell = cell
        self.grids = [[rng.uniform(0, 1, (80, 80)) for _ in range(3)] for _ in range(6)]

    def _noise(self, face, a, b):
        val = np.zeros_like(a)
        amp = 1.0
        tot = 0.0
        for octave, grid in enumerate(self.grids[face]):
            s = self.cell / (2.0**octave)
            x = (a + 10.0) / s
            y = (b + 10.0) / s
            x0 = np.floor(x).astype(int)
            y0 = np.floor(y).astype(int)
            fx = x - x0
            fy = y - y0
            fx = fx * fx * (3 - 2 * fx)
            fy = fy * fy * (3 - 2 * fy)
            n = grid.shape[0]
            x0 %= n
            y0 %= n
            x1 = (x0 + 1) % n
            y1 = (y0 + 1) % n
            v = ((1 - fx) * (1 - fy) * grid[y0, x0] + fx * (1 - fy) * grid[y0, x1]
                 + (1 - fx) * fy * grid[y1, x0] + fx * fy * grid[y1, x1])
            val += amp * v
            tot += amp
            amp *= 0.5
        return val / tot

    def cast(self, origin, dirs):
        """Distance along ``dirs`` (N, 3) (not normalised) and intensity 0..255."""
        tbest = np.full(dirs.shape[0], np.inf)
        face = np.zeros(dirs.shape[0], int)
        with np.errstate(divide="ignore", invalid="ignore"):
            for ax in range(3):
                for side in range(2):
                    t = (BOX[ax, side] - origin[ax]) / dirs[:, ax]
                    m = (t > 0) & (t < tbest)
                    tbest[m] = t[m]
                    face[m] = 2 * ax + side
        p = origin[None, :] + tbest[:, None] * dirs
        inten = np.zeros(dirs.shape[0])
        for f in range(6):
            m = face == f
            ax = f // 2
            o = [i for i in range(3) if i != ax]
            inten[m] = self._noise(f, p[m, o[0]], p[m, o[1]])
        inten = 30.0 + 200.0 * (inten - 0.2) / 0.6
        return tbest, np.clip(inten, 0, 255)

    def render(self, T_world_cam, f, cx, cy, w, h, ss: int = 2):
        """Grey float64 image and z-depth of a pinhole camera ``T_world_cam``."""
        us = (np.arange(w * ss) + 0.5) / ss - 0.5
        vs = (np.arange(h * ss) + 0.5) / ss - 0.5
        U, V = np.meshgrid(us, vs)
        d = np.stack([(U - cx) / f, (V - cy) / f, np.ones_like(U)], -1).reshape(-1, 3)
        dw = d @ T_world_cam[:3, :3].T
        t, inten = self.cast(T_world_cam[:3, 3].astype(float), dw)
        img = inten.reshape(h * ss, w * ss).reshape(h, ss, w, ss).mean(axis=(1, 3))
        if ss == 1:
            return img, t.reshape(h, w)
        # exact z-depth at pixel centres
        U0, V0 = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
        d0 = np.stack([(U0 - cx) / f, (V0 - cy) / f, np.ones_like(U0)], -1).reshape(-1, 3)
        t0, _ = self.cast(T_world_cam[:3, 3].astype(float), d0 @ T_world_cam[:3, :3].T)
        return img, t0.reshape(h, w)


def look_at(position, yaw):
    """Camera at ``position`` looking horizontally along yaw (rad) about the world y (down) axis."""
    T = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    T[:3, :3] = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    T[:3, 3] = position
    return T


def circle_poses(n, radius=0.5, rounds=1.0, yaw0=0.8, yaw_rate=0.5):
    """``n`` poses on ``rounds`` turns of a horizontal circle (with a small vertical wave);
    the camera yaws by ``yaw_rate`` times the circle angle, starting at ``yaw0``."""
    poses = []
    for i in range(n):
        a = 2 * np.pi * rounds * i / n
        p = np.array([radius * np.sin(a), 0.1 * np.sin(2 * a), radius * np.cos(a) - radius])
        poses.append(look_at(p, yaw0 + a * yaw_rate))
    return np.array(poses)


class RoomSequence:
    """List-like stereo sequence with exact ground truth."""

    def __init__(self, poses, size=(160, 120), f=None, baseline=0.1, seed=7, blackout=(), ss=1):
        self.room = Room(seed)
        self.w, self.h = size
        self.f = f if f is not None else 0.8 * self.w
        self.cx = (self.w - 1) / 2
        self.cy = (self.h - 1) / 2
        self.rig = StereoRig.from_rectified(self.f, self.cx, self.cy, baseline, size)
        self.poses = np.asarray(poses)
        self.blackout = set(blackout)
        self.ss = ss
        self._cache = {}

    def __len__(self):
        return len(self.poses)

    def pair(self, i) -> StereoPair:
        if i in self._cache:
            return self._cache[i]
        T = self.poses[i]
        left, depth = self.room.render(T, self.f, self.cx, self.cy, self.w, self.h, self.ss)
        T_r = T @ np.linalg.inv(self.rig.T_right_left)
        right, _ = self.room.render(T_r, self.f, self.cx, self.cy, self.w, self.h, self.ss)
        L = np.clip(np.round(left), 0, 255).astype(np.uint8)
        R = np.clip(np.round(right), 0, 255).astype(np.uint8)
        if i in self.blackout:
            L = np.zeros_like(L)
            R = np.zeros_like(R)
        gt = GroundTruth(depth=depth.astype(np.float32),
                         disparity=(self.f * self.rig.baseline / depth).astype(np.float32),
                         T_world_cam=T.copy())
        p = StereoPair(L, R, timestamp=0.1 * i, rig=self.rig, gt=gt, index=i)
        self._cache[i] = p
        return p

    def __iter__(self):
        for i in range(len(self)):
            yield self.pair(i)


@pytest.fixture(scope="session")
def room_sequence():
    return RoomSequence


@pytest.fixture(scope="session")
def circle():
    return circle_poses


@pytest.fixture(scope="session")
def look():
    return look_at
