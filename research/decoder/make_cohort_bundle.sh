#!/usr/bin/env bash
# Rebuild models/eegmmidb_cohort: the pretrained cohort decoder that `brave train/calibrate
# --from` adapts to a new wearer. 49 development EEGMMIDB subjects (R04, R08, R12; T1=left,
# T2=right), the Cyton's 16 channels resampled 160 -> 125 Hz, on the brain-only input issue 22's
# rule chose (docs/evaluation.md, candidate F: 8-30 Hz, from 1.5 s after each cue; the first
# seconds hold the eyes following the target), 150-sample windows (the loop's 1.2 s) every 100
# samples, CSP + LDA (the best model of that input's look: 0.610 per trial, ocular only 0.531),
# per-subject Euclidean alignment. No ICA: one cohort ICA matrix would not fit a new wearer's
# artifacts.
# Run from the repository root:  research/decoder/make_cohort_bundle.sh [OUT]
set -euo pipefail
OUT=${1:-models/eegmmidb_cohort}
export OMP_NUM_THREADS=1
nice -n 10 ${PYTHON:-.venv/bin/python} -m brave_sim.cli train \
  --files ../shared/data/eeg/eegmmidb16 --events T1=left,T2=right \
  --members csp --align euclidean --no-ica --window 150 --step 100 --tmin 1.5 --seed 0 \
  --out "$OUT"
