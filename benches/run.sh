#!/usr/bin/env bash
# The one benchmark command. Times scipy's RBFInterpolator as a reference (when numpy and scipy
# are installed), runs the criterion benchmarks, and writes the whole report with the machine's
# CPU line to docs/bench/latest.txt. Extra arguments go to criterion (e.g. a filter).
set -euo pipefail
cd "$(dirname "$0")/.."
report=docs/bench/latest.txt
mkdir -p docs/bench
{
  echo "# esk benchmarks, $(date -u '+%Y-%m-%d %H:%M UTC')"
  echo "cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'), $(nproc) cores"
  echo "rustc: $(rustc --version)"
  python3 benches/scipy_rbf.py docs/bench/scipy_rbf.json 2>&1 || echo "scipy reference skipped (pip install numpy scipy)"
  cargo bench -p esk_rbf -p esk_core -- "$@" 2>&1 | grep -v -E '^(Benchmarking|Gnuplot|Warning: Unable| *[0-9]+ \([0-9.]+%\)|Found [0-9]+ outliers)'
} | tee "$report"
