#!/usr/bin/env bash
# Round 3 (issue 3), step 5: is a whole-trial (4 s window) model a usable ONLINE option?
# `brave train` on the 39 training subjects of the seed-0 LOSO fold 1 (the settings of stage
# loso_trial_es: lstm+cnn+rf, early stopping on 20 % of the training subjects, aligned, one
# 4 s window per trial, no ICA as in the evaluation), then the fold's 10 unseen subjects replayed
# through StreamingFilter -> OnlineDecoder (500-sample ring buffer, onnxruntime, 15 Hz), without
# and with unsupervised re-centring, then the latency benchmark. Outputs in
# docs/results/trial_bundle_online/. CPU only, nice 10.
set -euo pipefail
cd "$(dirname "$0")/../.."
D=${BRAVE_DATA:-../shared/data}/eeg/eegmmidb16
OUT=docs/results/trial_bundle_online
BUNDLE=${BUNDLE:-${TMPDIR:-/tmp}/brave_trial_bundle}
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
TEST="S024 S013 S037 S006 S004 S005 S020 S023 S048 S038"   # seed-0 fold 1 of loso_trial_es
TRAIN=(); for d in "$D"/S*; do case " $TEST " in *" $(basename "$d") "*) ;; *) TRAIN+=("$d");; esac; done
TESTF=(); for s in $TEST; do TESTF+=("$D/$s"); done
nice -n 10 .venv/bin/brave train --files "${TRAIN[@]}" --events T1=left,T2=right --window 500 --step 500 \
  --tmin 0 --align euclidean --members lstm,cnn,rf --epochs 30 --val-fraction 0.2 --patience 6 \
  --stack-cv subject --no-ica --out "$BUNDLE"
cp "$BUNDLE/manifest.json" $OUT/manifest.json
for a in none recentre; do
  nice -n 10 .venv/bin/python benchmarks/bench_decode_trial_online.py --bundle "$BUNDLE" --adaptation $a \
    --files "${TESTF[@]}" | tee $OUT/online_$a.json
done
nice -n 10 .venv/bin/python benchmarks/bench_decode_latency.py --bundle "$BUNDLE" --n 1000 | tee $OUT/latency.txt
