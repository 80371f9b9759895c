"""An independent reference for the error on the sliding surface, written from eq. (11) alone.

With the nominal model equal to the plant, FOSMC makes ds/dt = -K_s s, so s(t) = s(0) exp(-K_s t) with
s(0) = w(0) = de/dt(0). With y = de/dt - w(0) and the Taylor-start definitions of the controller
(D^(mu-1) e = D^q y, D^(mu-2) e = I^(1-q) y, q = mu - 2), eq. (11) becomes the Volterra equation

    y + alpha D^q y + beta I^(1-q) y + gamma I^1 sig(e)^(r/m) = w0 (exp(-K_s t) - 1),

and applying I^q:  alpha y = w0 I^q (exp(-K_s t) - 1) - I^q y - beta I^1 y - gamma I^(1+q) sig(e)^(r/m),
with e = e0 + w0 t + I^1 y. It is solved here by product-trapezoidal quadrature (Diethelm), a scheme
unrelated to the controller's Grunwald-Letnikov sums.
"""

import math

import numpy as np


def product_trapezoid_weights(a, n):
    """Weights c_j of I^a f(t_n) ~ h^a / Gamma(a + 2) sum_j c_j f(t_j), for j = 0..n (n >= 1)."""
    j = np.arange(n + 1, dtype=float)
    k = n - j
    c = (k + 1) ** (a + 1) - 2 * k ** (a + 1) + np.maximum(k - 1, 0) ** (a + 1)
    c[0] = (n - 1) ** (a + 1) - (n - a - 1) * n ** a
    c[n] = 1.0
    return c


def fractional_integral(a, f, h):
    """I^a f at every grid point, by product-trapezoidal quadrature."""
    out = np.zeros_like(f)
    scale = h ** a / math.gamma(a + 2)
    for n in range(1, f.size):
        out[n] = scale * product_trapezoid_weights(a, n) @ f[: n + 1]
    return out


def solve(e0, w0, alpha, beta, gamma, k_s, mu, exponent, stop, h):
    q = mu - 2.0
    n_steps = int(round(stop / h))
    t = np.arange(n_steps + 1) * h
    forcing = fractional_integral(q, w0 * (np.exp(-k_s * t) - 1.0), h)
    y = np.zeros(n_steps + 1)
    e = np.full(n_steps + 1, e0)
    sig = np.zeros(n_steps + 1)
    sig[0] = math.copysign(abs(e0) ** exponent, e0)
    scale_q = h ** q / math.gamma(q + 2)
    scale_1q = h ** (1 + q) / math.gamma(q + 3)
    for n in range(1, n_steps + 1):
        wq = product_trapezoid_weights(q, n)
        w1q = product_trapezoid_weights(1 + q, n)
        history_q = scale_q * (wq[:n] @ y[:n])
        history_sig = scale_1q * (w1q[:n] @ sig[:n])
        integral_y = h * (0.5 * y[0] + y[1:n].sum())
        guess = y[n - 1]
        for _ in range(50):
            e_n = e0 + w0 * t[n] + integral_y + 0.5 * h * guess
            s_n = math.copysign(abs(e_n) ** exponent, e_n)
            value = (forcing[n] - (history_q + scale_q * guess)
                     - beta * (integral_y + 0.5 * h * guess)
                     - gamma * (history_sig + scale_1q * s_n)) / alpha
            if abs(value - guess) <= 1e-14 * max(1.0, abs(value)):
                guess = value
                break
            guess = value
        y[n] = guess
        e[n] = e0 + w0 * t[n] + integral_y + 0.5 * h * guess
        sig[n] = math.copysign(abs(e[n]) ** exponent, e[n])
    return t, e
