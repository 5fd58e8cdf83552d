"""numba kernels of FastSLAM 1.0 / 2.0 with stereo ``(u, v, d)`` point landmarks.

Everything here works on flat arrays owned by :class:`stereoslam.slam.fastslam.filter.FastSLAM`:

* particle poses ``T (N, 4, 4)`` (``T_world_base``), log weights ``logw (N,)``;
* the per-particle map table ``slot (N, C) int32`` (index into the landmark pool, ``-1`` = no
  landmark in that column), the existence counters ``cnt (N, C) int32`` and ``n_lm (N,)`` (columns
  in use);
* the shared landmark pool ``mu (S, 3)``, ``P (S, 3, 3)``, descriptors ``desc (S, W) uint8``,
  source ids ``src (S,) int64``, reference counts ``ref (S,) int32`` and the free-slot stack
  ``free (S,) int32`` with its height in ``nfree[0]``.

A pool slot may be referenced by several particles (after resampling duplicated a particle);
it is copied before any write to it (copy-on-write, :func:`_writable`), so a duplicated particle
never changes its twin's map and memory grows only with the landmarks actually updated.

A step runs in two phases: :func:`_particle_step` does all the per-particle mathematics (motion,
association, proposal, sampling, EKF updates into per-(particle, observation) buffers, weights,
existence counters) reading the pool only, so particles can run in parallel
(:func:`fastslam_step`, numba ``prange``) or one after the other (:func:`fastslam_step_serial`,
identical results); :func:`_commit` then writes the buffered landmarks into the pool serially.

Pose perturbations are right-multiplicative: ``T <- T Exp(S delta)`` with ``delta`` in the
``D``-dimensional subspace ``dof_idx`` of the twist ``(rho_x, rho_y, rho_z, phi_x, phi_y, phi_z)``
(``D = 3``: ``(rho_x, rho_y, phi_z)``, the planar robot; ``D = 6``: full 6-DoF), in the base frame.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit, prange

#: The rectified stereo camera and the in-view test, as the kernels read it (all float64):
#: focal length ``f``, left principal point ``(cx, cy)`` and ``baseline`` (pixels, metres), image
#: ``width`` x ``height`` (pixels), the validity threshold ``min_valid_disparity`` (pixels), the depth
#: range ``min_depth``..``max_depth`` (metres), the border ``margin`` (pixels) of the in-view test and
#: the disparity offset ``doffs`` (right ``cx`` minus left, pixels, default 0: ``d = f B / Z - doffs``).
KernelCamera = namedtuple("KernelCamera", ["f", "cx", "cy", "baseline", "width", "height",
                                           "min_valid_disparity", "min_depth", "max_depth", "margin", "doffs"],
                          defaults=(0.0,))
#: Association gates (all float64): ``assoc_chi2`` (accept an ML association below it),
#: ``new_chi2`` (start a new landmark above it), ``search_px`` (prediction window, pixels),
#: ``log_p0`` (log weight of a new landmark) and ``descriptor_max`` (Hamming gate, bits).
KernelGates = namedtuple("KernelGates", ["assoc_chi2", "new_chi2", "search_px", "log_p0", "descriptor_max"])
#: Filter options: ``version`` (int, 1 or 2) and the flags ``ml`` (maximum-likelihood association),
#: ``existence`` (existence counters) and ``use_descriptors`` (descriptor gating) as bools.
KernelOptions = namedtuple("KernelOptions", ["version", "ml", "existence", "use_descriptors"])

_LOG2PI = np.log(2.0 * np.pi)


# bits set in each byte value, for the Hamming distance of descriptors (a compile-time constant)
POPCOUNT = np.array([bin(i).count("1") for i in range(256)], dtype=np.int32)


@njit(cache=True, error_model="numpy")
def se3_exp(xi, out):
    """``out (4, 4) = Exp(xi)`` for a twist ``xi = (rho, phi)`` (rotation vector ``phi``):
    ``R = I + a [phi]x + b [phi]x^2``, ``t = (I + b [phi]x + c [phi]x^2) rho`` with
    ``a = sin(th)/th``, ``b = (1 - cos(th))/th^2``, ``c = (th - sin(th))/th^3``."""
    px, py, pz = xi[3], xi[4], xi[5]
    th2 = px * px + py * py + pz * pz
    th = np.sqrt(th2)
    if th < 1e-8:
        a = 1.0 - th2 / 6.0
        b = 0.5 - th2 / 24.0
        c = 1.0 / 6.0 - th2 / 120.0
    else:
        a = np.sin(th) / th
        b = (1.0 - np.cos(th)) / th2
        c = (th - np.sin(th)) / (th2 * th)
    # [phi]x^2 = phi phi^T - th2 I
    k00, k01, k02 = px * px - th2, px * py, px * pz
    k11, k12, k22 = py * py - th2, py * pz, pz * pz - th2
    out[0, 0] = 1.0 + b * k00
    out[0, 1] = -a * pz + b * k01
    out[0, 2] = a * py + b * k02
    out[1, 0] = a * pz + b * k01
    out[1, 1] = 1.0 + b * k11
    out[1, 2] = -a * px + b * k12
    out[2, 0] = -a * py + b * k02
    out[2, 1] = a * px + b * k12
    out[2, 2] = 1.0 + b * k22
    r0, r1, r2 = xi[0], xi[1], xi[2]
    out[0, 3] = (1.0 + c * k00) * r0 + (-b * pz + c * k01) * r1 + (b * py + c * k02) * r2
    out[1, 3] = (b * pz + c * k01) * r0 + (1.0 + c * k11) * r1 + (-b * px + c * k12) * r2
    out[2, 3] = (-b * py + c * k02) * r0 + (b * px + c * k12) * r1 + (1.0 + c * k22) * r2
    out[3, 0] = 0.0
    out[3, 1] = 0.0
    out[3, 2] = 0.0
    out[3, 3] = 1.0


@njit(cache=True, error_model="numpy")
def _mul4(A, B, out):
    for i in range(4):
        for j in range(4):
            s = 0.0
            for k in range(4):
                s += A[i, k] * B[k, j]
            out[i, j] = s


@njit(cache=True, error_model="numpy")
def inv3(A, out):
    """Inverse of a 3x3 matrix by cofactors; returns the determinant (0 = singular)."""
    c00 = A[1, 1] * A[2, 2] - A[1, 2] * A[2, 1]
    c01 = A[1, 2] * A[2, 0] - A[1, 0] * A[2, 2]
    c02 = A[1, 0] * A[2, 1] - A[1, 1] * A[2, 0]
    det = A[0, 0] * c00 + A[0, 1] * c01 + A[0, 2] * c02
    if det == 0.0:
        return 0.0
    inv = 1.0 / det
    out[0, 0] = c00 * inv
    out[1, 0] = c01 * inv
    out[2, 0] = c02 * inv
    out[0, 1] = (A[0, 2] * A[2, 1] - A[0, 1] * A[2, 2]) * inv
    out[1, 1] = (A[0, 0] * A[2, 2] - A[0, 2] * A[2, 0]) * inv
    out[2, 1] = (A[0, 1] * A[2, 0] - A[0, 0] * A[2, 1]) * inv
    out[0, 2] = (A[0, 1] * A[1, 2] - A[0, 2] * A[1, 1]) * inv
    out[1, 2] = (A[0, 2] * A[1, 0] - A[0, 0] * A[1, 2]) * inv
    out[2, 2] = (A[0, 0] * A[1, 1] - A[0, 1] * A[1, 0]) * inv
    return det


@njit(cache=True, error_model="numpy")
def cholesky_psd(A, L):
    """Lower Cholesky factor of a symmetric positive semi-definite ``A`` (zero columns where a
    pivot is not positive, so a rank-deficient covariance still samples correctly)."""
    n = A.shape[0]
    for i in range(n):
        for j in range(n):
            L[i, j] = 0.0
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= L[j, k] * L[j, k]
        if s <= 1e-300:
            continue
        d = np.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / d


@njit(cache=True, error_model="numpy")
def point_in_cam(T_wb, Tbc, m, pb, pc):
    """``pb = T_wb^-1 m`` (base frame) and ``pc = Tbc^-1 pb`` (camera frame)."""
    for i in range(3):
        pb[i] = (
            T_wb[0, i] * (m[0] - T_wb[0, 3])
            + T_wb[1, i] * (m[1] - T_wb[1, 3])
            + T_wb[2, i] * (m[2] - T_wb[2, 3])
        )
    for i in range(3):
        pc[i] = (
            Tbc[0, i] * (pb[0] - Tbc[0, 3])
            + Tbc[1, i] * (pb[1] - Tbc[1, 3])
            + Tbc[2, i] * (pb[2] - Tbc[2, 3])
        )


@njit(cache=True, error_model="numpy")
def project(pc, cam, zhat, Jp):
    """Stereo measurement ``zhat = (u, v, d)`` of a camera-frame point and ``Jp = dz/dpc``."""
    f, cx, cy, B = cam.f, cam.cx, cam.cy, cam.baseline
    iz = 1.0 / pc[2]
    zhat[0] = f * pc[0] * iz + cx
    zhat[1] = f * pc[1] * iz + cy
    zhat[2] = f * B * iz - cam.doffs
    Jp[0, 0] = f * iz
    Jp[0, 1] = 0.0
    Jp[0, 2] = -f * pc[0] * iz * iz
    Jp[1, 0] = 0.0
    Jp[1, 1] = f * iz
    Jp[1, 2] = -f * pc[1] * iz * iz
    Jp[2, 0] = 0.0
    Jp[2, 1] = 0.0
    Jp[2, 2] = -f * B * iz * iz


@njit(cache=True, error_model="numpy")
def camera_of(T_wb, Tbc, Rcw, cw):
    """``Rcw (3, 3)`` (world -> left camera rotation) and the camera centre ``cw (3,)`` in the
    world for base pose ``T_wb`` and mount ``Tbc``."""
    for i in range(3):
        for j in range(3):
            # R_wc = R_wb R_bc ; Rcw = R_wc^T
            Rcw[j, i] = T_wb[i, 0] * Tbc[0, j] + T_wb[i, 1] * Tbc[1, j] + T_wb[i, 2] * Tbc[2, j]
        cw[i] = T_wb[i, 0] * Tbc[0, 3] + T_wb[i, 1] * Tbc[1, 3] + T_wb[i, 2] * Tbc[2, 3] + T_wb[i, 3]


@njit(cache=True, error_model="numpy")
def predict_measurement(Rcw, cw, Tbc, m, cam, dof_idx, zhat, Hm, Hx, want_hx):
    """Predicted ``zhat = (u, v, d)``, ``Hm = dz/dm (3, 3)`` and, when ``want_hx``,
    ``Hx = dz/ddelta (3, D)`` for the right perturbation ``T_wb Exp(S delta)`` of the base pose
    whose camera is ``(Rcw, cw)`` (:func:`camera_of`). Returns the camera depth ``Z`` of the point
    (nothing else is valid when ``Z <= 1e-9``).

    ``pc = Rcw (m - cw)``; ``dz/dpc = [[f/Z, 0, -fX/Z^2], [0, f/Z, -fY/Z^2], [0, 0, -fB/Z^2]]``;
    ``Hm = dz/dpc Rcw``; with ``pb = R_bc pc + t_bc`` (the point in the base frame),
    ``dpb/drho = -I`` and ``dpb/dphi = [pb]x`` (``Exp(-eps) pb ~ pb - rho + [pb]x phi``), so
    ``Hx = dz/dpc R_bc^T [-I | [pb]x] S``.
    """
    d0 = m[0] - cw[0]
    d1 = m[1] - cw[1]
    d2 = m[2] - cw[2]
    X = Rcw[0, 0] * d0 + Rcw[0, 1] * d1 + Rcw[0, 2] * d2
    Y = Rcw[1, 0] * d0 + Rcw[1, 1] * d1 + Rcw[1, 2] * d2
    Z = Rcw[2, 0] * d0 + Rcw[2, 1] * d1 + Rcw[2, 2] * d2
    if Z <= 1e-9:
        return Z
    f, B = cam.f, cam.baseline
    iz = 1.0 / Z
    fz = f * iz
    zhat[0] = fz * X + cam.cx
    zhat[1] = fz * Y + cam.cy
    zhat[2] = fz * B - cam.doffs
    a2 = -fz * X * iz
    b2 = -fz * Y * iz
    c2 = -fz * B * iz
    for j in range(3):
        Hm[0, j] = fz * Rcw[0, j] + a2 * Rcw[2, j]
        Hm[1, j] = fz * Rcw[1, j] + b2 * Rcw[2, j]
        Hm[2, j] = c2 * Rcw[2, j]
    if not want_hx:
        return Z
    # A = dz/dpc R_bc^T = dz/dpb
    A00 = fz * Tbc[0, 0] + a2 * Tbc[0, 2]
    A01 = fz * Tbc[1, 0] + a2 * Tbc[1, 2]
    A02 = fz * Tbc[2, 0] + a2 * Tbc[2, 2]
    A10 = fz * Tbc[0, 1] + b2 * Tbc[0, 2]
    A11 = fz * Tbc[1, 1] + b2 * Tbc[1, 2]
    A12 = fz * Tbc[2, 1] + b2 * Tbc[2, 2]
    A20 = c2 * Tbc[0, 2]
    A21 = c2 * Tbc[1, 2]
    A22 = c2 * Tbc[2, 2]
    pb0 = Tbc[0, 0] * X + Tbc[0, 1] * Y + Tbc[0, 2] * Z + Tbc[0, 3]
    pb1 = Tbc[1, 0] * X + Tbc[1, 1] * Y + Tbc[1, 2] * Z + Tbc[1, 3]
    pb2 = Tbc[2, 0] * X + Tbc[2, 1] * Y + Tbc[2, 2] * Z + Tbc[2, 3]
    for jj in range(dof_idx.shape[0]):
        j = dof_idx[jj]
        if j == 0:
            g0, g1, g2 = -1.0, 0.0, 0.0
        elif j == 1:
            g0, g1, g2 = 0.0, -1.0, 0.0
        elif j == 2:
            g0, g1, g2 = 0.0, 0.0, -1.0
        elif j == 3:
            g0, g1, g2 = 0.0, pb2, -pb1
        elif j == 4:
            g0, g1, g2 = -pb2, 0.0, pb0
        else:
            g0, g1, g2 = pb1, -pb0, 0.0
        Hx[0, jj] = A00 * g0 + A01 * g1 + A02 * g2
        Hx[1, jj] = A10 * g0 + A11 * g1 + A12 * g2
        Hx[2, jj] = A20 * g0 + A21 * g1 + A22 * g2
    return Z


@njit(cache=True, error_model="numpy")
def measurement_jacobians(T_wb, Tbc, m, cam, dof_idx, zhat, Hm, Hx, work):
    """:func:`predict_measurement` from the base pose ``T_wb`` (``work (5, 3)`` is scratch)."""
    Rcw = work[:3]
    cw = work[3]
    camera_of(T_wb, Tbc, Rcw, cw)
    return predict_measurement(Rcw, cw, Tbc, m, cam, dof_idx, zhat, Hm, Hx, True)


@njit(cache=True, error_model="numpy")
def hpht_plus(H, P, Q, out, row):
    """``out (3, 3) = H P H^T + Q`` for ``H (3, n)``, ``P (n, n)`` symmetric, ``n <= 6``
    (symmetric result); ``row (6,)`` is scratch."""
    n = P.shape[0]
    for i in range(3):
        for l in range(n):
            s = 0.0
            for k in range(n):
                s += H[i, k] * P[k, l]
            row[l] = s
        for j in range(i, 3):
            s = Q[i, j]
            for l in range(n):
                s += row[l] * H[j, l]
            out[i, j] = s
            out[j, i] = s


@njit(cache=True, error_model="numpy")
def triangulate_world(T_wb, Tbc, z, cam, Qz, m, P):
    """Initialise a landmark from ``z = (u, v, d)`` seen from base pose ``T_wb``: ``m (3,)`` in the
    world and ``P = G Qz G^T`` with ``G = R_wc dX/dz``."""
    f, cx, cy, B = cam.f, cam.cx, cam.cy, cam.baseline
    d = z[2] + cam.doffs  # Z = f B / (d + doffs); the Jacobian below is in this d
    Z = f * B / d
    X = (z[0] - cx) * Z / f
    Y = (z[1] - cy) * Z / f
    J = np.zeros((3, 3))
    J[0, 0] = Z / f
    J[0, 2] = -X / d
    J[1, 1] = Z / f
    J[1, 2] = -Y / d
    J[2, 2] = -Z / d
    # T_wc = T_wb Tbc
    Twc = np.empty((4, 4))
    _mul4(T_wb, Tbc, Twc)
    for i in range(3):
        m[i] = Twc[i, 0] * X + Twc[i, 1] * Y + Twc[i, 2] * Z + Twc[i, 3]
    G = np.zeros((3, 3))
    for i in range(3):
        for j in range(3):
            s = 0.0
            for k in range(3):
                s += Twc[i, k] * J[k, j]
            G[i, j] = s
    GQ = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            GQ[i, j] = G[i, 0] * Qz[0, j] + G[i, 1] * Qz[1, j] + G[i, 2] * Qz[2, j]
    for i in range(3):
        for j in range(3):
            s = 0.0
            for k in range(3):
                s += GQ[i, k] * G[j, k]
            P[i, j] = s
    for i in range(3):
        for j in range(i + 1, 3):
            a = 0.5 * (P[i, j] + P[j, i])
            P[i, j] = a
            P[j, i] = a


@njit(cache=True, error_model="numpy")
def ekf_update3(mu, P, H, Qz, nu, scr):
    """EKF update of a 3-D landmark ``(mu, P)`` in place with innovation ``nu = z - zhat``,
    ``H = dz/dm`` and measurement noise ``Qz``: ``S = H P H^T + Qz``, ``K = P H^T S^-1``,
    ``mu += K nu``, Joseph form ``P = (I - K H) P (I - K H)^T + K Qz K^T``, symmetrised.
    ``scr (7, 3, 3)`` is scratch. Returns ``False`` if ``S`` is singular (nothing is changed then)."""
    PHt = scr[0]
    for i in range(3):
        for j in range(3):
            PHt[i, j] = P[i, 0] * H[j, 0] + P[i, 1] * H[j, 1] + P[i, 2] * H[j, 2]
    S = scr[1]
    for i in range(3):
        for j in range(3):
            S[i, j] = H[i, 0] * PHt[0, j] + H[i, 1] * PHt[1, j] + H[i, 2] * PHt[2, j] + Qz[i, j]
    Si = scr[2]
    if inv3(S, Si) <= 0.0:
        return False
    K = scr[3]
    for i in range(3):
        for j in range(3):
            K[i, j] = PHt[i, 0] * Si[0, j] + PHt[i, 1] * Si[1, j] + PHt[i, 2] * Si[2, j]
    for i in range(3):
        mu[i] += K[i, 0] * nu[0] + K[i, 1] * nu[1] + K[i, 2] * nu[2]
    IKH = scr[4]
    for i in range(3):
        for j in range(3):
            IKH[i, j] = (1.0 if i == j else 0.0) - (K[i, 0] * H[0, j] + K[i, 1] * H[1, j] + K[i, 2] * H[2, j])
    M = scr[5]  # (I - KH) P
    for i in range(3):
        for j in range(3):
            M[i, j] = IKH[i, 0] * P[0, j] + IKH[i, 1] * P[1, j] + IKH[i, 2] * P[2, j]
    KQ = scr[6]
    for i in range(3):
        for j in range(3):
            KQ[i, j] = K[i, 0] * Qz[0, j] + K[i, 1] * Qz[1, j] + K[i, 2] * Qz[2, j]
    for i in range(3):
        for j in range(i, 3):
            a = (M[i, 0] * IKH[j, 0] + M[i, 1] * IKH[j, 1] + M[i, 2] * IKH[j, 2]
                 + KQ[i, 0] * K[j, 0] + KQ[i, 1] * K[j, 1] + KQ[i, 2] * K[j, 2])
            b = (M[j, 0] * IKH[i, 0] + M[j, 1] * IKH[i, 1] + M[j, 2] * IKH[i, 2]
                 + KQ[j, 0] * K[i, 0] + KQ[j, 1] * K[i, 1] + KQ[j, 2] * K[i, 2])
            P[i, j] = 0.5 * (a + b)
            P[j, i] = P[i, j]
    return True


@njit(cache=True, error_model="numpy")
def proposal_update(dmu, Sx, Hx, Sz, nu, scr):
    """One sequential step of the FastSLAM 2.0 proposal (Montemerlo 2003, eqs. of Probabilistic
    Robotics Table 13.3 in Kalman form).

    With ``Sz = Q + Hm Sigma_j Hm^T`` (the landmark-marginalised measurement noise) the pose
    Gaussian ``N(dmu, Sx)`` becomes ``Sx' = (Hx^T Sz^-1 Hx + Sx^-1)^-1`` and
    ``dmu' = dmu + Sx' Hx^T Sz^-1 nu``, computed as ``K = Sx Hx^T L^-1``, ``L = Hx Sx Hx^T + Sz``,
    ``dmu' = dmu + K nu``, ``Sx' = (I - K Hx) Sx``. Updates in place and returns
    ``log N(nu; 0, L)`` (``-inf`` when ``L`` is singular), the importance-weight factor.
    ``scr (4, D, 3)`` (``D >= 3``) is scratch.
    """
    D = dmu.shape[0]
    SHt = scr[0]
    for i in range(D):
        for j in range(3):
            s = 0.0
            for k in range(D):
                s += Sx[i, k] * Hx[j, k]
            SHt[i, j] = s
    L = scr[1]
    for i in range(3):
        for j in range(3):
            s = Sz[i, j]
            for k in range(D):
                s += Hx[i, k] * SHt[k, j]
            L[i, j] = s
    Li = scr[2]
    det = inv3(L, Li)
    if det <= 0.0:
        return -np.inf
    q = 0.0
    for i in range(3):
        for j in range(3):
            q += nu[i] * Li[i, j] * nu[j]
    K = scr[3]
    for i in range(D):
        for j in range(3):
            K[i, j] = SHt[i, 0] * Li[0, j] + SHt[i, 1] * Li[1, j] + SHt[i, 2] * Li[2, j]
    for i in range(D):
        dmu[i] += K[i, 0] * nu[0] + K[i, 1] * nu[1] + K[i, 2] * nu[2]
    # Sx' = Sx - K (Hx Sx) = Sx - K SHt^T
    for i in range(D):
        for j in range(i, D):
            a = Sx[i, j] - (K[i, 0] * SHt[j, 0] + K[i, 1] * SHt[j, 1] + K[i, 2] * SHt[j, 2])
            b = Sx[j, i] - (K[j, 0] * SHt[i, 0] + K[j, 1] * SHt[i, 1] + K[j, 2] * SHt[i, 2])
            Sx[i, j] = 0.5 * (a + b)
            Sx[j, i] = Sx[i, j]
    return -0.5 * (q + np.log(det) + 3.0 * _LOG2PI)


@njit(cache=True, error_model="numpy")
def _gauss_logpdf3(nu, S, Si):
    det = inv3(S, Si)
    if det <= 0.0:
        return -np.inf, np.inf
    q = 0.0
    for i in range(3):
        for j in range(3):
            q += nu[i] * Si[i, j] * nu[j]
    return -0.5 * (q + np.log(det) + 3.0 * _LOG2PI), q


@njit(cache=True, error_model="numpy")
def _writable(p, c, slot, mu, P, desc, src, ref, free, nfree):
    """Pool slot of particle ``p``'s column ``c`` that ``p`` may write: a private copy when shared."""
    s = slot[p, c]
    if ref[s] == 1:
        return s
    nfree[0] -= 1
    ns = free[nfree[0]]
    for i in range(3):
        mu[ns, i] = mu[s, i]
        for j in range(3):
            P[ns, i, j] = P[s, i, j]
    for i in range(desc.shape[1]):
        desc[ns, i] = desc[s, i]
    src[ns] = src[s]
    ref[s] -= 1
    ref[ns] = 1
    slot[p, c] = ns
    return ns


