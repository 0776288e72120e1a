"""One episode: `run_episode` builds the parts a scenario names, runs the tick until the task
ends, and writes the summary. The tick is the diagram of brave_sim.loop, one stage call each.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import numpy as np

from brave_sim.clock import Clock, Every, SimClock, WallClock
from brave_sim.control.designs import make_design
from brave_sim.errors import BraveError
from brave_sim.interfaces import Decision
from brave_sim.loop.arm_stage import ArmStage
from brave_sim.loop.control_stage import ControlStage
from brave_sim.loop.decision_stage import DecisionStage
from brave_sim.loop.eeg_stage import EEGStage
from brave_sim.loop.parts import (decoder_name, goal_scene_for, grasp_plan_for, joint_limits_for, make_backend,
                                  make_controller, make_decoder, make_eeg_source, make_filter, make_frames,
                                  make_recorder, make_user, make_voice)
from brave_sim.loop.task_stage import TaskStage
from brave_sim.loop.voice_stage import VoiceStage
from brave_sim.record import EpisodeRecording, EventLog
from brave_sim.report import episode_summary, write_summary
from brave_sim.scenario import Scenario, check_files
from brave_sim.sim.user import NAME as USER_NAME


class RunFailed(BraveError):
    """A run that started and then failed: logged, arm made safe, exit code 1."""

    exit_code = 1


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
        self.t = 0.0  # the time of the tick running (where a failure happened)
        self.error: str | None = None

    # ------------------------------------------------------------ set-up
    def _setup(self) -> None:
        """Build every part the scenario names, then the stages of the tick around them."""
        sc = self.sc
        live_eeg = sc.eeg.spec.live
        live_voice = sc.voice.kind == "speech" and sc.voice.input == "mic"
        live = self.backend_kind == "serial" or live_eeg or live_voice
        self.clock: Clock = WallClock() if live else SimClock()
        self.backend = make_backend(self.backend_kind, sc, self.seed, self.port, self.clock)
        limits = joint_limits_for(self.backend)
        plan, twin = grasp_plan_for(self.backend, sc, self.seed)
        if twin is not None:
            twin.close()
        self.source = make_eeg_source(sc, self.clock, self.seed)
        if self.source is not None:
            self.parts.append(self.source)
        self.decoder = make_decoder(sc, self.rng_decoder)
        filt = make_filter(sc, self.source, self.decoder)
        self.voice = make_voice(sc, self.rng_voice, self.clock, self.seed)
        scene = goal_scene_for(self.backend, sc, self.seed)
        self.design = make_design(sc.control, self.decoder, self.events, f"scenario {sc.name!r}", scene=scene)
        user = make_user(sc, plan, self.voice, self.rng_user, self.design, scene)
        controller, smoother = make_controller(sc, limits, self.backend.read().positions)
        self.recorder = make_recorder(sc, self.out, self.source, self.seed)
        self.frames = make_frames(sc, self.out, self.backend, self.video)

        ev, rec = self.events, self.recorder
        self.eeg_in = EEGStage(self.source, filt, ev, rec, sc.record.eeg)
        info = self.source.info if self.source is not None else None
        self.decisions = DecisionStage(self.decoder, ev, rec, adapting=sc.decoder.adapt and info is not None,
                                       simulated=sc.decoder.kind == "simulated", threshold=sc.decoder.threshold,
                                       design=self.design, n_channels=len(info.ch_names) if info else 0,
                                       sfreq=info.sfreq if info else 0.0)
        self.voice_in = VoiceStage(self.voice, ev, rec, outside=() if sc.voice.directions else ("nudge",))
        self.control = ControlStage(controller, smoother, ev, rec, self.design)
        self.arm = ArmStage(self.backend, ev)
        self.task = TaskStage(user, self.backend, ev, sc.task.timeout_s, sc.task.linger_s,
                              goal=None if scene is None else scene.target)
        self.recording = EpisodeRecording(ev, rec, self.frames, arm_rate_hz=sc.record.arm_rate_hz,
                                          arm_events_hz=sc.record.arm_events_hz,
                                          video_fps=sc.record.video_fps, shadow=self.backend_kind != "sim")
        self.decisions_due = Every(1.0 / sc.control.decision_rate_hz, skip_missed=True)
        ev.log({"event": "start", "t": 0.0, "scenario": sc.name, "seed": self.seed,
                "backend": self.backend_kind, "decoder": decoder_name(self.decoder, self.sc),
                "user": getattr(user, "name", USER_NAME), "plan": plan,
                **({} if scene is None else {"candidates": len(scene.plans), "goal": scene.target})})

    # ------------------------------------------------------------ the loop
    def run(self) -> dict:
        wall0 = time.perf_counter()
        self.setup_s = self.cpu0 = None
        try:
            self._setup()
        except BaseException:
            self._teardown()
            raise
        self.setup_s = time.perf_counter() - wall0
        self.cpu0 = time.process_time()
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
            raise RunFailed(f"the run failed at t={self.t:.2f} s ({text}){where}.") from exc
        return self._finish(wall0)

    def _fail(self, message) -> None:
        self.error = str(message)
        self.events.log({"event": "error", "t": self.t, "message": str(message)})
        if self.backend is not None:
            self.arm.make_safe(self.t)

    def _loop(self) -> None:
        dt, timeout, clock = self.sc.control.control_period_s, self.sc.task.timeout_s, self.clock
        n_ticks = int(round(timeout / dt))  # timeout_s is a hard limit, lingering included
        if clock.realtime:
            n_ticks = 10 * n_ticks + 1000  # wall time: the clock, not the count, ends the run
        progress_every = max(1, int(round(0.5 / dt)))
        self.decision: Decision | None = None
        self.state = self.arm.backend.read()
        self.recording.follow_mode(0.0, self.control.mode, False, self.control.mode_index)
        for tick in range(n_ticks):
            t = tick * dt if not clock.realtime else clock.now()
            if clock.realtime and t >= timeout:
                break
            self.t = t
            self._tick(t, dt)
            if tick % progress_every == 0 and self.on_progress is not None:
                self.on_progress(t + dt, timeout)
            if self.task.over(t + dt):
                break
        self.t = clock.now() if clock.realtime else (tick + 1) * dt

    def _tick(self, t: float, dt: float) -> None:
        """One control period, in the order of the diagram at the top of this module."""
        for command in self.voice_in.poll(t):  # a word: the HITL law answers it at once
            answer = self.control.handle(command, t)
            self.voice_in.log(command, t)
            self.control.log(answer, command, t)
            self.decisions.learn_from(answer, t)  # a Correction labels the judged decision's window
        if self.decisions_due.due(t):
            eeg = self.eeg_in.read(t)  # every sample since the last decision: filtered, with its faults
            intent = self.task.user_turn(t, self.state, self.decision, self.control.mode, self.control.stopped)
            self.decisions.observe_intent(intent, t)  # the simulated decoder decides from it (a model)
            self.eeg_in.follow_intent(intent)  # a synthetic source imagines it (a model)
            self.decision = self.decisions.decide(t, eeg, intent, self.control.mode)
            if self.decision is not None:
                self.control.step(self.decision, intent)
        if self.recording.recorder is not None:  # the mode on the rerun timeline
            self.recording.follow_mode(t, self.control.mode, self.control.stopped, self.control.mode_index)
        targets, smoothed = self.control.command(t)
        self.arm.command(smoothed, dt)
        if self.clock.realtime:
            self.clock.sleep_until(t + dt)
        else:
            self.clock.advance(dt)
        self.state = self.arm.read()
        self.recording.after_move(t, dt, targets, smoothed, self.state, self.arm.physics)
        self.arm.check(self.state, t)

    # ------------------------------------------------------------ wrap-up
    def _finish(self, wall0: float) -> dict:
        wall = time.perf_counter() - wall0
        summary = episode_summary(
            self.sc, seed=self.seed, backend_kind=self.backend_kind, backend=self.backend,
            decoder_name=decoder_name(self.decoder, self.sc),
            voice_name=getattr(self.voice, "name", self.sc.voice.kind),
            user_name=getattr(getattr(getattr(self, "task", None), "user", None), "name", USER_NAME),
            user_phase=self.task.user.phase, eeg=self.eeg_in, decisions=self.decisions, voice=self.voice_in,
            control=self.control, task=self.task, events=self.events, sim_time=self.t, error=self.error,
            wall_s=wall, setup_s=wall if self.setup_s is None else self.setup_s,
            loop_cpu_s=None if self.cpu0 is None else time.process_time() - self.cpu0)
        self.events.log({"event": "end", "t": summary["sim_time_s"], "success": summary["success"],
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
        if voice is not None:
            voice.close()
        if self.backend is not None:
            try:
                self.backend.close()
            except Exception:  # noqa: BLE001
                pass
            self.backend = None
        self.events.close()
