#!/usr/bin/env bash
# The exact runs behind docs/evaluation.md. Each writes docs/results/<name>/{results.json,*.png}.
# Usage: research/decoder/run_evaluations.sh [stage...]   (stages: s001 mi loso_base loso_all
#        within_base synth artifacts within_all loso_stack loso_epoch loso_epoch_all
#        loso_epoch_all15 loso_epoch_all15_seed1 loso_trial_es loso_trial_es_seed1 loso_window_es
#        loso_trial_es_cnn_rf_ts loso_trial_es_cnn_rf_ts_seed1 loso_window_es_jitter;
#        default: all, in that order). CPU only, nice 10.
set -euo pipefail
cd "$(dirname "$0")/../.."
D=${BRAVE_DATA:-../shared/data}/eeg
R=docs/results
BRAVE="nice -n 10 .venv/bin/brave"
# brave eval's defaults became the headline configuration (whole 4 s trials, loso, aligned, early
# stopping, stacked by subject); these runs were made with the old ones, so each line starts from them
# (later flags on a line win, and --set ensemble.X overrides the --val-fraction/--stack-* flags).
OLD_DEFAULTS="--models ensemble,lstm,cnn,rf,csp_lda,ts_lr --protocol within --window 150 --step 25 --align none --val-fraction 0 --stack-cv trial --stack-folds 4 --sweep 63,100,150,200,250 --tsne-points 1500"
brave_eval() { $BRAVE eval $OLD_DEFAULTS "$@"; }
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
# Deep members on 2 shared CPU cores: few epochs, stacking with 3 inner folds.
SMALL="--set ensemble.epochs=10 --set ensemble.cv=3"
SMALL_BIG="--set ensemble.epochs=3 --set ensemble.cv=3"
COHORT="$D/eegmmidb16"

stage_s001() {
  brave_eval --train $D/eegmmidb/S001/S001R04.edf --events T1=left,T2=right --out $R/s001_imagery \
    --folds 5 $SMALL --sweep-folds 5 --title "EEGMMIDB S001 imagery R04, within"
  brave_eval --train $D/eegmmidb/S001/S001R0[37].edf $D/eegmmidb/S001/S001R11.edf --events T1=left,T2=right \
    --out $R/s001_executed --folds 5 $SMALL --sweep-folds 5 --title "EEGMMIDB S001 executed R03/R07/R11, within"
}
stage_mi() {
  brave_eval --train $D/mi_openbci --channels file --events MI_right_hand_grasp=right,rest=rest \
    --out $R/mi_openbci_within --folds 5 $SMALL --sweep none --title "MI-OpenBCI right-hand imagery vs rest, within"
  brave_eval --train $D/mi_openbci --channels file --events MI_right_hand_grasp=right,rest=rest \
    --protocol loso --align euclidean --out $R/mi_openbci_loso $SMALL --sweep none \
    --title "MI-OpenBCI, leave one subject out, aligned"
}
stage_loso_base() {
  for align in none; do  # the aligned baselines are in loso_all (same folds as the ensemble)
    brave_eval --train $COHORT --events T1=left,T2=right --protocol loso --folds 7 --align $align --step 50 \
      --models csp_lda,ts_lr --sweep none --out $R/eegmmidb49_loso7_baselines_$align \
      --title "EEGMMIDB 49 subjects, 7 folds of unseen subjects, align=$align"
  done
}
stage_within_base() {
  brave_eval --train $COHORT --events T1=left,T2=right --protocol within --folds 5 --step 50 \
    --models csp_lda,ts_lr --sweep none --out $R/eegmmidb49_within_baselines \
    --title "EEGMMIDB 49 subjects, within-subject 5-fold"
}
stage_within_all() {  # all six models on the first 4 subjects of the cohort
  brave_eval --train $COHORT/S00[2-5] --events T1=left,T2=right --protocol within \
    --folds 5 --step 50 $SMALL --sweep none --out $R/eegmmidb4_within_all \
    --title "EEGMMIDB S002-S005, within-subject 5-fold"
}
stage_loso_all() {  # all six models, 49 subjects in 5 folds of whole subjects, aligned
  brave_eval --train $COHORT --events T1=left,T2=right --protocol loso --folds 5 --align euclidean \
    --step 75 $SMALL_BIG --sweep none --tsne-points 1500 --out $R/eegmmidb49_loso5_all_euclidean \
    --title "EEGMMIDB 49 subjects, 5 folds of unseen subjects, aligned"
}
stage_synth() {
  local S=${TMPDIR:-/tmp}/brave_synth_cohort
  [ -d $S ] || nice -n 10 .venv/bin/brave synth --subjects 6 --trials 15 --classes left,right,idle --seed 7 --out $S
  brave_eval --train $S --events left=left,right=right,idle=idle --protocol within --folds 5 --step 50 \
    $SMALL --sweep-folds 2 --out $R/synthetic6_within --title "synthetic cohort (6), within"
  brave_eval --train $S --events left=left,right=right,idle=idle --protocol loso --folds 6 --align euclidean \
    --step 50 $SMALL --sweep none --out $R/synthetic6_loso --title "synthetic cohort (6), unseen subjects"
}
stage_artifacts() {  # train on class-confounded blinks, test on clean sessions of the same subjects
  local A=${TMPDIR:-/tmp}/brave_artifact_sets
  [ -d $A/clean ] || nice -n 10 .venv/bin/python -m research.decoder.make_artifact_sets $A
  local EV="--events left=left,right=right --band 1,40 --sweep none $SMALL"
  brave_eval --train $A/confounded --protocol within --folds 5 $EV --out $R/artifacts_confounded_cv \
    --title "confounded blinks, CV inside the confounded sessions"
  brave_eval --train $A/confounded --test $A/clean $EV --out $R/artifacts_to_clean_noica \
    --title "train confounded -> test clean, no ICA"
  brave_eval --train $A/confounded --test $A/clean $EV --ica --models ensemble,csp_lda,ts_lr \
    --out $R/artifacts_to_clean_ica --title "train confounded -> test clean, ICA on the training data"
}

