"""Speed of the paper-004 closed loop (mobile manipulator + ANNC), measured in one run.

    python bench/speed_p004.py [--duration 10] [--numpy-duration 0.05]

(a) the compiled simulator: the 10 s headless run (10 000 rows of 2 steps of 0.5 ms, velocity
    feedback implicit: the default) for the literal ANNC, the normalised ANNC and the network
    off, and the explicit scheme at 20 steps of 50 us that the default replaces;
(b) a plain per-step Python/numpy loop of the same closed loop (pinocchio crba,
    nonLinearEffects and frame Jacobian per step, numpy network), run for a short
    ``--numpy-duration`` and scaled to 10 s (it is linear in the number of steps).
Prints JSON with wall times [s] and the ratio numpy / compiled.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
import pinocchio as pin  # noqa: E402

from adaptlab.sim.controllers.annc import annc_inputs, procrustes_null_basis  # noqa: E402
from adaptlab.sim.plants.mobile_manipulator import build_model, s_bar, s_bar_dot_qdot  # noqa: E402
from adaptlab.sim.simulate import run  # noqa: E402
from adaptlab.sim.systems.mobile_manipulator import MobileManipulatorSimulation  # noqa: E402

CASES = {
    "annc_literal": {},
    "annc_normalised": {"controller.inputs": "normalised", "controller.Gamma": 1.0},
    "network_off": {"controller.nn": False},
}


def numpy_loop(sim: MobileManipulatorSimulation, duration: float) -> np.ndarray:
    """The closed loop of sim/systems/mobile_manipulator.py, one Python step at a time."""
    model, fid = build_model(sim.plant)
    data = model.createData()
    geom = sim._model[5]
    names = ("KP", "KI", "K", "Lambda", "Gamma", "phi_b")
    kp, ki, k, lam, gamma, phi = (sim.get(f"controller.{n}") for n in names)
    use_nn, norm = sim.get("controller.nn"), sim.get("controller.inputs") == "normalised"
    zeta, qdot, xal, N, int_r = (
        sim.zeta.copy(),
        sim.qdot.copy(),
        np.zeros(2),
        sim.N.copy(),
        np.zeros(5),
    )
    W, th, wo, to = (a.copy() for a in (sim.W_ih, sim.th_h, sim.w_ho, sim.th_o))
    h, sub = sim.h, sim.substeps
    n = int(round(duration / h))
    t = np.arange(n) * h
    xd, xdd, xddd = sim.reference.evaluate(t)
    F_all = sim.force.evaluate(t)
    S = np.empty((8, 5))
    sdq = np.empty(8)
    x_in = np.zeros(28)
    h_hat = np.zeros(5)
    out = np.empty((n, 5))
    for m in range(n):
        s_bar(geom, zeta, S)
        pin.computeJointJacobians(model, data, zeta)
        pin.updateFramePlacements(model, data)
        x = data.oMf[fid].translation
        J = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3] @ S
        N = procrustes_null_basis(J, N)
        e = np.concatenate([x - xd[m], xal])
        r = np.concatenate([J @ qdot - xdd[m], N.T @ qdot]) + lam * e
        if use_nn and m % sub == 0:
            xEd = np.concatenate([xd[m], [0, 0]])
            annc_inputs(norm, zeta, qdot, xEd, np.concatenate([xdd[m], [0, 0]]),
                        np.concatenate([xddd[m], [0, 0]]), sim.p0, x_in)  # fmt: skip
            s = np.tanh(np.einsum("i,kij->kj", x_in, W) + th)
            h_hat = np.sum(wo * s, axis=1) + to
            g = -gamma * h * sub * r
            delta = g[:, None] * wo * (1 - s * s)
            wo += g[:, None] * s
            to += g
            th += delta
            W += x_in[None, :, None] * delta[:, None, :]
        u = h_hat - kp * r - ki * int_r - k * np.clip(r / phi, -1, 1)
        tau = J.T @ u[:3] + N @ u[3:]
        H = pin.crba(model, data, zeta)
        H = np.triu(H) + np.triu(H, 1).T
        s_bar_dot_qdot(geom, zeta, qdot, sdq)
        b = S.T @ (H @ sdq + pin.nonLinearEffects(model, data, zeta, S @ qdot))
        qdd = np.linalg.solve(S.T @ H @ S, tau + J.T @ F_all[m] - b)
        int_r += h * r
        qdot = qdot + h * qdd
        zeta = zeta + h * (S @ qdot)
        xal = xal + h * (N.T @ qdot)
        out[m] = e
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--numpy-duration", type=float, default=0.05)
    a = ap.parse_args()
    MobileManipulatorSimulation().step(1)  # load the compiled kernel from the cache
    report = {"duration_s": a.duration, "row_s": 1e-3, "compiled_wall_s": {}}
    for name, kw in CASES.items():
        sim = MobileManipulatorSimulation(values=kw)
        t0 = time.perf_counter()
        res = run(sim, a.duration)
        report["compiled_wall_s"][name] = round(time.perf_counter() - t0, 3)
        assert res.diverged is None
    explicit = {"substeps": 20, "implicit_feedback": False}
    sim = MobileManipulatorSimulation(values=CASES["annc_normalised"], **explicit)
    t0 = time.perf_counter()
    run(sim, a.duration)
    report["compiled_wall_s"]["annc_normalised_explicit_50us"] = round(time.perf_counter() - t0, 3)
    # The numpy twin is the explicit scheme at h = 50 us: compare it with that.
    sim = MobileManipulatorSimulation(values=CASES["annc_normalised"], **explicit)
    t0 = time.perf_counter()
    e_np = numpy_loop(sim, a.numpy_duration)
    wall_np = time.perf_counter() - t0
    e_nb = run(MobileManipulatorSimulation(values=CASES["annc_normalised"], **explicit),
               a.numpy_duration).signals["e"]  # fmt: skip
    scaled = wall_np * a.duration / a.numpy_duration
    report["numpy_loop"] = {
        "simulated_s": a.numpy_duration,
        "wall_s": round(wall_np, 3),
        "per_step_us": round(1e6 * wall_np / len(e_np), 1),
        "scaled_to_duration_s": round(scaled, 1),
        "max_row_difference_vs_compiled_m": float(np.abs(e_np[::20] - e_nb).max()),
    }
    report["ratio_numpy_over_compiled"] = round(
        scaled / report["compiled_wall_s"]["annc_normalised"], 1
    )
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
