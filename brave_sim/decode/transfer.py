"""Transfer calibration: a cohort-trained BraveEnsemble adapted to one new wearer.

A cross-subject decoder meets a new wearer whose EEG is shifted (anatomy, electrode contact,
rhythm amplitudes). A short cue-based session of that wearer (e.g. one EEGMMIDB imagery run,
15 trials, 7-8 a class) adapts it; `adapt` is the one place this happens, for `brave eval
--calibration` and for `brave train/calibrate --from BUNDLE`. Methods (fixed names):

- "none": the cohort model as trained, predicting with the cohort's own alignment matrix.
- "recentre": unsupervised. The model's alignment matrix becomes R^-1/2 of the wearer's mean
  calibration covariance (Euclidean alignment, He & Wu 2019; the cohort was trained with every
  subject aligned to its own mean, so the wearer's windows now land where the cohort's did).
  Labels are not read. Needs a model trained with align="euclidean".
- "recentre_meta": "recentre", then the meta-classifier (the stacking logistic regression) is
  refitted on the members' probabilities of the calibration windows, pulled towards the
  cohort's weights by an L2 prior (`prior`, in trials). The members never saw this wearer, so
  their calibration probabilities are honest out-of-sample inputs for the meta-classifier.
- "recentre_finetune": "recentre", then each net's last layer (`head`) is trained for a few
  epochs on the calibration windows (the rest of the net frozen, batch norm in eval mode),
  pulled towards its cohort weights by the same kind of prior; the meta-classifier is kept.

The adapted model stays an ordinary BraveEnsemble (torch state dicts, arrays, the forest), so
it is saved as a normal bundle (safetensors + skops + ONNX; no pickle). pyRiemann's TLCenter
re-centres each domain at the identity, which for the tangent-space member is what "recentre"
already does through the alignment matrix, so it is not a separate method here.
"""
from __future__ import annotations

import copy

import numpy as np
import torch

from brave_sim.errors import BraveError

METHODS = ("none", "recentre", "recentre_meta", "recentre_finetune")
#: Folds of the wearer's own calibration trials on which `choose_method` compares the methods.
SELECT_FOLDS = 3
#: The method a calibration uses unless told otherwise (fixed before the issue-17 look).
DEFAULT_METHOD = "recentre_meta"
#: Fewest calibration trials of each class to adapt on: below it the wearer's mean covariance
#: and a refitted meta-classifier rest on too little (5 trials of 4 s at 125 Hz: 2500 samples a
#: class for a 16 x 16 covariance).
MIN_TRIALS_PER_CLASS = 5


def check_method(method: str) -> None:
    """One sentence (BraveError) for an adaptation method that is not one of METHODS."""
    if method not in METHODS:
        raise BraveError(f"--adapt {method!r} is unknown; use one of {', '.join(METHODS)}.")


def check_calibration(y_cal, classes, groups=None, minimum: int | None = None) -> dict:
    """{class: n trials} of a calibration session, or a BraveError saying why it is unusable.

    groups: the trial id of each window (None: every window is its own trial); minimum: trials
    a class needs (None: MIN_TRIALS_PER_CLASS).
    """
    minimum = MIN_TRIALS_PER_CLASS if minimum is None else int(minimum)
    y = np.asarray(y_cal).astype(str)
    trial = np.arange(len(y)) if groups is None else np.asarray(groups)
    counts = {str(c): int(len(np.unique(trial[y == str(c)]))) for c in classes}
    extra = sorted(set(y) - {str(c) for c in classes})
    if extra:
        raise BraveError(f"the calibration session has classes ({', '.join(extra)}) the model does "
                         f"not know (it decodes {', '.join(map(str, classes))}).")
    short = {c: n for c, n in counts.items() if n < minimum}
    if short:
        raise BraveError("the calibration session is too short to adapt on: "
                         + ", ".join(f"{n} trial(s) of {c}" for c, n in short.items())
                         + f", at least {minimum} of each class are needed.")
    return counts


