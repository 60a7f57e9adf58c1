#!/usr/bin/env bash
# Compares two builds' speed over code layouts: build/lpesim_bench of each build tree is linked
# again 8 times, its code shifted by 0, 16, ..., 112 bytes (a padding object linked first), and
# the 16 programs are run in turn, pinned, ROUNDS times. Prints each build's median per layout,
# the mean over layouts and B's ratio to A.
#
# Why: on this project's machines the same code, only shifted by 16-byte steps, ran
# BM_StartupNested between 46.1 and 47.3 ms (2.6 %), about the size of any one change to the
# nested step; one A/B of two builds cannot tell such a change from its layout. (It does not
# average over the order of the functions, which a change to one of them moves too.)
#
# Usage: scripts/layout_ab.sh A_BUILD_DIR B_BUILD_DIR [FILTER] [ROUNDS]
#   the build trees are Ninja trees (scripts/build.sh makes one) with lpesim_bench built;
#   FILTER a --benchmark_filter that selects one benchmark (default 'BM_StartupNested/');
#   ROUNDS default 2; CORE default 0.
set -euo pipefail
if [ $# -lt 2 ]; then
  echo "usage: $0 A_BUILD_DIR B_BUILD_DIR [FILTER] [ROUNDS]" >&2
  exit 2
fi
filter="${3:-BM_StartupNested/}"
rounds="${4:-2}"
core="${CORE:-0}"
for b in "$1" "$2"; do
  if [ ! -x "$b/lpesim_bench" ] || [ ! -f "$b/build.ninja" ]; then
    echo "$0: $b has no lpesim_bench built by Ninja (scripts/build.sh builds one)" >&2
    exit 2
  fi
done
# One benchmark: the medians below are of the first line a run prints.
n="$("$1/lpesim_bench" --benchmark_list_tests --benchmark_filter="$filter" 2>/dev/null | grep -c . || true)"
if [ "$n" != 1 ]; then
  echo "$0: FILTER '$filter' matches $n benchmarks of $1/lpesim_bench; give one" >&2
  exit 2
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
pads=(0 16 32 48 64 80 96 112)
for p in "${pads[@]}"; do
  # A .text of p bytes, first in the link: everything after it moves by p.
  printf '.text\n.skip %d, 0x90\n.section .note.GNU-stack,"",@progbits\n' "$p" > "$tmp/pad$p.s"
  as "$tmp/pad$p.s" -o "$tmp/pad$p.o"
done
side=A
for b in "$1" "$2"; do
  link="$(cd "$b" && ninja -t commands lpesim_bench | tail -1 | sed 's/^: && //; s/ && :$//')"
  case "$link" in *"-o lpesim_bench "*) ;; *) echo "$0: cannot read the link command of $b/lpesim_bench" >&2; exit 2 ;; esac
  for p in "${pads[@]}"; do
    (cd "$b" && eval "${link/-o lpesim_bench /-o $tmp/${side}_$p $tmp/pad$p.o }") >/dev/null
  done
  side=B
done
for r in $(seq "$rounds"); do
  for p in "${pads[@]}"; do
    for s in A B; do
      v=$(taskset -c "$core" "$tmp/${s}_$p" --benchmark_filter="$filter" --benchmark_min_time=0.5 2>/dev/null |
          awk '/^BM/ {print $2; exit}')
      echo "$s $p ${v:-nan}"
    done
  done
done | /usr/bin/python3 -c '
import collections, statistics, sys
d = collections.defaultdict(lambda: collections.defaultdict(list))
for line in sys.stdin:
    s, p, v = line.split()
    d[s][int(p)].append(float(v))
mean = {}
for s in ("A", "B"):
    per = [statistics.median(v) for _, v in sorted(d[s].items())]
    mean[s] = statistics.mean(per)
    print(f"{s}: mean over layouts {mean[s]:.3f} (min {min(per):.3f}, max {max(per):.3f}); per layout",
          " ".join(f"{x:.2f}" for x in per))
ratio = mean["B"] / mean["A"]
print(f"B / A: {ratio:.4f}")
'
echo "(A = $1, B = $2, $filter, $rounds rounds, times as Google Benchmark prints them)"
