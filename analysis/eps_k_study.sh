#!/usr/bin/env bash
# The ε_K convergence study of docs/eps_k-convergence.md. Usage:
#   analysis/eps_k_study.sh [WETFOAM_BINARY] [OUT_DIR]
# then: python3 analysis/eps_k_study.py OUT_DIR
set -euo pipefail
bin=${1:-target/release/wetfoam}
out=${2:-results/eps_k}
epss=(${EPSS:-4e-3 2e-3 1e-3 5e-4 2.5e-4 1.25e-4})
seeds=(1 2 3 4)
# case name | wetfoam run arguments
cases=(
  "phi0.90_kappa0.1|--phi 0.90 --kappa 0.1 --n 2000 --t-end 30 --n-min 300"
  "phi0.875_kappa0|--phi 0.875 --kappa 0 --n 2000 --t-end 150 --n-min 200"
)
for c in "${cases[@]}"; do
  name=${c%%|*}; args=${c#*|}
  for e in "${epss[@]}"; do
    for s in "${seeds[@]}"; do
      d="$out/$name/eps$e/seed$s"
      [ -f "$d/runs.parquet" ] && continue
      # shellcheck disable=SC2086
      "$bin" run $args --eps-k "$e" --seed "$s" --n-log 30 --t-first 0.1 --quiet --out "$d" > "$d.log" 2>&1 || { mkdir -p "$d"; echo "failed: $d" >&2; }
      tail -1 "$d.log" > /dev/null
    done
  done
done
echo "study done: $out"
