"""ONNX export of a fitted BraveEnsemble as ONE graph: alignment, LSTM, CNN, RF features, forest,
CSP+LDA, meta-classifier.

The torch part (alignment matrix, the nets, window statistics and CSP log-variances, the CSP+LDA
member's filters and discriminant) is
exported by torch.onnx; the forest becomes a TreeEnsembleClassifier node; onnx.compose joins them, and the logistic
regression is appended as MatMul + Add + Softmax. Inputs: "windows" (N, C, T) float32 µV, already
ICA-cleaned. Outputs: "probabilities" (N, K) and "members" (N, K * n_members).

A tangent-space member ("ts") needs a matrix logarithm, which ONNX lacks: it runs beside the
graph. The graph then has a second input "ts_probabilities" (N, K), and the model's metadata
holds the member's arrays as JSON (key "brave.ts": alignment, references, LR weights, exact
float64); OnnxEnsemble computes them with numpy/pyRiemann and feeds them in, so callers of
`run` see one engine either way.
"""
from __future__ import annotations

import io
import json
import warnings
from pathlib import Path

import numpy as np
import onnx
import torch
from onnx import TensorProto, helper, numpy_helper
from torch import nn

from brave_sim.decode.models.members import BUNDLED_MEMBERS, GRAPH_MEMBERS, NET_MEMBERS

OPSET = 17
ML_OPSET = 3
IR_VERSION = 8


class _TorchPart(nn.Module):
    """Everything of the ensemble torch can express; the forest's features come out raw."""

    def __init__(self, ensemble):
        super().__init__()
        self.register_buffer("align", torch.tensor(ensemble.alignment_matrix_, dtype=torch.float32))
        self.names = [n for n in ensemble.members_ if n in GRAPH_MEMBERS]  # ts runs beside it
        self.nets = nn.ModuleDict({n: m.module_ for n, m in ensemble.members_.items()
                                   if n in NET_MEMBERS})
        rf = ensemble.members_.get("rf")
        csp = rf.csp_filters_ if rf is not None else np.zeros((0, ensemble.n_channels_))
        self.register_buffer("csp", torch.tensor(csp, dtype=torch.float32))
        lda = ensemble.members_.get("csp")
        arrays = lda.arrays() if lda is not None else {"filters": np.zeros((0, ensemble.n_channels_)),
                                                       "coef": np.zeros((1, 0)), "intercept": np.zeros(1)}
        self.register_buffer("lda_filters", torch.tensor(arrays["filters"], dtype=torch.float32))
        self.register_buffer("lda_coef", torch.tensor(arrays["coef"].T, dtype=torch.float32))
        self.register_buffer("lda_intercept", torch.tensor(arrays["intercept"], dtype=torch.float32))

    def forward(self, x):
        if self.align is not None:
            x = torch.matmul(self.align, x)
        outs = []
        for n in self.names:
            if n == "rf":
                var = x.var(dim=-1, unbiased=False)
                feats = [x.mean(dim=-1), var, torch.sqrt(var), x.amax(dim=-1), x.amin(dim=-1)]
                if self.csp.shape[0]:
                    s = torch.matmul(self.csp, x)
                    feats.append(torch.log(torch.clamp((s * s).mean(dim=-1), min=1e-20)))
                outs.append(torch.cat(feats, dim=1))
            elif n == "csp":  # CSPLDAClassifier.predict_proba on restored arrays
                s = torch.matmul(self.lda_filters, x)
                z = torch.matmul(torch.log((s * s).mean(dim=-1)), self.lda_coef) + self.lda_intercept
                if self.lda_coef.shape[1] == 1:  # binary: sigmoid of the one discriminant
                    p1 = torch.sigmoid(z)
                    outs.append(torch.cat([1.0 - p1, p1], dim=1))
                else:
                    outs.append(torch.softmax(z, dim=1))
            else:
                outs.append(torch.softmax(self.nets[n](x), dim=1))
        return tuple(outs)


def export_onnx(ensemble, path: str | Path | None = None) -> onnx.ModelProto:
    """Export the fitted ensemble; writes `path` when given and returns the model."""
    unsupported = [n for n in ensemble.members_ if n not in BUNDLED_MEMBERS]
    if unsupported:
        raise ValueError(f"ONNX export covers the members {BUNDLED_MEMBERS}, not {unsupported}")
    names = list(ensemble.members_)
    in_graph = [n for n in names if n in GRAPH_MEMBERS]
    if not in_graph:
        raise ValueError("ONNX export needs at least one member besides ts")
    torch_model = _torch_graph(ensemble)
    outputs = {n: f"out_{i}" for i, n in enumerate(in_graph)}
    if "rf" in names:
        model = onnx.compose.merge_models(torch_model, _forest_graph(ensemble),
                                          io_map=[(outputs["rf"], "rf_features")])
        outputs["rf"] = "rf_probabilities"
    else:
        model = torch_model
    if "ts" in names:
        outputs["ts"] = TS_INPUT
        model.graph.input.append(helper.make_tensor_value_info(
            TS_INPUT, TensorProto.FLOAT, ["batch", len(ensemble.classes_)]))
        onnx.helper.set_model_props(model, {TS_METADATA: json.dumps(_tangent_metadata(ensemble))})
    member_outputs = [outputs[n] for n in names]
    model = _append_meta(model, ensemble, member_outputs)
    onnx.checker.check_model(model)
    if path is not None:
        onnx.save(model, str(path))
    return model


