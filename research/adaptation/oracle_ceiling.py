"""Ceiling check: how much better than the bundle could ANY per-session linear model get, if it
had the true intent of every window of the first half of a 5-min session (an oracle, not an
adaptation: it shows what corrections could at best buy)? Windows every 25 samples, scored on the
second half against the intent at the window's end, as the loop scores decisions.

    nice -n 10 .venv/bin/python -m research.adaptation.oracle_ceiling
"""
import numpy as np
from research.adaptation.offline_session import intent_schedule
from brave_sim.decode.online import OnlineDecoder
from brave_sim.eeg.filters import StreamingFilter
from brave_sim.eeg.synthetic import EEGGenerator, make_cohort
from brave_sim.decode.models.features import window_covariances
from sklearn.linear_model import LogisticRegression
from pyriemann.tangentspace import TangentSpace
base = OnlineDecoder.from_bundle("models/default")
cohort = make_cohort(10, 7)
for s in range(10):
    seed = 7000 + s + 900
    intents = intent_schedule(5, seed, 125.0)
    raw = np.concatenate([EEGGenerator(cohort[s], seed=seed).generate(intents[i:i+4096]) for i in range(0, intents.size, 4096)], 1)
    f = base.ica_matrix @ StreamingFilter(125., 16, band=(8., 30.), order=4, notch=50.).process(raw)
    ends = np.arange(300, f.shape[1], 25)
    X = np.stack([f[:, e-150:e] for e in ends]); y = intents[ends-1]
    P = np.array([base._probabilities(x[None].astype(np.float32))[0] for x in X])
    lv = np.log(X.var(-1))
    half = len(y)//2
    bund = np.mean(np.array(base.classes)[P.argmax(1)][half:] == y[half:])
    res = {"bundle_argmax": bund}
    for name, F in [("logvar", lv), ("logvar+bundle", np.c_[lv, np.log(P+1e-6)]), ("ts", TangentSpace().fit_transform(window_covariances(X)))]:
        F = (F - F[:half].mean(0)) / F[:half].std(0)
        m = LogisticRegression(C=0.1, max_iter=1000).fit(F[:half], y[:half])
        res[name] = m.score(F[half:], y[half:])
    # lagged labels: intent 1 s before decision
    y2 = intents[ends-1-125]
    F = (lv - lv[:half].mean(0)) / lv[:half].std(0)
    res["logvar_lagged_train"] = LogisticRegression(C=0.1, max_iter=1000).fit(F[:half], y2[:half]).score(F[half:], y[half:])
    print(s, {k: round(v, 3) for k, v in res.items()}, flush=True)
