#!/usr/bin/env bash
# Rebuild models/eegmmidb_cohort (issue 17): the pretrained cohort decoder that
# `brave train/calibrate --from` adapts to a new wearer. 49 development EEGMMIDB subjects
# (R04, R08, R12; T1=left, T2=right), the Cyton's 16 channels resampled 160 -> 125 Hz,
# 150-sample windows (the loop's 1.2 s) every 100 samples from 0.5 s after each cue, CNN + TS
# stacked by subject, per-subject Euclidean alignment, early stopping on 20% of the subjects.
# No ICA: one cohort ICA matrix would not fit a new wearer's artifacts.
# Run from the repository root:  research/decoder/make_cohort_bundle.sh [OUT]
set -euo pipefail
OUT=${1:-models/eegmmidb_cohort}
export OMP_NUM_THREADS=1
nice -n 10 ${PYTHON:-.venv/bin/python} -m brave_sim.cli train \
  --files ../shared/data/eeg/eegmmidb16 --events T1=left,T2=right \
  --members cnn,ts --align euclidean --no-ica --stack-cv subject \
  --val-fraction 0.2 --patience 4 --epochs 20 --window 150 --step 100 --tmin 0.5 --seed 0 \
  --out "$OUT"
