"""brave_sim.decode: EEG windows in, left / right / idle decisions out.

    models/      the decoders: ICA, CSP features, LSTM/CNN/RF, EEGNet, tangent space, baselines,
                 the stacking ensemble (scikit-learn estimators)
    the runtime  online (the decoder inside the loop), adaptation, bundle, onnx_export,
                 operating_point, selection (goal selection's rule) and calibration_choices
                 (both from one calibration stream), transfer + transfer_bundle (a cohort
                 bundle adapted to a wearer), train (recordings -> a bundle), cli (`brave train`)
    evaluation/  `brave eval`: leak-free cross-validation, the calibration protocol, plots

    from brave_sim.decode import BraveEnsemble, OnlineDecoder
    model = BraveEnsemble(sfreq=125.0, ch_names=CYTON_DAISY_CHANNELS).fit(X, y, groups=trial_ids)
    decoder = OnlineDecoder.from_bundle("models/default")

Names are imported on first use (PEP 562), so `brave_sim.decode.operating_point` or the online
decoder do not pay for torch at import.
"""
from __future__ import annotations

from brave_sim.lazy import lazy_exports

_EXPORTS = {
    "load_bundle": "bundle", "save_bundle": "bundle", "verify_bundle": "bundle",
    "CSPLDAClassifier": "models.baselines",
    "KNOWN_MEMBERS": "models.members", "MEMBER_NAMES": "models.members",
    "BraveEnsemble": "models.ensemble", "mirror_permutation": "models.ensemble",
    "RFClassifier": "models.forest", "ArtifactICA": "models.ica",
    "CNNClassifier": "models.nets", "LSTMClassifier": "models.nets",
    "TangentSpaceClassifier": "models.tangent",
    "OnlineDecoder": "online",
    "export_onnx": "onnx_export", "OnnxEnsemble": "onnx_export",
    "TrainOptions": "train_settings", "TrainSettings": "train_settings", "train_bundle": "train",
}

__all__ = sorted(_EXPORTS)


__getattr__ = lazy_exports(__name__, _EXPORTS, globals())
