"""Keyframe pose graph optimised with gtsam: SE(3) for stereo, Sim(3) for a monocular mode.

Vertices are keyframe poses ``T_world_kf``; edges are relative measurements ``T_i_j``
(takes points of keyframe j into keyframe i) from direct alignment: consecutive keyframes
(odometry) and loop closures (with a Huber kernel). The first vertex is held by a tight prior.
Optimisation is gtsam's Levenberg-Marquardt. In Sim(3) mode each pose is a similarity
``[[s R, t], [0, 1]]`` (gtsam's ``Similarity3``) and edges constrain scale too, as LSD-SLAM's
g2o graph does.

References
----------
.. [1] J. Engel, T. Schoeps and D. Cremers, "LSD-SLAM: Large-Scale Direct Monocular SLAM", ECCV
   2014.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stereoslam.errors import InputError, require_extra

__all__ = ["PoseGraph", "Edge"]


@dataclass(frozen=True)
class Edge:
    """A relative-pose constraint ``T_i_j`` between keyframes ``i`` and ``j``."""

    i: int
    j: int
    T_i_j: np.ndarray
    sigmas: tuple
    loop: bool = False
    information: np.ndarray | None = None


def _check_T(T, name) -> np.ndarray:
    T = np.asarray(T, dtype=np.float64)
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise InputError(f"{name} must be a finite 4x4 matrix; got shape {T.shape}")
    return T


class PoseGraph:
    """Keyframe pose graph.

    Parameters
    ----------
    sim3 : bool
        Optimise on Sim(3) (7 DoF per vertex) instead of SE(3).
    huber_k : float
        Huber threshold (in sigmas) of loop-closure edges.
    """

    def __init__(self, sim3: bool = False, huber_k: float = 1.345):
        self.sim3 = bool(sim3)
        self.huber_k = float(huber_k)
        self.poses: dict[int, np.ndarray] = {}
        self.edges: list[Edge] = []

    def add_vertex(self, i: int, T_world_kf) -> None:
        """Add (or reset) vertex ``i`` with its current estimate."""
        self.poses[int(i)] = _check_T(T_world_kf, "T_world_kf").copy()

    def add_edge(self, i: int, j: int, T_i_j, sigmas=(0.005, 0.002), loop: bool = False,
                 information=None) -> None:
        """Add the constraint ``T_i_j`` with ``sigmas = (translation m, rotation rad[, log-scale])``.

        ``information`` (6x6, twist order ``(v, w)``, e.g. a tracking Hessian), when given,
        replaces the diagonal noise of ``sigmas`` for the SE(3) part (the log-scale keeps its sigma).
        """
        if i not in self.poses or j not in self.poses:
            raise InputError(f"edge ({i}, {j}) names a vertex that is not in the graph")
        if i == j:
            raise InputError(f"an edge needs two different vertices; got ({i}, {j})")
        s = tuple(float(x) for x in sigmas)
        if len(s) not in (2, 3) or min(s) <= 0:
            raise InputError(f"sigmas must be 2 or 3 positive numbers; got {sigmas}")
        info = None
        if information is not None:
            info = np.asarray(information, dtype=np.float64)
            if info.shape != (6, 6) or not np.all(np.isfinite(info)):
                raise InputError(f"information must be a finite 6x6 matrix; got shape {info.shape}")
            info = 0.5 * (info + info.T)
            if np.linalg.eigvalsh(info).min() <= 0:
                raise InputError("information must be positive definite")
        self.edges.append(Edge(int(i), int(j), _check_T(T_i_j, "T_i_j").copy(), s, bool(loop), info))

    @property
    def n_loops(self) -> int:
        return sum(e.loop for e in self.edges)

    # ------------------------------------------------------------------ gtsam glue
    def _to_gtsam(self, gtsam, T):
        if self.sim3:
            s = float(np.cbrt(np.linalg.det(T[:3, :3])))
            return gtsam.Similarity3(gtsam.Rot3(T[:3, :3] / s), T[:3, 3] / s, s)
        R = T[:3, :3]
        u, _, vt = np.linalg.svd(R)
        return gtsam.Pose3(gtsam.Rot3(u @ vt), T[:3, 3])

    def _from_gtsam(self, obj) -> np.ndarray:
        if self.sim3:
            s = float(obj.scale())
            T = np.eye(4)
            T[:3, :3] = s * obj.rotation().matrix()
            T[:3, 3] = s * np.asarray(obj.translation())
            return T
        return np.asarray(obj.matrix(), dtype=np.float64)

    def _noise(self, gtsam, sigmas, robust: bool, information=None):
        st, sr = sigmas[0], sigmas[1]
        if information is not None:
            perm = [3, 4, 5, 0, 1, 2]  # (v, w) -> gtsam's (w, v)
            I6 = information[np.ix_(perm, perm)]
            if self.sim3:
                ss = sigmas[2] if len(sigmas) > 2 else sr
                I7 = np.zeros((7, 7))
                I7[:6, :6] = I6
                I7[6, 6] = 1.0 / ss**2
                I6 = I7
            model = gtsam.noiseModel.Gaussian.Information(I6)
            if robust:
                model = gtsam.noiseModel.Robust.Create(gtsam.noiseModel.mEstimator.Huber.Create(self.huber_k), model)
            return model
        if self.sim3:
            ss = sigmas[2] if len(sigmas) > 2 else sr
            # gtsam Similarity3 tangent order: (rotation, translation, log-scale)
            sig = np.array([sr, sr, sr, st, st, st, ss])
        else:
            # gtsam Pose3 tangent order: (rotation, translation)
            sig = np.array([sr, sr, sr, st, st, st])
        model = gtsam.noiseModel.Diagonal.Sigmas(sig)
        if robust:
            model = gtsam.noiseModel.Robust.Create(gtsam.noiseModel.mEstimator.Huber.Create(self.huber_k), model)
        return model

    def optimize(self, max_iterations: int = 50) -> dict:
        """Optimise all vertices; updates :attr:`poses` in place.

        Returns
        -------
        dict
            ``{"initial_error", "final_error", "iterations"}``.
        """
        if not self.poses:
            return {"initial_error": 0.0, "final_error": 0.0, "iterations": 0}
        gtsam = require_extra("gtsam", "slam")
        graph = gtsam.NonlinearFactorGraph()
        values = gtsam.Values()
        first = min(self.poses)
        for i, T in self.poses.items():
            values.insert(i, self._to_gtsam(gtsam, T))
        prior_sig = (1e-6, 1e-6, 1e-6)
        if self.sim3:
            graph.add(gtsam.PriorFactorSimilarity3(first, self._to_gtsam(gtsam, self.poses[first]),
                                                   self._noise(gtsam, prior_sig, False)))
        else:
            graph.add(gtsam.PriorFactorPose3(first, self._to_gtsam(gtsam, self.poses[first]),
                                             self._noise(gtsam, prior_sig, False)))
        for e in self.edges:
            meas = self._to_gtsam(gtsam, e.T_i_j)
            noise = self._noise(gtsam, e.sigmas, e.loop, e.information)
            if self.sim3:
                graph.add(gtsam.BetweenFactorSimilarity3(e.i, e.j, meas, noise))
            else:
                graph.add(gtsam.BetweenFactorPose3(e.i, e.j, meas, noise))
        params = gtsam.LevenbergMarquardtParams()
        params.setMaxIterations(int(max_iterations))
        opt = gtsam.LevenbergMarquardtOptimizer(graph, values, params)
        e0 = graph.error(values)
        result = opt.optimize()
        e1 = graph.error(result)
        for i in self.poses:
            obj = result.atSimilarity3(i) if self.sim3 else result.atPose3(i)
            self.poses[i] = self._from_gtsam(obj)
        return {"initial_error": float(e0), "final_error": float(e1), "iterations": int(opt.iterations())}
