"""Research scripts of brave-sim: training recipes, cross-validation studies, round scripts and
one-off analyses. Not installed and never imported by brave_sim; run from the repository root
(`python -m research.voice.train_kws`, `bash research/study/run_study.sh`). research/README.md
lists every script, what it produces and how to run it."""
