"""Issue 16, item 2: tune the enrolment method on some words and measure it on words kept out.

Run from the repository root (each step caches clip evidence in /tmp/brave_enrol):
  python -m research.voice.enrol_eval --export-method     # tune on TUNE_WORDS, write enrol_method.json
  python -m research.voice.enrol_eval --measure           # the figures in docs/results/voice/enrolment
  python -m research.voice.enrol_eval --espeak            # smoke test on espeak-ng voices (not a measure)
  python -m research.voice.enrol_eval --export-method --dry-run --score loo      # round 9: another score
  python -m research.voice.enrol_eval --export-method --score loo --method F     # rule, written to F,
  python -m research.voice.enrol_eval --measure --method F --out DIR             # measured from F
  python -m research.voice.enrol_eval --export-method --space bcresnet --method F  # issue 24: BC-ResNet's
                                                                                   # penultimate layer

Data (all ../shared/data/speech_train, no test-set speaker; the test set ../shared/data/speech is
never read, except its validation/train noise files, as research/voice/noise_pool.py):
- tuning: TUNE_WORDS from the tuning speakers (speaker id even), train-part noise files;
- measured: RESERVED `happy` (no model of the project trains on it) and the rare words as new
  words; for several new words at once also cat/left/right/stop/go, which the default back-end
  saw in training (so those figures measure the few-shot method on the pretrained embedding
  alone, not the shipped combination); built-in yes/no/up/down only from the other speakers;
  noise: the validation noise files' pool (noise_pool.make_segments).
Enrolment clips come from k different speakers; no test clip is of an enrolment speaker.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import time
from pathlib import Path

import numpy as np

TRAIN = Path("../shared/data/speech_train")
SPEECH = Path("../shared/data/speech")
CACHE = Path("/tmp/brave_enrol")
#: issue 24: the clips' BC-ResNet features are cached apart from the speech embedding's windows
CACHE_BCRESNET = Path("/tmp/brave_enrol_bcresnet")
OUT = Path("docs/results/voice/enrolment")
TUNE_WORDS = ("yes", "no", "up", "down", "bed")
NEW_WORDS = ("happy", "cat", "left", "right", "stop", "go")
RARE_WORDS = ("bird", "house", "dog", "marvin", "eight", "two", "six", "one", "four", "five")
BUILT_IN = ("yes", "no", "up", "down", "left", "right", "stop", "go")
KS = (1, 2, 3, 4, 5)
TARGET_FA = 0.02


def speaker(path: Path) -> str:
    return path.name.split("_")[0]


def is_tuning_speaker(s: str) -> bool:
    return int(s, 16) % 2 == 0


def word_clips(word: str, cap: int | None, speakers=None, seed: int = 0) -> list[Path]:
    """Clips of `word` in speech_train (a folder word or an _unknown_ word), sorted then sampled."""
    folder = TRAIN / word
    paths = sorted(folder.glob("*.opus")) if folder.is_dir() else sorted((TRAIN / "_unknown_").glob(f"*_{word}.opus"))
    if speakers is not None:
        paths = [p for p in paths if speakers(speaker(p))]
    if cap is not None and len(paths) > cap:
        paths = sorted(np.random.default_rng(seed).permutation(paths)[:cap].tolist())
    return [Path(p) for p in paths]


def evidence(items: list[tuple[str, str, object]], name: str, with_default: bool, space: str = "embedding") -> dict:
    """Per item (label, speaker, path or int16 audio): VAD-trimmed length, speech-embedding windows
    (space "bcresnet": the shipped BC-ResNet's (1, 48) penultimate features of the same trimmed
    speech instead, research.voice.bcresnet_space) and (with_default) the default back-end's
    (word, P) on the same trimmed speech. Cached (per space)."""
    from brave_sim.voice._audio import read_wav
    from brave_sim.voice.vad import SileroVAD

    h = hashlib.sha1(name.encode())
    if with_default:
        from brave_sim.voice.recognizer import DEFAULT_BACKEND
        if DEFAULT_BACKEND != "fusion-embed":  # the key of the caches made before round 9 stays valid
            h.update(DEFAULT_BACKEND.encode())
    for label, spk, src in items:
        h.update(f"{label}|{spk}|".encode())
        h.update(src.tobytes() if isinstance(src, np.ndarray) else str(src).encode())
    cache = CACHE_BCRESNET if space == "bcresnet" else CACHE
    if space == "bcresnet":     # features of one network: a retrained bcresnet gets its own cache
        from brave_sim.voice.recognizers.bcresnet import BCRESNET_DIR, META_FILE, NET_FILE
        h.update(json.loads((BCRESNET_DIR / META_FILE).read_text())["sha256"][NET_FILE].encode())
    path = cache / f"{name}_{h.hexdigest()[:12]}_d{int(with_default)}.npz"
    if not path.exists():
        t0 = time.perf_counter()
        vad = SileroVAD()
        if space == "bcresnet":
            from research.voice.bcresnet_space import BCResNetFeatures
            net = BCResNetFeatures()
            embed, shape = (lambda s: net(s)[None]), (1, 48)
        else:
            from brave_sim.voice.speech_embedding import SpeechEmbedding
            embed, shape = SpeechEmbedding().embed_utterance, (9, 96)
        base = None
        if with_default:
            from brave_sim.voice.recognizers import make_backend
            from brave_sim.voice.recognizer import DEFAULT_BACKEND
            from brave_sim.voice.vocabulary import DEFAULT
            base = make_backend(DEFAULT_BACKEND, DEFAULT.words)
        n = len(items)
        length, windows = np.zeros(n, int), np.zeros((n, *shape), np.float32)
        dword, dp = np.array([""] * n, dtype=object), np.zeros(n)
        for i, (_, _, src) in enumerate(items):
            audio = src if isinstance(src, np.ndarray) else read_wav(src)
            s = vad.trim(audio)
            if s is None or len(s) == 0:
                continue
            length[i] = len(s)
            windows[i] = embed(s)
            if base is not None:
                w, p = base.transcribe(s)
                dword[i], dp[i] = w or "", p
        cache.mkdir(parents=True, exist_ok=True)
        np.savez(path, length=length, windows=windows, dword=dword.astype(str), dp=dp)
        print(f"{name}: {n} items, {int((length > 0).sum())} passed the VAD ({time.perf_counter() - t0:.0f} s)",
              flush=True)
    z = np.load(path, allow_pickle=False)
    return {"label": np.array([i[0] for i in items]), "speaker": np.array([i[1] for i in items]),
            "length": z["length"], "windows": z["windows"], "dword": z["dword"], "dp": z["dp"]}


def noise_items(part: str) -> list[tuple[str, str, np.ndarray]]:
    from brave_sim.voice.dataset import SILENCE, list_clips, noise_part
    from research.voice.noise_pool import make_segments

    files = [c.path for c in list_clips(SPEECH) if c.folder == SILENCE and noise_part(c.path, 0) == part]
    if part == "val":
        segs = make_segments({0: files})
    else:  # train part: each file at three gains (the pool's mixes of 124 files would be 15,000)
        from research.voice.noise_pool import _gain
        from brave_sim.voice._audio import read_wav
        segs = {"audio": [_gain(read_wav(f), db) for f in files for db in (-6.0, 0.0, 6.0)]}
    return [("_noise_", "", a) for a in segs["audio"]]


def draw_enrolment(ev: dict, words, k: int, rng) -> tuple[np.ndarray, set]:
    """Indices of k clips (k different speakers, VAD-passed) of each word, and their speakers."""
    picked, used = [], set()
    for w in words:
        idx = np.where((ev["label"] == w) & (ev["length"] > 0))[0]
        speakers = rng.permutation(sorted(set(ev["speaker"][idx])))[:k]
        picked += [int(rng.choice(idx[ev["speaker"][idx] == s])) for s in speakers]
        used |= set(speakers)
    return np.array(picked), used


def decisions(matcher, ev: dict, idx: np.ndarray) -> tuple[list, np.ndarray, np.ndarray]:
    """The matcher's (word or None, cosine, P) on items idx; VAD-stopped items are rejections."""
    words, cos, p = [], np.zeros(len(idx)), np.zeros(len(idx))
    for j, i in enumerate(idx):
        if ev["length"][i] == 0:
            words.append(None)
            continue
        w, cos[j], p[j] = matcher.decide(ev["windows"][i])
        words.append(w)
    return words, cos, p


