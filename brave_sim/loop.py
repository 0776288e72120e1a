"""The closed loop: one tick wires EEG -> decoder -> HITL law -> ruckig -> arm -> user.

    source.read ─▶ filter ─▶ decoder.push ─(15 Hz)─▶ decide ─▶ controller.step ─┐
    voice.poll ─▶ controller.handle ─────────────────────────────────────────────┤
    user.act (intent, words) ◀─ Observation ◀─ backend.read ◀─ advance ◀─ command ◀─ ruckig

A Clock drives it: SimClock (as fast as the machine goes, repeatable for a seed) unless a
live part (serial arm, LSL or BrainFlow EEG) needs wall time. Every part is picked by the
scenario through a small factory; parts built by others are imported lazily, and a missing
one is a BraveError. `run_episode` holds no global state, so a sweep can call it repeatedly.
"""
from __future__ import annotations

import copy
import functools
import importlib
import time
from pathlib import Path
from typing import Callable

import numpy as np

from brave_sim.clock import Clock, SimClock, WallClock
from brave_sim.control import MODES, HITLController, JointLimits, TrajectorySmoother
from brave_sim.errors import BraveError
from brave_sim.interfaces import ACTION_OF_CLASS, CLASSES, Chunk, Decision, IntentDriven
from brave_sim.record import EventLog, RerunRecorder
from brave_sim.report import closed_loop_metrics, percentiles_ms, write_summary
from brave_sim.scenario import Scenario, check_files, eeg_files
from brave_sim.sim.decoder_model import SimulatedDecoder, default_confusion
from brave_sim.sim.user import NAME as USER_NAME
from brave_sim.sim.user import Observation, SimulatedUser, UserSettings
from brave_sim.sim.voice_model import MeasuredVoiceChannel, SimulatedVoiceChannel, load_voice_rates


#: How long the arm may report `ok=False` before the run counts as failed (s).
FAULT_TOLERANCE_S = 0.5


class RunFailed(BraveError):
    """A run that started and then failed: logged, arm made safe, exit code 1."""

    exit_code = 1


def _need(module: str, what: str):
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name and module.startswith(exc.name):
            raise BraveError(f"{what} is not available in this build ({module} is missing).") from None
        raise


# ---------------------------------------------------------------- factories
def make_backend(kind: str, scenario: Scenario, seed: int, port: str | None = None,
                 clock: Clock | None = None, shadow: bool = True):
    """The arm: the MuJoCo twin ("sim") or the real arm over serial ("serial").

    The serial arm gets a shadow twin of the same scene (unless `shadow=False`): it receives
    every command too, so the recording and the video show the commanded arm in 3D, and the
    user model plans its grasp on the twin's object."""
    if kind == "sim":
        mod = _need("brave_sim.backends.mujoco_backend", "the MuJoCo back-end")
        return mod.MujocoBackend(object=scenario.task.object, seed=seed,
                                 physics_dt=scenario.task.physics_dt,
                                 time_limit=scenario.task.timeout_s + 1.0)
    if kind == "serial":
        if not port:
            raise BraveError("--backend serial needs --port (e.g. /dev/ttyACM0).")
        mod = _need("brave_sim.backends.serial_backend", "the serial back-end")
        twin = make_backend("sim", scenario, seed) if shadow else None
        try:
            return mod.SerialBackend(port=port, clock=clock, shadow=twin)
        except BaseException:
            if twin is not None:
                twin.close()
            raise
    raise BraveError(f"unknown back-end {kind!r} (sim or serial).")


def make_eeg_source(scenario: Scenario, clock: Clock, seed: int):
    """The EEG source the scenario names, or None for `source = "none"`."""
    spec = scenario.eeg.source
    if spec == "none":
        return None
    files = eeg_files(spec)
    if files:
        spec = spec.split(":", 1)[0] + ":" + ",".join(str(scenario.resolve(f)) for f in files)
    mod = _need("brave_sim.eeg.sources", "the EEG sources")
    options = {}
    if spec == "synthetic" and scenario.eeg.cohort_seed is not None:
        synthetic = _need("brave_sim.eeg.synthetic", "the synthetic EEG cohort")
        options["params"] = synthetic.cohort_member(scenario.eeg.subject, scenario.eeg.cohort_seed)
    return mod.make_source(spec, clock=clock, seed=seed, subject=scenario.eeg.subject, **options)


def filter_settings(scenario: Scenario, decoder=None) -> dict:
    """Band, notch and order of the streaming filter: a bundle's own (what it was trained on,
    from its manifest) unless `decoder.bundle_filters = false`, else the scenario's eeg keys."""
    manifest = getattr(decoder, "manifest", None) or {}
    filters = manifest.get("filters") if scenario.decoder.bundle_filters else None
    if filters:
        return _need("brave_sim.eeg.filters", "the streaming EEG filters").filter_options(filters)
    return {"band": tuple(scenario.eeg.band), "notch": scenario.eeg.notch}


