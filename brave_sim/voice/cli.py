"""`brave voice-eval` (measure a back-end on labelled clips) and `brave listen` (live or scripted)."""
from __future__ import annotations

import argparse
from pathlib import Path

from brave_sim.errors import BraveError
from brave_sim.progress import Progress, add_quiet_flag

VOICE_EVAL_EXAMPLE = """\
example (the default back-end on the development clips, at most 50 per word folder):
  brave voice-eval ../shared/data/speech --limit 50 --out runs/voice"""


def register(subparsers) -> None:
    from brave_sim.voice.recognizers import DEFAULT_BACKEND, names

    p = subparsers.add_parser("voice-eval", help="measure a voice back-end on a folder of word folders",
                              description="Per-word accuracy, confusion matrix, false accepts and latency "
                                          "on a Speech Commands style folder.",
                              epilog=VOICE_EVAL_EXAMPLE, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dir", type=Path, help="folder with one sub-folder per word, _unknown_ and _silence_")
    p.add_argument("--out", type=Path, default=None, help="write voice_eval.json and confusion.png here")
    p.add_argument("--backend", default=DEFAULT_BACKEND, choices=names())   # the shipped ones, plus any registered
    p.add_argument("--model-dir", type=Path, default=None,
                   help="the back-end's model folder (whisper: a local faster-whisper model)")
    p.add_argument("--limit", type=int, default=None, help="at most N clips per folder")
    p.add_argument("--profile", type=Path, default=None, help="a voice profile (brave voice-enroll) to load")
    p.add_argument("--all-noise", action="store_true",
                   help="count every _silence_ file, not only the test noise files of a "
                        "back-end with a split")
    add_quiet_flag(p)
    p.set_defaults(func=voice_eval)

    q = subparsers.add_parser("listen", help="recognise voice commands from a microphone, WAV files or a script",
                              description="Print each recognised command with its latency from end of speech.")
    src = q.add_mutually_exclusive_group(required=True)
    src.add_argument("--wav", type=Path, nargs="+", help="WAV files (each cut into utterances by the VAD)")
    src.add_argument("--mic", action="store_true", help="a live input device through PortAudio (--device)")
    src.add_argument("--script", help='timed utterances, e.g. "0.5:elbow,2:up,3.5:stop" (headless)')
    src.add_argument("--list-devices", action="store_true", help="list the input devices --device can name")
    q.add_argument("--device", default=None,
                   help="--mic: input device index or name (a part of it will do); default: the system's")
    q.add_argument("--clip-source", default="speech-commands", choices=("speech-commands", "espeak"))
    q.add_argument("--seconds", type=float, default=10.0, help="how long --mic listens")
    q.add_argument("--seed", type=int, default=0)
    q.add_argument("--backend", default=DEFAULT_BACKEND, choices=names())
    q.add_argument("--model-dir", type=Path, default=None)
    q.add_argument("--profile", type=Path, default=None, help="a voice profile (brave voice-enroll) to load")
    q.add_argument("--early-fire-frames", type=int, default=None,
                   help="--mic/--wav: recognise after this many 32 ms frames of silence, before the "
                        "endpoint (0: at the endpoint only; default: the endpointer's)")
    q.set_defaults(func=listen)


def voice_eval(args) -> int:
    from brave_sim.voice.evaluate import evaluate, format_report, write_report
    from brave_sim.voice.recognizer import CommandRecognizer

    if not args.dir.is_dir():
        raise BraveError(f"{args.dir} is not a folder.")
    if args.limit is not None and args.limit < 1:
        raise BraveError("--limit must be at least 1.")
    recognizer = CommandRecognizer(args.backend, model_dir=args.model_dir, profile=args.profile)
    with Progress("brave voice-eval", quiet=args.quiet) as progress:
        result = evaluate(args.dir, recognizer, args.limit, all_noise=args.all_noise, progress=progress)
    print(format_report(result))
    if args.out:
        for path in write_report(result, args.out):
            print(f"wrote {path}")
    return 0


def parse_script(text: str) -> list[tuple[float, str]]:
    """ "0.5:elbow,2:up" -> [(0.5, "elbow"), (2.0, "up")], sorted by time."""
    items = []
    for part in filter(None, (p.strip() for p in text.split(","))):
        t, sep, word = part.partition(":")
        try:
            items.append((float(t), word.strip().lower()))
        except ValueError:
            raise BraveError(f"script item {part!r} is not TIME:WORD.") from None
        if not sep or not word.strip():
            raise BraveError(f"script item {part!r} is not TIME:WORD.")
    return sorted(items)


def _print(command) -> None:
    print(f"t={command.t:7.3f} s  {command.word:8s} -> {command.kind}"
          f"{'' if command.value is None else ' ' + str(command.value)}"
          f"  confidence {command.confidence:.2f}  latency {command.latency_s * 1000:.0f} ms", flush=True)


def listen(args) -> int:
    from brave_sim.voice.recognizer import CommandRecognizer

    if args.device is not None and not args.mic:
        raise BraveError("--device goes with --mic.")
    if args.list_devices:
        return _list_devices()
    if args.mic and not args.seconds > 0:
        raise BraveError("--seconds must be more than 0.")
    if args.early_fire_frames is not None and args.early_fire_frames < 0:
        raise BraveError("--early-fire-frames must be 0 or more.")
    recognizer = CommandRecognizer(args.backend, model_dir=args.model_dir, profile=args.profile)
    if args.script:
        return _listen_script(recognizer, parse_script(args.script), args)
    if args.wav:
        return _listen_wavs(recognizer, args.wav, args.early_fire_frames)
    return _listen_mic(recognizer, args.seconds, args.device, args.early_fire_frames)


def _listen_script(recognizer, script, args) -> int:
    from brave_sim.clock import SimClock
    from brave_sim.voice.channel import SpeechVoiceChannel

    clock = SimClock()
    channel = SpeechVoiceChannel(recognizer, clock, seed=args.seed, clip_source=args.clip_source)
    for t, word in script:
        channel.say(word, t)
    end = script[-1][0] + 3.0 if script else 0.0
    while clock.now() < end:
        clock.advance(1 / 15)
        for command in channel.poll(clock.now()):
            _print(command)
    for entry in channel.log:
        print(f"said {entry['word']!r} at {entry['t_said']:.2f} s ({entry['source']}) -> "
              f"{entry.get('recognised') or 'rejected'}")
    return 0


def _listen_wavs(recognizer, paths, early_fire_frames=None) -> int:
    from dataclasses import replace

    from brave_sim.clock import SimClock
    from brave_sim.voice._audio import SAMPLE_RATE, read_wav
    from brave_sim.voice.listener import Endpointer, VoiceListener

    for path in paths:
        audio = read_wav(path)
        print(f"{path}: {len(audio) / SAMPLE_RATE:.2f} s")
        endpointer = Endpointer(recognizer.vad, early_fire_frames=early_fire_frames)
        listener = VoiceListener(recognizer, SimClock())  # decided here, in this thread (hear)
        block = SAMPLE_RATE // 10
        utterances = []
        for i in range(0, len(audio), block):
            chunk = audio[i:i + block]
            utterances += endpointer.feed(chunk, (i + len(chunk)) / SAMPLE_RATE)
        utterances += endpointer.flush(len(audio) / SAMPLE_RATE)
        if not utterances and len(audio):  # a short clip: the whole file is one utterance
            from brave_sim.voice.listener import Utterance
            utterances = [Utterance(audio, len(audio) / SAMPLE_RATE)]
        for utt in utterances:
            told = len(listener.log)
            command = listener.hear(utt)
            if command is not None:
                _print(replace(command, t=utt.t_end))   # stamped at the cut it was heard in
            elif len(listener.log) > told:
                print(f"  t={utt.t_end:7.3f} s  (rejected)")
    return 0


def _list_devices() -> int:
    from brave_sim.voice.microphone import require_input_devices

    for d in require_input_devices():
        print(f"{'*' if d['default'] else ' '} {d['index']:3d}  {d['name']}  ({d['hostapi']}, "
              f"{d['channels']} in, {d['rate']:.0f} Hz)")
    print("(* the default input; --device takes the index or the name)")
    return 0


def _listen_mic(recognizer, seconds: float, device, early_fire_frames=None) -> int:
    """Listen to a live device: commands as they come, its level on a meter, faults told."""
    import sys

    from brave_sim.clock import WallClock
    from brave_sim.voice.listener import Endpointer, VoiceListener
    from brave_sim.voice.live import LiveInput
    from brave_sim.voice.microphone import level_bar

    clock = WallClock()
    listener = VoiceListener(recognizer, clock).start()
    try:
        live = LiveInput(listener.submit, clock, device,
                         Endpointer(recognizer.vad, early_fire_frames=early_fire_frames)).start()
    except BaseException:
        listener.stop()
        raise
    tty = sys.stdout.isatty()
    print(f"listening for {seconds:g} s on input device {live.device_name!r} ...", flush=True)

    def meter(text: str) -> None:
        if tty:
            print(f"\r\x1b[K{text}", end="", flush=True)

    levels = told = 0
    try:
        while clock.now() < seconds:
            time_left = seconds - clock.now()
            clock.sleep_until(clock.now() + min(0.1, max(0.0, time_left)))
            for event in live.events():
                if event["event"] == "voice_level":
                    levels += 1
                    if not tty and levels % 5 == 1:  # piped: a line every 5 s instead of a meter
                        print(f"t={event['t']:7.3f} s  level {event['db_max']:.0f} dBFS", flush=True)
                else:
                    meter("")
                    print(f"t={event['t']:7.3f} s  {_fault_text(event)}", flush=True)
            for command in listener.poll():
                meter("")
                _print(command)
            heard = listener.log[told:]
            told += len(heard)
            for _, word, t_end, _ in heard:
                if word is None:
                    meter("")
                    print(f"t={t_end:7.3f} s  (speech, rejected)", flush=True)
            if live.level is not None and not live.down:
                meter(f"level {live.level:6.1f} dBFS |{level_bar(live.level)}|")
    finally:
        live.stop()
        listener.stop()
        meter("")
    for command in listener.poll():
        _print(command)
    if live.faults:
        print(f"{live.faults} input device fault(s) while listening", flush=True)
    return 0


def _fault_text(event: dict) -> str:
    if event["event"] == "voice_fault":
        return f"input device lost: {event['message']}; retrying"
    return "input device back, listening again"