stage_loso_stack() {  # round 2 (issue 3): baselines inside the stack, stacking folds of whole subjects
  brave_eval --train $COHORT --events T1=left,T2=right --protocol loso --folds 5 --align euclidean \
    --step 75 --set ensemble.epochs=5 --set ensemble.cv=3 --set ensemble.stack_cv=subject \
    --set 'ensemble.members=["lstm","cnn","rf","ts","csp"]' --sweep none --tsne-points 1500 \
    --out $R/eegmmidb49_loso5_stack_subject \
    --title "EEGMMIDB 49 subjects, 5 folds of unseen subjects, aligned, stacked by subject"
}
stage_loso_epoch() {  # whole-trial epochs (one 4 s window per trial): a trial score, not per window
  brave_eval --train $COHORT --events T1=left,T2=right --protocol loso --folds 5 --align euclidean \
    --window 500 --step 500 --models ensemble,csp_lda,ts_lr --set ensemble.cv=3 \
    --set ensemble.stack_cv=subject --set 'ensemble.members=["rf","ts","csp"]' --sweep none \
    --tsne-points 0 --out $R/eegmmidb49_loso5_trial_epochs \
    --title "EEGMMIDB 49 subjects, 5 folds of unseen subjects, aligned, whole-trial epochs"
}
stage_loso_epoch_all() {  # the same whole-trial epochs with all five members (deep ones 5 epochs)
  brave_eval --train $COHORT --events T1=left,T2=right --protocol loso --folds 5 --align euclidean \
    --window 500 --step 500 --set ensemble.epochs=5 --set ensemble.cv=3 --set ensemble.stack_cv=subject \
    --set 'ensemble.members=["lstm","cnn","rf","ts","csp"]' --sweep none --tsne-points 0 \
    --out $R/eegmmidb49_loso5_trial_epochs_all \
    --title "EEGMMIDB 49 subjects, 5 folds of unseen subjects, aligned, whole-trial epochs, all members"
}
stage_loso_epoch_all15() {  # the same with 15 epochs (chosen on the development protocol:
  # CNN alone on whole-trial epochs of S002-S025 0.546 / 0.623 / 0.659 at 5 / 10 / 15 epochs)
  brave_eval --train $COHORT --events T1=left,T2=right --protocol loso --folds 5 --align euclidean \
    --window 500 --step 500 --set ensemble.epochs=15 --set ensemble.cv=3 --set ensemble.stack_cv=subject \
    --set 'ensemble.members=["lstm","cnn","rf","ts","csp"]' --sweep none --tsne-points 1500 \
    --out $R/eegmmidb49_loso5_trial_epochs_all15 \
    --title "EEGMMIDB 49 subjects, 5 folds of unseen subjects, aligned, whole-trial epochs, 15 epochs"
}

stage_loso_epoch_all15_seed1() {  # confirmation of loso_epoch_all15 on five other subject folds
  brave_eval --train $COHORT --events T1=left,T2=right --protocol loso --folds 5 --align euclidean \
    --window 500 --step 500 --set ensemble.epochs=15 --set ensemble.cv=3 --set ensemble.stack_cv=subject \
    --set 'ensemble.members=["lstm","cnn","rf","ts","csp"]' --sweep none --tsne-points 0 --seed 1 \
    --out $R/eegmmidb49_loso5_trial_epochs_all15_seed1 \
    --title "EEGMMIDB 49 subjects, 5 OTHER folds of unseen subjects (seed 1), aligned, whole-trial epochs, 15 epochs: confirmation run"
}

