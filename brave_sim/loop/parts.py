"""The parts a scenario names, built by small factories: arm, EEG source and filter, decoder, voice.

Parts built by others are imported lazily, and a missing one is a BraveError naming it, so a
build without (say) MuJoCo still runs the scenarios that do not need it. brave_sim.loop.episode
wires what these return into one tick.
"""
from __future__ import annotations

import copy
import functools
import importlib
from pathlib import Path

import numpy as np

from brave_sim.clock import Clock
from brave_sim.control import JointLimits
from brave_sim.errors import BraveError
from brave_sim.interfaces import CandidateVision
from brave_sim.scenario import Scenario
from brave_sim.sim.decoder_model import SimulatedDecoder, default_confusion
from brave_sim.sim.voice_model import MeasuredVoiceChannel, SimulatedVoiceChannel, load_voice_rates


def _need(module: str, what: str):
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name and module.startswith(exc.name):
            raise BraveError(f"{what} is not available in this build ({module} is missing).") from None
        raise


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
                                 time_limit=scenario.task.timeout_s + 1.0,
                                 candidates=scenario.task.candidates)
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
    spec = scenario.eeg.spec
    if spec.kind == "none":
        return None
    spec = spec.with_files(scenario.resolve)
    mod = _need("brave_sim.eeg.sources", "the EEG sources")
    options = {}
    if spec.kind == "intent-replay" and scenario.eeg.replay_movement_from_s > 0:
        options["movement_from_s"] = scenario.eeg.replay_movement_from_s
    if spec.kind == "synthetic" and scenario.eeg.cohort_seed is not None:
        synthetic = _need("brave_sim.eeg.synthetic", "the synthetic EEG cohort")
        options["params"] = synthetic.cohort_member(scenario.eeg.subject, scenario.eeg.cohort_seed)
    return mod.make_source(spec, clock=clock, seed=seed, subject=scenario.eeg.subject, **options)


def filter_settings(scenario: Scenario, decoder=None) -> dict:
    """Band, notch and order of the streaming filter: a bundle's own (what it was trained on,
    from its manifest) unless `decoder.bundle_filters = false`, else the scenario's eeg keys."""
    manifest = getattr(decoder, "manifest", None) or {}
    own = scenario.decoder.kind == "bundle" and scenario.decoder.bundle_filters
    filters = manifest.get("filters") if own else None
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
    if cfg.kind == "simulated" and cfg.model == "temporal":
        return _temporal_decoder(scenario, rng)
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


def _temporal_decoder(scenario: Scenario, rng: np.random.Generator):
    """The temporal decoder model (fitted on a real decoder), at its fitted or a set accuracy."""
    from brave_sim.sim.temporal_decoder import TemporalDecoderModel

    cfg = scenario.decoder
    path = scenario.resolve(cfg.fit_file) if cfg.fit_file else None
    try:
        return TemporalDecoderModel.from_fit(path, cfg.fit_subject, cfg.temporal_accuracy, rng)
    except (OSError, KeyError, ValueError) as exc:
        raise BraveError(f"decoder model 'temporal': {exc}.") from None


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
    if cfg.input == "mic":
        live = _need("brave_sim.voice.live", "the live microphone channel")
        return live.LiveVoiceChannel(clock, cfg.device, backend=cfg.options.backend,
                                     profile=str(scenario.resolve(cfg.profile)) if cfg.profile else None)
    mod = _need("brave_sim.voice.channel", "the speech voice channel")
    options = cfg.options.given()
    options.setdefault("seed", seed)
    if cfg.profile:
        options.setdefault("profile", str(scenario.resolve(cfg.profile)))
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
    physics = getattr(backend, "physics", None)  # an ArmPhysics (the twin's, a shadow's) or None
    if physics is not None:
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


class GoalScene:
    """What the goal-selection design knows of the twin's scene: a grasp plan per candidate (in
    yaw order, built on the bearing the autonomy perceives), the stage targets of a plan, the
    arm's start pose and joint limits; and, for the user model and the summary only, which
    candidate is the goal, each one's true bearing and the vision error (perceived - true)."""

    def __init__(self, plans: list[dict], plan_targets, start: np.ndarray, target: int,
                 bearings=None, vision_errors=None, limits: JointLimits | None = None):
        self.plans, self.plan_targets, self.start, self.target = plans, plan_targets, start, int(target)
        self.bearings = [float(p["base"]) for p in plans] if bearings is None else [float(b) for b in bearings]
        self.vision_errors = [0.0] * len(plans) if vision_errors is None else [float(e) for e in vision_errors]
        self.limits = limits if limits is not None else JointLimits.default()


def vision_rng(seed: int) -> np.random.Generator:
    """The vision error's own stream: the fifth child of the episode's seed sequence (the
    episode draws the first four, brave_sim.loop.episode), so no other draw changes."""
    return np.random.default_rng(np.random.SeedSequence(seed).spawn(5)[4])


def _perceived(position, error: float) -> np.ndarray:
    """`position` turned by `error` (rad) about the arm's base axis: where the autonomy sees it."""
    x, y, z = (float(v) for v in position)
    radius, yaw = float(np.hypot(x, y)), float(np.arctan2(y, x)) + error
    return np.array([radius * np.cos(yaw), radius * np.sin(yaw), z])