# ---------------------------------------------------------------- tuning (the only place settings come from)

def tune_evidence(space: str = "embedding") -> tuple[dict, dict]:
    items = [(w, speaker(p), p) for w in TUNE_WORDS for p in word_clips(w, 250, is_tuning_speaker, seed=1)]
    return (evidence(items, "tune", with_default=False, space=space),
            evidence(noise_items("train"), "tune_noise", False, space=space))


def logistic_1d(x: np.ndarray, y: np.ndarray, iters: int = 50) -> tuple[float, float]:
    """P(y=1 | x) = sigmoid(a x + b), fitted by Newton's method (a tiny ridge keeps it finite)."""
    a, b = 0.0, 0.0
    X = np.column_stack([x, np.ones_like(x)])
    for _ in range(iters):
        p = 1 / (1 + np.exp(-(X @ [a, b])))
        g = X.T @ (p - y) + 1e-3 * np.array([a, 0.0])
        H = (X * (p * (1 - p))[:, None]).T @ X + np.diag([1e-3, 1e-9])
        a, b = np.array([a, b]) - np.linalg.solve(H, g)
    return float(a), float(b)


COHORT_PER_WORD = 60


def is_cohort_speaker(s: str) -> bool:
    """Round 9: tuning speakers (even id) split again: id % 4 == 0 give the z-norm cohort."""
    return int(s, 16) % 4 == 0


