#!/usr/bin/env bash
# Issue 13's first learning check: Dy-Reaching at 0.011 m/step, 2 seeds x 5 epochs, 7 configurations.
# Runs land in benchmarks/results/issue13-learning-check/runs/<run_id>/ (config.json + metrics.parquet
# are committed); one log per run in $LOGS (default /tmp/issue13-logs).
# Usage: bash benchmarks/issue13_learning_check.sh [parallel jobs, default 2]
set -uo pipefail
JOBS=${1:-2}
OUT=benchmarks/results/issue13-learning-check
CONFIGS=(
  "plain|--method plain"
  "her|--method her"
  "dher|--method dher"
  "plain-initial|--method plain --hp goal_view=initial"
  "her-initial|--method her --hp goal_view=initial"
  "her-ours|--method her --env goal_start=ours"
  "dher-ours|--method dher --env goal_start=ours"
)
LOGS=${LOGS:-/tmp/issue13-logs}
mkdir -p "$LOGS"
for seed in 0 1; do
  for entry in "${CONFIGS[@]}"; do
    name=${entry%%|*}; args=${entry#*|}
    while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do wait -n; done
    # shellcheck disable=SC2086
    dherbench train --task dy-reaching --velocity 0.011 --epochs 5 --seed "$seed" $args --out "$OUT" \
      > "$LOGS/$name-seed$seed.log" 2>&1 &
  done
done
wait