def make_filter(scenario: Scenario, source, decoder=None):
    if source is None or not scenario.eeg.filter:
        return None
    mod = _need("brave_sim.eeg.filters", "the streaming EEG filters")
    return mod.StreamingFilter(source.info.sfreq, len(source.info.ch_names),
                               **filter_settings(scenario, decoder))


def make_decoder(scenario: Scenario, rng: np.random.Generator):
    cfg = scenario.decoder
    if cfg.kind == "simulated":
        confusion = (np.asarray(cfg.confusion, float) if cfg.confusion is not None
                     else default_confusion(cfg.accuracy))
        return SimulatedDecoder(confusion, latency_s=cfg.latency_ms / 1000.0, rng=rng)
    mod = _need("brave_sim.decode.online", "the online decoder")
    options = {"decision_rate_hz": scenario.control.decision_rate_hz}
    if cfg.threshold > 0:
        options["threshold"] = cfg.threshold
    if cfg.hysteresis is not None:
        options["hysteresis"] = cfg.hysteresis
    if cfg.adapt:
        options["adaptation"] = cfg.adaptation
    if cfg.smoothing_s > 0:  # evidence accumulation before the threshold (default off)
        options.update(smoothing_s=cfg.smoothing_s, smoothing_kind=cfg.smoothing_kind)
    try:
        return _fresh_decoder(mod.OnlineDecoder, scenario.resolve(cfg.bundle), options)
    except ValueError as exc:
        raise BraveError(f"decoder bundle {cfg.bundle}: {exc}.") from None


#: Decoders loaded from bundles in this process, by (path, manifest mtime, options): loading and
#: verifying a bundle takes about a second, an episode of a sweep should not pay it every time.
_BUNDLE_CACHE: dict = {}


def _fresh_decoder(cls, path: Path, options: dict):
    """A decoder in its initial state: a copy of one loaded before (the fitted model and the
    ONNX session are shared, they are only read), with its own adaptable weights and buffers."""
    path = Path(path).resolve()
    manifest = path / "manifest.json"
    key = (str(path), manifest.stat().st_mtime_ns if manifest.exists() else None,
           tuple(sorted(options.items())))
    loaded = _BUNDLE_CACHE.get(key)
    if loaded is None:
        loaded = cls.from_bundle(path, **options)
        _BUNDLE_CACHE.clear()  # one bundle at a time is what runs in a process
        _BUNDLE_CACHE[key] = loaded
    decoder = copy.copy(loaded)
    for name in ("meta_W", "meta_b"):  # the online-adaptation state, changed in place
        value = getattr(loaded, name, None)
        if value is not None:
            setattr(decoder, name, value.copy())
    decoder.reset()
    return decoder


def decoder_name(decoder, scenario: Scenario | None = None) -> str:
    """How summaries name the decoder: the model says so itself; a bundle by its path."""
    name = getattr(decoder, "name", None)
    if name:
        return str(name)
    if scenario is not None and scenario.decoder.kind == "bundle":
        return f"bundle {scenario.decoder.bundle} ({type(decoder).__name__})"
    return type(decoder).__name__


def make_voice(scenario: Scenario, rng: np.random.Generator, clock: Clock | None = None,
               seed: int = 0):
    cfg = scenario.voice
    if cfg.kind == "none":
        return None
    if cfg.kind == "simulated":
        return SimulatedVoiceChannel(accuracy=cfg.accuracy, rejection_rate=cfg.rejection_rate,
                                     latency_s=cfg.latency_ms / 1000.0, word_s=cfg.word_s, rng=rng)
    if cfg.kind == "measured":
        try:
            rates = _voice_rates(str(scenario.resolve(cfg.eval_file)),
                                 str(scenario.resolve(cfg.durations_file)) if cfg.durations_file else None,
                                 cfg.hangover_ms / 1000.0, cfg.word_s)
        except (OSError, ValueError, KeyError) as exc:
            raise BraveError(f"voice.eval_file {cfg.eval_file} is not a usable voice evaluation ({exc}).") from None
        return MeasuredVoiceChannel(rates, rng=rng)
    mod = _need("brave_sim.voice.channel", "the speech voice channel")
    options = dict(cfg.options)
    options.setdefault("seed", seed)
    try:
        return mod.SpeechVoiceChannel(clock=clock, **options)
    except TypeError as exc:
        raise BraveError(f"voice.options do not fit the speech channel ({exc}).") from None


