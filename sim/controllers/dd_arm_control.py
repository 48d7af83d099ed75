"""Paper 003's three motion controllers for the 3-DOF DD arm (docs/models/p003_dd_arm.md (b)).

All three run once per controller sample Ts (1 ms [A]) on measured positions and
backward-difference velocities, and return the torque before the motor limits.

1. Computed torque (6)-(9) on an inexact model (no load knowledge):
       T = M_hat(theta) th_dd_C + h_hat + G_hat + F_hat(theta_d),
       th_dd_C = K_p e + K_v e_d + th_dd_r,                                       (7)
   e = theta_r - theta (5); F_hat is the measured friction (10).
2. CT-like adaptive FLS (18)-(29), decentralised per joint k:
       T_k = M_bar_kk th_dd_c_k + w_hat_k(theta_k, theta_d_k, th_dd_r_k),           (18)
       w_hat_k = P_k^T xi_k(x_k)                                                  (20)-(22)
       P_k <- P_k + alpha_k (a1_k e_k + a2_k e_d_k) xi_k   once per sample         (26)-(27)
   The sign of (26) is printed garbled ("-+"); the "+" with e = desired - actual raises
   the torque when the joint lags [R].  alpha is a per-sample increment [A/R].
3. Continuous sliding mode with a per-joint two-layer NN (30)-(57):
       sigma_k = K_p (theta - theta_r) + K_v (theta_d - theta_d_r)   (actual - desired) (56)
       T_k = -(M_hat_kk / K_v) [K_p (N_1 - theta_d_r) + K_v (N_2 - th_dd_r) + d sigma]  (55)
   with B~ = [0; +1/M_hat] [R] (the printed minus is inconsistent), so that
   sigma_d = -d sigma when N = Z = [theta_d; theta_dd - T / M_hat] (40).
   NN (43)-(46): inputs (theta, theta_d, theta_r - theta) [P], 5 hidden units
   g(net) = 1 - 2 / (1 + e^-net) (45), 2 linear outputs clipped to bounds [P/A].
   Learning per sample (57) + hidden backpropagation [P: "traditional BPG"]:
       err = d sigma + sigma_d  (= G (Z - N), (40); sigma_d by backward difference)
       dw_1j = eta_1 K_p err o_j,  dw_2j = eta_2 K_v err o_j,
       dw_jl = eta_h err (K_p w_1j + K_v w_2j) g'(net_j) v_l,  g' = -(1 - g^2) / 2.
   [A] not in the paper, switchable (``clamp_guard``, controller.clamp_guard): an output
   held at its clamp is not pushed further out (its update is skipped).

The kernel of sim/systems/dd_arm.py calls ``computed_torque`` for the whole arm and
``fuzzy_ct_joint`` / ``smnn_joint`` per joint, once per sample.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from adaptlab.sim.approximators.fuzzy import fls_output, rule_activations
from adaptlab.sim.plants.dd_arm import rnea

N_HIDDEN = 5  # [P] "best results were achieved with j = 5"
N_INPUT = 3  # [P] position, velocity, position error


@njit(cache=True, error_model="numpy")
def computed_torque(
    links_hat, arm_hat, d1, a2, g, b_hat, Lf_hat, friction_comp, q, v, qr, vr, ar, Kp, Kv,
    acc_c, tau, w,
) -> None:  # fmt: skip
    """CT (6)-(7) with the measured-friction model (10) on the controller's model.

    links_hat (3, 10), arm_hat (3,): the controller's (inexact) model, sim/plants/dd_arm.py
    layout; b_hat, Lf_hat : (3,) friction (10) [N m s/rad, N m]; friction_comp: add
    F_hat (off: the rigid-body part only); q, v : (3,) measured; qr, vr, ar : (3,)
    reference; Kp [1/s^2], Kv [1/s] : (3,); acc_c (3,) out: th_dd_C; tau (3,) out [N m];
    w : rnea scratch.
    """
    for k in range(3):
        acc_c[k] = Kp[k] * (qr[k] - q[k]) + Kv[k] * (vr[k] - v[k]) + ar[k]
    rnea(links_hat, arm_hat, d1, a2, g, q, v, acc_c, tau, w)
    for k in range(3):
        tau[k] += b_hat[k] * v[k] + Lf_hat[k] * np.sign(v[k])
    if not friction_comp:  # removed again rather than never added: the same numbers as before
        for k in range(3):
            tau[k] -= b_hat[k] * v[k] + Lf_hat[k] * np.sign(v[k])


@njit(cache=True, error_model="numpy")
def fuzzy_ct_joint(
    q, v, e, ed, ar, Mbar, Kp, Kv, P, n_rules, rules, X, sigma, b, alpha, a1, a2, adapt, mu, xi
):
    """One joint of the CT-like adaptive FLS (18)-(27); returns (T_k, w_hat_k, nominal).

    q, v [rad, rad/s]: measured; e, ed: theta_r - theta and its rate; ar: th_dd_r;
    Mbar [kg m^2]; Kp, Kv; P : (15,) consequents [N m], updated in place when ``adapt``
    (after the output: the increment acts from the next sample); rules (15, 3), n_rules,
    X (3,), sigma (3,), b: the rule base (sim/approximators/fuzzy.py); alpha, a1, a2:
    (26)-(27); mu (3, 3), xi (15,) scratch / out (xi = activations used this sample).
    """
    x = np.empty(3)
    x[0] = q
    x[1] = v
    x[2] = ar  # the reference acceleration stands in for the unknown actual one [P]
    rule_activations(x, rules, n_rules, X, sigma, b, mu, xi)
    w_hat = fls_output(P, xi, n_rules)
    nominal = Mbar * (Kp * e + Kv * ed + ar)
    if adapt:
        fe = a1 * e + a2 * ed  # (27)
        for r in range(n_rules):
            P[r] += alpha * fe * xi[r]
    return nominal + w_hat, w_hat, nominal


@njit(cache=True, inline="always")
def _g(net):
    """(45): 1 - 2 / (1 + e^-net), = -tanh(net / 2), written so that it never overflows."""
    return -np.tanh(0.5 * net)


@njit(cache=True, error_model="numpy")
def smnn_joint(
    q,
    v,
    qr,
    vr,
    ar,
    sigma,
    sigma_dot,
    Mhat,
    Kp,
    Kv,
    d,
    Wh,
    Wo,
    eta1,
    eta2,
    eta_h,
    N1_max,
    N2_max,
    learn,
    nn_on,
    clamp_guard,
    vin,
    o,
    N,
):
    """One joint of the SM + NN controller (55)-(57); returns T_k [N m].

    sigma, sigma_dot: (56) at this sample and its backward difference; Mhat, Kp, Kv, d:
    (55); Wh : (5, 3) hidden weights, Wo : (2, 5) output weights, updated in place when
    ``learn``; eta1, eta2, eta_h: rates of output neurons 1, 2 and the hidden layer;
    N1_max [rad/s], N2_max [rad/s^2]: output clamps [P/A]; nn_on False gives N = 0
    (plain continuous SM); clamp_guard [A]: skip an output's update that would push it
    further past its clamp (off: plain backpropagation, as printed); vin (3,), o (5,),
    N (2,) scratch / out (N = clipped outputs).
    """
    vin[0] = q
    vin[1] = v
    vin[2] = qr - q  # [P] joint-space position error
    for j in range(N_HIDDEN):
        net = 0.0
        for l in range(N_INPUT):
            net += Wh[j, l] * vin[l]
        o[j] = _g(net)
    raw1 = 0.0
    raw2 = 0.0
    for j in range(N_HIDDEN):
        raw1 += Wo[0, j] * o[j]
        raw2 += Wo[1, j] * o[j]
    N[0] = min(max(raw1, -N1_max), N1_max)
    N[1] = min(max(raw2, -N2_max), N2_max)
    if not nn_on:
        N[0] = 0.0
        N[1] = 0.0
    T = -(Mhat / Kv) * (Kp * (N[0] - vr) + Kv * (N[1] - ar) + d * sigma)  # (55)
    if learn and nn_on:
        err = d * sigma + sigma_dot  # = G (Z - N), (40)
        g1 = Kp * err
        g2 = Kv * err
        # [A] skip an output update that would push a clamped output further out.
        up1 = not (clamp_guard and ((raw1 >= N1_max and g1 > 0.0) or
                                    (raw1 <= -N1_max and g1 < 0.0)))  # fmt: skip
        up2 = not (clamp_guard and ((raw2 >= N2_max and g2 > 0.0) or
                                    (raw2 <= -N2_max and g2 < 0.0)))  # fmt: skip
        for j in range(N_HIDDEN):
            back = 0.0
            if up1:
                back += g1 * Wo[0, j]
            if up2:
                back += g2 * Wo[1, j]
            gprime = -0.5 * (1.0 - o[j] * o[j])
            dh = eta_h * back * gprime
            for l in range(N_INPUT):
                Wh[j, l] += dh * vin[l]
            if up1:
                Wo[0, j] += eta1 * g1 * o[j]
            if up2:
                Wo[1, j] += eta2 * g2 * o[j]
    return T


@njit(cache=True)
def max_abs_weight(P, Wh, Wo):
    """The largest |entry| of the adaptive parameters: the FLS consequents P (3, 15) and
    the NN weights Wh (3, 5, 3), Wo (3, 2, 5) (a divergence check)."""
    wmax = 0.0
    for j in range(3):
        for r in range(P.shape[1]):
            wmax = max(wmax, abs(P[j, r]))
        for a in range(N_HIDDEN):
            for b in range(N_INPUT):
                wmax = max(wmax, abs(Wh[j, a, b]))
            wmax = max(wmax, abs(Wo[j, 0, a]), abs(Wo[j, 1, a]))
    return wmax
