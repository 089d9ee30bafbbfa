#!/usr/bin/env bash
# Bounded libFuzzer run of the .nl reader + evaluator (default 120 s; first argument overrides).
#   bash solver_bin/fuzz/run.sh [seconds]
# Seeds: the driver's test fixtures and the small corpus files.  Crashes are written as
# solver_bin/fuzz/crash-* and make the script fail.
set -euo pipefail
cd "$(dirname "$0")/.."
secs="${1:-120}"
bash setup.sh --with-clang >/dev/null
make -s fuzz
work=fuzz/corpus-run
mkdir -p "$work"
seeds=()
for f in ../tests/solver_bin/fixtures/*.nl; do [ -f "$f" ] && seeds+=("$f"); done
corpus=../../shared/nl-corpus
if [ -d "$corpus" ]; then
  while IFS= read -r f; do seeds+=("$f"); done < <(find "$corpus" -name '*.nl' -size -20k | sort)
fi
for f in "${seeds[@]}"; do cp -n "$f" "$work/" 2>/dev/null || true; done
./build-fuzz/fuzz_reader "$work" -max_total_time="$secs" -max_len=65536 -timeout=10 -rss_limit_mb=2048 \
  -artifact_prefix=fuzz/crash- -print_final_stats=1 2>&1 | tail -n 15
