"""Round 5 scripts: baselines on the calibration sessions, the default bundle at an operating
point, the pooled confirmation figures (results in docs/results/study/round5/)."""
