#!/usr/bin/python3
"""Where IDA's steps go: ida_steps.csv (lpesim run --solver ida --solver-option step_limits=true)
summarised per time window: steps, median step size, mean order, and the components that
limited the most steps there. Usage: ida_steps.py IDA_STEPS_CSV [WINDOW_EDGES_S, comma-separated]
(default: tenths of a second over the run). Prints a markdown table."""
import collections
import csv
import statistics
import sys


def fail(why):
    sys.stderr.write(f"ida_steps.py: {why}\n")
    sys.exit(2)


def main(argv):
    if len(argv) < 2:
        sys.stderr.write(__doc__ + "\n")
        sys.exit(2)
    try:
        rows = [(float(r["t_s"]), float(r["h_s"]), int(r["order"]), r["limiting_component"])
                for r in csv.DictReader(open(argv[1]))]
    except (OSError, KeyError, ValueError) as e:
        fail(f"cannot read {argv[1]} as ida_steps.csv: {e}")
    if not rows:
        fail(f"{argv[1]} holds no steps")
    t_end = rows[-1][0]
    if len(argv) > 2:
        try:
            edges = sorted(float(e) for e in argv[2].split(","))
        except ValueError:
            fail(f"window edges must be numbers in seconds, got '{argv[2]}'")
    else:
        edges = [k / 10 for k in range(int(t_end * 10) + 2)]
    print(f"{len(rows)} steps to t = {t_end:.6g} s\n")
    print("| window (s) | steps | median h (s) | mean order | limited most by (steps) |")
    print("|---|---|---|---|---|")
    for lo, hi in zip(edges, edges[1:]):
        sel = [r for r in rows if lo < r[0] <= hi]
        if not sel:
            continue
        top = collections.Counter(r[3] for r in sel).most_common(3)
        print(f"| {lo:g}-{hi:g} | {len(sel)} | {statistics.median(r[1] for r in sel):.3g} | "
              f"{sum(r[2] for r in sel) / len(sel):.1f} | " + ", ".join(f"{c} ({n})" for c, n in top) + " |")


if __name__ == "__main__":
    main(sys.argv)
