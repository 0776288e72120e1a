#!/usr/bin/env bash
# Round 6 (issue 17 item 3): one `brave sweep` of a control design on the calibrated synthetic
# cohort (scenarios/sweep_synthetic_calibrated.toml, round 5's simulated user and options), in
# this process (--serial), episodes kept. NAME, then brave sweep arguments (--ka, --kh, --seeds,
# --base-seed, --subjects, --set control__design=...). Output: runs/round6/NAME.
#   bash research/study/round6/sweep.sh gated_pick --set control__design=voice_gated --ka 0.02 --kh 0.12
set -euo pipefail
cd "$(dirname "$0")/../../.."
export MUJOCO_GL=${MUJOCO_GL:-egl} RAY_USAGE_STATS_ENABLED=0 OMP_NUM_THREADS=1
PY=${PY:-.venv/bin/python}
SCENARIO=${SCENARIO:-scenarios/sweep_synthetic_calibrated.toml}
name=$1; shift
# round 5's options (docs/study.md, round 5): the user model as it was there
R5=(--set user__accept_after_landing=true --set user__nudge_after_landing=true
    --set user__imagery_tries=1 --set control__nudge_halving=true)
nice -n 10 $PY -m brave_sim.cli sweep "$SCENARIO" --out "runs/round6/$name" --serial --quiet \
    --keep-episodes "${R5[@]}" "$@"