def goal_scene_for(backend, scenario: Scenario, seed: int = 0) -> GoalScene | None:
    """The candidates of a goal-selection task as the twin sees them (the simulated arm's own
    physics or a real arm's shadow twin); None for a one-object task. With
    `control.vision_error_rad` > 0 each candidate's bearing as the autonomy perceives it is off
    by a draw from N(0, vision_error_rad) (vision_rng(seed)), and its plan is built there."""
    if scenario.task.candidates < 2:
        return None
    twin = backend if isinstance(backend, CandidateVision) else getattr(backend, "shadow", None)
    if not isinstance(twin, CandidateVision):
        raise BraveError("task.candidates > 1 needs a twin that sees the candidates (the simulated "
                         "back-end, or the serial one with its shadow twin).")
    kin = _need("brave_sim.sim.kinematics", "the twin's grasp planner")
    positions = twin.candidate_positions()
    bearings = [float(np.arctan2(p[1], p[0])) for p in positions]
    sigma = float(getattr(scenario.control, "vision_error_rad", 0.0))
    errors = vision_rng(seed).normal(0.0, sigma, len(positions)) if sigma > 0 else np.zeros(len(positions))
    plans = [kin.grasp_plan(twin.physics, position if e == 0 else _perceived(position, e))
             for position, e in zip(positions, errors)]
    return GoalScene(plans, kin.plan_targets, np.asarray(backend.read().positions, float).copy(),
                     twin.task.target_index, bearings, errors, joint_limits_for(backend))


def make_user(scenario: Scenario, plan: dict, voice, rng: np.random.Generator, design=None,
              scene: GoalScene | None = None):
    """The simulated user (a model) aiming for `plan`, speaking into `voice` (None: nowhere);
    under goal selection the choosing user (a model) who wants `scene.target`."""
    from brave_sim.sim.user import SimulatedUser, UserSettings
    from brave_sim.loop.voice_stage import Mute

    sc = scenario
    if sc.control.design == "goal_select":
        from brave_sim.sim.choosing_user import ChoosingUser

        settings = UserSettings(**sc.user.model_dump(), word_s=sc.voice.word_s,
                                # fine adjustment: what a user learns in calibration
                                drive_speed_rad_s=sc.control.ka * sc.control.decision_rate_hz)
        adjusts = sc.control.fine_adjust and sc.control.ka > 0
        return ChoosingUser(scene.target, design, voice if voice is not None else Mute(), settings,
                            imagines=sc.control.ka > 0,
                            bearing=scene.bearings[scene.target] if adjusts else None)
    return SimulatedUser(plan, voice if voice is not None else Mute(),
                         UserSettings(**sc.user.model_dump(),
                                      drive_speed_rad_s=sc.control.ka * sc.control.decision_rate_hz,
                                      nudge_step_rad=sc.control.kh,
                                      # a changing step: judged from what the arm shows
                                      step_from_arm=sc.control.nudge_halving,
                                      word_s=sc.voice.word_s, directions=sc.voice.directions),
                         rng)


def make_controller(scenario: Scenario, limits: JointLimits, start: np.ndarray):
    """The HITL controller and ruckig smoother, both starting at the arm's pose `start`."""
    from brave_sim.control import HITLController, TrajectorySmoother

    sc = scenario
    controller = HITLController(sc.control.ka, sc.control.kh, limits, start,
                                mode=sc.control.initial_mode, word_s=sc.voice.word_s,
                                # what a calibration would measure of the user
                                reaction_s=sc.user.reaction_delay_s,
                                nudge_halving=sc.control.nudge_halving,
                                nudge_min=sc.control.nudge_min,
                                nudge_reset_s=sc.control.nudge_reset_s,
                                nudge_reset_on_mode=sc.control.nudge_reset_on_mode,
                                nudge_growth=sc.control.nudge_growth,
                                nudge_reset_on_pose=sc.control.nudge_reset_on_pose)
    return controller, TrajectorySmoother(limits, sc.control.control_period_s, start)


def make_recorder(scenario: Scenario, out: Path | None, source, seed: int):
    """The rerun recording (DIR/recording.rrd) when the scenario asks for one, else None."""
    if out is None or not scenario.record.rerun:
        return None
    from brave_sim.record import RerunRecorder

    names = source.info.ch_names if source is not None else ()
    return RerunRecorder(out / "recording.rrd", names, recording_id=f"{scenario.name}-seed{seed}")


def make_frames(scenario: Scenario, out: Path | None, backend, video: bool):
    """The twin's film (saved as DIR/episode.mp4) when asked for, else None."""
    if out is None or not video:
        return None
    physics = getattr(backend, "physics", None)
    if physics is None:
        raise BraveError("--video needs the simulated back-end (there is no twin to film).")
    render = _need("brave_sim.sim.render", "the twin renderer")
    rec = scenario.record
    return render.FrameRecorder(physics, rec.width, rec.height, int(round(rec.video_fps)))
