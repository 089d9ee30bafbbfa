#!/usr/bin/env bash
# Keeps OpenBLAS's serial build as the system's BLAS and LAPACK: Debian ranks the pthread build
# higher, which would make every process start BLAS threads of its own at load time; the driver
# opens the pthread build itself when ldlt runs on two threads (src/blas_threads.hpp). Prints a
# line only when it changes a link. Used by solver_bin/setup.sh.
set -euo pipefail
serial=/usr/lib/x86_64-linux-gnu/openblas-serial
sudo=""
if [ "$(id -u)" -ne 0 ]; then sudo="sudo"; fi
for library in libblas.so.3 liblapack.so.3 libopenblas.so.0; do
  group="$library-x86_64-linux-gnu"
  if [ "$(readlink -f "/etc/alternatives/$group")" != "$(readlink -f "$serial/$library")" ]; then
    $sudo update-alternatives --quiet --set "$group" "$serial/$library"
    echo "solver_bin/setup: $library is OpenBLAS's serial build"
  fi
done
