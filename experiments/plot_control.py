#!/usr/bin/python3
"""The setpoint study of the chamber-pressure controller (the paper's Fig. 7) from histories of
`lpesim run model/engines/re400_pc_control.toml`: a plot of normalised p_cc (p / nominal) and its
setpoint against normalised time (t / t_end), the valve opening below, and a table per setpoint
step: overshoot, settling time to within 0.5 %, steady error (mean over the last 0.2 s of the
hold), written as Markdown and CSV.

A step is where the held setpoint (column p_<chamber>_setpoint_Pa) changes, plus the closing of
the loop (--start S); each lasts to the next step or the end of the run. Overshoot: the largest
excursion past the new setpoint in the step's direction, in % of the step (0 if none); for the
loop closing, the step is from p at S to the setpoint.

usage: plot_control.py HISTORY_CSV OUT_PNG OUT_TABLE_MD OUT_TABLE_CSV --nominal P_PA --start S
       [--chamber cc] [--valve rv] [--label TEXT] [HISTORY_CSV LABEL]...   (python3-matplotlib)
"""
import argparse
import csv
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt

import history_csv  # next to this script



def read(path):
    return history_csv.read(path, "plot_control")


def steps(h, pcol, scol, start):
    t, p, s = h["t_s"], h[pcol], h[scol]
    i0 = next(i for i, v in enumerate(t) if v >= start)
    marks = [i0] + [i for i in range(i0 + 1, len(t)) if s[i] != s[i - 1]]
    out = []
    for k, a in enumerate(marks):
        b = marks[k + 1] if k + 1 < len(marks) else len(t)
        sp = s[b - 1]
        before = p[a] if k == 0 else s[a - 1]
        d = sp - before
        over = max(((v - sp) if d > 0 else (sp - v)) for v in p[a:b])
        overshoot = 100.0 * max(over, 0.0) / abs(d) if d != 0 else 0.0
        outside = [i for i in range(a, b) if abs(p[i] - sp) > 0.005 * sp]
        settled = not outside or outside[-1] < b - 1
        settle = (t[outside[-1] + 1] - t[a]) if outside and settled else (0.0 if not outside else float("nan"))
        tail = [i for i in range(a, b) if t[i] >= t[b - 1] - 0.2]
        err = 100.0 * sum((p[i] - sp) / sp for i in tail) / len(tail)
        out.append({"t_step_s": t[a], "from_Pa": before, "setpoint_Pa": sp, "overshoot_pct": overshoot,
                    "settling_s": settle, "steady_error_pct": err, "hold_s": t[b - 1] - t[a]})
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.replace("%", "%%"), formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("history"); ap.add_argument("png"); ap.add_argument("md"); ap.add_argument("csv")
    ap.add_argument("--nominal", type=float, required=True)
    ap.add_argument("--start", type=float, required=True)
    ap.add_argument("--chamber", default="cc"); ap.add_argument("--valve", default="rv")
    ap.add_argument("--label", default="digital PI")
    ap.add_argument("more", nargs="*", help="further HISTORY_CSV LABEL pairs, plotted only")
    a = ap.parse_intermixed_args()
    pcol, scol, ucol = f"p_{a.chamber}_Pa", f"p_{a.chamber}_setpoint_Pa", f"{a.valve}_opening"
    h = read(a.history)
    for c in (pcol, scol, ucol):
        if c not in h:
            sys.exit(f"plot_control: {a.history} has no column {c}")
    rows = steps(h, pcol, scol, a.start)
    with open(a.csv, "w") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow({k: f"{v:.6g}" for k, v in r.items()})
    with open(a.md, "w") as f:
        f.write(f"| step at (s) | from (% nominal) | setpoint (% nominal) | overshoot (% of step) | "
                f"settling to 0.5 % (s) | steady error (%) |\n|---|---|---|---|---|---|\n")
        for r in rows:
            f.write(f"| {r['t_step_s']:.3f} | {100 * r['from_Pa'] / a.nominal:.2f} | {100 * r['setpoint_Pa'] / a.nominal:.1f} | "
                    f"{r['overshoot_pct']:.2f} | {r['settling_s']:.3f} | {r['steady_error_pct']:+.4f} |\n")
    t_end = h["t_s"][-1]
    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(9, 7), sharex=True, gridspec_kw={"height_ratios": [3, 1.3]})
    runs = [(h, a.label)] + [(read(a.more[i]), a.more[i + 1]) for i in range(0, len(a.more) - 1, 2)]
    for hh, lab in runs:
        ax.plot([v / t_end for v in hh["t_s"]], [v / a.nominal for v in hh[pcol]], lw=1.4, label=f"p_{a.chamber}: {lab}")
        if ucol in hh:
            ax2.plot([v / t_end for v in hh["t_s"]], hh[ucol], lw=1.2, label=lab)
    ax.plot([v / t_end for v in h["t_s"]], [v / a.nominal for v in h[scol]], "k--", lw=1.0, label="setpoint")
    ax.axvline(a.start / t_end, color="grey", lw=0.8, ls=":")
    ax.set_ylabel("p_cc / nominal")
    ax.set_title(f"chamber pressure at the setpoints (the paper's Fig. 7); nominal {a.nominal / 1e6:g} MPa, t_end {t_end:g} s", fontsize=10)
    ax.set_ylim(0.0, 1.15)
    ax.grid(True, alpha=0.3); ax.legend(fontsize=8, loc="lower right")
    ax2.set_ylabel(f"{a.valve} opening"); ax2.set_xlabel("t / t_end"); ax2.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(a.png, dpi=120)


if __name__ == "__main__":
    main()