def cohort_from(ev: dict, per_word: int = COHORT_PER_WORD, seed: int = 9) -> tuple[np.ndarray, np.ndarray]:
    """(pooled unit vectors, words) of up to per_word VAD-passed clips a tuning word from the
    cohort speakers: the background of other speech the z-norm measures each word against."""
    from brave_sim.voice.recognizers.enrolled import pooled

    rng = np.random.default_rng(seed)
    rows = []
    for w in TUNE_WORDS:
        idx = np.where((ev["label"] == w) & (ev["length"] > 0)
                       & np.array([is_cohort_speaker(x) for x in ev["speaker"]]))[0]
        rows += sorted(rng.permutation(idx)[:per_word].tolist())
    rows = np.array(rows, int)
    settings = {"mean": ev["_mean"], "std": ev["_std"]}
    return pooled(ev["windows"][rows], settings), ev["label"][rows]


#: round 10: the space the clips are compared in ("embedding": the speech embedding's windows;
#: "embed-sc-dev": that head's 512 hidden units; issue 24, "bcresnet": the shipped BC-ResNet's 48
#: penultimate features; research only, a method file names its space)
SPACE = "embedding"


def head_space(ev: dict) -> dict:
    """The clips as embed-sc-dev's hidden layer sees them: (n, 1, 512) ReLU units of the standardised,
    flattened windows; one "window", so enrolled.pooled standardises and norms the units as it does
    the embedding. The head was fitted on all five tuning words (yes/no/up/down as commands, bed as
    `_unknown_`) and on cat/left/right/stop/go, so tuning and most measured words are in-sample for it."""
    from brave_sim.voice.recognizers.embed_head import EmbedHead
    from research.voice.backends import EMBED_SC_DEV_DIR

    head = EmbedHead(EMBED_SC_DEV_DIR)
    m = head.members[0]
    x = ((np.asarray(ev["windows"], np.float32) - head.mean) / head.std).reshape(len(ev["windows"]), -1)
    h = np.maximum(x @ m["w1"] + m["b1"], 0.0)
    return {**ev, "windows": h[:, None, :].astype(np.float32)}


