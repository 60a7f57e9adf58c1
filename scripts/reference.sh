#!/usr/bin/env bash
# The main job: builds if needed, runs the reference start-up of the RE-400 with the paper's
# nested Newton back end, and writes results/reference/{history.csv,summary.json,input_echo.toml,startup.png}.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/build.sh"
out="${1:-$root/results/reference}"
set +e
"$root/build/lpesim" run "$root/model/engines/re400.toml" --solver nested --out "$out"
rc=$?
set -e
/usr/bin/python3 "$root/experiments/plot_startup.py" "$out/history.csv" "$out/startup.png"
exit $rc
