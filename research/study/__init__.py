"""Gain-study scripts behind docs/study.md: run_study.sh (the sweeps), the bundles it needs and the
tables and splits made from kept episodes (results in docs/results/study/)."""
