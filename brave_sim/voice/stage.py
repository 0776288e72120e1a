"""The voice stage of the loop: the channel polled each tick, every word heard logged and counted.

The channel is the speech channel (microphone or WAV, a real recogniser) or a voice model
(simulated or measured rates); `voice.kind = "none"` has none and hears nothing.
"""
from __future__ import annotations


class VoiceStage:
    """Polls the voice channel and logs what it heard."""

    def __init__(self, channel, events):
        self.channel, self.events = channel, events
        self.commands = 0  # words heard, for the summary

    def poll(self, t: float) -> list:
        return [] if self.channel is None else self.channel.poll(t)

    def log(self, command, t: float) -> None:
        self.commands += 1
        self.events.log({"event": "voice", "t": t, "kind": command.kind, "value": command.value,
                         "word": command.word, "confidence": round(command.confidence, 3)})


class Mute:
    """What the user speaks into for `voice.kind = "none"`: words go nowhere."""

    def say(self, word: str, t: float) -> float:
        return t
