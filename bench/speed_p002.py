"""Speed of the paper-002 closed loop (flexible link) against a plain numpy loop.

    python bench/speed_p002.py [--duration 90] [--numpy-duration 10]

Times the full headless 90 s sine run (q_d = 0.05 sin(pi t); 180 000 RK4 steps of
5e-4 s, the controller every 5 ms) of PD, PID and PD + NN, with and without the extra
friction, after a warm-up call (compile or cache load). The baseline is the same closed
loop written as a plain per-step Python/numpy loop (below); it runs ``--numpy-duration``
seconds of simulated time and its wall time is scaled linearly to the full duration
(per-step cost is constant). It also prints how far the baseline's hub angle is from the
compiled one (the two are the same algorithm, so this is rounding only).
Prints JSON with wall times [s] and ratios.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from adaptlab.sim.controllers.flexible_link_control import slopes  # noqa: E402
from adaptlab.sim.plants.flexible_link import FlexibleLinkParams, system_matrices  # noqa: E402
from adaptlab.sim.simulate import run  # noqa: E402
from adaptlab.sim.systems.flexible_link import TABLE, FlexibleLinkSimulation  # noqa: E402


def numpy_loop(duration: float, extra: bool = False) -> np.ndarray:
    """The PD + NN loop of sim/systems/flexible_link.py, per step in numpy; hub angle (T,)."""
    p = FlexibleLinkParams()
    Kv, Lam, F, G, kappa, Kz, Zm, alpha = (TABLE.default(f"controller.{k}") for k in
                                           ("Kv", "Lambda", "F", "G", "kappa", "Kz", "Zm", "alpha"))
    KpF = TABLE.default("controller.KpF")
    M, D, K = system_matrices(p)
    Minv = np.linalg.inv(M)
    dt, sub, every = 1e-3, 2, 5
    h, Ts, L = dt / sub, dt * every, p.length
    k_slope = slopes(alpha)
    W, V = np.zeros((11, 1)), np.zeros((6, 10))
    dWp, dVp = np.zeros_like(W), np.zeros_like(V)
    x = np.zeros(8)
    prev = np.zeros(3)
    u = 0.0
    n = int(round(duration / dt))
    q = np.empty(n)

    def rhs(x, torque):
        f = p.b_h * x[4] + p.F_c * math.tanh(x[4] / p.eps_v)
        if extra:
            f += p.F_e * math.tanh(x[4] / p.eps_v) + 0.5 * p.F_e * x[4]
        g = -D @ x[4:] - K @ x[:4]
        g[0] += torque - f
        return np.concatenate([x[4:], Minv @ g])

    def net(W, V, xb):
        z = V.T @ xb
        s = 1.0 / (1.0 + np.exp(-k_slope * z))
        return z, np.concatenate([[1.0], s]), k_slope * s * (1.0 - s)

    for k in range(n):
        t = k * dt
        qd, qdd, qddd = 0.05 * math.sin(math.pi * t), 0.05 * math.pi * math.cos(math.pi * t), 0.0
        qddd = -0.05 * math.pi**2 * math.sin(math.pi * t)
        if k % every == 0:
            meas = np.array([x[0], x[1] / L, x[2] / L])
            if k == 0:
                prev = meas.copy()
            vel = (meas - prev) / Ts
            prev = meas
            e = qd - meas[0]
            r = (qdd - vel[0]) + Lam * e
            xb = np.array([1.0, e, qdd - vel[0], qd, qdd, qddd])
            z, sb, ds = net(W, V, xb)
            sig_vx = np.concatenate([[0.0], ds * z])
            dW = F * (sb - sig_vx)[:, None] * r - kappa * abs(r) * F * W
            dV = G * np.outer(xb, ds * W[1:, 0] * r) - kappa * abs(r) * G * V
            W = W + 0.5 * Ts * (dW + dWp)
            V = V + 0.5 * Ts * (dV + dVp)
            dWp, dVp = dW, dV
            _, sb, _ = net(W, V, xb)
            h_hat = float(W[:, 0] @ sb)
            z_norm = math.sqrt(np.sum(W**2) + np.sum(V**2))
            u_bar = h_hat + Kv * r + Kz * (z_norm + Zm) * r
            u = u_bar - (KpF[0] * meas[1] + KpF[1] * meas[2])
        q[k] = x[0]
        for _ in range(sub):
            k1 = rhs(x, p.K_a * u)
            k2 = rhs(x + 0.5 * h * k1, p.K_a * u)
            k3 = rhs(x + 0.5 * h * k2, p.K_a * u)
            k4 = rhs(x + h * k3, p.K_a * u)
            x = x + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    return q


def _best_of(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=90.0)
    ap.add_argument("--numpy-duration", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()

    def make(kind, extra):
        return FlexibleLinkSimulation(kind, controller=kind, values={"friction.extra": extra})

    t0 = time.perf_counter()
    run(make("nn", False), 0.01)
    warmup = time.perf_counter() - t0
    out = {"duration_s": a.duration, "warmup_s": warmup, "compiled_s": {}}
    for kind in ("pd", "pid", "nn"):
        for extra in (False, True):
            key = f"{kind}{'_extra_friction' if extra else ''}"
            out["compiled_s"][key] = _best_of(
                lambda k=kind, x=extra: run(make(k, x), a.duration), a.repeats
            )
    out["all_six_runs_s"] = sum(out["compiled_s"].values())

    t0 = time.perf_counter()
    q_np = numpy_loop(a.numpy_duration)
    t_np = time.perf_counter() - t0
    q_nb = run(make("nn", False), a.numpy_duration).signals["q"][:, 0]
    out["numpy_loop_s_measured"] = t_np
    out["numpy_loop_simulated_s"] = a.numpy_duration
    out["numpy_loop_s_scaled_to_duration"] = t_np * a.duration / a.numpy_duration
    out["speedup_nn_vs_numpy"] = out["numpy_loop_s_scaled_to_duration"] / out["compiled_s"]["nn"]
    out["numpy_vs_compiled_max_abs_q_rad"] = float(np.max(np.abs(q_np - q_nb)))
    out["steps_per_s_nn"] = a.duration / 5e-4 / out["compiled_s"]["nn"]
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
