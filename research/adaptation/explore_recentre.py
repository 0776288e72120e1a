"""Exploration: does input re-centring towards the training data's mean covariance help the
default bundle on unseen cohort-7 subjects? (offline, trial windows, argmax)"""
import time
import numpy as np
import torch
torch.set_num_threads(1)
from brave_sim.decode.online import OnlineDecoder
from brave_sim.decode.train import TrainSettings, windows_of, filtered_uv
from brave_sim.decode.models.features import window_covariances, inverse_sqrt
from brave_sim.eeg.synthetic import make_cohort, synthesize_session
from scipy.linalg import sqrtm

dec = OnlineDecoder.from_bundle("models/default")
tr = dec.manifest["training"]
st = TrainSettings(band=tuple(tr["band"]), notch=tr["notch"], filter_order=tr["filter_order"],
                   window=tr["window"], step=tr["step"], tmin=dec.manifest["tmin"])
ica = np.asarray(dec.ica_matrix)
EM = {"left": "left", "right": "right", "idle": "idle"}

def cont_cov(raw):
    d = ica @ filtered_uv(raw, st)
    W = np.stack([d[:, s:s + 150] for s in range(250, d.shape[1] - 150, 25)])
    return window_covariances(W).mean(0)

t0 = time.time()
train = make_cohort(8, 0)
covs = [cont_cov(synthesize_session(train[i], 20, seed=i)) for i in range(8)]
R_ref = np.mean(covs, 0)
np.save("/tmp/adapt_Rref.npy", R_ref)
print("ref", round(time.time() - t0, 1), flush=True)
ref_half = np.real(sqrtm(R_ref))
cohort = make_cohort(10, 7)
res = []
for s in range(10):
    raw = synthesize_session(cohort[s], 10, seed=7000 + s + 500)
    X, y, _, _ = windows_of([raw], EM, st, ica)
    R_s = cont_cov(raw)
    P = ref_half @ inverse_sqrt(R_s)
    def acc(Xw):
        pr = np.array([dec.classes[int(np.argmax(dec._probabilities(x[None])[0]))] for x in Xw])
        return float(np.mean(pr == y)), {c: round(float(np.mean(pr[y == c] == c)), 2) for c in dec.classes}
    a0 = acc(X)
    Xr = np.einsum("cd,ndt->nct", P, X).astype(np.float32)
    a1 = acc(Xr)
    res.append((a0[0], a1[0]))
    print(s, round(a0[0], 3), a0[1], "->", round(a1[0], 3), a1[1], flush=True)
print("mean", np.mean(res, 0))
