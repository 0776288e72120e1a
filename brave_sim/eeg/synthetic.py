"""Synthetic EEG that behaves like EEG, driven by the simulated user's intent.

Sources sit in a spherical head (see `leadfield`): a left and a right motor-cortex generator
carry mu (8-13 Hz) and beta (13-30 Hz) rhythms, two occipital generators carry alpha, and 48
scattered dipoles carry 1/f background activity; the lead field projects them to the 16
Cyton+Daisy electrodes, and sensor noise and artifacts are added there.

Motor imagery follows the physiology of event-related desynchronisation (Pfurtscheller & Lopes da
Silva 1999): imagining the left hand attenuates mu/beta over the right motor cortex (C4) and
less so over the left, the right hand the reverse; the drop starts a latency after the intent
and settles with a time constant, and when imagery stops the rhythms rebound above baseline
(the beta rebound) before returning. Idle keeps the rhythms. Every number differs per subject.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import mne
import numpy as np
from scipy import signal

try:  # the C routine behind signal.lfilter (see _lfilter)
    from scipy.signal._sigtools import _linear_filter
except ImportError:  # pragma: no cover
    _linear_filter = None

from brave_sim.eeg._intent import IntentTimeline
from brave_sim.eeg.artifacts import ArtifactConfig, ArtifactGenerator
from brave_sim.eeg.channels import make_info
from brave_sim.eeg.leadfield import JITTER_OFFSETS, RHYTHM_SITES, cyton_lead_field
from brave_sim.errors import BraveError
from brave_sim.interfaces import CYTON_DAISY_CHANNELS, Chunk, SourceInfo

#: Pink-noise IIR (Kellet's / "Voss" economy filter): power falls as 1/f over 4 decades.
_PINK_B = np.array([0.049922035, -0.095993537, 0.050612699, -0.004408786])
_PINK_A = np.array([1.0, -2.494956002, 2.017265875, -0.522189400])


@dataclass(frozen=True)
class SubjectParams:
    """One simulated subject: rhythms, how imagery changes them, and head anatomy.

    Amplitudes are RMS µV at the electrode above the generator. `erd_depth` is the fraction of
    mu amplitude lost contralaterally at full imagery, `imagery_quality` in [0, 1] scales how
    well the subject performs imagery (0: no modulation at all, a "BCI-illiterate" subject).
    """

    subject_id: int = 0
    mu_freq: float = 10.5
    mu_uv: float = 6.0
    beta_freq: float = 20.0
    beta_uv: float = 3.0
    alpha_freq: float = 10.0
    alpha_uv: float = 10.0
    alpha_modulation: float = 0.4
    background_uv: float = 8.0
    noise_uv: float = 1.0
    erd_depth: float = 0.65
    beta_erd_depth: float = 0.5
    ipsilateral_fraction: float = 0.25
    erd_latency_s: float = 0.4
    erd_tau_s: float = 0.5
    rebound_gain: float = 0.3
    beta_rebound_gain: float = 0.8
    rebound_tau_s: float = 0.6
    imagery_quality: float = 0.8
    site_jitter: tuple[int, ...] = (0, 0, 0, 0)
    orientation_jitter_deg: float = 15.0
    anatomy_seed: int = 0

    def __post_init__(self):
        if not 0.0 <= self.imagery_quality <= 1.0:
            raise BraveError(f"imagery_quality must lie in [0, 1], not {self.imagery_quality}")

    def as_dict(self) -> dict:
        return asdict(self)


def make_cohort(n_subjects: int, seed: int) -> list[SubjectParams]:
    """`n_subjects` different subjects drawn from population ranges reported for mu/beta/alpha
    and ERD; the same seed always gives the same cohort."""
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0xC0407]))
    out = []
    for i in range(int(n_subjects)):
        mu = float(np.clip(rng.normal(10.5, 0.9), 8.5, 12.5))
        out.append(SubjectParams(
            subject_id=i,
            mu_freq=mu,
            mu_uv=float(rng.uniform(3.5, 9.0)),
            beta_freq=float(np.clip(rng.normal(20.0, 2.5), 15.0, 26.0)),
            beta_uv=float(rng.uniform(1.5, 4.0)),
            alpha_freq=float(np.clip(mu + rng.normal(-0.3, 0.6), 8.5, 12.5)),
            alpha_uv=float(rng.uniform(5.0, 15.0)),
            alpha_modulation=float(rng.uniform(0.2, 0.6)),
            background_uv=float(rng.uniform(5.0, 10.0)),
            noise_uv=float(rng.uniform(0.5, 2.0)),
            erd_depth=float(rng.uniform(0.25, 0.7)),
            beta_erd_depth=float(rng.uniform(0.2, 0.6)),
            ipsilateral_fraction=float(rng.uniform(0.1, 0.4)),
            erd_latency_s=float(rng.uniform(0.25, 0.7)),
            erd_tau_s=float(rng.uniform(0.3, 0.9)),
            rebound_gain=float(rng.uniform(0.1, 0.5)),
            beta_rebound_gain=float(rng.uniform(0.4, 1.2)),
            rebound_tau_s=float(rng.uniform(0.4, 1.0)),
            imagery_quality=float(rng.beta(2.0, 2.0)),
            site_jitter=tuple(int(k) for k in rng.integers(0, len(JITTER_OFFSETS), len(RHYTHM_SITES))),
            orientation_jitter_deg=float(rng.uniform(5.0, 25.0)),
            anatomy_seed=int(rng.integers(2**31)),
        ))
    return out


def cohort_member(subject: int, seed: int) -> SubjectParams:
    """Subject `subject` (0-based) of the cohort `seed`: the same person however many others
    are drawn with it."""
    if subject < 0:
        raise BraveError(f"subject must be 0 or more, not {subject}.")
    return make_cohort(subject + 1, seed)[subject]


def _unit_rms_sos(sos: np.ndarray) -> np.ndarray:
    """Scale a filter so that unit white noise comes out with unit RMS (impulse-response energy)."""
    h = signal.sosfilt(sos, np.r_[1.0, np.zeros(8191)])
    sos = sos.copy()
    sos[0, :3] /= np.sqrt(np.sum(h * h))
    return sos


def _band_sos(freq: float, half_width: float, sfreq: float) -> np.ndarray:
    lo, hi = max(freq - half_width, 0.5), min(freq + half_width, 0.45 * sfreq)
    return _unit_rms_sos(signal.butter(2, [lo, hi], "bandpass", fs=sfreq, output="sos"))


def _lfilter(b: np.ndarray, a: np.ndarray, x: np.ndarray, zi: np.ndarray):
    """`signal.lfilter(b, a, x, axis=1, zi=zi)` for float arrays b, a (len(a) > 1) and zi of
    the right shape: the C routine it calls, without its per-call checks (the same floats)."""
    if _linear_filter is None:  # pragma: no cover - another scipy layout
        return signal.lfilter(b, a, x, axis=1, zi=zi)
    return _linear_filter(b, a, np.asarray(x), 1, zi)


class _Envelope:
    """ERD and rebound of the hemispheres (one row each): a delayed first-order approach to the
    imagery drive and an alpha-function rebound triggered by each release of it (linear filters,
    streamed; all rows share one subject's time constants, so one filter call serves them all)."""

    def __init__(self, latency_s: float, tau_s: float, rebound_tau_s: float, sfreq: float,
                 rows: int = 1):
        self._delay = np.zeros((rows, max(int(round(latency_s * sfreq)), 0)))
        a = math.exp(-1.0 / (tau_s * sfreq))
        self._erd_ba = (np.atleast_1d([1 - a]), np.atleast_1d([1.0, -a]))
        self._erd_zi = np.zeros((rows, 1))
        r = math.exp(-1.0 / (rebound_tau_s * sfreq))
        c = math.e / (rebound_tau_s * sfreq)      # unit release -> rebound peaking at 1
        self._rb_ba = (np.atleast_1d([0.0, c * r]), np.atleast_1d([1.0, -2 * r, r * r]))
        self._rb_zi = np.zeros((rows, 2))
        self._last = np.zeros((rows, 1))

    def step(self, drive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """drive (rows, n) -> (erd, rebound), each (rows, n)."""
        n = drive.shape[1]
        if self._delay.shape[1]:
            joined = np.concatenate([self._delay, drive], 1)
            delayed, self._delay = joined[:, :n], joined[:, n:]
        else:
            delayed = drive
        erd, self._erd_zi = _lfilter(*self._erd_ba, delayed, self._erd_zi)
        release = np.maximum(0.0, -np.diff(np.concatenate([self._last, erd], 1), axis=1))
        if n:
            self._last = erd[:, -1:].copy()
        rebound, self._rb_zi = _lfilter(*self._rb_ba, release, self._rb_zi)
        return erd, rebound


#: Samples of the intent-independent streams (rhythm carriers, background, sensor noise) made
#: per refill: one filter call per 8 s instead of one per decision tick.
_BLOCK = 1024


class EEGGenerator:
    """Streams one subject's EEG in µV, sample-exact whatever the chunk sizes.

    `generate(intents)` takes one intent label per sample ("left", "right", anything else is
    idle) and returns (n_channels, n) µV. Each random stream has its own generator, so the
    output depends only on the seed and the intent sequence.
    """

    def __init__(self, subject: SubjectParams, seed: int = 0, artifacts: ArtifactConfig | None = None,
                 sfreq: float = 125.0):
        self.subject, self.sfreq = subject, float(sfreq)
        self.ch_names = CYTON_DAISY_CHANNELS
        lf = cyton_lead_field()
        s = subject
        anat = np.random.default_rng(np.random.SeedSequence([s.anatomy_seed, 0xA7]))

        def oriented(i: int) -> np.ndarray:
            radial = lf.radial(i)
            tangent = np.cross(radial, anat.normal(size=3))
            tangent /= np.linalg.norm(tangent)
            ang = math.radians(s.orientation_jitter_deg) * anat.uniform(0.5, 1.0)
            return lf.gains[:, i, :] @ (math.cos(ang) * radial + math.sin(ang) * tangent)

        cols = {}
        for (site, _, _), k in zip(RHYTHM_SITES, s.site_jitter):
            g = oriented(lf.index(f"{site}/{k}"))
            cols[site] = g / np.abs(g).max()       # 1 at the electrode above the generator
        bg_idx = [i for i, lab in enumerate(lf.labels) if lab.startswith("background/")]
        bg = np.stack([oriented(i) for i in bg_idx], 1)
        bg *= s.background_uv / np.sqrt(np.mean(np.sum(bg * bg, 1)))  # mean channel RMS
        self._mix_mu = np.stack([cols["motor_left"], cols["motor_right"]], 1)
        self._mix_alpha = np.stack([cols["occipital_left"], cols["occipital_right"]], 1)
        self._mix_bg = bg

        ss = np.random.SeedSequence([int(seed), s.subject_id, 0xEE6])
        (self._rng_mu, self._rng_beta, self._rng_alpha, self._rng_alpha_env, self._rng_bg,
         self._rng_noise) = [np.random.default_rng(x) for x in ss.spawn(6)]
        self._sos_mu = _band_sos(s.mu_freq, 1.5, sfreq)
        self._sos_beta = _band_sos(s.beta_freq, 3.0, sfreq)
        self._sos_alpha = _band_sos(s.alpha_freq, 1.2, sfreq)
        self._sos_alpha_env = _unit_rms_sos(signal.butter(1, 0.3, fs=sfreq, output="sos"))
        self._zi_mu = np.zeros((self._sos_mu.shape[0], 2, 2))
        self._zi_beta = np.zeros((self._sos_beta.shape[0], 2, 2))
        self._zi_alpha = np.zeros((self._sos_alpha.shape[0], 2, 2))
        self._zi_alpha_env = np.zeros((1, 1, 2))
        h = signal.lfilter(_PINK_B, _PINK_A, np.r_[1.0, np.zeros(16383)])
        self._pink_b = _PINK_B / np.sqrt(np.sum(h * h))
        self._zi_bg = np.zeros((bg.shape[1], 3))
        self._env = _Envelope(s.erd_latency_s, s.erd_tau_s, s.rebound_tau_s, sfreq, rows=2)
        self._warm = True
        self._pre: dict[str, np.ndarray] | None = None  # pre-generated streams not yet used
        self.artifacts = ArtifactGenerator(artifacts, self.ch_names, sfreq, seed) if artifacts else None

    def _drive(self, intents: np.ndarray) -> np.ndarray:
        """Imagery drive (2, n) of the left and right motor cortex, scaled by imagery quality."""
        q, ipsi = self.subject.imagery_quality, self.subject.ipsilateral_fraction
        # per sample in Python floats, the same IEEE operations as the array expression
        # q * stack([right + ipsi * left, left + ipsi * right]) (bools as 0.0 / 1.0)
        rows = {"left": (q * (0.0 + ipsi * 1.0), q * (1.0 + ipsi * 0.0)),
                "right": (q * (1.0 + ipsi * 0.0), q * (0.0 + ipsi * 1.0))}
        rest = (q * (0.0 + ipsi * 0.0),) * 2
        labels = intents.tolist()
        if not labels:
            return np.zeros((2, 0))
        return np.array([rows.get(label, rest) for label in labels], float).T.copy()

    def generate(self, intents) -> np.ndarray:
        intents = np.asarray(intents, dtype=object)
        n = intents.size
        if self._warm:  # start filters in their steady state: no onset transient
            self._warm = False
            self._prime()
        s = self.subject
        erd, rebound = self._env.step(self._drive(intents))
        gains_mu = np.maximum(1 - s.erd_depth * erd + s.rebound_gain * rebound, 0.02)
        gains_beta = np.maximum(1 - s.beta_erd_depth * erd + s.beta_rebound_gain * rebound, 0.02)
        pre = self._take(n)
        motor = s.mu_uv * gains_mu * pre["mu"] + s.beta_uv * gains_beta * pre["beta"]
        out = self._mix_mu @ motor + pre["alpha"] + pre["background"]
        out += pre["noise"]
        if self.artifacts is not None:
            self.artifacts.apply(out, intents)
        return out

    def _take(self, n: int) -> dict[str, np.ndarray]:
        """The next `n` samples of the streams that do not depend on the intent."""
        have = 0 if self._pre is None else self._pre["mu"].shape[1]
        if have < n:
            fresh = self._streams(max(_BLOCK, n - have))
            self._pre = fresh if self._pre is None else {
                k: np.concatenate([self._pre[k], v], 1) for k, v in fresh.items()}
        taken = {k: v[:, :n] for k, v in self._pre.items()}
        self._pre = {k: v[:, n:] for k, v in self._pre.items()}
        return taken

    def _streams(self, n: int) -> dict[str, np.ndarray]:
        """`n` new samples of each random stream, filtered and mixed to the electrodes (µV).

        Every stream has its own generator and filter state, so making them in blocks gives
        the same samples as making them per chunk."""
        s = self.subject
        mu, self._zi_mu = signal.sosfilt(self._sos_mu, self._rng_mu.standard_normal((n, 2)).T, axis=1, zi=self._zi_mu)
        beta, self._zi_beta = signal.sosfilt(self._sos_beta, self._rng_beta.standard_normal((n, 2)).T, axis=1, zi=self._zi_beta)
        alpha, self._zi_alpha = signal.sosfilt(self._sos_alpha, self._rng_alpha.standard_normal((n, 2)).T, axis=1, zi=self._zi_alpha)
        env, self._zi_alpha_env = signal.sosfilt(self._sos_alpha_env, self._rng_alpha_env.standard_normal((n, 1)).T, axis=1, zi=self._zi_alpha_env)
        alpha_gain = np.clip(1 + s.alpha_modulation * env, 0.1, None)
        bg, self._zi_bg = signal.lfilter(self._pink_b, _PINK_A, self._rng_bg.standard_normal((n, self._mix_bg.shape[1])).T,
                                         axis=1, zi=self._zi_bg)
        return {"mu": mu, "beta": beta,
                "alpha": self._mix_alpha @ (s.alpha_uv * alpha_gain * alpha),
                "background": self._mix_bg @ bg,
                "noise": s.noise_uv * self._rng_noise.standard_normal((n, len(self.ch_names))).T}

    def _prime(self) -> None:
        """Run the noise filters for 10 s on a separate stream so the first sample is stationary."""
        rng = np.random.default_rng(0)
        n = int(10 * self.sfreq)
        _, self._zi_mu = signal.sosfilt(self._sos_mu, rng.standard_normal((2, n)), axis=1, zi=self._zi_mu)
        _, self._zi_beta = signal.sosfilt(self._sos_beta, rng.standard_normal((2, n)), axis=1, zi=self._zi_beta)
        _, self._zi_alpha = signal.sosfilt(self._sos_alpha, rng.standard_normal((2, n)), axis=1, zi=self._zi_alpha)
        _, self._zi_alpha_env = signal.sosfilt(self._sos_alpha_env, rng.standard_normal((1, n)), axis=1, zi=self._zi_alpha_env)
        _, self._zi_bg = signal.lfilter(self._pink_b, _PINK_A, rng.standard_normal((self._mix_bg.shape[1], n)),
                                        axis=1, zi=self._zi_bg)


def calibration_schedule(n_trials: int, classes, seed: int, sfreq: float, trial_s: float,
                         rest_s: float, lead_in_s: float = 2.0):
    """Cue-based protocol: rest, then per trial a cue and `trial_s` of imagery, then rest
    (`rest_s` plus up to 0.5 s of jitter). `n_trials` per class, order shuffled.

    Returns (intent per sample, list of (onset_s, class)).
    """
    rng = np.random.default_rng(np.random.SeedSequence([int(seed), 0x5C4ED]))
    order = list(np.repeat(list(classes), int(n_trials)))
    rng.shuffle(order)
    labels, trials = [], []
    n_lead = int(round(lead_in_s * sfreq))
    labels.append(np.full(n_lead, "idle", dtype=object))
    n_done = n_lead
    for cls in order:
        n_trial = int(round(trial_s * sfreq))
        n_rest = int(round((rest_s + rng.uniform(0, 0.5)) * sfreq))
        trials.append((n_done / sfreq, str(cls)))
        labels.append(np.full(n_trial, str(cls), dtype=object))
        labels.append(np.full(n_rest, "idle", dtype=object))
        n_done += n_trial + n_rest
    return np.concatenate(labels), trials


def synthesize_session(subject: SubjectParams, n_trials: int, classes=("left", "right", "idle"),
                       seed: int = 0, artifacts: ArtifactConfig | None = None, sfreq: float = 125.0,
                       trial_s: float = 4.0, rest_s: float = 2.0) -> mne.io.RawArray:
    """A labelled calibration session: `n_trials` trials of each class, as an MNE Raw in volts.

    Channels are the Cyton+Daisy montage (BrainFlow order, standard 10-20 positions); each trial
    is an annotation named by its class, starting at the cue and lasting `trial_s`.
    """
    classes = tuple(classes)
    if not classes or n_trials < 1:
        raise BraveError("a session needs at least one class and one trial per class")
    intents, trials = calibration_schedule(n_trials, classes, seed, sfreq, trial_s, rest_s)
    gen = EEGGenerator(subject, seed=seed, artifacts=artifacts, sfreq=sfreq)
    data = np.concatenate([gen.generate(intents[i:i + 4096]) for i in range(0, intents.size, 4096)], 1)
    info = make_info(CYTON_DAISY_CHANNELS, sfreq)
    info["description"] = f"brave-sim synthetic EEG, subject {subject.subject_id}, seed {seed}"
    raw = mne.io.RawArray(data * 1e-6, info, verbose=False)
    raw.set_annotations(mne.Annotations([t for t, _ in trials], [trial_s] * len(trials),
                                        [c for _, c in trials]))
    return raw


class SyntheticEEG:
    """An EEGSource of simulated EEG that follows `set_intent` as it is generated (closed loop).

    `read()` returns every sample up to `clock.now()`, released in blocks of `chunk` samples as
    a board sends packets; the intent in force at each sample's time shapes it.
    """

    def __init__(self, subject: SubjectParams, clock, seed: int = 0,
                 artifacts: ArtifactConfig | None = None, sfreq: float = 125.0, chunk: int = 1,
                 name: str = "synthetic"):
        self.clock, self.sfreq, self.chunk = clock, float(sfreq), max(int(chunk), 1)
        self.info = SourceInfo(CYTON_DAISY_CHANNELS, self.sfreq, "uV", name)
        self.subject = subject
        self._gen = EEGGenerator(subject, seed=seed, artifacts=artifacts, sfreq=sfreq)
        self._t0 = clock.now()
        self._n = 0
        self._intent = IntentTimeline(clock)
        self.closed = False

    @property
    def intent(self) -> str:
        return self._intent.current

    def set_intent(self, label: str) -> None:
        """From now on (the clock's now) the simulated user intends `label`."""
        self._intent.set(label)

    def read(self) -> Chunk:
        if self.closed:
            return Chunk(np.zeros((len(self.info.ch_names), 0), np.float32), np.zeros(0), {})
        due = int(math.floor((self.clock.now() - self._t0) * self.sfreq + 1e-9)) + 1 - self._n
        n = (due // self.chunk) * self.chunk
        t = self._t0 + (self._n + np.arange(max(n, 0))) / self.sfreq
        if n <= 0:
            return Chunk(np.zeros((len(self.info.ch_names), 0), np.float32), t, {})
        data = self._gen.generate(self._intent.at(t))
        self._n += n
        return Chunk(data.astype(np.float32), t, {})

    def close(self) -> None:
        self.closed = True