@njit(cache=True, error_model="numpy")
def _new_slot(free, nfree, ref):
    nfree[0] -= 1
    s = free[nfree[0]]
    ref[s] = 1
    return s


@njit(cache=True, error_model="numpy")
def release_column(p, c, slot, ref, free, nfree):
    """Drop particle ``p``'s landmark in column ``c`` (its slot goes back to the pool when unused)."""
    s = slot[p, c]
    if s < 0:
        return
    ref[s] -= 1
    if ref[s] == 0:
        free[nfree[0]] = s
        nfree[0] += 1
    slot[p, c] = -1


@njit(cache=True, error_model="numpy")
def _hamming(a, b, table):
    s = 0
    for i in range(a.shape[0]):
        s += table[a[i] ^ b[i]]
    return s


@njit(cache=True, error_model="numpy")
def _particle_step(
    p, qb, T, logw, slot, cnt, n_lm, mu, P, desc,
    Xi, Lr, R, noise, dof_idx, z, zcol, zdesc, Qz, Tbc, cam, gates, opts,
    assoc_out, kind_out, mu_out, P_out,
):
    """Phase 1 for particle ``p``: motion, association, proposal, sampling, landmark EKF updates
    and new-landmark initialisation into the buffer row ``qb``: ``mu_out[qb, k]``, ``P_out[qb, k]`` (``kind_out`` 1 =
    update of column ``assoc_out[p, k]``, 2 = new landmark there, 0 = nothing), weights and
    existence counters. Reads the shared pool, never writes it (so particles run in parallel)."""
    K = z.shape[0]
    C = slot.shape[1]
    D = dof_idx.shape[0]
    version = opts.version
    ml = opts.ml
    existence = opts.existence
    use_desc = opts.use_descriptors and zdesc.shape[1] > 0
    table = POPCOUNT
    g_assoc, g_new, g_search, logp0 = gates.assoc_chi2, gates.new_chi2, gates.search_px, gates.log_p0
    desc_max = gates.descriptor_max
    width, height, margin = cam.width, cam.height, cam.margin
    dmin, zmin, zmax = cam.min_valid_disparity, cam.min_depth, cam.max_depth

    Tn = np.empty((4, 4))
    E = np.empty((4, 4))
    Tm = np.empty((4, 4))
    tw = np.zeros(6)
    zhat = np.empty(3)
    Hm = np.empty((3, 3))
    Hx = np.empty((3, D))
    nu = np.empty(3)
    Sz = np.empty((3, 3))
    St = np.empty((3, 3))
    St2 = np.empty((3, 3))
    Si3 = np.empty((3, 3))
    escr = np.empty((7, 3, 3))
    pscr = np.empty((4, max(D, 3), 3))
    work = np.empty((5, 3))
    row6 = np.empty(6)
    Rcw = np.empty((3, 3))
    cw = np.empty(3)
    Jp = np.empty((3, 3))
    ncol = n_lm[p]
    pred = np.empty((ncol, 3))
    vis = np.zeros(ncol, dtype=np.bool_)
    predok = np.zeros(ncol, dtype=np.bool_)
    used = np.zeros(C, dtype=np.bool_)
    isnew = np.zeros(K, dtype=np.bool_)
    dmu = np.zeros(D)
    Sx = np.empty((D, D))
    Ls = np.empty((D, D))

    # ---- motion: nominal pose, and for 1.0 the sampled pose
    _mul4(T[p], Xi, Tn)
    if version == 1:
        for i in range(D):
            s = 0.0
            for k in range(D):
                s += Lr[i, k] * noise[p, k]
            tw[dof_idx[i]] = s
        se3_exp(tw, E)
        _mul4(Tn, E, Tm)
        Tn[:, :] = Tm
    # ---- predicted measurements of this particle's landmarks (ML search / existence)
    need_pred = ml or existence
    if need_pred:
        for c in range(ncol):
            s = slot[p, c]
            if s < 0:
                continue
            point_in_cam(Tn, Tbc, mu[s], work[0], work[1])
            Zc = work[1, 2]
            if Zc <= zmin or Zc > zmax:
                continue
            predok[c] = True
            project(work[1], cam, zhat, Jp)
            pred[c, 0] = zhat[0]
            pred[c, 1] = zhat[1]
            pred[c, 2] = zhat[2]
            vis[c] = (
                zhat[0] >= margin and zhat[0] <= width - 1 - margin
                and zhat[1] >= margin and zhat[1] <= height - 1 - margin
                and zhat[0] - zhat[2] >= margin and zhat[2] >= dmin
            )
    # ---- association and (2.0) the sequential proposal N(dmu, Sx) about Tn
    Sx[:, :] = R
    loglik = 0.0
    for k in range(K):
        assoc_out[p, k] = -1
        kind_out[qb, k] = 0
    if version == 1:
        camera_of(Tn, Tbc, Rcw, cw)  # 1.0: everything at the sampled pose
    for k in range(K):
        if version == 2:
            for i in range(6):
                tw[i] = 0.0
            for i in range(D):
                tw[dof_idx[i]] = dmu[i]
            se3_exp(tw, E)
            _mul4(Tn, E, Tm)
            camera_of(Tm, Tbc, Rcw, cw)  # 2.0 relinearises at the current proposal mean
        best_c = -1
        best_q = np.inf
        if not ml:
            c = zcol[k]
            if slot[p, c] < 0:
                isnew[k] = True
                continue
            best_c = c
        else:
            best_score = np.inf
            for c in range(ncol):
                s = slot[p, c]
                if s < 0 or used[c] or not predok[c]:
                    continue
                if abs(pred[c, 0] - z[k, 0]) > g_search or abs(pred[c, 1] - z[k, 1]) > g_search:
                    continue
                if use_desc and _hamming(zdesc[k], desc[s], table) > desc_max:
                    continue
                if predict_measurement(Rcw, cw, Tbc, mu[s], cam, dof_idx, zhat, Hm, Hx, version == 2) <= 1e-9:
                    continue
                for i in range(3):
                    nu[i] = z[k, i] - zhat[i]
                hpht_plus(Hm, P[s], Qz, St, row6)
                if version == 2:
                    hpht_plus(Hx, Sx, St, St2, row6)
                    lp, q = _gauss_logpdf3(nu, St2, Si3)
                else:
                    lp, q = _gauss_logpdf3(nu, St, Si3)
                if -lp < best_score:  # maximum likelihood
                    best_score = -lp
                    best_c = c
                    best_q = q
            if best_c < 0 or best_q > g_new:
                isnew[k] = True  # nothing plausible: a new landmark
                continue
            if best_q > g_assoc:
                continue  # ambiguous: between the association gate and the new threshold
        s = slot[p, best_c]
        used[best_c] = True
        assoc_out[p, k] = best_c
        if version == 2:
            if predict_measurement(Rcw, cw, Tbc, mu[s], cam, dof_idx, zhat, Hm, Hx, True) <= 1e-9:
                assoc_out[p, k] = -1
                continue
            for i in range(3):
                nu[i] = z[k, i] - zhat[i]
            hpht_plus(Hm, P[s], Qz, Sz, row6)
            loglik += proposal_update(dmu, Sx, Hx, Sz, nu, pscr)
    # ---- 2.0: sample the pose from the proposal
    if version == 2:
        cholesky_psd(Sx, Ls)
        for i in range(6):
            tw[i] = 0.0
        for i in range(D):
            s = dmu[i]
            for k in range(D):
                s += Ls[i, k] * noise[p, k]
            tw[dof_idx[i]] = s
        se3_exp(tw, E)
        _mul4(Tn, E, Tm)
        Tn[:, :] = Tm
    T[p, :, :] = Tn
    camera_of(Tn, Tbc, Rcw, cw)
    # ---- landmark EKF updates at the sampled pose (and the 1.0 weights), into the buffers
    for k in range(K):
        c = assoc_out[p, k]
        if c < 0:
            continue
        s = slot[p, c]
        if predict_measurement(Rcw, cw, Tbc, mu[s], cam, dof_idx, zhat, Hm, Hx, False) <= 1e-9:
            continue
        for i in range(3):
            nu[i] = z[k, i] - zhat[i]
        if version == 1:
            hpht_plus(Hm, P[s], Qz, St, row6)
            lp, q = _gauss_logpdf3(nu, St, Si3)
            loglik += lp
        mu_out[qb, k, :] = mu[s]
        P_out[qb, k, :, :] = P[s]
        if ekf_update3(mu_out[qb, k], P_out[qb, k], Hm, Qz, nu, escr):
            kind_out[qb, k] = 1
            cnt[p, c] += 1
    # ---- existence counters: in view but not observed -> decrement (removal in the commit)
    if existence:
        for c in range(ncol):
            if slot[p, c] >= 0 and not used[c] and vis[c]:
                cnt[p, c] -= 1
    # ---- new landmarks, initialised at the sampled pose
    for k in range(K):
        if not isnew[k]:
            continue
        if ml:
            c = n_lm[p]
            n_lm[p] += 1
        else:
            c = zcol[k]
        triangulate_world(Tn, Tbc, z[k], cam, Qz, mu_out[qb, k], P_out[qb, k])
        assoc_out[p, k] = c
        kind_out[qb, k] = 2
        cnt[p, c] = 1
        loglik += logp0
    logw[p] += loglik


