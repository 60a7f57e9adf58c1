#!/usr/bin/python3
"""Figures of an `lpesim study` folder: work_precision.png (error against wall time and against
residual evaluations, one line per back end and configuration over the settings of the dt
sweep / IDA's tolerances, the way the SciML benchmarks draw them), success.png (converged runs
per back end and scenario, as shipped and in the best configuration) and sweep.png (how far
each configuration of the sweep got through the nominal start-up).
Usage: plot_study.py STUDY_DIR"""
import csv
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def fnum(s):
    try:
        return float(s)
    except (TypeError, ValueError):
        return math.nan


def work_precision(d):
    wp = [r for r in rows(d + "/work_precision.csv") if r["scenario"] == "dt_sweep"]
    if not wp:
        wp = [r for r in rows(d + "/work_precision.csv") if r["scenario"] == "nominal"]
    lines = {}
    for r in wp:
        # One line per back end and role over the settings (steps, or IDA's tolerances).
        lines.setdefault((r["solver"], r["role"], ""), []).append(r)
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.5))
    for (solver, role, cfg), rs in sorted(lines.items()):
        err = [max(fnum(r["err_pcc_max_outside_events"]), fnum(r["err_omega_max_outside_events"])) for r in rs]
        wall = [fnum(r["wall_time_s"]) for r in rs]
        nres = [fnum(r["residual_evaluations"]) for r in rs]
        pts = sorted(zip(wall, err, nres))
        label = f"{solver} ({role})"
        axes[0].plot([p[0] for p in pts], [max(p[1], 1e-9) for p in pts], "o-", label=label)
        pts = sorted(zip(nres, err))
        axes[1].plot([p[0] for p in pts], [max(p[1], 1e-9) for p in pts], "o-", label=label)
    for ax, xl in zip(axes, ["wall time of the run (s, median)", "residual evaluations"]):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.axhline(0.01, color="grey", ls="--", lw=0.8)
        ax.set_xlabel(xl)
        ax.set_ylabel("max relative error of p_cc and omega outside ignitions")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle("Work-precision, start-up 0-5 s, against IDA at rtol 1e-10 (dashed: 1 %)")
    fig.tight_layout()
    fig.savefig(d + "/work_precision.png", dpi=110)
    plt.close(fig)


def success(d):
    conv = rows(d + "/convergence.csv")
    solvers = list(dict.fromkeys(r["solver"] for r in conv))
    scenarios = list(dict.fromkeys(r["scenario"] for r in conv))
    fig, axes = plt.subplots(1, 2, figsize=(13, 0.45 * len(solvers) + 2))
    for ax, role in zip(axes, ["shipped", "best"]):
        # A scenario of several settings (dt_sweep: one row per dt) is the sum of its rows,
        # as tables.md counts it.
        count = {}
        for r in conv:
            if role not in r["role"].split("+"):
                continue
            c = count.setdefault((r["solver"], r["scenario"]), [0, 0])
            c[0] += int(r["converged_runs"])
            c[1] += int(r["runs"])
        grid = [[math.nan] * len(scenarios) for _ in solvers]
        text = [[""] * len(scenarios) for _ in solvers]
        for (solver, scenario), (c, n) in count.items():
            i, j = solvers.index(solver), scenarios.index(scenario)
            grid[i][j] = c / n if n else math.nan
            text[i][j] = f"{c}/{n}"
        ax.imshow(grid, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
        for i in range(len(solvers)):
            for j in range(len(scenarios)):
                ax.text(j, i, text[i][j], ha="center", va="center", fontsize=7)
        ax.set_xticks(range(len(scenarios)), scenarios, rotation=35, ha="right", fontsize=8)
        ax.set_yticks(range(len(solvers)), solvers, fontsize=8)
        ax.set_title(f"runs completed, {role} configuration")
    fig.tight_layout()
    fig.savefig(d + "/success.png", dpi=110)
    plt.close(fig)


def sweep(d):
    sw = rows(d + "/sweep.csv")
    labels = [f"{r['solver']}: {r['config']}" for r in sw]
    t = [max(fnum(r["t_reached_s"]), 1e-5) for r in sw]
    colors = ["tab:green" if r["converged"] == "true" else "tab:red" for r in sw]
    fig, ax = plt.subplots(figsize=(11, 0.22 * len(sw) + 1.5))
    ax.barh(range(len(sw)), t, color=colors)
    ax.set_yticks(range(len(sw)), labels, fontsize=6)
    ax.invert_yaxis()
    ax.set_xscale("log")
    ax.set_xlabel("simulated time reached on the nominal start-up (s; green: completed 5 s)")
    fig.tight_layout()
    fig.savefig(d + "/sweep.png", dpi=110)
    plt.close(fig)


def main(argv):
    if len(argv) != 2:
        sys.exit(__doc__)
    d = argv[1]
    work_precision(d)
    success(d)
    sweep(d)


if __name__ == "__main__":
    main(sys.argv)