def export_method(draws: int = 20, score: str = "cosine", write: bool | Path = True) -> dict:
    """Statistics, per-k thresholds (2 % false accepts on the tuning words' other speech and
    noise) and per-k calibration, all from the tuning words and speakers; written to the package.
    score "znorm" (round 9): cosines z-normalised against a cohort of the tuning words' clips
    (cohort_from); its enrolment and trial clips are then only of the other tuning speakers, and
    a draw's left-out word is left out of the cohort too, as the measured new words are at run time.
    score "cosine-split": the plain rule on those same speakers (the fair comparison)."""
    from brave_sim.voice.recognizers.enrolled import METHOD_FILE, EnrolledWords

    ev, noise = tune_evidence("bcresnet" if SPACE == "bcresnet" else "embedding")
    if SPACE == "embed-sc-dev":
        ev, noise = head_space(ev), head_space(noise)
    ok = ev["length"] > 0
    flat = ev["windows"][ok].reshape(-1, ev["windows"].shape[-1])
    settings = {"mean": flat.mean(0).astype(np.float32), "std": flat.std(0).astype(np.float32)}
    if score == "loo":
        settings["score"] = "loo"
    if score in ("znorm", "cmean", "cosine-split"):
        ev["_mean"], ev["_std"] = settings["mean"], settings["std"]
        cohort, cohort_words = cohort_from(ev)
        ok = ok & ~np.array([is_cohort_speaker(x) for x in ev["speaker"]])
        ev = {**ev, "length": np.where(ok, ev["length"], 0)}   # cohort speakers: never enrolled or tried
        if score != "cosine-split":
            settings.update(score=score, cohort=cohort, cohort_words=cohort_words)
    rng = np.random.default_rng(16)
    threshold_by_k, calibration_by_k, tuning = {}, {}, {}
    for k in KS:
        pos_cos, pos_ok, neg_cos = [], [], []
        for d in range(draws):
            out = TUNE_WORDS[d % len(TUNE_WORDS)]
            enrolled = [w for w in TUNE_WORDS if w != out]
            picked, used = draw_enrolment(ev, enrolled, k, rng)
            m = EnrolledWords(enrolled, ev["windows"][picked], list(ev["label"][picked]),
                              {**settings, "threshold_by_k": {"1": -1e9}, "calibration_by_k": {"1": [1.0, 0.0]}},
                              cohort_exclude=(out,))
            test = np.where(ok & ~np.isin(ev["speaker"], list(used)))[0]
            for i in test:
                s = m.scores(ev["windows"][i])
                j = int(np.argmax(s))
                if ev["label"][i] == out:
                    neg_cos.append(s[j])
                else:
                    pos_cos.append(s[j])
                    pos_ok.append(m.words[j] == ev["label"][i])
            for i in np.where(noise["length"] > 0)[0]:
                neg_cos.append(float(np.max(m.scores(noise["windows"][i]))))
        pos_cos, pos_ok, neg_cos = map(np.asarray, (pos_cos, pos_ok, neg_cos))
        thr = float(np.quantile(neg_cos, 1 - TARGET_FA))
        cos = np.concatenate([pos_cos, neg_cos])
        right = np.concatenate([pos_ok, np.zeros(len(neg_cos), bool)]).astype(float)
        threshold_by_k[str(k)] = thr
        calibration_by_k[str(k)] = list(logistic_1d(cos, right))
        tuning[str(k)] = {"right_at_threshold": float(np.mean(pos_ok & (pos_cos >= thr))),
                          "top1": float(pos_ok.mean()), "false_accepts": float(np.mean(neg_cos >= thr)),
                          "n_pos": int(len(pos_cos)), "n_neg": int(len(neg_cos))}
        print(f"tuning k={k}: threshold {thr:.3f}, right {tuning[str(k)]['right_at_threshold']:.3f} "
              f"(top-1 {pos_ok.mean():.3f}) at {tuning[str(k)]['false_accepts']:.3f} false accepts", flush=True)
    meta = {"method": "nearest centroid, cosine of standardised mean-pooled speech-embedding windows",
            "tuned_on": f"speech_train words {', '.join(TUNE_WORDS)}, even speaker ids (<= 250 clips a word), "
                        "train-part noise files at -6/0/+6 dB; leave-one-word-out as other speech",
            "command": "python -m research.voice.enrol_eval --export-method",
            "target_false_accepts": TARGET_FA, "draws": draws,
            "mean": [round(float(v), 6) for v in settings["mean"]], "std": [round(float(v), 6) for v in settings["std"]],
            "threshold_by_k": threshold_by_k, "calibration_by_k": calibration_by_k, "tuning": tuning}
    if SPACE != "embedding":
        what = ("penultimate features of the shipped BC-ResNet (/net/ReduceMean_output_0, 48; "
                "VAD-trimmed utterance centred in 1 s, log-mel)" if SPACE == "bcresnet" else f"{SPACE} hidden units")
        meta.update(space=SPACE, command=meta["command"] + f" --space {SPACE}",
                    method=meta["method"].replace("mean-pooled speech-embedding windows", what)
                    if SPACE == "bcresnet" else meta["method"].replace("speech-embedding windows", what))
    if score == "loo":
        meta.update(score="loo", command=meta["command"] + " --score loo",
                    method=meta["method"] + "; divided by the word's leave-one-out agreement (round 9)")
    if score in ("znorm", "cmean"):
        meta["method"] += f"; {score}-normalised per word against a cohort of other speech (round 9)"
        meta["tuned_on"] += (f"; cohort: {COHORT_PER_WORD} clips a word of speaker ids % 4 == 0, "
                             "enrolment and trials of ids % 4 == 2 only")
        meta["command"] += f" --score {score}"
        meta.update(score=score, cohort_words=[str(w) for w in settings["cohort_words"]],
                    cohort=[[round(float(v), 4) for v in row] for row in settings["cohort"]])
    if write:
        path = write if isinstance(write, Path) else METHOD_FILE
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(meta, indent=1) + "\n")
        print(f"wrote {path}")
    return meta


