#!/usr/bin/env bash
# Regenerates results/control/ (issue 11: closed-loop chamber-pressure control, the paper's
# Fig. 7): the linear model the gains come from, the gains, the setpoint study of
# model/engines/re400_pc_control.toml with the nested back end and with IDA, its plot and table.
# results/control/README.md says what each file is and which command below made it.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/build.sh"
cd "$root"  # engine paths relative to the checkout, so that the input echoes name no machine
out="${1:-$root/results/control}"
mkdir -p "$out"
lpesim="$root/build/lpesim"
engine="model/engines/re400_pc_control.toml"
# The plant the controller is designed on: the same engine without [controller] (rv at its
# design opening 0.7, its schedule), linearised about the design point.
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
sed -e '/^# ---- closed-loop control/,$d' -e "s#\"\\.\\./data/#\"$root/model/data/#" "$engine" > "$tmp/open_loop.toml"
"$lpesim" linearize "$tmp/open_loop.toml" --steady --inputs rv.opening --outputs p_cc_Pa,omega_rad_s --out "$out/linear"
/usr/bin/python3 "$root/experiments/control_design.py" "$out/linear" 8 5e-3 5e-3 20e-3 2 | tee "$out/gains.txt"
# The setpoint study: nested (the paper's back end) and IDA, one row per 5 ms (the sample period).
"$lpesim" run "$engine" --solver nested --output-interval 5e-3 --out "$out/nested" --quiet
"$lpesim" run "$engine" --solver ida --output-interval 5e-3 --out "$out/ida" --quiet
/usr/bin/python3 "$root/experiments/plot_control.py" "$out/nested/history.csv" "$out/setpoints.png" \
  "$out/steps.md" "$out/steps.csv" --nominal 7e6 --start 1.0 --label "digital PI (nested)" \
  "$out/ida/history.csv" "digital PI (IDA)"
/usr/bin/python3 "$root/experiments/plot_control.py" "$out/ida/history.csv" "$tmp/ida.png" \
  "$out/steps_ida.md" "$out/steps_ida.csv" --nominal 7e6 --start 1.0 --label "digital PI (IDA)"
# The hydromechanical regulator for comparison (issue 11 item 3): model/engines/re400_regulator.toml,
# rv a sensing piston on p_cc with a pilot branch, its spring's preload stepped through the same
# setpoints; nested and IDA, the same table (its steady errors are the droop).
reg="model/engines/re400_regulator.toml"
"$lpesim" run "$reg" --solver nested --output-interval 5e-3 --out "$out/regulator_nested" --quiet
"$lpesim" run "$reg" --solver ida --output-interval 5e-3 --out "$out/regulator_ida" --quiet
/usr/bin/python3 "$root/experiments/plot_control.py" "$out/regulator_nested/history.csv" "$out/regulator_setpoints.png" \
  "$out/regulator_steps.md" "$out/regulator_steps.csv" --nominal 7e6 --start 1.0 \
  --label "hydromechanical regulator (nested)" "$out/regulator_ida/history.csv" "hydromechanical regulator (IDA)" \
  "$out/nested/history.csv" "digital PI (nested)"
/usr/bin/python3 "$root/experiments/plot_control.py" "$out/regulator_ida/history.csv" "$tmp/regulator_ida.png" \
  "$out/regulator_steps_ida.md" "$out/regulator_steps_ida.csv" --nominal 7e6 --start 1.0 \
  --label "hydromechanical regulator (IDA)"
# The regulator never settles to within 0.5 % of its setpoint (the droop is larger), so its own
# table: per step, the steady p_cc (mean over the last 0.2 s of the hold), its error from the
# setpoint, the error the piston's static balance predicts, droop (p_d - p_amb) (x_d - x) / stroke
# / p_d with x/stroke the steady opening (components/regulator.cpp), and settling to within
# 0.5 % of nominal around the steady value.
/usr/bin/python3 - "$out/regulator_nested/history.csv" "$out/regulator_droop.md" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
t = [float(r["t_s"]) for r in rows]; p = [float(r["p_cc_Pa"]) for r in rows]
s = [float(r["p_cc_setpoint_Pa"]) for r in rows]; u = [float(r["rv_opening"]) for r in rows]
pd, pa, droop, xd = 7.0e6, 101325.0, 0.05, 0.7  # re400_regulator.toml, re400.toml's [design]
marks = [next(i for i, v in enumerate(t) if v >= 1.0)] + [i for i in range(1, len(t)) if s[i] != s[i - 1]]
out = ["| step at (s) | setpoint (% nominal) | steady p_cc (% nominal) | steady error (% nominal) | predicted droop (% nominal) | steady opening | overshoot past steady (% of step) | settling to 0.5 % of steady (s) |",
       "|---|---|---|---|---|---|---|---|"]
for k, a in enumerate(marks):
    b = marks[k + 1] if k + 1 < len(marks) else len(t)
    tail = [i for i in range(a, b) if t[i] >= t[b - 1] - 0.2]
    pss = sum(p[i] for i in tail) / len(tail); uss = sum(u[i] for i in tail) / len(tail)
    err = 100 * (pss - s[b - 1]) / pd; pred = 100 * droop * (pd - pa) * (xd - uss) / pd
    p0 = p[a - 1] if a > 0 else p[a]; step = pss - p0
    over = max(((p[i] - pss) * (1 if step > 0 else -1) for i in range(a, b)), default=0.0)
    over = 100 * max(over, 0.0) / abs(step) + 0.0 if abs(step) > 1e-9 * pd else 0.0
    late = [i for i in range(a, b) if abs(p[i] - pss) > 0.005 * pd]
    settle = (t[late[-1] + 1] - t[a]) if late else 0.0
    out.append(f"| {t[a]:.3f} | {100 * s[b - 1] / pd:.1f} | {100 * pss / pd:.3f} | {err:+.3f} | {pred:+.3f} | {uss:.4f} | {over:.2f} | {settle:.3f} |")
open(sys.argv[2], "w").write("\n".join(out) + "\n")
PY