def adapt(model, X_cal, y_cal, method: str = DEFAULT_METHOD, groups=None, prior: float = 10.0,
          epochs: int = 10, seed: int = 0, check: bool = True):
    """A copy of the fitted BraveEnsemble `model` adapted to one wearer's calibration windows.

    X_cal: (n, channels, samples) µV, cut and filtered as the model's training windows were;
    y_cal: their labels (unused by "none" and "recentre"); groups: their trial ids.
    prior: strength of the pull towards the cohort's weights, in trials (see the module doc).
    The returned model predicts with align_predict="fitted" (its stored alignment matrix), so
    one window at a time, as online, gets the wearer's alignment.
    """
    if method not in METHODS:
        raise BraveError(f"adaptation method {method!r} is unknown; use one of {', '.join(METHODS)}.")
    X = model._check_X(X_cal)
    if X.shape[1:] != (model.n_channels_, model.n_samples_):
        raise BraveError(f"calibration windows are {X.shape[1]} x {X.shape[2]}, the model takes "
                         f"{model.n_channels_} x {model.n_samples_}.")
    y = np.asarray(y_cal).astype(str)
    if check:
        check_calibration(y, model.classes_, groups)
    out = copy.deepcopy(model)
    out.align_predict = "fitted"
    out.adaptation_ = {"method": method}
    if method == "none":
        return out
    if model.align != "euclidean":
        raise BraveError("re-centring on the wearer needs a model trained with align='euclidean' "
                         "(brave train --align euclidean).")
    from brave_sim.decode.models.features import apply_spatial, euclidean_alignment_matrix

    out.alignment_matrix_ = euclidean_alignment_matrix(X)
    Xa = apply_spatial(out.alignment_matrix_, X)
    if method == "recentre_meta" and out.meta_ is not None:
        out.meta_ = refit_meta(out.meta_, out.member_probabilities(Xa), y, prior)
    elif method == "recentre_finetune":
        for name, member in out.members_.items():
            if hasattr(member, "module_"):
                finetune_head(member, Xa, y, epochs=epochs, prior=prior, seed=seed)
    out.adaptation_.update(n_windows=int(len(y)), prior=float(prior))
    return out


def check_selectable(y_cal, classes, groups=None, folds: int = SELECT_FOLDS) -> dict:
    """{class: n trials}, or a BraveError when the session is too short to cross-validate the
    choice of adaptation: every fold must test each class, and every fold's training part must
    hold MIN_TRIALS_PER_CLASS - 1 trials of it (one fewer than a whole calibration needs)."""
    counts = check_calibration(y_cal, classes, groups)
    need = max(folds, int(np.ceil((MIN_TRIALS_PER_CLASS - 1) * folds / (folds - 1))))
    short = {c: n for c, n in counts.items() if n < need}
    if short:
        raise BraveError("the calibration session is too short to choose its adaptation by "
                         f"{folds}-fold cross-validation: "
                         + ", ".join(f"{n} trial(s) of {c}" for c, n in short.items())
                         + f", at least {need} of each class are needed.")
    return counts


def selection_folds(y_cal, groups, folds: int = SELECT_FOLDS, seed: int = 0) -> np.ndarray:
    """Each window's fold: the trials of every class dealt round-robin, in a seeded order, so
    every fold tests each class and a trial's windows stay together."""
    y = np.asarray(y_cal).astype(str)
    trial = np.arange(len(y)) if groups is None else np.asarray(groups)
    rng = np.random.default_rng(seed)
    fold_of_trial = {}
    for c in sorted(set(y)):
        ids = list(dict.fromkeys(trial[y == c]))
        for i, k in enumerate(rng.permutation(len(ids))):
            fold_of_trial[ids[k]] = i % folds
    return np.asarray([fold_of_trial[g] for g in trial])


