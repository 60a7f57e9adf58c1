#!/usr/bin/env bash
# The main job: builds if needed, runs the reference start-up of the RE-400 with the paper's
# nested Newton back end, and writes results/reference/{history.csv,summary.json,input_echo.toml,startup.png}.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/build.sh"
out="$(realpath -m "${1:-$root/results/reference}")"
cd "$root"  # the engine by its path in the checkout, so that input_echo.toml names no machine
set +e
"$root/build/lpesim" run model/engines/re400.toml --solver nested --out "$out"
rc=$?
set -e
/usr/bin/python3 "$root/experiments/plot_startup.py" "$out/history.csv" "$out/startup.png"
exit $rc
