#!/usr/bin/python3
"""Ignition times and selected values of several runs, to show how the Euler step (nested) and
IDA's tolerance move the trajectory. Usage: event_times.py OUT_MD LABEL=HISTORY_CSV..."""
import csv
import sys


def main(argv):
    if len(argv) < 3:
        sys.exit(__doc__)
    lines = ["| run | CC ignition (p_cc > 3 atm) s | GG ignition s | omega(1 s) rad/s | omega(2 s) rad/s | p_cc(1.5 s) MPa | omega(5 s) rad/s |",
             "|---|---|---|---|---|---|---|"]
    for arg in argv[2:]:
        label, path = arg.split("=", 1)
        rows = list(csv.DictReader(open(path)))
        at = {round(float(r["t_s"]), 6): r for r in rows}

        def first(col):
            return next((float(r["t_s"]) for r in rows if float(r[col]) > 3 * 101325.0), float("nan"))

        def val(t, col, k=1.0):
            r = at.get(round(t, 6))
            return "%.5g" % (float(r[col]) * k) if r else "-"
        lines.append(f"| {label} | {first('p_cc_Pa'):.4f} | {first('p_gg_Pa'):.4f} | {val(1.0, 'omega_rad_s')} | "
                     f"{val(2.0, 'omega_rad_s')} | {val(1.5, 'p_cc_Pa', 1e-6)} | {val(5.0, 'omega_rad_s')} |")
    open(argv[1], "w").write("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main(sys.argv)
