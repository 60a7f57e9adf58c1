#!/usr/bin/python3
"""PI gains for [controller] from `lpesim linearize` output (A, B, C, D of the engine about its
design point, input rv.opening, first output p_cc_Pa), and the loop's crossover and phase margin.

Method (model/controller.hpp): the PI zero Ki/Kp = a cancels the slowest plant pole a (the
turbopump); Kp is then set so that the loop L = C_PI G S H Z crosses 0 dB at wc, with G the
linear model's exact frequency response (not its first-order approximation), S the sensor lag,
H the actuator lag and Z = exp(-s Ts / 2) the zero-order hold. Prints Kp, Ki, the crossover and
the phase margin. Pure Python (no numpy on the target machine).

usage: control_design.py LIN_DIR WC_RAD_S TS_S SENSOR_TAU_S ACTUATOR_TAU_S [ZERO_FACTOR]
(ZERO_FACTOR: the PI zero at this multiple of a; default 1, the cancellation)
"""
import cmath
import csv
import json
import math
import sys


def read(path):
    with open(path) as f:
        return [[float(v) for v in row] for row in csv.reader(f) if row]


def solve(M, b):  # complex Gaussian elimination with partial pivoting
    n = len(M)
    M = [row[:] + [b[i]] for i, row in enumerate(M)]
    for k in range(n):
        p = max(range(k, n), key=lambda i: abs(M[i][k]))
        M[k], M[p] = M[p], M[k]
        for i in range(k + 1, n):
            f = M[i][k] / M[k][k]
            for j in range(k, n + 1):
                M[i][j] -= f * M[k][j]
    x = [0j] * n
    for i in reversed(range(n)):
        x[i] = (M[i][n] - sum(M[i][j] * x[j] for j in range(i + 1, n))) / M[i][i]
    return x


def main():
    d, wc, Ts, ts, ta = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5])
    A, B, C, D = (read(f"{d}/{n}.csv") for n in "ABCD")
    lin = json.load(open(f"{d}/linearization.json"))
    a = -max(p[0] for p in lin["poles_re_im"])  # slowest pole (all are stable)
    z = a * (float(sys.argv[6]) if len(sys.argv) > 6 else 1.0)  # the PI zero
    n = len(A)

    def G(w):
        s = 1j * w
        M = [[(s if i == j else 0) - A[i][j] for j in range(n)] for i in range(n)]
        x = solve(M, [complex(B[i][0]) for i in range(n)])
        return sum(C[0][i] * x[i] for i in range(n)) + D[0][0]

    def lags(w):
        s = 1j * w
        return cmath.exp(-s * Ts / 2) / ((1 + s * ts) * (1 + s * ta))

    def loop(w, kp):
        return kp * (1 + z / (1j * w)) * G(w) * lags(w)

    kp = 1.0 / abs(loop(wc, 1.0))
    ki = kp * z
    pm = 180.0 + math.degrees(cmath.phase(loop(wc, kp)))
    # the actual crossover: bisection on |L| = 1 around wc
    lo, hi = wc / 10, wc * 10
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if abs(loop(mid, kp)) > 1 else (lo, mid)
    # gain margin: where the phase first falls through -180 deg (log sweep upward from wc)
    gm, wg, w, prev = None, None, wc, cmath.phase(loop(wc, kp))
    while w < 1e5:
        w *= 1.01
        ph = cmath.phase(loop(w, kp))
        if prev < 0 < ph:  # wrapped from -180 to +180
            gm, wg = -20 * math.log10(abs(loop(w, kp))), w
            break
        prev = ph
    print(f"slow pole a = {a:.4f} rad/s, PI zero {z:.4f} rad/s, |G(0)| = {abs(G(1e-9)):.4e} Pa per unit opening, |G(j wc)| = {abs(G(wc)):.4e}")
    print(f"kp_1_Pa = {kp:.4e}, ki_1_Pa_s = {ki:.4e}, crossover {lo:.3f} rad/s, phase margin {pm:.1f} deg, "
          f"gain margin " + (f"{gm:.1f} dB at {wg:.1f} rad/s" if gm is not None else "infinite (no -180 deg crossing below 1e5 rad/s)"))


if __name__ == "__main__":
    main()