@functools.lru_cache(maxsize=8)
def _voice_rates(eval_file: str, durations_file: str | None, hangover_s: float, word_s: float):
    """Read a voice evaluation once per process (a sweep runs many episodes on one file)."""
    return load_voice_rates(eval_file, durations_file, hangover_s=hangover_s, default_word_s=word_s)


def joint_limits_for(backend) -> JointLimits:
    """Ranges and servo speeds of the arm behind `backend` (the twin's, else the defaults)."""
    limits = JointLimits.default()
    physics = getattr(backend, "physics", None)
    if physics is not None and hasattr(physics, "ctrl_ranges"):
        ranges = np.asarray(physics.ctrl_ranges(), float)
        limits = limits.with_ranges(ranges[:, 0], ranges[:, 1])
    try:
        from brave_sim.sim.physics import MAX_SPEED_RAD_S
    except ImportError:
        return limits
    speeds = np.asarray(list(MAX_SPEED_RAD_S.values()) if isinstance(MAX_SPEED_RAD_S, dict)
                        else MAX_SPEED_RAD_S, float)
    return limits.with_velocity(np.resize(speeds, 7))


def grasp_plan_for(backend, scenario: Scenario, seed: int) -> tuple[dict, object]:
    """The targets the user aims for; on a real arm they come from a twin of the same scene."""
    kin = _need("brave_sim.sim.kinematics", "the twin's grasp planner")
    physics = getattr(backend, "physics", None)
    if physics is not None:
        return kin.grasp_plan(physics), None
    twin = make_backend("sim", scenario, seed)
    return kin.grasp_plan(twin.physics), twin


# ---------------------------------------------------------------- the episode
def run_episode(scenario: Scenario, out_dir: Path | None = None, seed: int | None = None,
                backend: str = "sim", *, port: str | None = None, video: bool | None = None,
                on_progress: Callable[[float, float], None] | None = None, **overrides) -> dict:
    """Run one closed-loop grasp episode and return its summary (also DIR/summary.json).

    `overrides` change scenario keys (`ka=0.05`, `kh=0.1`, `user__reaction_delay_s=0.5`);
    `seed` defaults to the scenario's. Set-up problems raise BraveError; a failure once the
    loop runs is logged, the arm made safe, what was recorded written, then RunFailed raised.
    """
    if overrides:
        scenario = scenario.with_overrides(**overrides)
        check_files(scenario, f"scenario {scenario.name!r}")
    seed = scenario.task.seed if seed is None else int(seed)
    out = Path(out_dir) if out_dir is not None else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    episode = _Episode(scenario, out, seed, backend, port,
                       scenario.record.video if video is None else bool(video), on_progress)
    return episode.run()


