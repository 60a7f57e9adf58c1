"""Bode plot of a linear model written by `lpesim linearize`: DIR/bode.png.

Usage: /usr/bin/python3 experiments/plot_bode.py DIR
G(jw) = C (jw I - A)^-1 B + D for every input-output pair, magnitude normalised by the DC gain
where it is nonzero, phase in degrees.
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def load(path):
    rows = [line for line in open(path).read().splitlines() if line.strip()]
    return np.array([[float(v) for v in r.split(",")] for r in rows]) if rows else np.zeros((0, 0))


def main(d):
    info = json.load(open(f"{d}/linearization.json"))
    A, B, C, D = (load(f"{d}/{n}.csv") for n in "ABCD")
    ns, nu, no = A.shape[0], len(info["inputs"]), len(info["outputs"])
    B, C, D = B.reshape(ns, nu), C.reshape(no, ns), D.reshape(no, nu)
    w = np.logspace(-1, 4, 400)  # rad/s
    G = np.array([C @ np.linalg.solve(1j * wk * np.eye(ns) - A, B) + D for wk in w])
    fig, (am, ph) = plt.subplots(2, 1, sharex=True, figsize=(7, 6))
    for o in range(no):
        for i in range(nu):
            g = G[:, o, i]
            dc = abs(g[0]) if abs(g[0]) > 0 else 1.0
            label = f"{info['inputs'][i]} -> {info['outputs'][o]}"
            am.semilogx(w, 20 * np.log10(np.abs(g) / dc), label=label)
            ph.semilogx(w, np.degrees(np.unwrap(np.angle(g))), label=label)
    am.set_ylabel("|G| / |G(0)| (dB)")
    ph.set_ylabel("phase (deg)")
    ph.set_xlabel("frequency (rad/s)")
    am.set_title(f"linear model about t = {info['t_s']:.3g} s ({ns} states)")
    am.legend(fontsize=7)
    for a in (am, ph):
        a.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(f"{d}/bode.png", dpi=110)


if __name__ == "__main__":
    main(sys.argv[1])
