"""`[decoder]`: which decoder decides, one model per kind.

- `SimulatedConfusionDecoder` (kind = "simulated", model = "confusion"): each decision drawn
  independently through `confusion` (or a table at `accuracy`), `latency_ms` behind the intent
  (brave_sim/sim/decoder_model.py);
- `SimulatedTemporalDecoder` (kind = "simulated", model = "temporal"): a semi-Markov model of the
  decoded label given the intent, fitted on a real decoder (brave_sim/sim/temporal_decoder.py);
- `BundleDecoder` (kind = "bundle"): a trained decoder bundle run online (brave_sim/decode/online.py).

`threshold` and `adapt` are every kind's: decisions below this confidence count as idle, and
the HITL corrections go to the decoder's adapt() when it has one.
"""
from __future__ import annotations

from typing import Literal, Optional

from pydantic import Field, model_validator

from brave_sim.config._kinds import KindSection, Kinds


class _Decoder(KindSection):
    #: decisions below this confidence count as idle
    threshold: float = Field(0.0, ge=0, le=1)
    #: pass each HITL confirmation / rejection with its EEG window to the decoder's adapt()
    #: (a decoder without one does not adapt)
    adapt: bool = False


class SimulatedConfusionDecoder(_Decoder):
    TAG = "confusion"
    LABEL = "model = 'confusion' (kind = 'simulated')"

    kind: Literal["simulated"] = "simulated"
    model: Literal["confusion"] = "confusion"
    #: rows: true left/right/idle; columns: decoded left/right/idle (unset: a table at `accuracy`)
    confusion: Optional[list[list[float]]] = None
    accuracy: float = Field(0.8, ge=0, le=1)
    latency_ms: float = Field(200.0, ge=0, le=5000)

    @model_validator(mode="after")
    def _check(self):
        if self.confusion is not None:
            if len(self.confusion) != 3 or any(len(r) != 3 for r in self.confusion):
                raise ValueError("confusion must be a 3x3 table (left, right, idle)")
            if any(v < 0 for r in self.confusion for v in r) or any(sum(r) <= 0 for r in self.confusion):
                raise ValueError("confusion entries must be >= 0 with positive row sums")
        return self


class SimulatedTemporalDecoder(_Decoder):
    TAG = "temporal"
    LABEL = "model = 'temporal' (kind = 'simulated')"

    kind: Literal["simulated"] = "simulated"
    model: Literal["temporal"] = "temporal"
    #: the fit file (unset: the shipped brave_sim/sim/temporal_decoder_fit.json)
    fit_file: Optional[str] = None
    #: whose fit ("pooled" or a subject of the fit file, e.g. "S003")
    fit_subject: str = "pooled"
    #: balanced accuracy of independent decisions on the fit's cue protocol (the model moved
    #: toward a perfect decoder to reach it); unset: as fitted
    temporal_accuracy: Optional[float] = Field(None, gt=0, lt=1)


class BundleDecoder(_Decoder):
    TAG = "bundle"
    LABEL = "kind = 'bundle'"

    kind: Literal["bundle"] = "bundle"
    bundle: str
    #: the command (run from the repository root) that builds `bundle` when it is missing: the
    #: missing-file error names it (bundles too heavy to build on first use or to ship)
    bundle_command: Optional[str] = None
    #: the Schmitt trigger's half-width around the threshold (unset: the bundle's)
    hysteresis: Optional[float] = Field(None, ge=0, lt=1)
    #: filter the EEG as the bundle's manifest says (its training band and notch) instead of
    #: with eeg.band / eeg.notch
    bundle_filters: bool = True
    #: how the OnlineDecoder adapts when adapt = true
    adaptation: Literal["meta", "recentre", "session"] = "meta"
    #: evidence accumulation before the threshold: the class probabilities averaged over the
    #: last smoothing_s seconds of decisions (0 = off, each window alone)
    smoothing_s: float = Field(0.0, ge=0, le=10)
    #: "boxcar" (plain mean of those decisions) or "exponential" (time constant smoothing_s)
    smoothing_kind: Literal["boxcar", "exponential"] = "boxcar"


def _tag(values: dict) -> str:
    return "bundle" if values["kind"] == "bundle" else values["model"]


DECODER_KINDS = Kinds("decoder", {"kind": (("simulated", "bundle"), "simulated"),
                                  "model": (("confusion", "temporal"), "confusion")},
                      _tag, SimulatedConfusionDecoder, SimulatedTemporalDecoder, BundleDecoder)
#: the type of `Scenario.decoder`: one of the three models
DecoderConfig = DECODER_KINDS.type
