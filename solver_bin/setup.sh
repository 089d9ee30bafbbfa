#!/usr/bin/env bash
# Idempotent set-up of the AMPL-interfaced Ipopt driver: installs the Debian packages it needs
# (only those missing, via apt-get) and builds bin/ipopt (and bin/nlcheck) when sources changed.
#   bash solver_bin/setup.sh              driver build
#   bash solver_bin/setup.sh --with-clang also clang + libclang-rt (for the sanitizer/fuzz builds)
set -euo pipefail
cd "$(dirname "$0")"

pkgs=(coinor-libipopt-dev libmumps-seq-dev libsuitesparse-dev libmetis-dev liblapack-dev libblas-dev libopenblas0-serial libopenblas0-pthread g++ make)
if [ "${1:-}" = "--with-clang" ]; then pkgs+=(clang libclang-rt-14-dev); fi
bash apt-missing.sh solver_bin/setup "${pkgs[@]}"
bash blas-alternatives.sh

if make -q all >/dev/null 2>&1; then
  echo "solver_bin/setup: bin/ipopt is up to date"
else
  log=$(mktemp)
  if ! make -j2 all >"$log" 2>&1; then
    cat "$log" >&2
    rm -f "$log"
    echo "solver_bin/setup: build failed" >&2
    exit 1
  fi
  rm -f "$log"
  echo "solver_bin/setup: built bin/ipopt ($(./bin/ipopt -v))"
fi
