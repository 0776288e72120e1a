"""brave_sim.decode: the BRAVE decoder (ICA, CSP, LSTM + CNN + RF stacking), bundles, ONNX.

    from brave_sim.decode import BraveEnsemble, OnlineDecoder
    model = BraveEnsemble(sfreq=125.0, ch_names=CYTON_DAISY_CHANNELS).fit(X, y, groups=trial_ids)
    decoder = OnlineDecoder.from_bundle("models/default")
"""
from brave_sim.decode.bundle import load_bundle, save_bundle, verify_bundle
from brave_sim.decode.baselines import CSPLDAClassifier
from brave_sim.decode.ensemble import KNOWN_MEMBERS, MEMBER_NAMES, BraveEnsemble, mirror_permutation
from brave_sim.decode.forest import RFClassifier
from brave_sim.decode.ica import ArtifactICA
from brave_sim.decode.nets import CNNClassifier, LSTMClassifier
from brave_sim.decode.online import OnlineDecoder
from brave_sim.decode.tangent import TangentSpaceClassifier

__all__ = ["ArtifactICA", "BraveEnsemble", "CNNClassifier", "CSPLDAClassifier", "KNOWN_MEMBERS",
           "LSTMClassifier", "MEMBER_NAMES", "OnlineDecoder", "RFClassifier", "TangentSpaceClassifier",
           "load_bundle", "mirror_permutation", "save_bundle", "verify_bundle"]


def __getattr__(name):  # onnx is heavier; load it on first use
    if name in ("export_onnx", "OnnxEnsemble"):
        from brave_sim.decode import onnx_export
        return getattr(onnx_export, name)
    raise AttributeError(name)