class _Episode:
    """The state of one run; built, run and torn down by run_episode."""

    def __init__(self, scenario, out, seed, backend_kind, port, video, on_progress):
        self.sc, self.out, self.seed = scenario, out, seed
        self.backend_kind, self.port, self.video, self.on_progress = backend_kind, port, video, on_progress
        rngs = [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(4)]
        self.rng_decoder, self.rng_voice, self.rng_user, self._rng_spare = rngs
        self.parts: list = []  # things to close, in reverse order
        self.events = EventLog(out / "events.jsonl" if out and scenario.record.events else None)
        self.recorder = None
        self.frames = None
        self.backend = None

    # ------------------------------------------------------------ set-up
    def _setup(self) -> None:
        sc = self.sc
        live_eeg = sc.eeg.source.split(":", 1)[0] in ("lsl", "brainflow")
        self.clock: Clock = WallClock() if (self.backend_kind == "serial" or live_eeg) else SimClock()
        self.backend = make_backend(self.backend_kind, sc, self.seed, self.port, self.clock)
        self.limits = joint_limits_for(self.backend)
        self.plan, twin = grasp_plan_for(self.backend, sc, self.seed)
        if twin is not None:
            twin.close()
        self.source = make_eeg_source(sc, self.clock, self.seed)
        if self.source is not None:
            self.parts.append(self.source)
        self._intent_source = self.source is not None and isinstance(self.source, IntentDriven)
        self.decoder = make_decoder(sc, self.rng_decoder)
        self.filter = make_filter(sc, self.source, self.decoder)
        self._eeg_bad: dict = {}  # the faults of the last chunk; non-empty: decisions are idle
        self._adapt = sc.decoder.adapt and hasattr(self.decoder, "adapt") and self.source is not None
        if self._adapt:
            self._history = _EEGHistory(len(self.source.info.ch_names),
                                        int(getattr(self.decoder, "window", 150)),
                                        int(3 * self.source.info.sfreq))
        self.voice = make_voice(sc, self.rng_voice, self.clock, self.seed)
        self.user = SimulatedUser(self.plan, self.voice if self.voice is not None else _Mute(),
                                  UserSettings(**sc.user.model_dump(),
                                               drive_speed_rad_s=sc.control.ka * sc.control.decision_rate_hz,
                                               nudge_step_rad=sc.control.kh,
                                               # a changing step: judged from what the arm shows
                                               step_from_arm=sc.control.nudge_halving,
                                               word_s=sc.voice.word_s),
                                  self.rng_user)
        start = self.backend.read().positions
        self.controller = HITLController(sc.control.ka, sc.control.kh, self.limits, start,
                                         mode=sc.control.initial_mode, word_s=sc.voice.word_s,
                                         # what a calibration would measure of the user
                                         reaction_s=sc.user.reaction_delay_s,
                                         nudge_halving=sc.control.nudge_halving,
                                         nudge_min=sc.control.nudge_min,
                                         nudge_reset_s=sc.control.nudge_reset_s,
                                         nudge_reset_on_mode=sc.control.nudge_reset_on_mode,
                                         nudge_growth=sc.control.nudge_growth,
                                         nudge_reset_on_pose=sc.control.nudge_reset_on_pose)
        self.smoother = TrajectorySmoother(self.limits, sc.control.control_period_s, start)
        if self.out is not None and sc.record.rerun:
            names = self.source.info.ch_names if self.source is not None else ()
            self.recorder = RerunRecorder(self.out / "recording.rrd", names,
                                          recording_id=f"{sc.name}-seed{self.seed}")
        if self.out is not None and self.video:
            physics = getattr(self.backend, "physics", None)
            if physics is None:
                raise BraveError("--video needs the simulated back-end (there is no twin to film).")
            render = _need("brave_sim.sim.render", "the twin renderer")
            self.frames = render.FrameRecorder(physics, sc.record.width, sc.record.height,
                                               int(round(sc.record.video_fps)))
        self.events.log({"event": "start", "t": 0.0, "scenario": sc.name, "seed": self.seed,
                         "backend": self.backend_kind, "decoder": decoder_name(self.decoder, self.sc),
                         "user": USER_NAME, "plan": self.plan})

    # ------------------------------------------------------------ the loop
    def run(self) -> dict:
        wall0 = time.perf_counter()
        self.stats = dict(decisions=0, correct=0, latencies=[], commands=0, t=0.0, intents=[], by_intent={},
                          time_to_grasp=None, status={}, error=None, eeg_faults={},
                          fault_decisions=0, adaptations=0)
        try:
            self._setup()
        except BaseException:
            self._teardown()
            raise
        self.stats["setup_s"] = time.perf_counter() - wall0
        self.stats["cpu0"] = time.process_time()
        try:
            self._loop()
        except KeyboardInterrupt:
            self._fail("interrupted")
            self._finish(wall0)
            raise
        except Exception as exc:  # noqa: BLE001 - any fault inside a run: log, make safe, report
            text = str(exc) if isinstance(exc, BraveError) else f"{type(exc).__name__}: {exc}"
            text = " ".join(text.split())  # one line, whatever the exception said
            self._fail(text)
            self._finish(wall0)
            where = f"; see {self.out / 'events.jsonl'}" if self.out is not None else ""
            raise RunFailed(f"the run failed at t={self.stats['t']:.2f} s ({text}){where}.") from exc
        return self._finish(wall0)

    def _fail(self, message) -> None:
        self.stats["error"] = str(message)
        self.events.log({"event": "error", "t": self.stats["t"], "message": str(message)})
        if self.backend is not None:
            try:
                self.backend.safe()
                self.events.log({"event": "safe", "t": self.stats["t"]})
            except Exception as exc:  # noqa: BLE001 - already failing; keep the first error
                self.events.log({"event": "safe_failed", "t": self.stats["t"], "message": str(exc)})

    def _loop(self) -> None:
        sc, st = self.sc, self.stats
        dt = sc.control.control_period_s
        decision_dt = 1.0 / sc.control.decision_rate_hz
        arm_dt = 1.0 / sc.record.arm_rate_hz
        arm_event_dt = 1.0 / sc.record.arm_events_hz if sc.record.arm_events_hz > 0 else None
        next_arm_event = 0.0
        frame_dt = 1.0 / sc.record.video_fps
        timeout = sc.task.timeout_s
        next_decision, next_arm, next_frame = 0.0, 0.0, 0.0
        intent, mode, stopped = "idle", self.controller.mode, False
        decision: Decision | None = None
        state = self.backend.read()
        n_ticks = int(round(timeout / dt))  # timeout_s is a hard limit, lingering included
        if self.clock.realtime:
            n_ticks = 10 * n_ticks + 1000  # wall time: the clock, not the count, ends the run
        fault_since: float | None = None
        link_events = hasattr(self.backend, "pop_events")
        progress_every = max(1, int(round(0.5 / dt)))
        if self.recorder is not None:
            self.recorder.mode(0.0, mode, MODES.index(mode))
        for tick in range(n_ticks):
            t = tick * dt if not self.clock.realtime else self.clock.now()
            if self.clock.realtime and t >= timeout:
                break
            st["t"] = t
            if self.voice is not None:
                for command in self.voice.poll(t):
                    self._command(command, t)
            if t + 1e-9 >= next_decision:
                # on wall time a late tick skips missed decisions instead of bursting them
                next_decision = (next_decision + decision_dt if t - next_decision < decision_dt
                                 else t + decision_dt)
                self._eeg(t)  # every sample since the last decision, as one chunk
                intent = self._user(t, state, decision, intent)
                decision = self._decide(t, intent)
                if decision is not None:
                    self.controller.step(decision)
                    self.stats["intents"].append(intent)
            if self.controller.mode != mode or self.controller.stopped != stopped:
                mode, stopped = self.controller.mode, self.controller.stopped
                if self.recorder is not None:
                    self.recorder.mode(t, mode + (" (stopped)" if stopped else ""), MODES.index(mode))
            targets = self.controller.targets
            smoothed = self.smoother.update(targets)
            self.backend.command(smoothed)
            self.backend.advance(dt)
            if self.clock.realtime:
                self.clock.sleep_until(t + dt)
            else:
                self.clock.advance(dt)
            state = self.backend.read()
            if link_events:
                for event in self.backend.pop_events():  # disconnects, watchdog, NACKs
                    self.events.log(event)
            if self.recorder is not None:
                self.recorder.joints(t + dt, targets, smoothed, state.positions)
                if t + 1e-9 >= next_arm:
                    next_arm += arm_dt
                    self._record_arm(t + dt)
            if arm_event_dt is not None and t + 1e-9 >= next_arm_event:
                next_arm_event += arm_event_dt
                self._log_arm(t + dt, targets, state)
            if self.frames is not None and t + 1e-9 >= next_frame:
                next_frame += frame_dt
                self.frames.capture()
            if not state.ok:  # a short drop-out (e.g. a serial reconnect) is logged, a long one fails
                if fault_since is None:
                    fault_since = t
                    self.events.log({"event": "arm_fault", "t": t, "flags": _jsonable(state.flags)})
                elif t - fault_since >= FAULT_TOLERANCE_S:
                    raise RuntimeError(f"the arm reported a fault for {FAULT_TOLERANCE_S} s: {state.flags}")
            elif fault_since is not None:
                fault_since = None
                self.events.log({"event": "arm_ok", "t": t})
            if tick % progress_every == 0 and self.on_progress is not None:
                self.on_progress(t + dt, timeout)
            if self._task_over(t + dt):
                break
        st["t"] = self.clock.now() if self.clock.realtime else (tick + 1) * dt

    def _eeg(self, t: float) -> None:
        """Read, check, filter and pass on every sample since the last decision.

        A chunk with faults (stalled stream, railed or flat electrodes, a gap...) still goes to
        the decoder, and it is logged and counted; until a clean chunk arrives every decision
        is idle, so bad data never moves the arm."""
        if self.source is None:
            return
        chunk = self.source.read()
        faults = dict(chunk.faults or {})
        for kind in faults:
            self.stats["eeg_faults"][kind] = self.stats["eeg_faults"].get(kind, 0) + 1
        if set(faults) != set(self._eeg_bad):
            if faults:
                self.events.log({"event": "eeg_fault", "t": t, "faults": _jsonable(faults)})
            else:
                self.events.log({"event": "eeg_ok", "t": t})
        self._eeg_bad = faults
        filtered = chunk
        if self.filter is not None and chunk.n_samples:
            filtered = Chunk(np.asarray(self.filter.process(chunk.data), np.float32),
                             chunk.timestamps, chunk.faults)
        self.decoder.push(filtered)
        if self._adapt and filtered.n_samples:
            self._history.add(filtered.data)
        if chunk.n_samples == 0:
            return
        if self.recorder is not None and self.sc.record.eeg:
            self.recorder.eeg("raw", chunk.data, chunk.timestamps)
            self.recorder.eeg("filtered", filtered.data, filtered.timestamps)

    def _command(self, command, t: float) -> None:
        self.stats["commands"] += 1
        event = self.controller.handle(command, hold=self.smoother.position)
        self.events.log({"event": "voice", "t": t, "kind": command.kind, "value": command.value,
                         "word": command.word, "confidence": round(command.confidence, 3)})
        if event is not None:
            event = dict(event, t=t)
            self.events.log(event)
            if self.recorder is not None:
                self.recorder.text(t, "control/events", f"{event['event']}: {command.word}")
            if event["event"] == "correction" and self._adapt:
                self._adapt_to(event, t)

    def _adapt_to(self, correction: dict, t: float) -> None:
        """Hand the window behind the judged decision to the decoder, labelled by the user.

        A decoder whose adapt() takes `accepted` gets the decoded label and the verdict (a "no"
        is the partial label "not this class": the user also rejects movements begun while it
        wanted rest); an older one gets the decoded label for a "yes" and the other direction
        for a "no"."""
        import inspect

        decoded = correction["decoded"]
        partial = "accepted" in inspect.signature(self.decoder.adapt).parameters
        label = decoded if correction["accepted"] or partial else _OPPOSITE.get(decoded)
        window = self._history.window_of(decoded)
        if label is None or window is None:
            return
        ica = getattr(self.decoder, "ica_matrix", None)
        if ica is not None:
            window = np.asarray(ica, float) @ window
        if partial:
            updated = bool(self.decoder.adapt(window.astype(np.float32), label,
                                              accepted=bool(correction["accepted"])))
        else:
            updated = bool(self.decoder.adapt(window.astype(np.float32), label))
        self.stats["adaptations"] += int(updated)
        self.events.log({"event": "adapt", "t": t, "decoded": decoded, "label": label,
                         "accepted": correction["accepted"], "updated": updated})

    def _user(self, t: float, state, decision, intent: str) -> str:
        physics = getattr(self.backend, "physics", None)
        grasped = bool(physics.object_grasped()) if physics is not None else False
        self.user.observe(Observation(t, state.positions.copy(), self.controller.mode,
                                      self.controller.stopped, grasped,
                                      decision.label if decision is not None else "idle",
                                      state.velocities.copy()))
        new = self.user.act(t)
        for event in self.user.events:
            self.events.log(event)
        self.user.events.clear()
        if new != intent:
            self.events.log({"event": "intent", "t": t, "intent": new, "phase": self.user.phase})
        if hasattr(self.decoder, "observe_intent"):
            self.decoder.observe_intent(new, t)
        if self._intent_source:
            self.source.set_intent(new)
        return new

    def _decide(self, t: float, intent: str) -> Decision | None:
        started = time.perf_counter()
        decision = self.decoder.decide(t)
        elapsed = time.perf_counter() - started
        if decision is None:
            return None
        if (self.sc.decoder.kind == "simulated" and decision.label != "idle"
                and decision.confidence < self.sc.decoder.threshold):
            decision = Decision(decision.t, "idle", ACTION_OF_CLASS["idle"], decision.confidence,
                                decision.probabilities, decision.latency_s)
        st = self.stats
        bad_eeg = bool(self._eeg_bad)
        if bad_eeg:  # bad data decides nothing: the arm holds until the EEG is clean again
            st["fault_decisions"] += 1
            if decision.label != "idle":
                decision = Decision(decision.t, "idle", ACTION_OF_CLASS["idle"], 0.0,
                                    decision.probabilities, decision.latency_s)
        if self._adapt:
            self._history.mark(decision.label)
        st["decisions"] += 1
        st["correct"] += int(decision.label == intent)
        hits = st["by_intent"].setdefault(intent, [0, 0])
        hits[0] += int(decision.label == intent)
        hits[1] += 1
        st["latencies"].append(elapsed)
        event = {"event": "decision", "t": t, "label": decision.label, "intent": intent,
                 "confidence": round(decision.confidence, 3), "mode": self.controller.mode}
        if bad_eeg:
            event["eeg_fault"] = sorted(self._eeg_bad)
        self.events.log(event)
        if self.recorder is not None:
            self.recorder.decision(t, decision, intent)
        return decision

    def _log_arm(self, t: float, targets: np.ndarray, state) -> None:
        event = {"event": "arm", "t": t, "positions": np.round(state.positions, 5).tolist(),
                 "targets": np.round(targets, 5).tolist()}
        physics = getattr(self.backend, "physics", None)
        if physics is not None:
            event["grasped"] = bool(physics.object_grasped())
            event["object_height"] = round(float(physics.object_height()), 5)
            if self.backend_kind != "sim":
                event["shadow"] = True  # grasped / object_height: the shadow twin's, not seen
        self.events.log(event)

    def _record_arm(self, t: float) -> None:
        physics = getattr(self.backend, "physics", None)
        if physics is None:
            return
        self.recorder.arm(t, physics.body_poses(), physics.geom_shapes())
        self.recorder.object_height(t, physics.object_height())

    def _task_over(self, t: float) -> bool:
        st = self.stats
        if hasattr(self.backend, "task_status"):
            status = self.backend.task_status()
        else:  # a real arm cannot see the object: the user's plan being done is the outcome
            status = {"success": self.user.done, "failed": False,
                      "reason": "user plan completed (no object sensing)" if self.user.done else ""}
        st["status"] = status
        if status.get("success") and st["time_to_grasp"] is None:
            st["time_to_grasp"] = t
            self.events.log({"event": "task_success", "t": t, **_jsonable(status)})
        if status.get("failed"):
            self.events.log({"event": "task_failed", "t": t, **_jsonable(status)})
            return True
        if st["time_to_grasp"] is None:
            return t >= self.sc.task.timeout_s - 1e-9
        return t >= st["time_to_grasp"] + self.sc.task.linger_s - 1e-9

    # ------------------------------------------------------------ wrap-up
    def _finish(self, wall0: float) -> dict:
        st, sc = self.stats, self.sc
        wall = time.perf_counter() - wall0
        setup = st.get("setup_s", wall)
        loop_wall = wall - setup
        status = st.get("status") or {}
        sim_time = round(float(st["t"]), 6)
        corrections = getattr(getattr(self, "controller", None), "corrections", [])
        summary = {
            "scenario": sc.name,
            "success": bool(status.get("success", False)) and st["error"] is None,
            "reason": status.get("reason") or ("timeout" if st["error"] is None else "error"),
            "time_to_grasp_s": None if st["time_to_grasp"] is None else round(st["time_to_grasp"], 6),
            "sim_time_s": sim_time,
            "wall_time_s": round(wall, 4),
            # the loop's own speed; set-up (loading a bundle, building the twin) is `setup_s`
            "realtime_factor": (round(sim_time / loop_wall, 3) if loop_wall > 0 else None),
            "setup_s": round(setup, 4),
            # CPU seconds of this process in the loop: what one core gives on a shared machine
            "loop_cpu_s": round(time.process_time() - st["cpu0"], 4) if "cpu0" in st else None,
            "decisions": st["decisions"],
            "online_accuracy": (round(st["correct"] / st["decisions"], 6) if st["decisions"] else None),
            # per intent: how often the decoder said what the user imagined, and how often
            "online_accuracy_by_intent": {k: {"accuracy": round(h / n, 6), "decisions": n}
                                          for k, (h, n) in sorted(st["by_intent"].items())},
            **hitl_accuracy(getattr(getattr(self, "controller", None), "outcomes", []),
                            st["intents"], sc.control.ka, sc.control.kh),
            **closed_loop_metrics(self.events.events, getattr(self, "controller", None),
                                  getattr(self, "decoder", None)),
            "latency_ms": percentiles_ms(st["latencies"]),
            "backend": self.backend_kind,
            "seed": self.seed,
            "decoder": decoder_name(self.decoder, self.sc) if hasattr(self, "decoder") else sc.decoder.kind,
            "voice": getattr(getattr(self, "voice", None), "name", sc.voice.kind),
            "user": USER_NAME,
            "eeg_source": sc.eeg.source,
            "ka": sc.control.ka,
            "kh": sc.control.kh,
            "voice_commands": st["commands"],
            **nudge_summary(getattr(getattr(self, "controller", None), "nudge_log", []),
                            sc.control.kh, sc.control.nudge_halving),
            "mode_switches": self.events.count("mode"),
            "rejections": sum(1 for c in corrections if not c.accepted),
            "confirmations": sum(1 for c in corrections if c.accepted),
            "stops": self.events.count("stop"),
            "eeg_faults": dict(st["eeg_faults"]),
            "fault_decisions": st["fault_decisions"],
            "adaptations": st["adaptations"],
            "shadow_twin": self.backend_kind != "sim" and getattr(self.backend, "shadow", None) is not None,
            "lifted_height": _num(status.get("lifted_height")),
            "held_s": _num(status.get("held_s")),
            "user_phase": self.user.phase if hasattr(self, "user") else None,
            "error": st["error"],
        }
        stats = getattr(self.backend, "stats", None)
        if callable(stats):
            try:
                summary["arm_link"] = _jsonable(stats())
            except Exception as exc:  # noqa: BLE001 - figures of a broken link are not worth a crash
                summary["arm_link"] = {"error": f"{type(exc).__name__}: {exc}"}
        self.events.log({"event": "end", "t": sim_time, "success": summary["success"],
                         "reason": summary["reason"]})
        if self.out is not None and self.frames is not None and self.frames.frames:
            try:
                summary["video"] = str(self.frames.save(self.out / "episode.mp4"))
            except Exception as exc:  # noqa: BLE001 - the run's figures matter more than its film
                summary["video_error"] = f"{type(exc).__name__}: {exc}"
        self._teardown()
        if self.out is not None:
            write_summary(self.out / "summary.json", summary)
        return summary

    def _teardown(self) -> None:
        for part in ("recorder", "frames"):
            obj = getattr(self, part, None)
            if obj is not None:
                try:
                    obj.close()
                except Exception:  # noqa: BLE001 - closing what we can
                    pass
                setattr(self, part, None)
        for part in reversed(self.parts):
            try:
                part.close()
            except Exception:  # noqa: BLE001
                pass
        self.parts.clear()
        voice = getattr(self, "voice", None)
        if voice is not None and hasattr(voice, "close"):
            voice.close()
        if self.backend is not None:
            try:
                self.backend.close()
            except Exception:  # noqa: BLE001
                pass
            self.backend = None
        self.events.close()


