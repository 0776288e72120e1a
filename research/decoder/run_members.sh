#!/usr/bin/env bash
# Issue 17, item 2 (model side): the runs behind docs/evaluation.md "Issue 17: members".
# Usage: research/decoder/run_members.sh [stage...]  (default: the five stages run, in the
#        order of the list at the end; the session ran the first three in one process and the
#        two EEGNet stages in another, side by side). CPU only, nice 10, one torch thread.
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

stage_members_trial3() {  # PLANNED, stopped after 9 min without a result (CPU): the full new ensemble
  brave eval --train $COHORT $COMMON --models ensemble,bplstm,cnn,rf,eegnet,csp_lda,ts_lr \
    --set 'ensemble.members=["bplstm","cnn","rf","eegnet"]' \
    --out $R/eegmmidb49_loso3_members_trial \
    --title "EEGMMIDB 49 subjects, 3 folds of unseen subjects, whole trials, bplstm+cnn+rf+eegnet"
}
stage_members_trial3_cheap() {  # whole trials: bplstm inside a cheap stack (with rf, ts), baselines
  brave eval --train $COHORT $COMMON --models ensemble,bplstm,rf,csp_lda,ts_lr \
    --set 'ensemble.members=["bplstm","rf","ts"]' --out $R/eegmmidb49_loso3_members_trial_bplstm \
    --title "EEGMMIDB 49 subjects, 3 folds of unseen subjects, whole trials, bplstm+rf+ts"
}
stage_members_trial3_rf_ts() {  # the same stack without bplstm: does it earn its place?
  brave eval --train $COHORT $COMMON --models ensemble --set 'ensemble.members=["rf","ts"]' \
    --out $R/eegmmidb49_loso3_members_trial_rf_ts \
    --title "EEGMMIDB 49 subjects, 3 folds of unseen subjects, whole trials, rf+ts"
}
stage_members_trial3_eegnet() {  # whole trials: EEGNet-8,2 alone (the same folds)
  brave eval --train $COHORT $COMMON --models eegnet --out $R/eegmmidb49_loso3_members_trial_eegnet \
    --title "EEGMMIDB 49 subjects, 3 folds of unseen subjects, whole trials, EEGNet-8,2"
}
stage_members_trial3_eegnet_e60() {  # the same, epoch cap 60 (rule in docs/evaluation.md, before the run)
  brave eval --train $COHORT $COMMON --models eegnet --set eegnet.epochs=60 \
    --out $R/eegmmidb49_loso3_members_trial_eegnet_e60 \
    --title "EEGMMIDB 49 subjects, 3 folds of unseen subjects, whole trials, EEGNet-8,2, up to 60 epochs"
}
stage_members_window3_cheap() {  # 1.2 s windows (150 samples, hop 75): bplstm alone vs the baselines
  brave eval --train $COHORT $COMMON --window 150 --step 75 --models bplstm,csp_lda,ts_lr \
    --out $R/eegmmidb49_loso3_members_window_bplstm \
    --title "EEGMMIDB 49 subjects, 3 folds of unseen subjects, 1.2 s windows, bplstm"
}
stage_members_window3_eegnet() {  # 1.2 s windows: EEGNet-8,2 alone (the same folds)
  brave eval --train $COHORT $COMMON --window 150 --step 75 --models eegnet \
    --out $R/eegmmidb49_loso3_members_window_eegnet \
    --title "EEGMMIDB 49 subjects, 3 folds of unseen subjects, 1.2 s windows, EEGNet-8,2"
}
stage_members_trial3_old_lstm() {  # added after the bplstm run (listed as such): the paper's LSTM, same folds
  brave eval --train $COHORT $COMMON --models lstm --out $R/eegmmidb49_loso3_members_trial_lstm \
    --title "EEGMMIDB 49 subjects, 3 folds of unseen subjects, whole trials, the paper's LSTM"
}

stages=("$@")
[ ${#stages[@]} -gt 0 ] || stages=(members_trial3_cheap members_trial3_rf_ts members_window3_cheap
                                   members_trial3_eegnet members_window3_eegnet)
for s in "${stages[@]}"; do echo "=== stage $s $(date -u +%H:%M:%S)"; "stage_$s"; done
