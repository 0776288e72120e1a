"""`brave voice-enroll`: record or gather a wearer's clips of each word and write a voice profile.

--mic writes every recorded clip to PROFILE/clips/<word>/ before anything is computed from it,
so a failed enrolment never loses what the wearer said; --from only reads. The profile is
replaced only when the new one is whole (profile.save_profile), so the old one keeps working.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

from brave_sim.errors import BraveError

EXAMPLE = """\
examples:
  brave voice-enroll --words elbow,fingers,grip --from my_clips --profile sessions/ana/voice_profile
  brave voice-enroll --words elbow,grab=grip --mic --takes 5 --profile sessions/ana/voice_profile
  brave listen --wav said.wav --profile sessions/ana/voice_profile"""


def register(subparsers) -> None:
    from brave_sim.voice.enrol import MIN_CLIPS

    p = subparsers.add_parser("voice-enroll", help="learn a wearer's words (mode and pose words) into a voice profile",
                              description=__doc__.splitlines()[0], epilog=EXAMPLE,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.set_defaults(func=voice_enroll)
    p.add_argument("--words", required=True, help="comma-separated words; NEW=WORD gives a new word WORD's meaning")
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--from", dest="from_dir", type=Path, help="folder of word folders: DIR/<word>/*.wav (16 kHz)")
    src.add_argument("--mic", action="store_true", help="record the clips from the input device")
    p.add_argument("--profile", type=Path, default=Path("voice_profile"), help="profile folder to write")
    mic = {"--takes": (int, 5, f"clips recorded per word (at least {MIN_CLIPS})"),
           "--seconds": (float, 1.5, "length of each recording"),
           "--device": (str, None, "input device (name or index, as sounddevice takes it)")}
    for flag, (kind, default, text) in mic.items():
        p.add_argument(flag, type=kind, default=default, help=f"--mic: {text}")


def record_takes(words, folder: Path, takes: int, seconds: float, recorder, say=print) -> Path:
    """Prompt for and record `takes` clips of each word into folder/<word>/, each written at once."""
    from brave_sim.voice._audio import write_wav

    for word in words:
        (folder / word).mkdir(parents=True, exist_ok=True)
        start = len(list((folder / word).glob("*.wav")))
        for i in range(takes):
            say(f"say {word!r} ({i + 1}/{takes}) now ...")
            audio = recorder(seconds)
            path = folder / word / f"{time.strftime('%Y%m%d-%H%M%S')}-{start + i:03d}.wav"
            write_wav(path, audio)
    return folder


def voice_enroll(args, recorder=None) -> int:
    from brave_sim.voice.enrol import MIN_CLIPS, enrol_folder, parse_words
    from brave_sim.voice.profile import save_profile

    meanings = parse_words(args.words)
    if args.mic:
        from brave_sim.voice.microphone import record  # PortAudio only when the mic is used

        if args.takes < MIN_CLIPS:
            raise BraveError(f"--takes {args.takes} is too few; enrolment needs at least {MIN_CLIPS} clips a word.")
        folder = args.profile / "clips"
        record_takes(meanings, folder, args.takes, args.seconds,
                     recorder or (lambda s: record(s, args.device)))
        print(f"recordings kept in {folder}")
    else:
        folder = args.from_dir
    profile = enrol_folder(folder, meanings)
    path = save_profile(profile, args.profile)
    counts = ", ".join(f"{w} ({profile.clip_words.count(w)})" for w in profile.words)
    print(f"enrolled {counts}; wrote {path}")
    return 0
