"""`brave eval`: the decoders scored on folds that cannot leak (MOABB's evaluations, apart from
the models and the runtime).

    datasets      recordings -> labelled trials and windows, each with its trial and subject id
    evaluate      `evaluate`: cross-validation over trials or subjects; every model on the same folds
    calibration   the protocol of `brave eval --calibration`: cohort -> adapt on the wearer -> score
    audit         the confound audit: each model on the ocular channels, below 4 Hz, EOG regressed, by time
    plots         confusion matrices, t-SNE, the window sweep
    online_check  a bundle in the real online path on the synthetic source
    cli           the `brave eval` command

Names are imported on first use (PEP 562).
"""
from __future__ import annotations

from brave_sim.lazy import lazy_exports

_EXPORTS = {
    "expand_paths": "datasets", "load_trials": "datasets", "parse_event_map": "datasets",
    "subject_of": "datasets", "window_set": "datasets",
    "default_model_factories": "evaluate",
    "evaluate_calibration": "calibration",
}

__all__ = sorted(_EXPORTS)


__getattr__ = lazy_exports(__name__, _EXPORTS, globals())
