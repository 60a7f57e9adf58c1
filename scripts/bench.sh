#!/usr/bin/env bash
# Speed, measured: Google Benchmark medians (and, for the start-up, the fastest repetition) of
# the model and the nested back end, one time step of every back end, and the instruction count
# of the whole reference start-up under callgrind (repeatable where wall time is not: the
# machine is shared). Pinned to one core (CORE, default 0). Writes results/benchmarks.txt.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/build.sh" >/dev/null
core="${CORE:-0}"
out="${1:-$root/results/benchmarks.txt}"
pin=(taskset -c "$core")
command -v taskset >/dev/null || pin=()
{
  echo "# ${pin[*]} build/lpesim_bench --benchmark_repetitions=10 --benchmark_report_aggregates_only=true   ($(date -u +%F), $(nproc) cores, shared machine)"
  "${pin[@]}" "$root/build/lpesim_bench" --benchmark_repetitions=10 --benchmark_report_aggregates_only=true 2>/dev/null |
    grep -E "^-|^Benchmark|_median|_min"
  echo
  echo "# ${pin[*]} build/lpesim_bench_backends --benchmark_repetitions=3 --benchmark_report_aggregates_only=true --benchmark_min_time=0.2"
  "${pin[@]}" "$root/build/lpesim_bench_backends" --benchmark_repetitions=3 --benchmark_report_aggregates_only=true \
    --benchmark_min_time=0.2 2>/dev/null | grep -E "^-|^Benchmark|_median|ERROR" | awk '!seen[$0]++'
  echo
  echo "# the same without the compiled sequences (model/compiled_sequences.hpp; every record through the interpreter):"
  echo "# LPESIM_COMPILED_SEQUENCES=0 ${pin[*]} build/lpesim_bench --benchmark_filter='BM_ResidualEvaluation|BM_NestedStep|Startup(Nested|Ida)/' --benchmark_repetitions=10 --benchmark_report_aggregates_only=true"
  LPESIM_COMPILED_SEQUENCES=0 "${pin[@]}" "$root/build/lpesim_bench" --benchmark_repetitions=10 --benchmark_report_aggregates_only=true \
    --benchmark_filter='BM_ResidualEvaluation|BM_NestedStep|Startup(Nested|Ida)/' 2>/dev/null | grep -E "_median|_min"
  if command -v valgrind >/dev/null; then
    echo
    echo "# valgrind --tool=callgrind build/lpesim run model/engines/re400.toml --output-interval 0.1 --quiet   (instructions of the whole command)"
    tmp="$(mktemp -d)"
    valgrind --tool=callgrind --callgrind-out-file="$tmp/cg.out" "$root/build/lpesim" run "$root/model/engines/re400.toml" \
      --out "$tmp/run" --output-interval 0.1 --quiet 2>&1 | grep -E "refs" | sed 's/^==[0-9]*== *//'
    echo "# the same with LPESIM_COMPILED_SEQUENCES=0"
    LPESIM_COMPILED_SEQUENCES=0 valgrind --tool=callgrind --callgrind-out-file="$tmp/cg0.out" "$root/build/lpesim" run \
      "$root/model/engines/re400.toml" --out "$tmp/run0" --output-interval 0.1 --quiet 2>&1 | grep -E "refs" |
      sed 's/^==[0-9]*== *//'
    rm -rf "$tmp"
  fi
} > "$out"
cat "$out"
