#!/usr/bin/env bash
# Re-run the study behind docs/study.md: the sweeps, outputs copied into docs/results/study/<name>/.
# Runs on local Ray (one worker per core); a few minutes (decoder model) to ~10 min (real decoder)
# each on a 2-core machine. Gains of the confirmation runs (fresh seeds / voice alone) are the
# best cell of the decoder-model grid: BEST_KA, BEST_KH. The synthetic and replay grids hold
# K_a = 0 (voice alone) themselves.
set -euo pipefail
cd "$(dirname "$0")/../.."
export MUJOCO_GL=${MUJOCO_GL:-egl} RAY_USAGE_STATS_ENABLED=0
BRAVE=${BRAVE:-.venv/bin/brave}
OUT=${OUT:-runs/study}
WORKERS=${WORKERS:-2}
# Another voice evaluation for every sweep: VOICE_EVAL is read like the scenarios' own
# voice.eval_file (relative to scenarios/), e.g. ../docs/results/voice/embed_test/voice_eval.json.
# It is copied once into $OUT (the sweeps read that copy, so a file rewritten mid-run cannot mix
# two rate sets) and next to each study's results as voice_eval_used.json. Empty: the scenarios'
# own file (embed_test since round 3; round 2 ran with ../docs/results/voice/kws_test/voice_eval.json). SUFFIX names the output folders apart (e.g. _embed keeps the kws-rate results).
VOICE_EVAL=${VOICE_EVAL:-}
SUFFIX=${SUFFIX:-}
# scenario keys for every sweep, e.g. SET=control__nudge_halving=true SUFFIX=_halving (round 3b)
SET=${SET:-}
# the K_h list of the voice_alone stage and the synthetic grid's (empty: the scenario's)
VA_KH=${VA_KH:-0.08,0.12,0.2}
SYN_KH=${SYN_KH:-}
# the cells re-run on fresh seeds: pick them from the matching grid first
SYN_BEST_KA=${SYN_BEST_KA:-0.01,0.02} SYN_BEST_KH=${SYN_BEST_KH:-0.12}
REP_BEST_KA=${REP_BEST_KA:-0.01,0.02} REP_BEST_KH=${REP_BEST_KH:-0.12}
# first seed of the fresh-seed runs (round 4 confirms on 300 and up, never used before)
BEST_SEED=${BEST_SEED:-100} CONFIRM_SEED=${CONFIRM_SEED:-200}
which=${1:-all}

