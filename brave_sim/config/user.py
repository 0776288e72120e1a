"""`[user]`: the simulated user's settings, one definition for the scenario and the model.

`UserConfig` is the scenario's `[user]` section; `UserSettings` (brave_sim/sim/user.py) adds
what the loop knows of the arm and the voice (the drive speed, the nudge step, ...) to it.
"""
from __future__ import annotations

from typing import Literal

from pydantic import Field, model_validator

from brave_sim.config._kinds import Section


class UserConfig(Section):
    """How the simulated user (a model, brave_sim/sim/user.py) behaves: the `[user]` section."""

    reaction_delay_s: float = Field(0.35, ge=0, le=5)
    perception_noise_rad: float = Field(0.01, ge=0, le=0.5)
    tolerance_rad: float = Field(0.03, gt=0, le=0.5)
    nudge_zone_rad: float = Field(0.12, ge=0, le=1)
    word_gap_s: float = Field(0.3, ge=0, le=5)
    patience_s: float = Field(2.0, gt=0, le=30)
    reject_wrong: bool = True
    use_poses: bool = False
    #: after seeing the object held, keep closing this long (squeeze) before lifting
    squeeze_s: float = Field(0.6, ge=0, le=10)
    #: a phase is done once the joint stays within tolerance this long
    dwell_s: float = Field(0.3, ge=0, le=10)
    #: how long the user expects the decoder to take to follow a change of intent
    decoder_lag_s: float = Field(0.3, ge=0, le=5)
    #: before grasping, go back to a joint that drifted more than this many tolerances
    recheck_factor: float = Field(1.5, ge=1, le=100)
    #: after a word, wait this long past its end for it to take effect (recognition delay)
    expect_latency_s: float = Field(0.4, ge=0, le=10)
    #: shortest burst of imagery the simulated user plans (the real decoder needs ~1-1.5 s)
    min_imagery_s: float = Field(0.0, ge=0, le=10)
    #: "no" after this many wrong decoded movements among the last `reject_memory` perceived
    reject_after: int = Field(3, ge=1, le=100)
    reject_memory: int = Field(4, ge=1, le=100)
    # how a trained user plays the HITL law (docs/study.md, "the trained user"); off by default
    #: coarse travel by voice nudges (K_h), imagery for the fine rest
    coarse_by_voice: bool = False
    #: ... while at least this fraction of a nudge step is left to travel
    coarse_fraction: float = Field(0.75, gt=0, le=5)
    #: say the next nudge before the last is seen landing (same direction, a whole step left)
    pipeline_nudges: bool = False
    #: fine travel by imagery inside the nudge zone too (instead of nudges)
    fine_by_imagery: bool = False
    #: the words for +1 / -1 nudges (up/right = +1, down/left = -1)
    nudge_plus: Literal["up", "right"] = "up"
    nudge_minus: Literal["down", "left"] = "down"
    #: end planned imagery this much early (the decoder's lag as the user learned it)
    anticipate_s: float = Field(0.0, ge=0, le=5)
    #: after a mode switch, fix an earlier joint that drifted before moving on
    recheck_on_switch: bool = False
    #: with use_poses: say "grip" in the active mode, no switch to fingers and back
    pose_without_mode: bool = False
    #: lifting with an empty hand for regrasp_after_s: open it and reach again
    regrasp: bool = False
    regrasp_after_s: float = Field(1.0, ge=0.1, le=10)
    #: judge a joint placed only once the user's own last nudge could be seen landed
    accept_after_landing: bool = False
    #: say the next fine nudge only once the last one could be seen landed (the same time as
    #: accept_after_landing), not as soon as the word could have been heard
    nudge_after_landing: bool = False
    #: with fine_by_imagery: once this many planned bursts' worth of imagery time (summed, cut
    #: short ones too) on one target has not brought the joint a tolerance closer, travel to it
    #: by voice nudges (0: imagery every time)
    imagery_tries: int = Field(0, ge=0, le=100)
    #: goal selection (control.design = "goal_select", brave_sim/sim/choosing_user.py): the word
    #: that confirms a proposed goal ("go" or "yes"; "no" undoes one)
    confirm_word: Literal["go", "yes"] = "go"

    @model_validator(mode="after")
    def _check_reject(self):
        if self.reject_after > self.reject_memory:
            raise ValueError("reject_after must not exceed reject_memory")
        return self