# ---------------------------------------------------------------- measurement (settings fixed above)

def measure_evidence(space: str = "embedding") -> tuple[dict, dict]:
    other = lambda s: not is_tuning_speaker(s)
    items = [(w, speaker(p), p) for w in NEW_WORDS for p in word_clips(w, 971 if w == "happy" else 300, seed=2)]
    items += [(w, speaker(p), p) for w in RARE_WORDS for p in word_clips(w, None)]
    items += [(w, speaker(p), p) for w in ("yes", "no", "up", "down") for p in word_clips(w, 80, other, seed=2)]
    return (evidence(items, "measure", with_default=True, space=space),
            evidence(noise_items("val"), "measure_noise", True, space=space))


#: round 9: the method file a measurement reads (None: the shipped enrol_method.json)
METHOD_PATH: Path | None = None


def _enrolled(words, windows, labels):
    from brave_sim.voice.recognizers.enrolled import EnrolledWords, method_settings
    return EnrolledWords(words, windows, labels, method_settings(METHOD_PATH) if METHOD_PATH else None)


def summary(values) -> dict:
    v = np.asarray(values, float)
    return {"mean": float(v.mean()), "sd": float(v.std(ddof=1)) if len(v) > 1 else 0.0,
            "min": float(v.min()), "max": float(v.max()), "n_draws": int(len(v))}


