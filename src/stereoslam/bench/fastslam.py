"""Benchmark suite ``fastslam``: accuracy, throughput and memory of FastSLAM 1.0/2.0 on Kalomiros and
Lygouras's room, against the PythonRobotics FastSLAM 1.0 peer run in the same process.

Scenario (the issue's): the landmark world of the 5.5 x 4.2 m room, the almost-circular path at
0.15 m/s, 2 rounds, observations at 10 Hz with 0.5 px pixel noise, 5 % wheel-odometry noise.

Peer: a faithful re-implementation of PythonRobotics ``SLAM/FastSLAM1/fast_slam1.py`` - one
Python ``Particle`` object per particle holding numpy landmark arrays, per-particle Python
loops for prediction, weighting, the landmark EKF (Cholesky update) and low-variance
resampling, 2-D range-bearing observations with known ids - on its own scenario (100 particles,
8 landmarks in range, dt = 0.1 s), because that is how it is used. The figure compared is
particle-observation updates per second.
"""

from __future__ import annotations

import math
import time

import numpy as np

from stereoslam.bench.harness import BenchContext, SuiteResult, peak_memory, time_call


# ----------------------------------------------------------------------------- the peer
class _PeerParticle:
    def __init__(self, n_lm, n_particle):
        self.w = 1.0 / n_particle
        self.x = 0.0
        self.y = 0.0
        self.yaw = 0.0
        self.lm = np.zeros((n_lm, 2))
        self.lmP = np.zeros((n_lm * 2, 2))


