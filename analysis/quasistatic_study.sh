#!/usr/bin/env bash
# The quasistatic studies of docs/quasistatic.md: the force-tolerance convergence of the
# quasistatic mode, and the overdamped mode at each ε_K of the ε_K study against it, on the
# same prepared packings (seeds 1–4). Usage:
#   analysis/quasistatic_study.sh [WETFOAM_BINARY] [OUT_DIR]
# then: python3 analysis/quasistatic_study.py OUT_DIR
set -euo pipefail
bin=${1:-target/release/wetfoam}
out=${2:-results/quasistatic}
n=${N:-500}
seeds=(${SEEDS:-1 2 3 4})
# variant name | wetfoam run arguments (the order is the order of computation); the overdamped
# variants name Heun, the default when docs/quasistatic.md was written
variants=(
  "qs-ftol1e-4|--dynamics quasistatic --force-tol 1e-4"
  "qs-ftol1e-3|--dynamics quasistatic --force-tol 1e-3"
  "od-eps4e-3|--eps-k 4e-3 --integrator heun"
  "od-eps1e-3|--eps-k 1e-3 --integrator heun"
  "od-eps2.5e-4|--eps-k 2.5e-4 --integrator heun"
  "od-eps1.25e-4|--eps-k 1.25e-4 --integrator heun"
  "od-eps6.25e-5|--eps-k 6.25e-5 --integrator heun"
  "qs-ftol1e-5|--dynamics quasistatic --force-tol 1e-5"
)
cases=(
  "phi0.90_kappa0.1|--phi 0.90 --kappa 0.1 --t-end ${T90:-20} --n-min 100"
  "phi0.875_kappa0|--phi 0.875 --kappa 0 --t-end ${T875:-50} --n-min 100"
)
for v in "${variants[@]}"; do
  vname=${v%%|*}; vargs=${v#*|}
  for c in "${cases[@]}"; do
    cname=${c%%|*}; cargs=${c#*|}
    for s in "${seeds[@]}"; do
      d="$out/$cname/$vname/seed$s"
      [ -f "$d/runs.parquet" ] && continue
      mkdir -p "$(dirname "$d")"
      # shellcheck disable=SC2086
      "$bin" run $cargs $vargs --n "$n" --seed "$s" --n-log 30 --t-first 0.1 --quiet --out "$d" > "$d.log" 2>&1 \
        || echo "failed: $d (see $d.log)" >&2
    done
  done
done
echo "study done: $out"
