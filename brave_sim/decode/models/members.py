"""The ensemble's members, named once: which are the paper's three, and how a bundle holds each.

Everything that lists members (the ensemble's defaults, bundles, ONNX export, `brave train
--members`, the evaluation's models) reads them from `MEMBERS`.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Member:
    """paper: one of the paper's three (the default ensemble, each also scored alone).
    bundled: how a bundle holds it: "net" (torch weights, inside the ONNX graph), "forest"
    (CSP filters + skops forest, inside the graph), "linear" (arrays, inside the graph as
    matrix products), "beside" (arrays, run beside the graph: the
    tangent space needs a matrix logarithm, which ONNX has no operator for), None: not at all."""

    paper: bool
    bundled: str | None


MEMBERS: dict[str, Member] = {
    "lstm": Member(paper=True, bundled="net"),
    "cnn": Member(paper=True, bundled="net"),
    "rf": Member(paper=True, bundled="forest"),
    "ts": Member(paper=False, bundled="beside"),    # tangent space + LR (the TS+LR baseline)
    "csp": Member(paper=False, bundled="linear"),   # CSP + shrinkage LDA (the CSP+LDA baseline)
    "eegnet": Member(paper=False, bundled="net"),   # EEGNet-8,2 (braindecode; the EEGNet baseline)
    "bplstm": Member(paper=False, bundled="net"),   # LSTM on mu/beta log band powers (issue 17)
}

#: The paper's ensemble (the default members).
MEMBER_NAMES: tuple[str, ...] = tuple(n for n, m in MEMBERS.items() if m.paper)
#: Every member `BraveEnsemble.make_member` knows.
KNOWN_MEMBERS: tuple[str, ...] = tuple(MEMBERS)
#: Members a bundle (safetensors + skops + ONNX) can hold.
BUNDLED_MEMBERS: tuple[str, ...] = tuple(n for n, m in MEMBERS.items() if m.bundled)
#: Bundled members that run inside the ONNX graph, and of those the torch nets.
GRAPH_MEMBERS: tuple[str, ...] = tuple(n for n, m in MEMBERS.items() if m.bundled in ("net", "forest", "linear"))
NET_MEMBERS: tuple[str, ...] = tuple(n for n, m in MEMBERS.items() if m.bundled == "net")
