"""The decoders, each a scikit-learn estimator on windows (n_windows, n_channels, n_samples) in µV.

    ica             ArtifactICA: ocular/muscle components out, applied online as one matrix
    features        Euclidean alignment, CSP log-variances, window statistics (plain arrays)
    forest          RFClassifier: the tree member on those features
    nets            LSTMClassifier, CNNClassifier: the two torch members
    bandpower_lstm  an LSTM over log band powers;   eegnet: EEGNet-8,2
    tangent         the filter-bank tangent-space member
    baselines       CSP + LDA and tangent space + LR, and per-subject alignment
    members         every member named once: which are bundled, which go into the ONNX graph
    ensemble        BraveEnsemble: the members stacked on out-of-fold probabilities

Names are imported on first use (PEP 562): the torch members load only when asked for.
"""
from __future__ import annotations

from brave_sim.lazy import lazy_exports

_EXPORTS = {
    "ArtifactICA": "ica", "RFClassifier": "forest",
    "CNNClassifier": "nets", "LSTMClassifier": "nets",
    "BandPowerLSTMClassifier": "bandpower_lstm", "EEGNetClassifier": "eegnet",
    "TangentSpaceClassifier": "tangent",
    "CSPLDAClassifier": "baselines", "make_csp_lda": "baselines", "make_ts_lr": "baselines",
    "BUNDLED_MEMBERS": "members", "GRAPH_MEMBERS": "members", "KNOWN_MEMBERS": "members",
    "MEMBER_NAMES": "members", "NET_MEMBERS": "members",
    "BraveEnsemble": "ensemble", "mirror_permutation": "ensemble",
}

__all__ = sorted(_EXPORTS)


__getattr__ = lazy_exports(__name__, _EXPORTS, globals())
