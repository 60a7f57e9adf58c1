#!/usr/bin/env bash
# CI's extra checks (issue 9), run by .ci/run after scripts/test.sh:
#   1. build-asan/: the project built with GCC under AddressSanitizer + UndefinedBehaviorSanitizer
#      and with warnings as errors (LPESIM_WERROR: one build serves both, to stay within CI's time
#      on 2 cores), then the test suite (or the subset below) run under the sanitizers;
#   2. build-fuzz/: the libFuzzer targets of fuzz/ (clang 16 from Debian 12: clang-14 cannot
#      compile the project's C++20, a lambda capturing a structured binding in
#      model/toml_reader.hpp) on the engine-file and the combustion-table parsers, each for
#      LPESIM_FUZZ_SECONDS (default 20) from the seed corpus in fuzz/corpus/{engine,table}/.
# A sanitizer report (ASan error, a leak, UB), a failed test or a fuzz finding fails the script.
# Steps can be picked: bash scripts/ci_extra.sh [asan] [fuzz] (default: both).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
cd "$root"
steps=("$@")
[ ${#steps[@]} -eq 0 ] && steps=(asan fuzz)
jobs="$(nproc)"
fuzz_seconds="${LPESIM_FUZZ_SECONDS:-20}"

# Packages beyond scripts/setup.sh's (which scripts/test.sh has run): only what is missing.
bash scripts/setup.sh
PKGS=(clang-16 libclang-rt-16-dev libomp-16-dev)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "ci_extra: installing ${missing[*]}" >&2
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

stamp() { date +%s; }
report() { echo "ci_extra: $1: $(( $(stamp) - $2 )) s"; }

# Leaks in the libraries' own one-time allocations are not the project's; none is suppressed
# today (add "leak:libNAME" lines here with the reason if one appears).
supp="$(mktemp)"
trap 'rm -f "$supp"' EXIT
: > "$supp"
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:halt_on_error=1:detect_stack_use_after_return=0"
export LSAN_OPTIONS="suppressions=$supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"

for step in "${steps[@]}"; do
  case "$step" in
  asan)
    t0=$(stamp)
    san="-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined"
    # -O1 -g1 (line tables: what a sanitizer report's stack needs), not RelWithDebInfo's -O2 -g:
    # the build is most of this step's time on 2 cores, and ASan's own advice is -O1.
    # LPESIM_COMPILED_SEQUENCES=OFF: the generated sequences take about three minutes to compile
    # under ASan; they call the interpreter's own laws, which the tests here run, and the Release
    # build's tests check them against the interpreter bit for bit.
    cmake -S "$root" -B "$root/build-asan" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DLPESIM_WERROR=ON \
      -DLPESIM_COMPILED_SEQUENCES=OFF \
      -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
      -DCMAKE_C_FLAGS="$san" -DCMAKE_CXX_FLAGS="$san" -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
      >/dev/null
    # Only what the tests need (the benchmarks are not run under the sanitizers).
    cmake --build "$root/build-asan" -j "$jobs" --target lpesim lpesim_tests lpesim_solver_tests
    report "ASan/UBSan + -Werror build" "$t0"
    t0=$(stamp)
    # Left out under the sanitizers (a ctest -E regex; ASAN_TEST_EXCLUDE= runs everything): the
    # groups that run whole start-ups or the lpesim program many times (GlobalStartup, Startup:
    # 5 s start-ups; Study, Scenario: lpesim run processes; Robustness: the suite, ~45 s in
    # Release; Diagnose: instrumented start-up steps), several times slower under ASan. Kept: the
    # solver tests (lpesim_solver_tests), the back ends on the engine, the model, input and table
    # tests. NOT YET MEASURED on a quiet machine: time the whole suite under ASan and narrow this.
    exclude="${ASAN_TEST_EXCLUDE-^(GlobalStartup|Startup|Study|Scenario|Robustness|Diagnose)\.}"
    if [ -n "$exclude" ]; then
      ctest --test-dir "$root/build-asan" --output-on-failure -j "$jobs" -E "$exclude"
    else
      ctest --test-dir "$root/build-asan" --output-on-failure -j "$jobs"
    fi
    report "tests under ASan/UBSan" "$t0"
    ;;
  fuzz)
    t0=$(stamp)
    cmake -S "$root" -B "$root/build-fuzz" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
      -DCMAKE_C_COMPILER=clang-16 -DCMAKE_CXX_COMPILER=clang++-16 -DLPESIM_FUZZ=ON >/dev/null
    cmake --build "$root/build-fuzz" -j "$jobs" --target engine_input_fuzz combustion_table_fuzz
    report "fuzz build" "$t0"
    for target in engine:engine_input_fuzz table:combustion_table_fuzz; do
      corpus="${target%%:*}"; exe="$root/build-fuzz/fuzz/${target#*:}"
      t0=$(stamp)
      # New inputs go to a scratch corpus (the committed seeds stay as they are); a finding is
      # written to build-fuzz/findings/ and fails the run (libFuzzer exits non-zero).
      work="$root/build-fuzz/corpus/$corpus"
      mkdir -p "$work" "$root/build-fuzz/findings"
      if ! "$exe" -max_total_time="$fuzz_seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
           -artifact_prefix="$root/build-fuzz/findings/$corpus-" "$work" "$root/fuzz/corpus/$corpus" \
           >"$root/build-fuzz/fuzz-$corpus.log" 2>&1; then
        tail -n 60 "$root/build-fuzz/fuzz-$corpus.log"
        echo "ci_extra: fuzz target ${target#*:} found a crash (input in build-fuzz/findings/)" >&2
        exit 1
      fi
      grep -E "^Done|stat::number_of_executed_units|stat::new_units_added" "$root/build-fuzz/fuzz-$corpus.log" || true
      report "fuzz ${target#*:} (${fuzz_seconds} s)" "$t0"
    done
    ;;
  *) echo "ci_extra: unknown step '$step' (asan, fuzz)" >&2; exit 2 ;;
  esac
done
echo "ci_extra: all passed"
