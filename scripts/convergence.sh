#!/usr/bin/env bash
# How the start-up moves with the time step of nested-in-Euler and the tolerance of IDA:
# results/convergence/{nested_dt1e-4,nested_dt1e-5,ida_rtol1e-6,ida_rtol1e-8}/ and events.md.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/build.sh" >/dev/null
out="${1:-$root/results/convergence}"
run() { "$root/build/lpesim" run "$root/model/engines/re400.toml" --out "$out/$1" --quiet "${@:2}" | tail -1; }
run nested_dt1e-4 --dt 1e-4
run nested_dt1e-5 --dt 1e-5
run ida_rtol1e-6 --solver ida --solver-option rtol=1e-6
run ida_rtol1e-8 --solver ida --solver-option rtol=1e-8
/usr/bin/python3 "$root/experiments/event_times.py" "$out/events.md" \
  "nested, dt 1e-4 s=$out/nested_dt1e-4/history.csv" "nested, dt 1e-5 s=$out/nested_dt1e-5/history.csv" \
  "ida, rtol 1e-6=$out/ida_rtol1e-6/history.csv" "ida, rtol 1e-8=$out/ida_rtol1e-8/history.csv"
