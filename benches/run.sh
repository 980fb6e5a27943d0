#!/usr/bin/env bash
# The one benchmark command. Times scipy's RBFInterpolator as a reference (when numpy and scipy
# are installed), runs the criterion benchmarks, and writes the whole report with the machine's
# CPU line to docs/bench/latest.txt.
set -euo pipefail
cd "$(dirname "$0")/.."
report=docs/bench/latest.txt
mkdir -p docs/bench
{
  echo "# esk benchmarks, $(date -u '+%Y-%m-%d %H:%M UTC')"
  echo "cpu: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//'), $(nproc) cores"
  echo "rustc: $(rustc --version)"
  python3 benches/scipy_rbf.py docs/bench/scipy_rbf.json 2>&1 || echo "scipy reference skipped (pip install numpy scipy)"
  for bench in "esk_rbf rbf" "esk_core evaluate" "esk_core bake" "esk_studio frame"; do
    set -- $bench
    cargo bench -q -p "$1" --bench "$2" 2>&1 | grep -v -E \
      '^ *(Benchmarking|Gnuplot|Warning: Unable|change|Compiling|Finished|Running|No change|Change within|Performance has|Found [0-9]+ outliers|[0-9]+ \([0-9.]+%\)|(time|thrpt): +\[[-+−])'
  done
} | tee "$report"