@njit(cache=True, error_model="numpy")
def _commit(p, q, slot, cnt, mu, P, desc, src, ref, free, nfree, zid, zdesc, use_desc, existence,
            assoc_out, kind_out, mu_out, P_out):
    """Phase 2 for particle ``p`` (buffer row ``q``): write its buffered landmarks into the pool
    (copy-on-write: a slot shared with another particle is copied first, so the others keep
    reading the original), allocate its new landmarks and release those whose existence counter
    fell below 0 (a slot returns to the free stack only when no particle references it)."""
    K = assoc_out.shape[1]
    for k in range(K):
        kd = kind_out[q, k]
        if kd == 0:
            continue
        c = assoc_out[p, k]
        if kd == 1:
            s = _writable(p, c, slot, mu, P, desc, src, ref, free, nfree)
        else:
            s = _new_slot(free, nfree, ref)
            slot[p, c] = s
            src[s] = zid[k]
        for i in range(3):
            mu[s, i] = mu_out[q, k, i]
            for j in range(3):
                P[s, i, j] = P_out[q, k, i, j]
        if kd == 2 or use_desc:
            for i in range(desc.shape[1]):
                desc[s, i] = zdesc[k, i]
    if existence:
        for c in range(slot.shape[1]):
            if slot[p, c] >= 0 and cnt[p, c] < 0:
                release_column(p, c, slot, ref, free, nfree)


