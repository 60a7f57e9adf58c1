#!/usr/bin/python3
"""Compares the runs of several back ends on one engine with the nested run as reference.
Usage: compare_backends.py RUNS_DIR OUT_MD [OUT_PNG]
RUNS_DIR holds one folder per back end (named after it), each with summary.json and history.csv
as `lpesim run` writes them. Writes a markdown table: completed or where and why it failed, wall
time, work counters, the largest deviation from nested of the paper's Table 1 variables at the
end, and the largest deviation along the trajectory (at the output times both runs have)."""
import csv
import json
import os
import sys

TABLE1 = ["omega_rad_s", "p_gg_Pa", "mdot_fu_gg_kg_s", "mdot_ox_gg_kg_s", "p_cc_Pa", "mdot_fu_cc_kg_s",
          "mdot_ox_cc_kg_s", "p_fu_pump_out_Pa", "p_ox_pump_out_Pa", "power_turbine_W"]


def history(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {round(float(r["t_s"]), 9): r for r in rows}


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    root = argv[1]
    names = sorted(d for d in os.listdir(root) if os.path.isfile(os.path.join(root, d, "summary.json")))
    if "nested" not in names:
        sys.exit("compare_backends: RUNS_DIR has no nested run to compare with")
    ref = history(os.path.join(root, "nested", "history.csv"))
    t_end = max(ref)
    lines = ["| back end | result | wall s | steps | nonlinear it. | residual ev. | Jacobian ev. | end: max dev. of Table 1 vs nested | trajectory: max dev. (var, t) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for n in ["nested"] + [m for m in names if m != "nested"]:
        s = json.load(open(os.path.join(root, n, "summary.json")))
        h = history(os.path.join(root, n, "history.csv"))
        if s["failure"]:
            f = s["failure"]
            result = f"failed at t = {f['t_s']:.4g} s: {f['reason'][:160]}"
        else:
            result = "completed"
        end_dev = traj = "-"
        if not s["failure"] and t_end in h:
            end_dev = "%.3g %%" % (100 * max(abs(float(h[t_end][k]) / float(ref[t_end][k]) - 1) for k in TABLE1))
            worst = (0.0, "", 0.0)
            for t, r in ref.items():
                if t not in h:
                    continue
                for k in TABLE1:
                    scale = max(abs(float(row[k])) for row in (ref[t_end],))
                    d = abs(float(h[t][k]) - float(r[k])) / scale
                    if d > worst[0]:
                        worst = (d, k, t)
            traj = "%.3g %% of final (%s, t = %.3g s)" % (100 * worst[0], worst[1], worst[2])
        lines.append(f"| {n} | {result} | {s['wall_time_s']:.3g} | {s['steps']} | {s['nonlinear_iterations']} | "
                     f"{s['residual_evaluations']} | {s['jacobian_evaluations']} | {end_dev} | {traj} |")
    with open(argv[2], "w") as out:
        out.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    if len(argv) > 3:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), sharex=True)
        for n in names:
            h = history(os.path.join(root, n, "history.csv"))
            ts = sorted(h)
            for ax, (k, title, sc) in zip(axes.flat, [("omega_rad_s", "turbopump speed (rad/s)", 1), ("p_cc_Pa", "chamber pressure (MPa)", 1e-6),
                                                     ("p_gg_Pa", "gas generator pressure (MPa)", 1e-6), ("p_ox_pump_out_Pa", "ox pump exit pressure (MPa)", 1e-6)]):
                ax.plot(ts, [float(h[t][k]) * sc for t in ts], label=n, lw=1.0)
                ax.set_title(title, fontsize=10)
                ax.grid(True, alpha=0.3)
        axes[0][0].legend(fontsize=7)
        for ax in axes[1]:
            ax.set_xlabel("time (s)")
        fig.tight_layout()
        fig.savefig(argv[3], dpi=100)


if __name__ == "__main__":
    main(sys.argv)