def _pi_2_pi(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


class PythonRoboticsFastSLAM1:
    """The per-particle-loop FastSLAM 1.0 of PythonRobotics (2-D range-bearing, known ids)."""

    Q = np.diag([3.0, np.deg2rad(10.0)]) ** 2
    R = np.diag([1.0, np.deg2rad(20.0)]) ** 2
    DT = 0.1

    def __init__(self, n_particle=100, seed=0):
        self.rng = np.random.default_rng(seed)
        self.n = n_particle
        self.rfid = np.array([[10.0, -2.0], [15.0, 10.0], [15.0, 15.0], [10.0, 20.0], [3.0, 15.0],
                              [-5.0, 20.0], [-5.0, 5.0], [-10.0, 15.0]])
        self.particles = [_PeerParticle(len(self.rfid), n_particle) for _ in range(n_particle)]
        self.x_true = np.zeros((3, 1))
        self.updates = 0

    def motion(self, x, u):
        B = np.array([[self.DT * math.cos(x[2, 0]), 0], [self.DT * math.sin(x[2, 0]), 0], [0.0, self.DT]])
        x = np.eye(3) @ x + B @ u
        x[2, 0] = _pi_2_pi(x[2, 0])
        return x

    def observe(self, u):
        self.x_true = self.motion(self.x_true, u)
        z = np.zeros((3, 0))
        for i in range(len(self.rfid)):
            dx = self.rfid[i, 0] - self.x_true[0, 0]
            dy = self.rfid[i, 1] - self.x_true[1, 0]
            d = math.hypot(dx, dy)
            ang = _pi_2_pi(math.atan2(dy, dx) - self.x_true[2, 0])
            if d <= 20.0:
                zn = d + self.rng.normal() * 0.09
                zi = np.array([zn, _pi_2_pi(ang + self.rng.normal() * 0.0012), i]).reshape(3, 1)
                z = np.hstack((z, zi))
        ud = np.array([u[0, 0] + self.rng.normal() * 0.25, u[1, 0] + self.rng.normal() * 0.03 + 0.01]).reshape(2, 1)
        return z, ud

    def predict(self, u):
        for p in self.particles:
            px = np.array([[p.x], [p.y], [p.yaw]])
            ud = u + (self.rng.standard_normal((1, 2)) @ self.R).T
            px = self.motion(px, ud)
            p.x, p.y, p.yaw = px[0, 0], px[1, 0], px[2, 0]

    def jacobians(self, p, xf, Pf):
        dx = xf[0, 0] - p.x
        dy = xf[1, 0] - p.y
        d2 = dx**2 + dy**2
        d = math.sqrt(d2)
        zp = np.array([[d, _pi_2_pi(math.atan2(dy, dx) - p.yaw)]]).T
        Hv = np.array([[-dx / d, -dy / d, 0.0], [dy / d2, -dx / d2, -1.0]])
        Hf = np.array([[dx / d, dy / d], [-dy / d2, dx / d2]])
        Sf = Hf @ Pf @ Hf.T + self.Q
        return zp, Hv, Hf, Sf

    def add_lm(self, p, z):
        r, b, i = z[0], z[1], int(z[2])
        s, c = math.sin(_pi_2_pi(p.yaw + b)), math.cos(_pi_2_pi(p.yaw + b))
        p.lm[i] = (p.x + r * c, p.y + r * s)
        G = np.array([[c, -r * s], [s, r * c]])
        p.lmP[2 * i:2 * i + 2] = G @ self.Q @ G.T

    def weight(self, p, z):
        i = int(z[2])
        xf = p.lm[i].reshape(2, 1)
        Pf = p.lmP[2 * i:2 * i + 2]
        zp, _, _, Sf = self.jacobians(p, xf, Pf)
        dz = z[0:2].reshape(2, 1) - zp
        dz[1, 0] = _pi_2_pi(dz[1, 0])
        invS = np.linalg.inv(Sf)
        return math.exp(-0.5 * (dz.T @ invS @ dz).item()) / (2.0 * math.pi * math.sqrt(np.linalg.det(Sf)))

    def update_lm(self, p, z):
        i = int(z[2])
        xf = p.lm[i].reshape(2, 1)
        Pf = p.lmP[2 * i:2 * i + 2]
        zp, _, Hf, _ = self.jacobians(p, xf, Pf)
        dz = z[0:2].reshape(2, 1) - zp
        dz[1, 0] = _pi_2_pi(dz[1, 0])
        PHt = Pf @ Hf.T
        S = Hf @ PHt + self.Q
        S = (S + S.T) * 0.5
        SChol = np.linalg.cholesky(S).T
        SCholInv = np.linalg.inv(SChol)
        W1 = PHt @ SCholInv
        W = W1 @ SCholInv.T
        p.lm[i] = (xf + W @ dz).ravel()
        p.lmP[2 * i:2 * i + 2] = Pf - W1 @ W1.T

    def update(self, z):
        for iz in range(z.shape[1]):
            for p in self.particles:
                if abs(p.lm[int(z[2, iz]), 0]) <= 0.01:
                    self.add_lm(p, z[:, iz])
                else:
                    p.w *= self.weight(p, z[:, iz])
                    self.update_lm(p, z[:, iz])
                self.updates += 1

    def resample(self):
        sw = sum(p.w for p in self.particles)
        for p in self.particles:
            p.w = p.w / sw if sw > 0 else 1.0 / self.n
        pw = np.array([p.w for p in self.particles])
        if 1.0 / (pw @ pw) < self.n / 1.5:
            wcum = np.cumsum(pw)
            base = np.arange(self.n) / self.n
            rid = base + self.rng.random(self.n) / self.n
            inds, ind = [], 0
            for ip in range(self.n):
                while ind < self.n - 1 and rid[ip] > wcum[ind]:
                    ind += 1
                inds.append(ind)
            old = self.particles[:]
            for i, j in enumerate(inds):
                # the original copies by reference here (the shared-map bug); copy to stay correct
                self.particles[i].x, self.particles[i].y = old[j].x, old[j].y
                self.particles[i].yaw = old[j].yaw
                self.particles[i].lm = old[j].lm.copy()
                self.particles[i].lmP = old[j].lmP.copy()
                self.particles[i].w = 1.0 / self.n

    def step(self):
        u = np.array([[1.0], [0.1]])
        z, ud = self.observe(u)
        self.predict(ud)
        self.update(z)
        self.resample()


def run_peer(n_particle=100, n_steps=30, seed=0) -> dict:
    peer = PythonRoboticsFastSLAM1(n_particle, seed)
    peer.step()  # warm-up (landmark initialisation)
    u0 = peer.updates
    t0 = time.perf_counter()
    for _ in range(n_steps):
        peer.step()
    dt = time.perf_counter() - t0
    return {"ms_per_step": 1e3 * dt / n_steps, "updates_per_s": (peer.updates - u0) / dt,
            "obs_per_step": (peer.updates - u0) / n_steps / n_particle}


# ----------------------------------------------------------------------------- the suite
def run(ctx: BenchContext) -> SuiteResult:
    from stereoslam.sim.landmark_world import LandmarkWorldConfig, make_landmark_world, room_scenario
    from stereoslam.slam.fastslam.evaluate import evaluate_fastslam
    from stereoslam.slam.fastslam.filter import FastSLAMConfig, run_fastslam

    res = SuiteResult("fastslam")
    log = room_scenario(rounds=2, seed=0) if not ctx.quick else room_scenario(n_frames=300, seed=0)
    run_fastslam(room_scenario(n_frames=5), FastSLAMConfig(n_particles=2))  # compile
    for v in (1, 2):
        run_fastslam(room_scenario(n_frames=5), FastSLAMConfig(n_particles=2, version=v, association="ml"))
    obs_per_frame = log.n_observations / len(log)
    particles = (10,) if ctx.quick else (10, 100)
    for n in particles:
        for version in (1, 2):
            for assoc in ("known", "ml"):
                cfg = FastSLAMConfig(n_particles=n, version=version, association=assoc, keep_history=True)
                r = run_fastslam(log, cfg)
                a = evaluate_fastslam(r, log)
                res.add(f"room {n}p v{version} {assoc}", ate_cm=round(100 * a.ate_mean, 2),
                        ate_best_cm=round(100 * a.ate_best, 2), map_rmse_cm=round(100 * a.map_rmse, 2),
                        landmarks=a.n_map, true_seen=a.n_true_seen,
                        ms_per_step=round(1e3 * r.elapsed_s / len(log), 3),
                        updates_per_s=round(r.updates_per_s), resamples=r.n_resamples)
    # seeds: the 10-particle 2.0 targets over 3 seeds
    if not ctx.quick:
        for assoc in ("known", "ml"):
            ates, maps = [], []
            for seed in (1, 2, 3):
                lg = room_scenario(rounds=2, seed=seed)
                a = evaluate_fastslam(run_fastslam(lg, FastSLAMConfig(n_particles=10, association=assoc)), lg)
                ates.append(a.ate_mean)
                maps.append(a.map_rmse)
            res.add(f"room 10p v2 {assoc} seeds 1-3 (worst)", ate_cm=round(100 * max(ates), 2),
                    map_rmse_cm=round(100 * max(maps), 2))
    # throughput: 1000 particles, ~30 observations per frame (denser walls)
    dense = make_landmark_world(LandmarkWorldConfig(n_wall=240))
    tlog = room_scenario(n_frames=40 if ctx.quick else 100, seed=0, world=dense)
    tobs = tlog.n_observations / len(tlog)
    n_big = 1000
    thr = {}
    for version in (1, 2):
        for parallel in (False, True):
            cfg = FastSLAMConfig(n_particles=n_big, version=version, keep_history=False, parallel=parallel)
            holder = {}

            def go(cfg=cfg, holder=holder):
                holder["r"] = run_fastslam(tlog, cfg)

            tm = time_call(go, repeat=max(1, ctx.n_repeat // 3), warmup=1)
            r = holder["r"]
            ups = r.n_updates / (tm.median_ms / 1e3)
            thr[(version, parallel)] = ups
            res.add(f"throughput {n_big}p v{version} known {'2 threads' if parallel else '1 thread'}",
                    obs_per_frame=round(tobs, 1), ms_per_step=round(tm.median_ms / len(tlog), 2),
                    updates_per_s=round(ups), keeps_10hz=bool(tm.median_ms / len(tlog) < 100.0))
    # memory: 100 particles, 1.0 (resamples nearly every frame), map sharing
    mcfg = FastSLAMConfig(n_particles=100, version=1, keep_history=False)
    holder = {}
    mem = peak_memory(lambda: holder.setdefault("r", run_fastslam(log, mcfg)))
    r = holder["r"]
    res.add("memory 100p v1 known", traced_mib=mem["traced_mib"], rss_mib=mem["rss_mib"],
            ekf_slots_max=int(r.slots_in_use.max()), landmark_refs_max=int(r.landmark_refs.max()),
            shared_fraction=round(1 - r.slots_in_use.max() / r.landmark_refs.max(), 3))
    # the whole image chain: rendered room -> Shi-Tomasi corners -> sparse census disparity ->
    # FastSLAM 2.0 with ML association and 10 particles
    from stereoslam.io.sources import open_source
    from stereoslam.slam.fastslam.frames import observations_from_frames

    spec = "sim:room?frames=40" if ctx.quick else "sim:room?rounds=2"
    t0 = time.perf_counter()
    clog = observations_from_frames(open_source(spec))
    chain_s = time.perf_counter() - t0
    for version in (1, 2):
        r = run_fastslam(clog, FastSLAMConfig(n_particles=10, version=version, association="ml"))
        a = evaluate_fastslam(r, clog)
        res.add(f"images {spec} 10p v{version} ml", ate_cm=round(100 * a.ate_mean, 2),
                ate_best_cm=round(100 * a.ate_best, 2), landmarks=a.n_map,
                obs_per_frame=round(clog.n_observations / len(clog), 1),
                chain_ms_per_frame=round(1e3 * chain_s / len(clog), 1),
                ms_per_step=round(1e3 * r.elapsed_s / len(clog), 3))
    # the peer, same process
    peer = run_peer(100, n_steps=10 if ctx.quick else 30)
    res.add("peer PythonRobotics FastSLAM1 100p", ms_per_step=round(peer["ms_per_step"], 2),
            updates_per_s=round(peer["updates_per_s"]), obs_per_frame=round(peer["obs_per_step"], 1))
    for (version, parallel), ups in thr.items():
        name = f"updates_per_s 1000p v{version} {'2 threads' if parallel else '1 thread'} / peer"
        res.ratios[name] = round(ups / peer["updates_per_s"], 1)
    res.notes.append(
        f"room scenario: {len(log)} frames, {obs_per_frame:.1f} observations/frame, "
        "0.5 px noise, 5 % wheel noise; ATE/map RMSE after rigid alignment (no scale)."
    )
    import os

    res.notes.append(f"load average at the end: {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs "
                     "(the machine is shared; absolute speeds drift, the ratios are same-run)")
    res.notes.append("peer: re-implementation of PythonRobotics fast_slam1.py (per-particle Python "
                     "loops, 2-D range-bearing, 8 landmarks), resampling fixed to copy maps.")
    return res
