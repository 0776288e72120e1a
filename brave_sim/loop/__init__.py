"""The closed loop: one tick, its stages in the order they run, each returning what the next takes.

    voice_stage.poll ─Command─▶ control_stage.handle ─Answer | Correction─▶ decision_stage.learn_from
    at the decision rate (15 Hz):
      eeg_stage.read ─EEG (filtered chunk, faults)─┐
      task_stage.user_turn ─intent─▶ eeg_stage.follow_intent, decision_stage.observe_intent
                                   └─▶ decision_stage.decide ─Decision─▶ control_stage.step
    every tick (100 Hz):
      control_stage.command (ruckig) ─▶ arm_stage.command ─▶ clock ─▶ arm_stage.read ─ArmState─┐
      recording.after_move, arm_stage.check, task_stage.over ◀──────────────────────────────────┘

- `episode`: `run_episode` and the tick; `parts`: the factories that build each part the
  scenario names (parts built by others are imported lazily; a missing one is a BraveError).
- `eeg_stage`: source, quality faults, streaming filter. `decision_stage`: the decoder fed and
  asked, idle on bad EEG, taught by corrections (it keeps the adaptation history).
- `voice_stage`, `control_stage` (HITL law + ruckig), `arm_stage` (drop-outs, making safe),
  `task_stage` (the simulated user, the grasp's outcome).

The parts are held to the protocols of brave_sim.interfaces. A brave_sim.clock.Clock drives the
tick: simulated time (as fast as the machine goes, repeatable for a seed) unless a live part
(serial arm, LSL or BrainFlow EEG, a microphone) needs wall time. `run_episode` holds no global
state, so a sweep can call it repeatedly.
"""
from brave_sim.loop.episode import RunFailed, run_episode

__all__ = ["RunFailed", "run_episode"]