def choose_method(model, X_cal, y_cal, groups=None, methods=METHODS, folds: int = SELECT_FOLDS,
                  seed: int = 0, **adapt_kw) -> tuple[str, dict]:
    """The adaptation (none included) whose cross-validated trial accuracy on the wearer's own
    calibration trials is highest, and every method's score.

    Each method adapts on the other folds and decides each held-out trial from the mean of its
    windows' probabilities; ties go to the earlier method in `methods` (put "none" first, so an
    adaptation must do better than the cohort model to be chosen). The test trials are never
    read. Returns (method, {method: {"accuracy", "hits", "n_trials"}})."""
    from brave_sim.metrics.decisions import trial_vote

    methods = tuple(methods)
    if not methods:
        raise BraveError("choose_method needs at least one adaptation method.")
    y = np.asarray(y_cal).astype(str)
    trial = np.arange(len(y)) if groups is None else np.asarray(groups)
    check_selectable(y, model.classes_, trial, folds)
    fold = selection_folds(y, trial, folds, seed)
    scores = {m: {"hits": 0, "n_trials": 0} for m in methods}
    for k in range(folds):
        tr, te = fold != k, fold == k
        for m in methods:
            adapted = adapt(model, X_cal[tr], y[tr], m, groups=trial[tr], seed=seed, check=False, **adapt_kw)
            uniq, decided = trial_vote(adapted.predict_proba(X_cal[te]), adapted.classes_, trial[te])
            truth = np.asarray([y[te][trial[te] == u][0] for u in uniq])
            scores[m]["hits"] += int(np.sum(decided.astype(str) == truth))
            scores[m]["n_trials"] += int(len(uniq))
    for s in scores.values():
        s["accuracy"] = s["hits"] / s["n_trials"]
    best = max(methods, key=lambda m: (scores[m]["accuracy"], -methods.index(m)))
    return best, scores


# ---------------------------------------------------------------- supervised parts
def refit_meta(meta, P: np.ndarray, y: np.ndarray, prior: float = 10.0, steps: int = 200):
    """A copy of the fitted LogisticRegression `meta` refitted on (P, y) with an L2 pull of
    strength `prior` (in samples) towards its current weights: with few trials it moves little."""
    new = copy.deepcopy(meta)
    classes = [str(c) for c in meta.classes_]
    target = torch.as_tensor(np.searchsorted(classes, y.astype(str)), dtype=torch.long)
    x = torch.as_tensor(np.asarray(P, np.float64))
    w0 = torch.as_tensor(np.asarray(meta.coef_, np.float64))
    b0 = torch.as_tensor(np.asarray(meta.intercept_, np.float64))
    w, b = w0.clone().requires_grad_(True), b0.clone().requires_grad_(True)
    opt = torch.optim.LBFGS([w, b], max_iter=steps, line_search_fn="strong_wolfe")
    n = float(len(target))

    def logits():
        z = x @ w.T + b
        return torch.cat([torch.zeros_like(z), z], dim=1) if w.shape[0] == 1 else z

    def closure():
        opt.zero_grad()
        loss = (torch.nn.functional.cross_entropy(logits(), target, reduction="sum")
                + 0.5 * prior * (((w - w0) ** 2).sum() + ((b - b0) ** 2).sum())) / n
        loss.backward()
        return loss

    opt.step(closure)
    new.coef_ = np.ascontiguousarray(w.detach().numpy())
    new.intercept_ = np.ascontiguousarray(b.detach().numpy())
    return new


def finetune_head(member, X: np.ndarray, y: np.ndarray, epochs: int = 10, prior: float = 10.0,
                  lr: float = 1e-2, seed: int = 0) -> None:
    """Train a torch member's `head` layer in place on (X, y); the rest of the net is frozen."""
    module = member.module_
    classes = [str(c) for c in member.classes_]
    target = torch.as_tensor(np.searchsorted(classes, y.astype(str)), dtype=torch.long)
    threads = torch.get_num_threads()
    torch.set_num_threads(getattr(member, "n_threads", 1))
    try:
        module.eval()  # dropout off, batch-norm statistics of the cohort kept
        with torch.inference_mode():
            feats = module.features(torch.as_tensor(np.asarray(X, np.float32)))
        feats = feats.clone()
        head = module.head
        start = [p.detach().clone() for p in head.parameters()]
        opt = torch.optim.Adam(head.parameters(), lr=lr)
        gen = torch.Generator().manual_seed(int(seed))
        n = float(len(target))
        for _ in range(int(epochs)):
            order = torch.randperm(len(target), generator=gen)
            for i in range(0, len(order), 32):
                idx = order[i:i + 32]
                opt.zero_grad()
                loss = torch.nn.functional.cross_entropy(head(feats[idx]), target[idx])
                loss = loss + 0.5 * prior / n * sum(((p - p0) ** 2).sum()
                                                    for p, p0 in zip(head.parameters(), start))
                loss.backward()
                opt.step()
    finally:
        torch.set_num_threads(threads)
        module.eval()