def measure_alone(ev, noise, k: int, draws: int, rng, test_cap: int = 200, stricter: float = 0.0) -> dict:
    """The enrolment module alone: happy + 2 of cat/left/right/stop/go enrolled; the other three
    and the rare words are other speech; noise from the validation pool. `stricter` raises every
    threshold (for the operating curve only, read on this data: not a tuned setting)."""
    acc, acc_happy, fa_speech, fa_noise, fa_rare = [], [], [], [], []
    for _ in range(draws):
        enrolled = ["happy"] + list(rng.choice(NEW_WORDS[1:], 2, replace=False))
        picked, used = draw_enrolment(ev, enrolled, k, rng)
        m = _enrolled(enrolled, ev["windows"][picked], list(ev["label"][picked]))
        m.thresholds = m.thresholds + stricter
        keep = ~np.isin(ev["speaker"], list(used))
        right = []
        for w in enrolled:
            idx = np.where(keep & (ev["label"] == w))[0]
            idx = rng.permutation(idx)[:test_cap]
            got, _, _ = decisions(m, ev, idx)
            right.append(np.mean([g == w for g in got]))
        acc.append(float(np.mean(right)))
        acc_happy.append(float(right[0]))
        others = [w for w in NEW_WORDS + RARE_WORDS if w not in enrolled]
        idx = np.where(keep & np.isin(ev["label"], others))[0]
        got, _, _ = decisions(m, ev, idx)
        fa_speech.append(float(np.mean([g is not None for g in got])))
        rare = np.isin(ev["label"][idx], RARE_WORDS)        # round 10: words no head of the project heard
        fa_rare.append(float(np.mean([g is not None for g, r in zip(got, rare) if r])))
        got, _, _ = decisions(m, noise, np.arange(len(noise["label"])))
        fa_noise.append(float(np.mean([g is not None for g in got])))
    return {"right": summary(acc), "right_happy": summary(acc_happy), "false_accepts_speech": summary(fa_speech),
            "false_accepts_noise": summary(fa_noise), "false_accepts_rare_words": summary(fa_rare)}


def measure_combined(ev, noise, k: int, draws: int, rng, test_cap: int = 300) -> dict:
    """The shipped path: happy enrolled (meaning `open`, any meaning does) beside the default
    back-end, routed by enrolled.route; built-in words, cat and the rare words, noise."""
    from brave_sim.voice.recognizers.enrolled import route

    def routed(m, e, idx):
        got_e, _, p_e = decisions(m, e, idx)
        return [route(we, pe, (wd or None) if wd != "happy" else None, pd)[0]
                for we, pe, wd, pd in zip(got_e, p_e, e["dword"][idx], e["dp"][idx])]

    res = {"right_happy": [], "right_builtin": [], "right_builtin_without": [], "false_accepts_speech": [],
           "false_accepts_speech_without": [], "false_accepts_noise": [], "false_accepts_noise_without": []}
    for _ in range(draws):
        picked, used = draw_enrolment(ev, ["happy"], k, rng)
        m = _enrolled(["happy"], ev["windows"][picked], ["happy"] * len(picked))
        keep = ~np.isin(ev["speaker"], list(used))
        idx = rng.permutation(np.where(keep & (ev["label"] == "happy"))[0])[:test_cap]
        res["right_happy"].append(np.mean([g == "happy" for g in routed(m, ev, idx)]))
        idx = np.where(keep & np.isin(ev["label"], BUILT_IN))[0]
        got = routed(m, ev, idx)
        truth = ev["label"][idx]
        res["right_builtin"].append(np.mean([g == t for g, t in zip(got, truth)]))
        res["right_builtin_without"].append(np.mean(ev["dword"][idx] == truth))
        idx = np.where(keep & np.isin(ev["label"], ("cat",) + RARE_WORDS))[0]
        res["false_accepts_speech"].append(np.mean([g is not None for g in routed(m, ev, idx)]))
        res["false_accepts_speech_without"].append(np.mean(ev["dword"][idx] != ""))
        alln = np.arange(len(noise["label"]))
        res["false_accepts_noise"].append(np.mean([g is not None for g in routed(m, noise, alln)]))
        res["false_accepts_noise_without"].append(np.mean(noise["dword"] != ""))
    return {key: summary(v) for key, v in res.items()}


