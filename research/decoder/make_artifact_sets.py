"""Synthetic sessions for the artifact-reliance study: the same subjects twice, once with blinks
whose rate rises six-fold during 'left' imagery (the class-correlated confound), once clean.

Usage: make_artifact_sets.py OUT_DIR  ->  OUT_DIR/confounded/*.fif and OUT_DIR/clean/*.fif
"""
import sys
from pathlib import Path

from brave_sim.eeg.artifacts import ArtifactConfig
from brave_sim.eeg.synthetic import make_cohort, synthesize_session

out = Path(sys.argv[1])
confound = ArtifactConfig.from_names(["blink"], confound="blink", confound_class="left", confound_gain=6.0)
for kind, artifacts, seed0 in (("confounded", confound, 100), ("clean", None, 200)):
    (out / kind).mkdir(parents=True, exist_ok=True)
    for subject in make_cohort(6, seed=11):
        raw = synthesize_session(subject, 20, ("left", "right"), seed=seed0 + subject.subject_id, artifacts=artifacts)
        raw.save(out / kind / f"S{subject.subject_id:03d}_raw.fif", overwrite=True, verbose="error")
print(f"wrote {out}")
