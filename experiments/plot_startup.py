#!/usr/bin/python3
"""Plots a start-up history like the paper's Figs. 3-6: turbopump speed, combustion chamber
pressure, gas generator pressure and oxidizer pump exit pressure against time.
Usage: plot_startup.py HISTORY_CSV OUT_PNG [HISTORY_CSV LABEL]...  (Debian's python3-matplotlib)"""
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

import history_csv  # next to this script



def read(path):
    return history_csv.read(path, "plot_startup")


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    runs = [(argv[1], "nested")]
    extra = argv[3:]
    runs += [(extra[i], extra[i + 1]) for i in range(0, len(extra) - 1, 2)]
    panels = [("omega_rad_s", "turbopump speed (rad/s)", 1.0, "Fig. 3"),
              ("p_cc_Pa", "combustion chamber pressure (MPa)", 1e-6, "Fig. 4"),
              ("p_gg_Pa", "gas generator pressure (MPa)", 1e-6, "Fig. 5"),
              ("p_ox_pump_out_Pa", "oxidizer pump exit pressure (MPa)", 1e-6, "Fig. 6")]
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True)
    for path, label in runs:
        h = read(path)
        for ax, (col, title, k, fig_no) in zip(axes.flat, panels):
            ax.plot(h["t_s"], [v * k for v in h[col]], label=label, lw=1.4)
            ax.set_title(f"{title}  [paper {fig_no}]", fontsize=10)
            ax.grid(True, alpha=0.3)
    for ax in axes[1]:
        ax.set_xlabel("time (s)")
    if len(runs) > 1:
        axes[0][0].legend()
    fig.suptitle("RE-400 start-up from rest (lpesim)", fontsize=12)
    fig.tight_layout()
    fig.savefig(argv[2], dpi=110)


if __name__ == "__main__":
    main(sys.argv)
