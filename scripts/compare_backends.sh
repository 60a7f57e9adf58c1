#!/usr/bin/env bash
# Runs the nominal start-up with every back end (each capped in wall time) and compares them
# with nested: results/backends/{NAME/,comparison.md,comparison.png}.
set -uo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/build.sh" >/dev/null
out="${1:-$root/results/backends}"
cap="${MAX_WALL_S:-300}"
mkdir -p "$out"
for s in $("$root/build/lpesim" solvers | awk '$1 !~ /^-/ && NF > 1 && $2 != "" {print $1}' | grep -v -- '--solver-option'); do
  echo "== $s" >&2
  "$root/build/lpesim" run "$root/model/engines/re400.toml" --solver "$s" --out "$out/$s" --max-wall "$cap" --quiet 2>&1 | tail -1
done
# Variants a user of these methods would also try (reported beside the defaults, not instead).
"$root/build/lpesim" run "$root/model/engines/re400.toml" --solver newton --solver-option line_search=none \
  --out "$out/newton_line_search=none" --max-wall "$cap" --quiet 2>&1 | tail -1
"$root/build/lpesim" run "$root/model/engines/re400.toml" --solver ida --solver-option reinit_guess=previous \
  --out "$out/ida_reinit_guess=previous" --max-wall "$cap" --quiet 2>&1 | tail -1
/usr/bin/python3 "$root/experiments/compare_backends.py" "$out" "$out/comparison.md" "$out/comparison.png"