@njit(cache=True, error_model="numpy")
def _motion_factors(xi, R, D):
    """``(Exp(xi), chol(R))``: the nominal motion and the noise factor every particle uses."""
    Xi = np.empty((4, 4))
    se3_exp(xi, Xi)
    Lr = np.empty((D, D))
    cholesky_psd(R, Lr)
    return Xi, Lr


@njit(cache=True, error_model="numpy", parallel=True)
def fastslam_step(
    T, logw, slot, cnt, n_lm,
    mu, P, desc, src, ref, free, nfree,
    xi, R, noise, dof_idx,
    z, zcol, zid, zdesc,
    Qz, Tbc, cam, gates, opts,
    assoc_out,
):
    """One FastSLAM step for every particle (motion, association, proposal, map update, weights).

    Particles are processed in parallel (they only read the shared pool); the pool writes are
    then committed serially with copy-on-write.

    Parameters
    ----------
    T : (N, 4, 4) float64
        ``T_world_base`` per particle (updated in place to the new pose).
    logw : (N,) float64
        Log importance weights; this step's log-likelihood is added.
    slot, cnt : (N, C) int32
        Map table (pool index or -1) and existence counters.
    n_lm : (N,) int32
        Columns in use per particle (ML association appends new landmarks at ``n_lm[p]``).
    mu, P, desc, src, ref, free, nfree
        The shared landmark pool (see the module docstring). The caller guarantees at least
        ``N * K`` free slots and ``n_lm + K <= C``.
    xi : (6,) float64
        Nominal motion twist (``T <- T Exp(xi)``); zeros for the first frame.
    R : (D, D) float64
        Motion noise covariance of the right perturbation ``delta``.
    noise : (N, D) float64
        Standard normal draws: the motion noise (1.0) or the proposal sample (2.0).
    dof_idx : (D,) int64
        Twist components of the perturbation.
    z : (K, 3) float64
        Observations ``(u, v, d)``.
    zcol : (K,) int64
        Known association: the map column of each observation. Ignored for ML.
    zid : (K,) int64
        Source id of each observation, stored with new landmarks (-1 = unknown).
    zdesc : (K, W) uint8
        Observation descriptors (``W`` = the pool's descriptor width, possibly 0).
    Qz : (3, 3) float64
        Measurement noise covariance of ``(u, v, d)``.
    Tbc : (4, 4) float64
        ``T_base_cam``.
    cam : KernelCamera
        Camera, depth range and in-view test (named fields, see :data:`KernelCamera`).
    gates : KernelGates
        Association gates (:data:`KernelGates`).
    opts : KernelOptions
        ``version``, ``ml``, ``existence``, ``use_descriptors`` (:data:`KernelOptions`).
    assoc_out : (N, K) int64
        Output: the column each observation was associated with (new landmarks included), or -1
        when it was ignored.
    """
    N = T.shape[0]
    K = z.shape[0]
    D = dof_idx.shape[0]
    Xi, Lr = _motion_factors(xi, R, D)
    kind_out = np.zeros((N, K), dtype=np.int8)
    mu_out = np.empty((N, K, 3))
    P_out = np.empty((N, K, 3, 3))
    for p in prange(N):
        _particle_step(p, p, T, logw, slot, cnt, n_lm, mu, P, desc, Xi, Lr, R, noise, dof_idx, z, zcol,
                       zdesc, Qz, Tbc, cam, gates, opts, assoc_out, kind_out, mu_out, P_out)
    use_desc = opts.use_descriptors and zdesc.shape[1] > 0
    for p in range(N):
        _commit(p, p, slot, cnt, mu, P, desc, src, ref, free, nfree, zid, zdesc, use_desc,
                opts.existence, assoc_out, kind_out, mu_out, P_out)


