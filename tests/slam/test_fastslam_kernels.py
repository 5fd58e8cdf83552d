"""FastSLAM kernels against plain numpy references and closed forms."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import multivariate_normal

from stereoslam.camera.model import StereoRig
from stereoslam.geometry.lie import hat, se3_log
from stereoslam.geometry.lie import se3_exp as lie_se3_exp
from stereoslam.geometry.triangulation import triangulate_with_covariance
from stereoslam.sim.paths import T_base_cam
from stereoslam.slam.fastslam import _kernels as K
from stereoslam.slam.fastslam.filter import FastSLAM, FastSLAMConfig

RIG = StereoRig.from_rectified(250.0, 159.5, 119.5, 0.12, (320, 240))
CAM = K.KernelCamera(f=250.0, cx=159.5, cy=119.5, baseline=0.12, width=320.0, height=240.0,
                     min_valid_disparity=1.0, min_depth=0.1, max_depth=50.0, margin=4.0)
TBC = T_base_cam()


# ------------------------------------------------------------------ plain numpy references
def ref_h(T_wb, m):
    T_wc = T_wb @ TBC
    pc = T_wc[:3, :3].T @ (m - T_wc[:3, 3])
    f, cx, cy, B = CAM[:4]
    return np.array([f * pc[0] / pc[2] + cx, f * pc[1] / pc[2] + cy, f * B / pc[2]])


def ref_jacobians(T_wb, m, dof_idx):
    """Analytic Hm, Hx of the test's own derivation: z(pc), pc = R_bc^T (pb - t_bc),
    pb = R_wb^T (m - t_wb); right perturbation Exp(-eps) pb ~ pb - rho + [pb]x phi."""
    f, _, _, B = CAM[:4]
    pb = T_wb[:3, :3].T @ (m - T_wb[:3, 3])
    pc = TBC[:3, :3].T @ (pb - TBC[:3, 3])
    X, Y, Z = pc
    Jp = np.array([[f / Z, 0, -f * X / Z**2], [0, f / Z, -f * Y / Z**2], [0, 0, -f * B / Z**2]])
    A = Jp @ TBC[:3, :3].T
    Hm = A @ T_wb[:3, :3].T
    G = np.hstack([-np.eye(3), hat(pb)])
    return Hm, (A @ G)[:, dof_idx]


def numeric_jacobians(T_wb, m, dof_idx, eps=1e-6):
    Hm = np.empty((3, 3))
    for j in range(3):
        dm = np.zeros(3)
        dm[j] = eps
        Hm[:, j] = (ref_h(T_wb, m + dm) - ref_h(T_wb, m - dm)) / (2 * eps)
    Hx = np.empty((3, len(dof_idx)))
    for jj, j in enumerate(dof_idx):
        d = np.zeros(6)
        d[j] = eps
        Hx[:, jj] = (ref_h(T_wb @ lie_se3_exp(d), m) - ref_h(T_wb @ lie_se3_exp(-d), m)) / (2 * eps)
    return Hm, Hx


def ref_triangulate(T_wb, z, Q):
    f, cx, cy, B = CAM[:4]
    u, v, d = z
    Z = f * B / d
    X, Y = (u - cx) * Z / f, (v - cy) * Z / f
    J = np.array([[Z / f, 0, -X / d], [0, Z / f, -Y / d], [0, 0, -Z / d]])
    T_wc = T_wb @ TBC
    G = T_wc[:3, :3] @ J
    return T_wc[:3, :3] @ np.array([X, Y, Z]) + T_wc[:3, 3], G @ Q @ G.T


def ref_ekf(mu, P, H, Q, nu):
    S = H @ P @ H.T + Q
    Kg = P @ H.T @ np.linalg.inv(S)
    IKH = np.eye(3) - Kg @ H
    return mu + Kg @ nu, IKH @ P @ IKH.T + Kg @ Q @ Kg.T


class RefFastSLAM:
    """Plain per-particle-loop FastSLAM 1.0/2.0 with known association (dicts of landmarks),
    consuming the same random numbers in the same order as :class:`FastSLAM`."""

    def __init__(self, cfg: FastSLAMConfig, T0):
        self.cfg = cfg
        self.rng = np.random.default_rng(cfg.seed)
        self.T = [T0.copy() for _ in range(cfg.n_particles)]
        self.logw = np.zeros(cfg.n_particles)
        self.maps = [{} for _ in range(cfg.n_particles)]
        self.idx = cfg.dof_indices()
        self.Q = cfg.measurement_covariance()

    def exp_d(self, delta):
        tw = np.zeros(6)
        tw[self.idx] = delta
        return lie_se3_exp(tw)

    def step(self, z, ids, v, omega, dt):
        cfg, N, D = self.cfg, self.cfg.n_particles, len(self.idx)
        R = cfg.odometry_covariance(v, omega, dt)
        noise = self.rng.standard_normal((N, D))
        Xi = lie_se3_exp(np.array([v * dt, 0, 0, 0, 0, omega * dt]))
        Lr = np.linalg.cholesky(R) if np.any(R) else np.zeros((D, D))
        for p in range(N):
            Tn = self.T[p] @ Xi
            lm = self.maps[p]
            loglik = 0.0
            if cfg.version == 1:
                Tn = Tn @ self.exp_d(Lr @ noise[p])
            else:
                dmu, Sx = np.zeros(D), R.copy()
                for zk, i in zip(z, ids, strict=True):
                    if i not in lm:
                        continue
                    mu, P = lm[i]
                    Tm = Tn @ self.exp_d(dmu)
                    Hm, Hx = ref_jacobians(Tm, mu, self.idx)
                    nu = zk - ref_h(Tm, mu)
                    L = Hx @ Sx @ Hx.T + Hm @ P @ Hm.T + self.Q
                    loglik += multivariate_normal(np.zeros(3), L).logpdf(nu)
                    Kx = Sx @ Hx.T @ np.linalg.inv(L)
                    dmu = dmu + Kx @ nu
                    Sx = Sx - Kx @ Hx @ Sx
                    Sx = 0.5 * (Sx + Sx.T)
                Ls = np.linalg.cholesky(Sx) if np.any(Sx) else np.zeros((D, D))
                Tn = Tn @ self.exp_d(dmu + Ls @ noise[p])
            self.T[p] = Tn
            for zk, i in zip(z, ids, strict=True):
                if i in lm:
                    mu, P = lm[i]
                    Hm, _ = ref_jacobians(Tn, mu, self.idx)
                    nu = zk - ref_h(Tn, mu)
                    if cfg.version == 1:
                        loglik += multivariate_normal(np.zeros(3), Hm @ P @ Hm.T + self.Q).logpdf(nu)
                    lm[i] = ref_ekf(mu, P, Hm, self.Q, nu)
            for zk, i in zip(z, ids, strict=True):
                if i not in lm:
                    lm[i] = ref_triangulate(Tn, zk, self.Q)
                    loglik += cfg.log_p0()
                    lm[i] = (lm[i][0], lm[i][1])
            self.logw[p] += loglik
        w = np.exp(self.logw - self.logw.max())
        w /= w.sum()
        self.logw = np.log(np.maximum(w, 1e-300))
        if 1.0 / np.sum(w**2) < cfg.resample_threshold * N:
            r = self.rng.uniform(0.0, 1.0 / N)
            cw = np.cumsum(w)
            idx = [min(int(np.searchsorted(cw, r + m / N)), N - 1) for m in range(N)]
            self.T = [self.T[i].copy() for i in idx]
            self.maps = [{k: (a.copy(), b.copy()) for k, (a, b) in self.maps[i].items()} for i in idx]
            self.logw = np.zeros(N)


def _toy_log(n_frames=25, seed=3):
    """A short drive past a wall of 12 landmarks, with ids."""
    rng = np.random.default_rng(seed)
    lm = np.column_stack([np.full(12, 4.0), np.linspace(-1.5, 1.5, 12), rng.uniform(0.1, 0.9, 12)])
    frames = []
    T = np.eye(4)
    v, om, dt = 0.15, 0.05, 0.1
    Xi = lie_se3_exp(np.array([v * dt, 0, 0, 0, 0, om * dt]))
    for k in range(n_frames):
        if k:
            T = T @ Xi
        z = np.array([ref_h(T, m) for m in lm]) + rng.normal(0, 0.5, (12, 3))
        frames.append(z)
    return frames, (v, om, dt)


@pytest.mark.parametrize("version", [1, 2])
def test_kernel_equals_plain_python_reference(version):
    frames, (v, om, dt) = _toy_log()
    ids = np.arange(12)
    cfg = FastSLAMConfig(n_particles=6, version=version, seed=11, resample_threshold=0.95)
    slam = FastSLAM(RIG, cfg, T_base_cam=TBC)
    ref = RefFastSLAM(cfg, np.eye(4))
    for k, z in enumerate(frames):
        a = (v, om, dt) if k else (0.0, 0.0, 0.0)
        slam.step(z, ids, v=a[0], omega=a[1], dt=a[2])
        ref.step(z, ids, *a)
        np.testing.assert_allclose(slam.T, np.stack(ref.T), rtol=0, atol=1e-9)
        np.testing.assert_allclose(slam.logw, ref.logw, rtol=1e-7, atol=1e-7)
        for p in range(cfg.n_particles):
            m = slam.particle_map(p)
            for j, i in enumerate(m.ids):
                mu, P = ref.maps[p][int(i)]
                np.testing.assert_allclose(m.xyz[j], mu, rtol=0, atol=1e-9)
                np.testing.assert_allclose(m.cov[j], P, rtol=1e-7, atol=1e-14)
    assert slam.n_resamples >= 1  # the comparison went through resampling too


def test_jacobians_match_reference_and_numeric():
    rng = np.random.default_rng(0)
    for dof_idx in (np.array([0, 1, 5]), np.arange(6)):
        for _ in range(20):
            xi = rng.normal(0, [0.5, 0.5, 0.05, 0.05, 0.05, 1.0])
            T = lie_se3_exp(xi)
            m = T[:3, 3] + T[:3, :3] @ np.array([rng.uniform(1, 4), rng.uniform(-1, 1), rng.uniform(0, 0.6)])
            zhat, Hm, Hx = np.empty(3), np.empty((3, 3)), np.empty((3, len(dof_idx)))
            Z = K.measurement_jacobians(T, TBC, m, CAM, dof_idx, zhat, Hm, Hx, np.empty((5, 3)))
            assert Z > 0
            np.testing.assert_allclose(zhat, ref_h(T, m), rtol=1e-12)
            Hm_r, Hx_r = ref_jacobians(T, m, dof_idx)
            np.testing.assert_allclose(Hm, Hm_r, rtol=1e-10, atol=1e-10)
            np.testing.assert_allclose(Hx, Hx_r, rtol=1e-10, atol=1e-10)
            Hm_n, Hx_n = numeric_jacobians(T, m, dof_idx)
            np.testing.assert_allclose(Hm, Hm_n, rtol=1e-5, atol=1e-4)
            np.testing.assert_allclose(Hx, Hx_n, rtol=1e-5, atol=1e-4)


def test_kernel_se3_exp_equals_geometry_lie():
    rng = np.random.default_rng(1)
    for scale in (1e-10, 1e-3, 0.5, 2.5):
        xi = rng.normal(0, scale, 6)
        out = np.empty((4, 4))
        K.se3_exp(xi, out)
        np.testing.assert_allclose(out, lie_se3_exp(xi), atol=1e-12)


def test_triangulation_covariance_matches_geometry_module():
    rng = np.random.default_rng(2)
    T = lie_se3_exp(np.array([1.0, 2.0, 0, 0, 0, 0.7]))
    Q = np.diag([0.5**2, 0.5**2, 0.7**2])
    uv = rng.uniform([0, 0], [319, 239], (10, 2))
    d = rng.uniform(2, 40, 10)
    xyz_c, cov_c = triangulate_with_covariance(uv, d, RIG, 0.5, 0.5, 0.7)
    T_wc = T @ TBC
    for k in range(10):
        m, P = np.empty(3), np.empty((3, 3))
        K.triangulate_world(T, TBC, np.array([uv[k, 0], uv[k, 1], d[k]]), CAM, Q, m, P)
        np.testing.assert_allclose(m, T_wc[:3, :3] @ xyz_c[k] + T_wc[:3, 3], atol=1e-12)
        np.testing.assert_allclose(P, T_wc[:3, :3] @ cov_c[k] @ T_wc[:3, :3].T, rtol=1e-10, atol=1e-16)
        # and the projection of the point gives back the measurement
        np.testing.assert_allclose(ref_h(T, m), [uv[k, 0], uv[k, 1], d[k]], atol=1e-9)


# ------------------------------------------------------------------ must show: analytic Kalman
def test_ekf_update_equals_scalar_kalman_per_axis():
    """1-D case: diagonal H, P, Q decouple the axes; each must be the scalar Kalman update."""
    mu = np.array([1.0, -2.0, 0.5])
    P = np.diag([0.04, 0.09, 0.25])
    H = np.diag([2.0, -1.5, 0.7])
    Q = np.diag([0.25, 0.5, 1.0])
    z = np.array([2.3, 2.8, 0.2])
    nu = z - H @ mu
    m2, P2 = mu.copy(), P.copy()
    assert K.ekf_update3(m2, P2, H, Q, nu, np.empty((7, 3, 3)))
    for i in range(3):
        p, h, q = P[i, i], H[i, i], Q[i, i]
        k = p * h / (h * h * p + q)
        assert m2[i] == pytest.approx(mu[i] + k * (z[i] - h * mu[i]), rel=1e-14)
        assert P2[i, i] == pytest.approx(p * q / (h * h * p + q), rel=1e-13)  # (1 - k h) p
    assert np.count_nonzero(P2 - np.diag(np.diag(P2))) == 0


def test_ekf_update_equals_information_form_in_2d_and_3d():
    rng = np.random.default_rng(4)
    for _ in range(50):
        A = rng.normal(size=(3, 3))
        P = A @ A.T + 0.1 * np.eye(3)
        H = rng.normal(size=(3, 3))
        B = rng.normal(size=(3, 3))
        Q = B @ B.T + 0.1 * np.eye(3)
        mu, nu = rng.normal(size=3), rng.normal(size=3)
        m2, P2 = mu.copy(), P.copy()
        K.ekf_update3(m2, P2, H, Q, nu, np.empty((7, 3, 3)))
        # information form: P' = (P^-1 + H^T Q^-1 H)^-1, mu' = mu + P' H^T Q^-1 nu
        Pi = np.linalg.inv(np.linalg.inv(P) + H.T @ np.linalg.inv(Q) @ H)
        np.testing.assert_allclose(P2, Pi, rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(m2, mu + Pi @ H.T @ np.linalg.inv(Q) @ nu, rtol=1e-8, atol=1e-10)
        assert np.array_equal(P2, P2.T)


def test_filter_landmark_update_equals_analytic_ekf_of_the_stereo_model():
    """A single particle that does not move (dt = 0: zero motion noise) sees one landmark twice;
    its landmark posterior is the EKF update computed here with numeric Jacobians."""
    cfg = FastSLAMConfig(n_particles=1, version=1)
    slam = FastSLAM(RIG, cfg, T_base_cam=TBC)
    z1 = np.array([180.0, 100.0, 12.0])
    z2 = np.array([181.2, 99.1, 12.6])
    slam.step(z1[None], [5])
    m0, P0 = ref_triangulate(np.eye(4), z1, cfg.measurement_covariance())
    slam.step(z2[None], [5])
    Hm, _ = numeric_jacobians(np.eye(4), m0, np.array([0, 1, 5]))
    Q = cfg.measurement_covariance()
    S = Hm @ P0 @ Hm.T + Q
    Kg = P0 @ Hm.T @ np.linalg.inv(S)
    lm = slam.best_map()
    np.testing.assert_allclose(lm.xyz[0], m0 + Kg @ (z2 - ref_h(np.eye(4), m0)), atol=1e-6)
    np.testing.assert_allclose(lm.cov[0], (np.eye(3) - Kg @ Hm) @ P0, rtol=1e-4, atol=1e-10)


# ------------------------------------------------------------------ must show: 2.0 proposal
def test_proposal_equals_closed_form_on_linear_gaussian_toy():
    """x ~ N(0, R) (pose, 3-D), m ~ N(mu_m, Sm), z = Hx x + Hm m + e, e ~ N(0, Q): the exact
    posterior p(x | z) (landmark marginalised) by joint-Gaussian conditioning, and the evidence
    p(z), must equal the proposal's N(dmu, Sx) and its returned log weight."""
    rng = np.random.default_rng(5)
    for _ in range(30):
        A = rng.normal(size=(3, 3))
        R = A @ A.T + 0.05 * np.eye(3)
        B = rng.normal(size=(3, 3))
        Sm = B @ B.T + 0.05 * np.eye(3)
        C = rng.normal(size=(3, 3))
        Q = C @ C.T + 0.05 * np.eye(3)
        Hx, Hm = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
        mu_m = rng.normal(size=3)
        z = rng.normal(size=3) * 3
        # joint Gaussian of (x, z)
        Szz = Hx @ R @ Hx.T + Hm @ Sm @ Hm.T + Q
        Sxz = R @ Hx.T
        post_mu = Sxz @ np.linalg.solve(Szz, z - Hm @ mu_m)
        post_S = R - Sxz @ np.linalg.solve(Szz, Sxz.T)
        dmu, Sx = np.zeros(3), R.copy()
        logw = K.proposal_update(dmu, Sx, Hx, Hm @ Sm @ Hm.T + Q, z - Hm @ mu_m, np.empty((4, 3, 3)))
        np.testing.assert_allclose(dmu, post_mu, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(Sx, post_S, rtol=1e-8, atol=1e-10)
        assert logw == pytest.approx(multivariate_normal(Hm @ mu_m, Szz).logpdf(z), rel=1e-10)
        # Probabilistic Robotics Table 13.3 information form
        Qj = Q + Hm @ Sm @ Hm.T
        Sx_tab = np.linalg.inv(Hx.T @ np.linalg.inv(Qj) @ Hx + np.linalg.inv(R))
        np.testing.assert_allclose(Sx, Sx_tab, rtol=1e-7, atol=1e-10)
        np.testing.assert_allclose(dmu, Sx_tab @ Hx.T @ np.linalg.inv(Qj) @ (z - Hm @ mu_m), rtol=1e-7, atol=1e-9)


def test_filter_samples_poses_from_the_proposal():
    """FastSLAM 2.0 must SAMPLE from N(mu_x, Sigma_x) (the common Python version only shifts the
    mean): 20,000 particles after one step have the proposal's mean and covariance."""
    N = 20000
    cfg = FastSLAMConfig(n_particles=N, version=2, resample_threshold=1e-9, keep_history=False,
                         odom_noise_frac=0.2, sigma_lateral=0.05, seed=9)
    slam = FastSLAM(RIG, cfg, T_base_cam=TBC)
    z0 = np.array([[150.0, 110.0, 20.0], [60.0, 130.0, 15.0], [260.0, 90.0, 25.0]])
    slam.step(z0, [0, 1, 2])
    m = slam.particle_map(0)
    v, om, dt = 0.5, 0.3, 0.2
    Tn = lie_se3_exp(np.array([v * dt, 0, 0, 0, 0, om * dt]))
    z1 = np.array([ref_h(Tn, x) for x in m.xyz]) + np.array([[1.5, -0.5, 0.4], [-1.0, 0.8, -0.3], [0.6, 0.2, 0.5]])
    # the proposal computed here, sequentially relinearised like the filter
    R = cfg.odometry_covariance(v, om, dt)
    dmu, Sx = np.zeros(3), R.copy()
    idx = np.array([0, 1, 5])
    for j in range(3):
        tw = np.zeros(6)
        tw[idx] = dmu
        Tm = Tn @ lie_se3_exp(tw)
        Hm, Hx = numeric_jacobians(Tm, m.xyz[j], idx)
        L = Hx @ Sx @ Hx.T + Hm @ m.cov[j] @ Hm.T + cfg.measurement_covariance()
        Kx = Sx @ Hx.T @ np.linalg.inv(L)
        dmu = dmu + Kx @ (z1[j] - ref_h(Tm, m.xyz[j]))
        Sx = Sx - Kx @ Hx @ Sx
    slam.step(z1, [0, 1, 2], v=v, omega=om, dt=dt)
    deltas = np.array([se3_log(np.linalg.inv(Tn) @ T)[idx] for T in slam.T])
    emp_mu, emp_S = deltas.mean(0), np.cov(deltas.T)
    se = np.sqrt(np.diag(Sx) / N)
    assert np.all(np.abs(emp_mu - dmu) < 5 * se)
    np.testing.assert_allclose(emp_S, Sx, rtol=0.06, atol=0.06 * np.sqrt(np.outer(np.diag(Sx), np.diag(Sx))).max())
    assert np.all(np.sqrt(np.diag(Sx)) > 1e-5)  # not a degenerate (mean-only) proposal
    assert np.all(deltas.std(0) > 0.5 * np.sqrt(np.diag(Sx)))


# ------------------------------------------------------------------ must show: resampling
def test_low_variance_resampling_is_unbiased():
    rng = np.random.default_rng(2024)
    N = 10
    w = rng.dirichlet(np.ones(N) * 0.7)
    trials = 40000
    counts = np.zeros(N)
    for _ in range(trials):
        idx = K.low_variance_indices(w, rng.uniform(0, 1.0 / N))
        c = np.bincount(idx, minlength=N)
        # low variance: each particle is drawn floor(N w) or ceil(N w) times
        assert np.all(c >= np.floor(N * w) - 1e-9) and np.all(c <= np.ceil(N * w) + 1e-9)
        counts += c
    mean = counts / trials
    # the per-trial count is a two-point variable with variance f (1 - f), f = frac(N w)
    f = N * w - np.floor(N * w)
    se = np.sqrt(np.maximum(f * (1 - f), 1e-12) / trials)
    z = np.abs(mean - N * w) / se
    assert np.all(z < 4.5), z
    # a biased variant (always r = 0) would fail the same test
    biased = np.bincount(K.low_variance_indices(w, 0.0), minlength=N)
    assert np.any(np.abs(biased - N * w) / se > 4.5)


def test_resample_maps_shares_slots_and_keeps_refcounts():
    slot = np.array([[0, 1, -1], [2, 3, 4]], dtype=np.int32)
    cnt = np.array([[1, 2, 0], [3, 4, 5]], dtype=np.int32)
    n_lm = np.array([2, 3], dtype=np.int32)
    ref = np.array([1, 1, 1, 1, 1, 0, 0], dtype=np.int32)
    free = np.array([6, 5, 0, 0, 0, 0, 0], dtype=np.int32)
    nfree = np.array([2])
    s2, c2, n2 = K.resample_maps(np.array([1, 1]), slot, cnt, n_lm, ref, free, nfree)
    assert s2.tolist() == [[2, 3, 4], [2, 3, 4]] and c2.tolist() == [[3, 4, 5], [3, 4, 5]]
    assert n2.tolist() == [3, 3]
    assert ref.tolist() == [0, 0, 2, 2, 2, 0, 0]
    assert sorted(free[: nfree[0]].tolist()) == [0, 1, 5, 6]


def test_parallel_and_serial_kernels_agree():
    frames, (v, om, dt) = _toy_log(n_frames=12)
    runs = []
    for par in (False, True):
        cfg = FastSLAMConfig(n_particles=7, version=2, association="ml", seed=5, parallel=par)
        slam = FastSLAM(RIG, cfg, T_base_cam=TBC)
        for k, z in enumerate(frames):
            a = (v, om, dt) if k else (0.0, 0.0, 0.0)
            slam.step(z, v=a[0], omega=a[1], dt=a[2])
        runs.append(slam)
    a, b = runs
    np.testing.assert_array_equal(a.T, b.T)
    np.testing.assert_array_equal(a.logw, b.logw)
    for p in range(7):
        ma, mb = a.particle_map(p), b.particle_map(p)
        np.testing.assert_array_equal(ma.xyz, mb.xyz)
        np.testing.assert_array_equal(ma.cov, mb.cov)