_OPPOSITE = {"left": "right", "right": "left"}


class _EEGHistory:
    """The last few seconds of filtered EEG, and where each decision's window ended in it, so
    a correction heard a second later finds the window of the decision it judges."""

    def __init__(self, n_channels: int, window: int, keep: int):
        self.window = window
        self._data = np.zeros((n_channels, window + keep), np.float32)
        self._n = 0  # samples seen in all
        self._marks: list[tuple[str, int]] = []

    def add(self, data: np.ndarray) -> None:
        n, size = data.shape[1], self._data.shape[1]
        if n >= size:
            self._data[:] = data[:, -size:]
        else:
            self._data = np.roll(self._data, -n, axis=1)
            self._data[:, -n:] = data
        self._n += n

    def mark(self, label: str) -> None:
        self._marks.append((label, self._n))
        if len(self._marks) > 64:
            del self._marks[:32]

    def window_of(self, label: str) -> np.ndarray | None:
        """The window that ended at the latest decision for `label` (None: not held any more)."""
        for decided, end in reversed(self._marks):
            if decided == label:
                back = self._n - end  # samples that came after it
                size = self._data.shape[1]
                if end < self.window or back + self.window > size:
                    return None
                stop = size - back
                return self._data[:, stop - self.window:stop].astype(float)
        return None