VOICE=()
for kv in $SET; do VOICE+=(--set "$kv"); done
if [[ -n $VOICE_EVAL ]]; then
  src=$VOICE_EVAL; [[ $src = /* ]] || src=scenarios/$src
  [ -f "$src" ] || { echo "VOICE_EVAL: $src does not exist" >&2; exit 2; }
  mkdir -p "$OUT"
  snapshot="$OUT/voice_eval$SUFFIX.json"
  cp "$src" "$snapshot"
  VOICE+=(--set "voice__eval_file=$(realpath "$snapshot")")
fi

run() {  # name, scenario, extra args...
  local name=$1$SUFFIX scenario=$2; shift 2
  nice -n 10 $BRAVE sweep "$scenario" --out "$OUT/$name" --keep-episodes --workers "$WORKERS" "$@" "${VOICE[@]}"
  collect "$name"
}

collect() {  # name: a finished sweep in $OUT/name -> docs/results/study/name
  local name=$1
  mkdir -p "docs/results/study/$name"
  [[ -n $VOICE_EVAL ]] && cp "$snapshot" "docs/results/study/$name/voice_eval_used.json"
  # the loop's own count of the HITL gain (whole-action cancellation), per gain pair
  .venv/bin/python -m research.study.online_gap.hitl_gain "$OUT/$name/episodes" \
      > "docs/results/study/$name/hitl_gain_loop.json"
  # where the joint travel came from: the decoder (K_a a) or the voice nudges (K_h H)
  .venv/bin/python -m research.study.decoder_share "$OUT/$name/episodes" \
      > "docs/results/study/$name/decoder_share.json"
  # that HITL gain split: decisions with a voice nudge vs the corrections ("no", vetoes) alone
  .venv/bin/python -m research.study.hitl_split "$OUT/$name/episodes" \
      > "docs/results/study/$name/hitl_split.json"
  cp "$OUT/$name"/{sweep.csv,summary.json,heatmap_success.png,heatmap_time.png,hitl_accuracy.png} \
     "docs/results/study/$name/"
  [ -f "$OUT/$name/heatmap_success_any_time.png" ] && cp "$OUT/$name/heatmap_success_any_time.png" "docs/results/study/$name/"
  return 0
}

if [[ $which == all || $which == simulated ]]; then
  run simulated scenarios/sweep_simulated.toml
  # the same user, told to travel coarsely by voice (what it does with the real decoder)
  run simulated_coarse scenarios/sweep_simulated.toml --ka 0.02,0.04 --kh 0.2,0.3 \
      --set user__coarse_by_voice=true
fi
if [[ $which == all || $which == simulated_best ]]; then
  # 50 fresh seeds (the grid used seeds 0-9): the best cell, K_a 0.02, and voice alone (K_a = 0) at its K_h
  run simulated_best scenarios/sweep_simulated.toml --ka "0,${BEST_KA:-0.01},0.02" --kh "${BEST_KH:-0.08}" \
      --seeds 50 --base-seed 100
fi
if [[ $which == all || $which == synthetic ]]; then
  # the grid holds K_a = 0 (voice alone) next to the decoder's gains
  run synthetic scenarios/sweep_synthetic.toml --seeds 1 ${SYN_KH:+--kh "$SYN_KH"}
fi
if [[ $which == all || $which == voice_alone ]]; then
  # voice alone (K_a = 0): the EEG and the decoder move nothing, so the subject does not matter
  # and only the seed (object placement, voice draws) does: 25 fresh seeds, one subject
  run voice_alone scenarios/sweep_synthetic.toml --ka 0 --kh "$VA_KH" --seeds 25 --base-seed 100 \
      --subjects 0
fi
if [[ $which == voice_alone_confirm ]]; then
  # the voice-alone pick again on 50 seeds never used for a pick (200-249; round 4: 300-349);
  # not part of "all"
  run voice_alone_confirm scenarios/sweep_synthetic.toml --ka 0 --kh "${VA_CONFIRM_KH:-0.12}" \
      --seeds 50 --base-seed "$CONFIRM_SEED" --subjects 0
fi
if [[ $which == all || $which == synthetic_best ]]; then
  # the best decoder cells of the synthetic grid again, 3 fresh seeds per subject
  run synthetic_best scenarios/sweep_synthetic.toml --ka "$SYN_BEST_KA" --kh "$SYN_BEST_KH" --seeds 3 --base-seed "$BEST_SEED"
fi
if [[ $which == all || $which == synthetic_threshold ]]; then
  # a stricter decoder threshold (fewer false movements at rest; the grid used 0.45 / 0.05)
  for th in 0.55 0.65; do
    nice -n 10 $BRAVE sweep scenarios/sweep_synthetic.toml --ka 0.01,0.02 --kh 0.12 --seeds 1 \
        --set decoder__threshold=$th --out "$OUT/syn_th$th$SUFFIX" --workers "$WORKERS" "${VOICE[@]}"
    mkdir -p "docs/results/study/synthetic_threshold$SUFFIX/th$th"
    cp "$OUT/syn_th$th$SUFFIX"/{summary.json,sweep.csv} "docs/results/study/synthetic_threshold$SUFFIX/th$th/"
  done
  # threshold 0.65 on fresh seeds, synthetic cohort and replayed EEG
  for pair in "syn_th0.65_fresh scenarios/sweep_synthetic.toml 3" "rep_th0.65_fresh scenarios/sweep_replay.toml 4"; do
    set -- $pair
    nice -n 10 $BRAVE sweep "$2" --ka 0.01 --kh 0.12 --seeds "$3" --base-seed 100 \
        --set decoder__threshold=0.65 --out "$OUT/$1$SUFFIX" --workers "$WORKERS" --keep-episodes "${VOICE[@]}"
    mkdir -p "docs/results/study/synthetic_threshold$SUFFIX/$1"
    cp "$OUT/$1$SUFFIX"/{summary.json,sweep.csv} "docs/results/study/synthetic_threshold$SUFFIX/$1/"
    .venv/bin/python -m research.study.decoder_share "$OUT/$1$SUFFIX/episodes" \
        > "docs/results/study/synthetic_threshold$SUFFIX/$1/decoder_share.json"
  done
fi
if [[ $which == all || $which == replay ]]; then
  [ -d runs/study_bundles/S006 ] || .venv/bin/python -m research.study.make_replay_bundles \
      --subjects S002,S003,S004,S005,S006 --out runs/study_bundles
  run replay scenarios/sweep_replay.toml
  cp runs/study_bundles/offline_scores.json "docs/results/study/replay$SUFFIX/bundle_offline_scores.json"
fi
if [[ $which == all || $which == replay_best ]]; then
  # the best decoder cells of the replay grid again, 4 fresh seeds per subject
  run replay_best scenarios/sweep_replay.toml --ka "$REP_BEST_KA" --kh "$REP_BEST_KH" --seeds 4 --base-seed "$BEST_SEED"
fi

# ---- round 5: the decoder at a calibrated operating point (docs/study.md, round 5) ----
# REST_FALSE: the budget of decisions at rest that may move the arm (0.02 / 0.05 / 0.10 measured)
REST_FALSE=${REST_FALSE:-0.05}
if [[ $which == synthetic_calibrated || $which == synthetic_calibrated_confirm ]]; then
  # each subject's own bundle (6 min calibration session) at the threshold a third session gave
  if [ -f runs/calibrated_bundles/s9/manifest.json ]; then
    .venv/bin/python -m research.study.make_calibrated_bundles --subjects 0-9 \
        --out runs/calibrated_bundles --only-threshold --rest-false "$REST_FALSE"
  else
    .venv/bin/python -m research.study.make_calibrated_bundles --subjects 0-9 \
        --out runs/calibrated_bundles --rest-false "$REST_FALSE"
  fi
fi
if [[ $which == synthetic_calibrated ]]; then
  run "synthetic_calibrated_fa$REST_FALSE" scenarios/sweep_synthetic_calibrated.toml \
      --ka 0.01,0.02 --kh 0.12,0.2 --seeds 2
  cp runs/calibrated_bundles/offline_scores.json "docs/results/study/synthetic_calibrated_fa$REST_FALSE$SUFFIX/"
  # models/default on the same seeds and cells, K_a = 0 beside them
  run synthetic_r5_grid scenarios/sweep_synthetic.toml --ka 0,0.01,0.02 --kh 0.12,0.2 --seeds 2
fi
if [[ $which == synthetic_calibrated_confirm ]]; then
  # the picks on 5 fresh seeds per subject (R5_SEED and up; round 5: 600, 700, 800, 900),
  # models/default and the voice alone beside them
  run "synthetic_calibrated_confirm${R5_SEED:-600}_fa$REST_FALSE" scenarios/sweep_synthetic_calibrated.toml \
      --ka 0.01 --kh 0.12,0.2 --seeds 5 --base-seed "${R5_SEED:-600}"
  run "synthetic_r5_confirm${R5_SEED:-600}" scenarios/sweep_synthetic.toml --ka 0,0.01 --kh 0.12,0.2 \
      --seeds 5 --base-seed "${R5_SEED:-600}"
fi
if [[ $which == replay_op || $which == replay_op_confirm ]]; then
  [ -d runs/study_bundles/S006 ] || .venv/bin/python -m research.study.make_replay_bundles \
      --subjects S002,S003,S004,S005,S006 --out runs/study_bundles
  .venv/bin/python -m research.study.make_replay_operating_points --bundles runs/study_bundles \
      --out runs/study_bundles_op --rest-false "$REST_FALSE"
fi
if [[ $which == replay_op ]]; then
  run "replay_op_fa$REST_FALSE" scenarios/sweep_replay_operating_point.toml --ka 0.01,0.02 \
      --kh 0.12,0.2 --seeds 4
  cp runs/study_bundles_op/operating_points.json "docs/results/study/replay_op_fa$REST_FALSE$SUFFIX/"
  run replay_r5_grid scenarios/sweep_replay.toml --ka 0,0.01,0.02 --kh 0.12,0.2 --seeds 4
fi
if [[ $which == replay_op_confirm ]]; then
  # 10 fresh seeds per subject (R5_SEED and up; round 5 used 700, 800 and 900)
  run "replay_op_confirm${R5_SEED:-600}_fa$REST_FALSE" scenarios/sweep_replay_operating_point.toml \
      --ka "${REP_OP_KA:-0.01,0.02}" --kh "${REP_OP_KH:-0.12}" --seeds 10 --base-seed "${R5_SEED:-600}"
  run "replay_r5_confirm${R5_SEED:-600}" scenarios/sweep_replay.toml --ka "0,${REP_OP_KA:-0.01,0.02}" \
      --kh "${REP_OP_KH:-0.12}" --seeds 10 --base-seed "${R5_SEED:-600}"
fi