TS_INPUT = "ts_probabilities"
TS_METADATA = "brave.ts"


def _tangent_metadata(ensemble) -> dict:
    """What the ts member needs beside the graph, as JSON (floats round-trip exactly)."""
    from brave_sim.decode.models.tangent import tangent_arrays

    ts = ensemble.members_["ts"]
    return {"params": {k: v for k, v in ts.get_params().items()
                       if isinstance(v, (int, float, str, type(None), list, tuple))},
            "classes": [str(c) for c in ts.classes_],
            "alignment": np.asarray(ensemble.alignment_matrix_, np.float64).tolist(),
            **{k: v.tolist() for k, v in tangent_arrays(ts).items()}}


class TangentBeside:
    """The ts member's probabilities from the JSON an exported graph carries (numpy/pyRiemann)."""

    def __init__(self, meta: dict):
        from brave_sim.decode.models.tangent import TangentSpaceClassifier, restore_tangent

        params = dict(meta["params"])
        if params.get("bands") is not None:
            params["bands"] = [tuple(b) for b in params["bands"]]
        self.alignment = np.asarray(meta["alignment"], np.float64)
        self.model = restore_tangent(TangentSpaceClassifier(**params),
                                     {k: np.asarray(meta[k]) for k in ("references", "coef", "intercept")},
                                     meta["classes"])

    def __call__(self, X) -> np.ndarray:
        aligned = np.einsum("cd,ndt->nct", self.alignment, np.asarray(X, np.float64))
        return self.model.predict_proba(aligned).astype(np.float32)


def _torch_graph(ensemble) -> onnx.ModelProto:
    part = _TorchPart(ensemble).eval()
    dummy = torch.zeros(1, ensemble.n_channels_, ensemble.n_samples_)
    outputs = [f"out_{i}" for i in range(len(part.names))]
    buf = io.BytesIO()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        torch.onnx.export(part, (dummy,), buf, input_names=["windows"], output_names=outputs,
                          dynamic_axes={"windows": {0: "batch"}, **{o: {0: "batch"} for o in outputs}},
                          opset_version=OPSET, dynamo=False)
    model = onnx.load_from_string(buf.getvalue())
    model.ir_version = IR_VERSION
    return model


def _forest_graph(ensemble) -> onnx.ModelProto:
    """The forest as one ai.onnx.ml TreeEnsembleClassifier node, read off sklearn's trees.

    (skl2onnx 1.19 fails on this numpy/protobuf pair, and the node is a plain table.) sklearn
    compares float32 features with float64 thresholds; each threshold becomes the largest
    float32 not above it, which makes `x <= t` decide identically for every float32 x.
    """
    rf = ensemble.members_["rf"]
    forest = rf.forest_
    K = len(rf.classes_)
    cols = {k: [] for k in ("treeids", "nodeids", "featureids", "values", "modes", "true", "false")}
    cls = {k: [] for k in ("treeids", "nodeids", "ids", "weights")}
    n_trees = len(forest.estimators_)
    for t, est in enumerate(forest.estimators_):
        tree = est.tree_
        value = tree.value[:, 0, :] / tree.value[:, 0, :].sum(axis=1, keepdims=True)
        for node in range(tree.node_count):
            leaf = tree.children_left[node] == -1
            cols["treeids"].append(t)
            cols["nodeids"].append(node)
            cols["featureids"].append(0 if leaf else int(tree.feature[node]))
            cols["values"].append(0.0 if leaf else float(_float32_floor(tree.threshold[node])))
            cols["modes"].append("LEAF" if leaf else "BRANCH_LEQ")
            cols["true"].append(0 if leaf else int(tree.children_left[node]))
            cols["false"].append(0 if leaf else int(tree.children_right[node]))
            if leaf:
                for k in range(K):
                    cls["treeids"].append(t)
                    cls["nodeids"].append(node)
                    cls["ids"].append(k)
                    cls["weights"].append(float(value[node, k]) / n_trees)
    node = helper.make_node(
        "TreeEnsembleClassifier", ["rf_features"], ["rf_label", "rf_probabilities"],
        domain="ai.onnx.ml", name="random_forest",
        nodes_treeids=cols["treeids"], nodes_nodeids=cols["nodeids"],
        nodes_featureids=cols["featureids"], nodes_values=cols["values"],
        nodes_modes=cols["modes"], nodes_truenodeids=cols["true"],
        nodes_falsenodeids=cols["false"], class_treeids=cls["treeids"],
        class_nodeids=cls["nodeids"], class_ids=cls["ids"], class_weights=cls["weights"],
        classlabels_int64s=list(range(K)), post_transform="NONE")
    graph = helper.make_graph(
        [node], "random_forest",
        [helper.make_tensor_value_info("rf_features", TensorProto.FLOAT, ["batch", forest.n_features_in_])],
        [helper.make_tensor_value_info("rf_probabilities", TensorProto.FLOAT, ["batch", K])])
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", OPSET),
                                                    helper.make_opsetid("ai.onnx.ml", ML_OPSET)])
    model.ir_version = IR_VERSION
    return model


