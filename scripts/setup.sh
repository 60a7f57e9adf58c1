#!/usr/bin/env bash
# Installs lpesim's build dependencies from Debian 12's packages (idempotent: only what is missing).
set -euo pipefail
PKGS=(g++ cmake ninja-build pkg-config
      libeigen3-dev libceres-dev libnlopt-dev libnlopt-cxx-dev libsundials-dev
      libbenchmark-dev libgtest-dev libgmock-dev libtomlplusplus-dev libcminpack-dev nlohmann-json3-dev
      python3-matplotlib
      libopenmpi-dev openmpi-bin)  # MPI: `mpirun -n N lpesim study --engines ...` (CMake option LPESIM_MPI)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "lpesim setup: installing ${missing[*]}" >&2
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