def confusions(ev, k: int, draws: int, rng, top: int = 10) -> dict:
    """Which other word is accepted as which enrolled word (happy alone, k clips): where it fails."""
    hits, totals = {}, {}
    for _ in range(draws):
        picked, used = draw_enrolment(ev, ["happy"], k, rng)
        m = _enrolled(["happy"], ev["windows"][picked], ["happy"] * len(picked))
        idx = np.where(~np.isin(ev["speaker"], list(used)) & (ev["label"] != "happy"))[0]
        got, _, _ = decisions(m, ev, idx)
        for label, g in zip(ev["label"][idx], got):
            label = str(label)
            totals[label] = totals.get(label, 0) + 1
            if g is not None:
                hits[label] = hits.get(label, 0) + 1
    rates = {w: round(hits[w] / totals[w], 3) for w in hits}
    return dict(sorted(rates.items(), key=lambda kv: -kv[1])[:top]) | {"_clips": {w: totals[w] // draws for w in rates}}


def measure(draws: int = 10, out_dir: Path = OUT) -> dict:
    space = json.loads(Path(METHOD_PATH).read_text()).get("space", "embedding") if METHOD_PATH else "embedding"
    ev, noise = measure_evidence("bcresnet" if space == "bcresnet" else "embedding")
    if space == "embed-sc-dev":
        ev, noise = head_space(ev), head_space(noise)
    rng = np.random.default_rng(2026)
    command = "python -m research.voice.enrol_eval --measure" + (
        f" --method {METHOD_PATH} --out {out_dir}" if METHOD_PATH else "")
    out = {"command": command, "draws": draws, **({"space": space} if space != "embedding" else {}), "method_file": str(METHOD_PATH or "brave_sim/voice/recognizers/enrol_method.json"),
           "data": "speech_train (no test-set speaker); noise: validation noise pool of ../shared/data/speech",
           "clips": {w: int((ev["label"] == w).sum()) for w in sorted(set(ev["label"]))},
           "noise_segments": int(len(noise["label"])), "alone": {}, "combined": {}}
    for k in (1, 3, 5):
        out["alone"][str(k)] = measure_alone(ev, noise, k, draws, rng)
        out["combined"][str(k)] = measure_combined(ev, noise, k, draws, rng)
        a, c = out["alone"][str(k)], out["combined"][str(k)]
        print(f"k={k} alone: right {a['right']['mean']:.3f}±{a['right']['sd']:.3f} (happy {a['right_happy']['mean']:.3f}), "
              f"false accepts speech {a['false_accepts_speech']['mean']:.3f}±{a['false_accepts_speech']['sd']:.3f}, "
              f"noise {a['false_accepts_noise']['mean']:.3f}", flush=True)
        print(f"k={k} combined: happy {c['right_happy']['mean']:.3f}±{c['right_happy']['sd']:.3f}, built-in "
              f"{c['right_builtin']['mean']:.3f} (without {c['right_builtin_without']['mean']:.3f}), false accepts "
              f"speech {c['false_accepts_speech']['mean']:.3f} (without {c['false_accepts_speech_without']['mean']:.3f}), "
              f"noise {c['false_accepts_noise']['mean']:.3f} (without {c['false_accepts_noise_without']['mean']:.3f})",
              flush=True)
    # the operating curve at k = 5: thresholds raised by delta, same draws' seed; read on the
    # measured words themselves, so it shows the trade-off, it is not a result
    out["curve_k5_alone"] = {}
    for delta in (0.0, 0.05, 0.1, 0.15, 0.2):
        r = measure_alone(ev, noise, 5, draws, np.random.default_rng(5), stricter=delta)
        out["curve_k5_alone"][f"{delta:+.2f}"] = r
        print(f"curve k=5 alone, thresholds {delta:+.2f}: right {r['right']['mean']:.3f}, "
              f"false accepts speech {r['false_accepts_speech']['mean']:.3f}", flush=True)
    out["confusions_k5"] = confusions(ev, 5, draws, np.random.default_rng(6))
    print("confusions at k = 5:", out["confusions_k5"], flush=True)
    rare = {}
    for w in RARE_WORDS:  # too few clips for a figure: enrol from all but one speaker, test on that one
        idx = np.where((ev["label"] == w) & (ev["length"] > 0))[0]
        rare[w] = {"clips": int(len(idx)), "speakers": int(len(set(ev["speaker"][idx])))}
    out["rare_words"] = rare
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "enrol_eval.json").write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {out_dir / 'enrol_eval.json'}")
    return out


def espeak_smoke(n_a: int = 5, n_b: int = 3) -> dict:
    """Enrol the mode and pose words from espeak-ng voices A (train variants), test on voices B
    (test variants): a smoke test of the whole path, not a measure of real speech."""
    from brave_sim.voice._audio import espeak
    from brave_sim.voice.recognizers import KWS_SPLIT
    from brave_sim.voice.dataset import load_split
    from brave_sim.voice.recognizers.enrolled import EnrolledWords
    from research.voice.train_kws import voice_name

    split = load_split(KWS_SPLIT)
    words = ("base", "arm", "elbow", "fingers", "hand", "open", "grip", "pinch", "point", "rest")
    accents = split["espeak_accents"]
    rng = np.random.default_rng(5)

    def renders(variants, n):
        out = []
        for w in words:
            for i in range(n):
                v = voice_name(accents[i % len(accents)], variants[rng.integers(len(variants))])
                out.append((w, v, espeak(w, v, int(rng.integers(130, 190)), int(rng.integers(30, 70)))))
        return out

    a = evidence(renders(split["espeak_variants"]["train"], n_a), "espeak_a", False)
    b = evidence(renders(split["espeak_variants"]["test"], n_b), "espeak_b", False)
    m = EnrolledWords(list(words), a["windows"][a["length"] > 0], list(a["label"][a["length"] > 0]))
    got, _, _ = decisions(m, b, np.arange(len(b["label"])))
    right = float(np.mean([g == t for g, t in zip(got, b["label"])]))
    print(f"espeak smoke: enrolled {len(words)} words x {n_a} voices A, {right:.3f} right on {len(got)} clips of voices B")
    return {"right": right, "n_test": len(got)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--export-method", action="store_true")
    ap.add_argument("--measure", action="store_true")
    ap.add_argument("--espeak", action="store_true")
    ap.add_argument("--draws", type=int, default=10)
    ap.add_argument("--score", default="cosine", choices=("cosine", "cosine-split", "znorm", "cmean", "loo"),
                    help="the tuning's score rule (round 9: znorm / cmean against a cohort; cosine-split: the plain "
                         "rule on the same speakers, for the comparison)")
    ap.add_argument("--dry-run", action="store_true", help="with --export-method: print the tuning, write nothing")
    ap.add_argument("--space", default="embedding", choices=("embedding", "embed-sc-dev", "bcresnet"),
                    help="--export-method: compare clips in embed-sc-dev's hidden layer (round 10) or the shipped "
                         "BC-ResNet's penultimate layer (issue 24); --dry-run or --method F only. --measure reads "
                         "the space from the method file")
    ap.add_argument("--method", type=Path, default=None,
                    help="--export-method: write the method here instead of the package; --measure: read it from here")
    ap.add_argument("--out", type=Path, default=OUT, help="--measure: the results folder")
    args = ap.parse_args()
    global METHOD_PATH, SPACE
    if args.space != "embedding" and args.export_method and not (args.dry_run or args.method):
        raise SystemExit(f"--space {args.space} writes only to --method F (the package's method has no such space)")
    SPACE = args.space
    if args.export_method:
        export_method(score=args.score, write=False if args.dry_run else (args.method or True))
    if args.measure:
        METHOD_PATH = args.method
        measure(args.draws, args.out)
    if args.espeak:
        espeak_smoke()


if __name__ == "__main__":
    main()
