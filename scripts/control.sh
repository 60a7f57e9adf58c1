#!/usr/bin/env bash
# Regenerates results/control/ (issue 11: closed-loop chamber-pressure control, the paper's
# Fig. 7): the linear model the gains come from, the gains, the setpoint study of
# model/engines/re400_pc_control.toml with the nested back end and with IDA, its plot and table.
# results/control/README.md says what each file is and which command below made it.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/build.sh"
out="${1:-$root/results/control}"
mkdir -p "$out"
lpesim="$root/build/lpesim"
engine="$root/model/engines/re400_pc_control.toml"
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
