#!/usr/bin/env bash
# Round 7 (issue 17 item 5): one `brave sweep` of an item-5 scenario as it stands (its [sweep]
# table is the cell fixed before the confirmation), in this process (--serial), at normal
# priority. SCENARIO NAME, then brave sweep arguments (--base-seed, --seeds, --ka 0 for voice
# alone). Output: runs/round7/NAME, then its summary.json and sweep.csv copied into
# docs/results/study/round7/NAME.
#   bash research/study/round7/sweep.sh scenarios/brain_synthetic.toml syn_cell --base-seed 2100 --seeds 15
set -euo pipefail
cd "$(dirname "$0")/../../.."
export MUJOCO_GL=${MUJOCO_GL:-egl} PYOPENGL_PLATFORM=${PYOPENGL_PLATFORM:-egl} RAY_USAGE_STATS_ENABLED=0 OMP_NUM_THREADS=1
PY=${PY:-.venv/bin/python}
scenario=$1; name=$2; shift 2
$PY -m brave_sim.cli sweep "$scenario" --out "runs/round7/$name" --serial --quiet "$@"
mkdir -p "docs/results/study/round7/$name"
cp "runs/round7/$name/summary.json" "runs/round7/$name/sweep.csv" "docs/results/study/round7/$name/"
