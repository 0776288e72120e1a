"""What a calibration session the bundle was not trained on fixes in it, from one stream of it.

The session is streamed through the bundle as the loop does (operating_point.stream_session),
once; the lowest threshold within the rest budget becomes its operating point
(brave_sim.decode.operating_point) and the goal-selection trade-off of the same stream goes
beside it (brave_sim.decode.selection), so a calibrated bundle is ready for either design.
"""
from __future__ import annotations

from brave_sim.decode.operating_point import stream_session, tradeoff, write_operating_point
from brave_sim.decode.selection import write_selection


def choose_operating_point(bundle, session, rest_false: float, log=print, dead_s: float = 0.5,
                           imagery_from_s: float = 0.5, event_map: dict | None = None, **about) -> dict:
    """Stream the recorded `session` (MNE Raw) through `bundle`, write the pick into it
    (`about`: what the manifest says of the session, as `write_operating_point` takes it), and
    the selection trade-off of the same stream (evidence from `dead_s` after each cue; the
    offline bit rates from `imagery_from_s`). Returns the operating point's pick."""
    from brave_sim.decode.online import OnlineDecoder

    decoder = OnlineDecoder.from_bundle(bundle)
    streamed = stream_session(decoder, session, event_map=event_map)
    pick = write_operating_point(bundle, tradeoff(streamed), rest_false, **about)
    block = write_selection(bundle, streamed, decoder.window / float(session.info["sfreq"]), dead_s=dead_s,
                            imagery_from_s=imagery_from_s, **about)
    log(f"operating point: threshold {pick['threshold']} (rest decisions that move "
        f"{pick['rest_false_movement']:.1%}, imagery decisions followed {pick['imagery_recall']:.1%}"
        f"{'' if pick['within_budget'] else '; no threshold was within the budget: the strictest'})")
    best = max(block["tradeoff"], key=lambda r: r["bits_per_min"])
    log(f"goal selection: up to {best['bits_per_min']:.2f} bits/min on this session (threshold "
        f"{best['threshold']:g}, {best['rest_false_per_min']} false selections a minute at rest); "
        f"offline {block['offline']['per_cue']['bits_per_min']:.2f} bits/min per cue")
    return pick
