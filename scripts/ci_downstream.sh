#!/usr/bin/env bash
# CI: lpesim as a package (issue 10 item 6), run by .ci/run after scripts/test.sh:
#   1. lpesim configures with -DBUILD_TESTING=OFF while GoogleTest and Google Benchmark cannot
#      be found (CMAKE_DISABLE_FIND_PACKAGE_*): neither is needed for the libraries and program;
#   2. `cmake --install` of build/ (built by scripts/build.sh; nothing is rebuilt) into a
#      temporary prefix: headers, static libraries, lpesim, engines, lpesimConfig.cmake;
#   3. tests/downstream/, a project of its own, finds it by find_package(lpesim), links
#      lpesim::lpesim, and is run on model/engines/re400.toml (the source tree's and the
#      installed copy): a short nested start-up that must reach its end time and write its
#      results. Its compile lines must not name the source tree (only the installed headers).
# LPESIM_DOWNSTREAM_FRESH=1 builds and installs the BUILD_TESTING=OFF tree of step 1 instead
# of build/ (one more build of the libraries: minutes on 2 cores).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
stamp() { date +%s; }
report() { echo "ci_downstream: $1: $(( $(stamp) - $2 )) s"; }
fail() { echo "ci_downstream: $*" >&2; exit 1; }
jobs="$(nproc)"
bash scripts/setup.sh
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

t0=$(stamp)
notest="$root/build-notest"
cmake -S "$root" -B "$notest" -G Ninja -DCMAKE_BUILD_TYPE=Release -DBUILD_TESTING=OFF \
  -DCMAKE_DISABLE_FIND_PACKAGE_GTest=ON -DCMAKE_DISABLE_FIND_PACKAGE_benchmark=ON >"$tmp/notest.log" 2>&1 ||
  { cat "$tmp/notest.log"; fail "lpesim does not configure without GoogleTest and Google Benchmark"; }
report "configure with BUILD_TESTING=OFF, no GoogleTest, no Google Benchmark" "$t0"

t0=$(stamp)
if [ "${LPESIM_DOWNSTREAM_FRESH:-0}" = 1 ]; then
  installed="$notest"
  cmake --build "$installed" -j "$jobs"
else
  installed="$root/build"
  bash scripts/build.sh >/dev/null
fi
prefix="$tmp/prefix"
cmake --install "$installed" --prefix "$prefix" >"$tmp/install.log"
for f in lib/cmake/lpesim/lpesimConfig.cmake lib/cmake/lpesim/lpesimConfigVersion.cmake \
         lib/cmake/lpesim/lpesimTargets.cmake lib/liblpesim_model.a lib/liblpesim_solvers.a \
         lib/liblpesim_experiments.a include/lpesim/experiments/run.hpp bin/lpesim \
         share/lpesim/engines/re400.toml share/lpesim/data/rp1_irfna.csv; do
  [ -e "$prefix/$f" ] || fail "cmake --install did not install $f"
done
report "install of $(basename "$installed")/ into a temporary prefix ($(wc -l <"$tmp/install.log") files)" "$t0"

t0=$(stamp)
cmake -S "$root/tests/downstream" -B "$tmp/downstream" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_PREFIX_PATH="$prefix" -DCMAKE_EXPORT_COMPILE_COMMANDS=ON >/dev/null
cmake --build "$tmp/downstream" -j "$jobs"
if grep -q -- "-I$root\|-isystem $root\|$root/build" "$tmp/downstream/compile_commands.json"; then
  grep -- "$root" "$tmp/downstream/compile_commands.json" >&2
  fail "the downstream build reaches into the source or build tree"
fi
report "downstream configure and build (find_package(lpesim), lpesim::lpesim)" "$t0"

t0=$(stamp)
i=0
for engine in "$root/model/engines/re400.toml" "$prefix/share/lpesim/engines/re400.toml"; do
  i=$((i + 1)); out="$tmp/run$i"
  "$tmp/downstream/downstream" "$engine" "$out" 0.05 >"$tmp/downstream.log" 2>&1 ||
    { cat "$tmp/downstream.log"; fail "the downstream program failed on $engine"; }
  cat "$tmp/downstream.log"
  grep -Eq "^downstream: model of .*: [1-9][0-9]* unknowns, [1-9][0-9]* states$" "$tmp/downstream.log" ||
    fail "the downstream program did not report the model of $engine"
  grep -Eq "^lpesim: nested reached t = 0.05 s " "$tmp/downstream.log" ||
    fail "the downstream start-up of $engine did not reach t = 0.05 s"
  [ -s "$out/history.csv" ] && [ -s "$out/summary.json" ] || fail "the downstream run wrote no results in $out"
done
report "downstream runs" "$t0"
echo "ci_downstream: all passed"
