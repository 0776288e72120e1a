#!/usr/bin/env bash
# Issue 17, item 2 (model side): the runs behind docs/evaluation.md "Issue 17: members".
# Usage: research/decoder/run_members.sh [stage...]  (stages: members_trial3 members_window3;
#        default both, in that order). CPU only, nice 10, one torch thread.
# Rules (fixed before the first run, see docs/evaluation.md): brave eval's defaults (loso,
# euclidean alignment, 8-30 Hz, early stopping on 20 % of each fit's training subjects,
# <= 30 epochs, patience 6, stacking by subject), seed 0, 3 folds of whole subjects and 2
# inner stacking folds (the 2 shared cores cannot afford 5 x 4 EEGNet fits in this session).
set -euo pipefail
cd "$(dirname "$0")/../.."
D=${BRAVE_DATA:-../shared/data}/eeg
R=docs/results
PY=${PYTHON:-.venv/bin/python}
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
brave() { nice -n 10 "$PY" -m brave_sim.cli "$@"; }
COHORT="$D/eegmmidb16"
COMMON="--events T1=left,T2=right --folds 3 --stack-folds 2 --seed 0"

stage_members_trial3() {  # whole 4 s trials: the new ensemble, its members read off it, baselines
  brave eval --train $COHORT $COMMON --models ensemble,bplstm,cnn,rf,eegnet,csp_lda,ts_lr \
    --set 'ensemble.members=["bplstm","cnn","rf","eegnet"]' \
    --out $R/eegmmidb49_loso3_members_trial \
    --title "EEGMMIDB 49 subjects, 3 folds of unseen subjects, whole trials, bplstm+cnn+rf+eegnet"
}
stage_members_window3() {  # 1.2 s windows (150 samples, hop 75): the new nets alone vs the baselines
  brave eval --train $COHORT $COMMON --window 150 --step 75 --models bplstm,eegnet,csp_lda,ts_lr \
    --out $R/eegmmidb49_loso3_members_window \
    --title "EEGMMIDB 49 subjects, 3 folds of unseen subjects, 1.2 s windows, bplstm and eegnet alone"
}

stages=("$@")
[ ${#stages[@]} -gt 0 ] || stages=(members_trial3 members_window3)
for s in "${stages[@]}"; do echo "=== stage $s $(date -u +%H:%M:%S)"; "stage_$s"; done
