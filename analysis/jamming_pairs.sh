#!/usr/bin/env bash
# Side-by-side jamming scan of docs/quasistatic.md: κ = 0, both dynamics modes from the same
# prepared packings (seeds 1..R of `wetfoam run`), gathered into one sweep-layout directory
# per mode for `wetfoam fit`. Usage:
#   analysis/jamming_pairs.sh [WETFOAM_BINARY] [OUT_DIR]
# Sizes: N (400), PHIS ("0.87 0.875 0.88 0.885 0.89 0.90"), SEEDS ("1 2 3"), T_END (60).
set -euo pipefail
bin=${1:-target/release/wetfoam}
out=${2:-results/jamming-pairs}
n=${N:-400}
phis=(${PHIS:-0.87 0.875 0.88 0.885 0.89 0.90})
seeds=(${SEEDS:-1 2 3})
t_end=${T_END:-60}
for mode in quasistatic overdamped; do
  for phi in "${phis[@]}"; do
    for s in "${seeds[@]}"; do
      d="$out/runs/$mode/phi$phi/seed$s"
      [ -f "$d/runs.parquet" ] && continue
      mkdir -p "$(dirname "$d")"
      # Heun, the default when docs/quasistatic.md was written (no role when quasistatic)
      "$bin" run --dynamics "$mode" --integrator heun --phi "$phi" --kappa 0 --n "$n" --t-end "$t_end" --n-min 100 \
        --seed "$s" --n-log 30 --t-first 0.1 --quiet --out "$d" > "$d.log" 2>&1 || echo "failed: $d" >&2
    done
  done
  python3 "$(dirname "$0")/gather_runs.py" "$out/runs/$mode" "$out/$mode"
  "$bin" fit "$out/$mode" --quiet
done
echo "done: $out/quasistatic and $out/overdamped (fits.parquet in each)"