def _float32_floor(x: float) -> np.float32:
    f = np.float32(x)
    return f if float(f) <= x else np.nextafter(f, np.float32(-np.inf))


def _append_meta(model: onnx.ModelProto, ensemble, member_outputs: list[str]) -> onnx.ModelProto:
    g = model.graph
    K = len(ensemble.classes_)
    g.node.append(helper.make_node("Concat", member_outputs, ["members"], axis=1, name="concat_members"))
    if ensemble.meta_ is None:
        g.node.append(helper.make_node("Identity", ["members"], ["probabilities"], name="single_member"))
    else:
        W, b = meta_softmax_weights(ensemble.meta_)
        g.initializer.extend([numpy_helper.from_array(W.T.astype(np.float32), "meta_W"),
                              numpy_helper.from_array(b.astype(np.float32), "meta_b")])
        g.node.extend([
            helper.make_node("MatMul", ["members", "meta_W"], ["meta_z0"], name="meta_matmul"),
            helper.make_node("Add", ["meta_z0", "meta_b"], ["meta_z"], name="meta_add"),
            helper.make_node("Softmax", ["meta_z"], ["probabilities"], axis=1, name="meta_softmax"),
        ])
    outs = [o for o in g.output if o.name not in member_outputs]
    del g.output[:]
    g.output.extend(outs)
    g.output.extend([
        helper.make_tensor_value_info("probabilities", TensorProto.FLOAT, ["batch", K]),
        helper.make_tensor_value_info("members", TensorProto.FLOAT, ["batch", K * len(member_outputs)]),
    ])
    return model


def meta_softmax_weights(meta) -> tuple[np.ndarray, np.ndarray]:
    """A fitted LogisticRegression as softmax weights W (K x F) and bias b (K,).

    A binary model's P(class 1) = sigmoid(z) = softmax([0, z])[1], so it becomes rows [0, coef].
    """
    coef, intercept = np.asarray(meta.coef_, float), np.asarray(meta.intercept_, float)
    if coef.shape[0] == 1:
        return np.vstack([np.zeros_like(coef), coef]), np.concatenate([[0.0], intercept])
    return coef, intercept


class OnnxEnsemble:
    """An onnxruntime session with the ensemble's predict_proba interface (one thread)."""

    def __init__(self, model: onnx.ModelProto | str | Path | bytes, classes, n_threads: int = 1):
        import onnxruntime as ort

        opts = ort.SessionOptions()
        opts.intra_op_num_threads = n_threads
        opts.inter_op_num_threads = 1
        opts.log_severity_level = 3
        # a small graph run once per decision beside the physics: no thread pool spin-waits
        # between runs (the ops and their order are the same, so are the outputs)
        opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        opts.add_session_config_entry("session.intra_op.allow_spinning", "0")
        opts.add_session_config_entry("session.inter_op.allow_spinning", "0")
        if isinstance(model, (str, Path)):
            model = onnx.load(str(model))
        elif isinstance(model, bytes):
            model = onnx.load_from_string(model)
        props = {p.key: p.value for p in model.metadata_props}
        self.tangent = TangentBeside(json.loads(props[TS_METADATA])) if TS_METADATA in props else None
        self.session = ort.InferenceSession(model.SerializeToString(), opts,
                                            providers=["CPUExecutionProvider"])
        self.classes_ = np.asarray(classes)

    def run(self, X) -> tuple[np.ndarray, np.ndarray]:
        """(probabilities, member probabilities) for windows (N, C, T)."""
        X = np.ascontiguousarray(X, dtype=np.float32)
        feeds = {"windows": X}
        if self.tangent is not None:
            feeds[TS_INPUT] = self.tangent(X)
        proba, members = self.session.run(["probabilities", "members"], feeds)
        return proba, members

    def predict_proba(self, X) -> np.ndarray:
        return self.run(X)[0].astype(np.float64)

    def predict(self, X) -> np.ndarray:
        return self.classes_[self.predict_proba(X).argmax(axis=1)]
