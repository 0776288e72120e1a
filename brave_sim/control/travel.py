"""Who moved the arm: the joint-target travel the decoder, the voice nudges and the pose words caused.

One definition for every figure (`decoder_travel_share` in `brave run`'s and `brave sweep`'s
summaries): over an episode, summed over the joints each command moved (radians, L1 over joints),

    decoder_travel_share = sum |K_a·â| / (sum |K_a·â| + sum |K_h·H| + pose travel)

counted where the controller applies it (HITLController feeds this ledger), so:

* joint limits: each contribution is the target change actually applied after clipping. When
  the decoded step and a nudge land on one step, the decoder's clipped step is counted first
  and the voice gets the rest of that step's clipped change; a step into a limit counts 0.
* cancellations: a decoded step a "no" later undoes counts 0 for the decoder (its travel moves
  to `decoder_cancelled_rad`, kept apart), the undo itself counts for no one; a vetoed or
  stopped step never moves anything. A decoded step and a nudge in opposite directions within
  one step each count in full (who pushed, not the net displacement).
* pose words: the change of the finger targets the pose set (after clipping).
* "stop" (targets frozen where the arm is) and mode switches move no target of their own.
"""
from __future__ import annotations

import math

import numpy as np


class TravelLedger:
    """Running sums of applied target travel per source (rad)."""

    def __init__(self):
        self.decoder_rad = 0.0
        self.voice_rad = 0.0
        self.pose_rad = 0.0
        self.decoder_cancelled_rad = 0.0

    def step(self, before, decoder_only, after) -> None:
        """One application of the law: targets before, with the decoded step only, with both."""
        before, decoder_only, after = (np.asarray(a, float) for a in (before, decoder_only, after))
        self.decoder_rad += float(np.sum(np.abs(decoder_only - before)))
        self.voice_rad += float(np.sum(np.abs(after - decoder_only)))

    def pose(self, before, after) -> None:
        self.pose_rad += float(np.sum(np.abs(np.asarray(after, float) - np.asarray(before, float))))

    def cancel(self, decoder_delta) -> None:
        """A decoded step (its applied change) undone by a rejection."""
        moved = float(np.sum(np.abs(np.asarray(decoder_delta, float))))
        self.decoder_rad -= moved
        self.decoder_cancelled_rad += moved

    @property
    def decoder_share(self) -> float:
        """Decoder travel over all travel; nan when nothing moved."""
        return decoder_share(self.decoder_rad, self.voice_rad, self.pose_rad)

    def as_dict(self) -> dict:
        return {"decoder_rad": round(max(0.0, self.decoder_rad), 6), "voice_rad": round(self.voice_rad, 6),
                "pose_rad": round(self.pose_rad, 6),
                "decoder_cancelled_rad": round(self.decoder_cancelled_rad, 6)}


def decoder_share(decoder_rad: float, voice_rad: float, pose_rad: float) -> float:
    """The decoder's share of the travel (sums of one episode or pooled); nan when nothing moved."""
    parts = [max(0.0, float(x)) for x in (decoder_rad, voice_rad, pose_rad)]
    total = sum(parts)
    return parts[0] / total if total > 1e-12 else math.nan
