"""The voice stage of the loop: the channel polled each tick, every word heard logged and counted.

The channel is the speech channel (simulated user's clips or a live input device, a real
recogniser) or a voice model (simulated or measured rates); `voice.kind = "none"` has none and
hears nothing. A live device's level and faults (brave_sim.voice.live) are logged here too: a
fault means no words until the device is back, while the rest of the loop goes on.
"""
from __future__ import annotations

from brave_sim.interfaces import Command, DeviceEvents


class VoiceStage:
    """Polls the voice channel and logs what it heard."""

    def __init__(self, channel, events, recorder=None, outside: tuple[str, ...] = ()):
        self.channel, self.events, self.recorder = channel, events, recorder
        #: command kinds outside the wearer's vocabulary (voice.directions = false: "nudge"):
        #: a word heard as one of them is no command, logged and counted as such
        self.outside = tuple(outside)
        self.outside_heard = 0
        self.commands = 0  # words heard, for the summary
        self.faults = 0  # live input device faults, for the summary
        self._device = channel is not None and isinstance(channel, DeviceEvents)

    def poll(self, t: float) -> list[Command]:
        if self.channel is None:
            return []
        if self._device:
            for event in self.channel.events():
                self._device_event(event)
        heard = self.channel.poll(t)
        if self.outside and heard:
            kept = [c for c in heard if c.kind not in self.outside]
            for c in heard:
                if c.kind in self.outside:
                    self.outside_heard += 1
                    self.events.log({"event": "voice_outside_vocabulary", "t": t, "word": c.word})
            heard = kept
        return heard

    def _device_event(self, event: dict) -> None:
        self.events.log(event)
        if event["event"] == "voice_fault":
            self.faults += 1
        if self.recorder is not None:
            if event["event"] == "voice_level":
                self.recorder.voice_level(event["t"], event["db_max"])
            else:
                self.recorder.text(event["t"], "voice/device", event.get("message", event["event"]))

    def log(self, command: Command, t: float) -> None:
        self.commands += 1
        self.events.log({"event": "voice", "t": t, "kind": command.kind, "value": command.value,
                         "word": command.word, "confidence": round(command.confidence, 3)})


class Mute:
    """What the user speaks into for `voice.kind = "none"`: words go nowhere."""

    def say(self, word: str, t: float) -> float:
        return t

    def poll(self, t: float) -> list[Command]:
        return []

    def close(self) -> None:
        pass
