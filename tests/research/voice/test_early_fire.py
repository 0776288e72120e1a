"""research.voice.early_fire: the per-setting counts the rule reads, on made-up rows."""
from research.voice.early_fire import format_summary, summarise


def _row(kind, word, right=False, extra=0, cut=None):
    return {"folder": "x", "kind": kind, "word": word, "right": right, "extra": extra, "cut_frames": cut}


def test_summary_counts_right_wrong_rejected_and_false_accepts():
    rows = [_row("command", "yes", True, cut=1.4), _row("command", "no", cut=2.4), _row("command", None),
            _row("other", "up", extra=1, cut=0.4), _row("other", None), _row("noise", None)]
    s = summarise(rows)
    assert (s["command"], s["right"], s["wrong"], s["rejected"]) == (3, 1, 1, 1)
    assert (s["other"], s["other_fa"], s["noise"], s["noise_fa"], s["pieces_with_extra"]) == (2, 1, 1, 0, 1)
    assert s["cut_frames_p50"] == 1.4
    assert "1/3" in format_summary({"summary": {"1": s}})