# Round 3 (issue 3): early stopping of the deep members on validation SUBJECTS held out of each
# training fold (20% of its subjects, best validation loss, up to 30 epochs, patience 6): no
# choice involves a test subject. The paper's three members only (lstm, cnn, rf): bundleable.
# These settings were fixed before any of these runs; seed 1 is the confirmation run.
ES="--set ensemble.epochs=30 --set ensemble.val_fraction=0.2 --set ensemble.patience=6 --set ensemble.cv=3 --set ensemble.stack_cv=subject"
stage_loso_trial_es() {
  brave_eval --train $COHORT --events T1=left,T2=right --protocol loso --folds 5 --align euclidean \
    --window 500 --step 500 $ES --set 'ensemble.members=["lstm","cnn","rf"]' --sweep none --tsne-points 0 \
    --out $R/eegmmidb49_loso5_trial_es \
    --title "EEGMMIDB 49 subjects, 5 folds of unseen subjects, aligned, whole-trial epochs, lstm+cnn+rf, early stopping on training subjects"
}
stage_loso_trial_es_seed1() {  # the same on five other subject folds: confirmation
  brave_eval --train $COHORT --events T1=left,T2=right --protocol loso --folds 5 --align euclidean \
    --window 500 --step 500 $ES --set 'ensemble.members=["lstm","cnn","rf"]' --sweep none --tsne-points 0 \
    --seed 1 --out $R/eegmmidb49_loso5_trial_es_seed1 \
    --title "EEGMMIDB 49 subjects, 5 OTHER folds (seed 1), aligned, whole-trial epochs, lstm+cnn+rf, early stopping: confirmation"
}
stage_loso_window_es() {  # the same early stopping on 1.2 s windows (150/75), the folds of loso_stack
  brave_eval --train $COHORT --events T1=left,T2=right --protocol loso --folds 5 --align euclidean \
    --step 75 $ES --set 'ensemble.members=["lstm","cnn","rf"]' --sweep none --tsne-points 0 \
    --out $R/eegmmidb49_loso5_window_es \
    --title "EEGMMIDB 49 subjects, 5 folds of unseen subjects, aligned, 1.2 s windows, lstm+cnn+rf, early stopping on training subjects"
}
# Decided after the seed-0 run above had shown the LSTM useless on whole trials (best validation
# epoch 1-3, 0.517), before looking at any of these: the bundleable stack without the LSTM,
# with the tangent-space member (it runs beside the ONNX graph), on both partitions.
stage_loso_trial_es_cnn_rf_ts() {
  brave_eval --train $COHORT --events T1=left,T2=right --protocol loso --folds 5 --align euclidean \
    --window 500 --step 500 $ES --set 'ensemble.members=["cnn","rf","ts"]' --sweep none --tsne-points 0 \
    --models ensemble,cnn,rf,csp_lda,ts_lr \
    --out $R/eegmmidb49_loso5_trial_es_cnn_rf_ts \
    --title "EEGMMIDB 49 subjects, 5 folds of unseen subjects, aligned, whole-trial epochs, cnn+rf+ts, early stopping"
}
stage_loso_trial_es_cnn_rf_ts_seed1() {
  brave_eval --train $COHORT --events T1=left,T2=right --protocol loso --folds 5 --align euclidean \
    --window 500 --step 500 $ES --set 'ensemble.members=["cnn","rf","ts"]' --sweep none --tsne-points 0 \
    --models ensemble,cnn,rf,csp_lda,ts_lr \
    --seed 1 --out $R/eegmmidb49_loso5_trial_es_cnn_rf_ts_seed1 \
    --title "EEGMMIDB 49 subjects, 5 OTHER folds (seed 1), aligned, whole-trial epochs, cnn+rf+ts, early stopping"
}
stage_loso_window_es_jitter() {  # loso_window_es + training-time jitter (amplitude x U(0.8, 1.2), noise 0.1 sd)
  brave_eval --train $COHORT --events T1=left,T2=right --protocol loso --folds 5 --align euclidean \
    --step 75 $ES --set ensemble.jitter_scale=0.2 --set ensemble.jitter_noise=0.1 \
    --set 'ensemble.members=["lstm","cnn","rf"]' --sweep none --tsne-points 0 \
    --out $R/eegmmidb49_loso5_window_es_jitter \
    --title "EEGMMIDB 49 subjects, 5 folds of unseen subjects, aligned, 1.2 s windows, lstm+cnn+rf, early stopping + jitter"
}

stages=("$@")
[ ${#stages[@]} -gt 0 ] || stages=(s001 mi loso_base loso_all within_base synth artifacts within_all loso_stack loso_epoch loso_epoch_all loso_epoch_all15 loso_epoch_all15_seed1 loso_trial_es loso_trial_es_seed1 loso_window_es loso_trial_es_cnn_rf_ts loso_trial_es_cnn_rf_ts_seed1 loso_window_es_jitter)
for s in "${stages[@]}"; do echo "=== stage $s $(date -u +%H:%M:%S)"; "stage_$s"; done