@njit(cache=True, error_model="numpy")
def fastslam_step_serial(
    T, logw, slot, cnt, n_lm,
    mu, P, desc, src, ref, free, nfree,
    xi, R, noise, dof_idx,
    z, zcol, zid, zdesc,
    Qz, Tbc, cam, gates, opts,
    assoc_out,
):
    """:func:`fastslam_step` with the particles processed one after the other (same arithmetic,
    same result; cheaper than starting threads for a few particles).
    """
    N = T.shape[0]
    K = z.shape[0]
    D = dof_idx.shape[0]
    Xi, Lr = _motion_factors(xi, R, D)
    kind_out = np.zeros((1, K), dtype=np.int8)
    mu_out = np.empty((1, K, 3))
    P_out = np.empty((1, K, 3, 3))
    use_desc = opts.use_descriptors and zdesc.shape[1] > 0
    for p in range(N):
        # committing right away is exact: a shared slot is copied before it is written, so the
        # particles after p still read the values from before this step
        _particle_step(p, 0, T, logw, slot, cnt, n_lm, mu, P, desc, Xi, Lr, R, noise, dof_idx, z, zcol,
                       zdesc, Qz, Tbc, cam, gates, opts, assoc_out, kind_out, mu_out, P_out)
        _commit(p, 0, slot, cnt, mu, P, desc, src, ref, free, nfree, zid, zdesc, use_desc,
                opts.existence, assoc_out, kind_out, mu_out, P_out)