class _Mute:
    """Voice channel for `voice.kind = "none"`: words go nowhere."""

    def say(self, word: str, t: float) -> float:
        return t


def nudge_summary(nudge_log: list, kh: float, halving: bool) -> dict:
    """The voice steps used (what step halving changed): count, median and smallest step."""
    if not halving:
        return {}
    steps = [row[3] for row in nudge_log]
    return {"nudge_halving": True, "nudges": len(steps),
            "nudges_halved": sum(1 for s in steps if s < kh - 1e-12),
            "nudge_step_median": round(float(np.median(steps)), 6) if steps else None,
            "nudge_step_min": round(float(min(steps)), 6) if steps else None}


def hitl_accuracy(outcomes: list, intents: list, ka: float, kh: float) -> dict:
    """Accuracy of what the arm finally did, HITL corrections counted (docs/study.md).

    Per decision the user wanted the nudge direction when a nudge was applied, else its intent;
    what was executed is sign(K_a*a + K_h*H) with cancelled (rejected or vetoed) steps at a = 0.
    `accuracy_with_hitl`: executed == wanted over every decision; `executed_accuracy`: the
    decoded label == the intent over the decisions that were not cancelled. With K_a = 0 no
    decoded action is executed, so there is nothing a correction could change: None."""
    n = min(len(outcomes), len(intents))
    if n == 0 or ka == 0:
        return {"accuracy_with_hitl": None, "executed_accuracy": None, "cancelled_decisions": 0}
    with_hitl = kept = kept_right = cancelled = 0
    for (t, label, action, h, was_cancelled), intent in zip(outcomes[:n], intents[:n]):
        wanted = int(np.sign(h)) if h else ACTION_OF_CLASS.get(intent, 0)
        executed = int(np.sign(round(ka * action + kh * h, 12)))
        with_hitl += int(executed == wanted)
        cancelled += int(was_cancelled)
        if not was_cancelled:
            kept += 1
            kept_right += int(label == intent)
    return {"accuracy_with_hitl": round(with_hitl / n, 6),
            "executed_accuracy": round(kept_right / kept, 6) if kept else None,
            "cancelled_decisions": cancelled}


def _num(value):
    return None if value is None else round(float(value), 6)


def _jsonable(status: dict) -> dict:
    return {str(k): (v.item() if isinstance(v, np.generic) else v) for k, v in (status or {}).items()}
