"""The gtsam keyframe pose graph, SE(3) and Sim(3)."""

from __future__ import annotations

import numpy as np
import pytest

from stereoslam.errors import InputError
from stereoslam.geometry.lie import se3_exp, se3_inverse, sim3_exp, sim3_inverse


def _loop(n=12):
    poses = []
    for i in range(n):
        a = 2 * np.pi * i / n
        poses.append(se3_exp(np.array([np.sin(a), 0, np.cos(a) - 1, 0, a, 0]) * 1.0))
    return poses


@pytest.mark.parametrize("sim3", [False, True])
def test_loop_closure_removes_drift(sim3):
    from stereoslam.slam.direct.pose_graph import PoseGraph

    rng = np.random.default_rng(0)
    gt = _loop()
    n = len(gt)
    g = PoseGraph(sim3=sim3)
    est = [gt[0]]
    for i in range(1, n):
        rel = se3_inverse(gt[i - 1]) @ gt[i]
        noisy = rel @ se3_exp(np.concatenate([rng.normal(0, 0.01, 3), rng.normal(0, 0.005, 3)]))
        if sim3:
            noisy = noisy @ sim3_exp(np.array([0, 0, 0, 0, 0, 0, 0.01]))  # scale drift
        est.append(est[-1] @ noisy)
    for i, T in enumerate(est):
        g.add_vertex(i, T)
    for i in range(1, n):
        g.add_edge(i - 1, i, (sim3_inverse if sim3 else se3_inverse)(est[i - 1]) @ est[i],
                   (0.01, 0.005))
    # exact loop closure between the last and the first keyframe
    g.add_edge(0, n - 1, se3_inverse(gt[0]) @ gt[n - 1], (0.001, 0.0005), loop=True)
    assert g.n_loops == 1

    def err(poses):
        return np.sqrt(np.mean([np.sum((poses[i][:3, 3] - gt[i][:3, 3]) ** 2) for i in range(n)]))

    before = err(est)
    info = g.optimize()
    after = err([g.poses[i] for i in range(n)])
    assert info["final_error"] < info["initial_error"]
    assert after < 0.5 * before
    np.testing.assert_allclose(g.poses[0], est[0], atol=1e-5)  # the prior holds the first vertex


def test_bad_edges():
    from stereoslam.slam.direct.pose_graph import PoseGraph

    g = PoseGraph()
    g.add_vertex(0, np.eye(4))
    with pytest.raises(InputError):
        g.add_edge(0, 1, np.eye(4))
    g.add_vertex(1, np.eye(4))
    with pytest.raises(InputError):
        g.add_edge(0, 0, np.eye(4))
    with pytest.raises(InputError):
        g.add_edge(0, 1, np.eye(3))
    with pytest.raises(InputError):
        g.add_edge(0, 1, np.eye(4), sigmas=(0.0, 1.0))
    with pytest.raises(InputError):
        g.add_vertex(2, np.full((4, 4), np.nan))
    with pytest.raises(InputError, match="positive definite"):
        g.add_edge(0, 1, np.eye(4), information=-np.eye(6))
    with pytest.raises(InputError):
        g.add_edge(0, 1, np.eye(4), information=np.eye(5))


def test_information_weights_the_edges():
    # two contradicting measurements of one edge: the optimum follows the better-informed one
    from stereoslam.slam.direct.pose_graph import PoseGraph

    a, b = np.eye(4), np.eye(4)
    a[0, 3], b[0, 3] = 1.0, 1.2
    g = PoseGraph()
    g.add_vertex(0, np.eye(4))
    g.add_vertex(1, a)
    g.add_edge(0, 1, a, information=np.diag([1e4] * 3 + [1e4] * 3))
    g.add_edge(0, 1, b, information=np.diag([1e2] * 3 + [1e4] * 3))
    g.optimize()
    assert g.poses[1][0, 3] == pytest.approx((1e4 * 1.0 + 1e2 * 1.2) / (1e4 + 1e2), abs=1e-6)
