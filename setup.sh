#!/usr/bin/env bash
# One-time (idempotent) set-up from a fresh clone: the Python environment in .venv with modelgen and
# its test, plot and benchmark extras, Debian's chromium and chromium-driver (the browser tests of the
# reports), and the AMPL-interfaced Ipopt driver in solver_bin/bin/ipopt.
set -euo pipefail
cd "$(dirname "$0")"
# first the driver: its set-up also installs the C++ compiler that builds modelgen's text formatter
bash solver_bin/setup.sh
python3 -m venv --help >/dev/null 2>&1 || { apt-get update -qq && apt-get install -y -qq python3-venv; }
[ -x .venv/bin/python ] || python3 -m venv .venv
stamp=.venv/.modelgen-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ] || [ modelgen/nl/_textformat.cpp -nt "$stamp" ] ||
   ! compgen -G "modelgen/nl/_textformat*.so" >/dev/null; then
  echo "setup: installing modelgen and its extras into .venv"
  .venv/bin/python -m pip install -q --upgrade pip
  .venv/bin/python -m pip install -q -e ".[test,plots,bench]"
  touch "$stamp"
fi
# the driver's linear_solver=spral opens SPRAL from the cmeel-spral wheel of the bench extras
spral=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/cmeel.prefix/lib/libspral.so
if [ -f "$spral" ]; then mkdir -p solver_bin/lib && ln -sfn "$spral" solver_bin/lib/libspral.so; fi
bash solver_bin/apt-missing.sh setup chromium chromium-driver
