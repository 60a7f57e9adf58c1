#!/usr/bin/env bash
# Builds lpesim and runs its test suite (GoogleTest through ctest).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
bash "$root/scripts/build.sh"
ctest --test-dir "$root/build" --output-on-failure -j 2