@njit(cache=True, error_model="numpy")
def low_variance_indices(w, r):
    """Low-variance (systematic) resampling, Probabilistic Robotics Table 4.4.

    ``w (N,)`` normalised weights, ``r`` a uniform draw in ``[0, 1/N)``; returns ``(N,)`` int64
    indices. Every particle ``i`` is drawn ``floor(N w_i)`` or ``ceil(N w_i)`` times.
    """
    N = w.shape[0]
    idx = np.empty(N, dtype=np.int64)
    c = w[0]
    i = 0
    for m in range(N):
        U = r + m / N
        while U > c and i < N - 1:
            i += 1
            c += w[i]
        idx[m] = i
    return idx


@njit(cache=True, error_model="numpy")
def resample_maps(idx, slot, cnt, n_lm, ref, free, nfree):
    """Replace the map table rows by ``slot[idx]`` sharing pool slots (reference counts updated,
    unreferenced slots freed). Returns the new ``(slot, cnt, n_lm)``."""
    N, C = slot.shape
    new_slot = np.empty_like(slot)
    new_cnt = np.empty_like(cnt)
    new_n = np.empty_like(n_lm)
    for p in range(N):
        q = idx[p]
        new_n[p] = n_lm[q]
        for c in range(C):
            s = slot[q, c]
            new_slot[p, c] = s
            new_cnt[p, c] = cnt[q, c]
            if s >= 0:
                ref[s] += 1
    for p in range(N):
        for c in range(C):
            s = slot[p, c]
            if s >= 0:
                ref[s] -= 1
                if ref[s] == 0:
                    free[nfree[0]] = s
                    nfree[0] += 1
    return new_slot, new_cnt, new_n
