"""research/study/round6/gate_margins.py: the per-wearer gate trade-off from a calibration session."""
import numpy as np

from brave_sim.control.designs import gate_margin_of
from brave_sim.decode.operating_point import Streamed
from research.study.round6.gate_margins import LEAKS, margin_tradeoff


def _session():
    # 40 imagery decisions per side (past 1.5 s into the cue) and 40 at rest (past 1 s after one)
    rng = np.random.default_rng(0)
    cue = np.array(["right"] * 40 + ["left"] * 40 + ["idle"] * 40, dtype=object)
    lean = np.where(cue == "right", 0.25, np.where(cue == "left", -0.25, 0.0))
    right = np.clip(0.3 + lean + rng.normal(0, 0.05, cue.size), 0.01, 0.98)
    left = np.clip(0.3 - lean + rng.normal(0, 0.05, cue.size), 0.01, 0.98)
    idle = np.clip(1 - left - right, 0.0, 1.0)
    probs = np.stack([left, right, idle], axis=1)
    onset = np.where(cue == "idle", np.inf, 2.0)
    end = np.where(cue == "idle", 2.0, np.inf)
    return Streamed(probs, ["left", "right", "idle"], cue, onset, end)


def test_the_trade_off_counts_steps_toward_away_and_at_rest():
    rows = margin_tradeoff(_session())
    assert {r["leak"] for r in rows} == set(LEAKS)
    at0 = [r for r in rows if r["leak"] == 0.0]
    assert at0[0]["margin"] == 0.0 and at0[0]["rest_moves"] == 1.0  # margin 0 steps every time
    assert all(r["toward"] > 0.9 and r["away"] == 0.0 for r in at0 if r["margin"] <= 0.3)
    rest = [r["rest_moves"] for r in at0]
    assert rest == sorted(rest, reverse=True) and rest[-1] == 0.0  # a higher margin steps less


def test_the_loop_takes_the_lowest_margin_within_the_rest_budget():
    class Bundle:
        manifest = {"gate": {"tradeoff": margin_tradeoff(_session())}}
    margin = gate_margin_of(Bundle(), 0.0, 0.1)
    rows = {r["margin"]: r for r in Bundle.manifest["gate"]["tradeoff"] if r["leak"] == 0.0}
    assert rows[margin]["rest_moves"] <= 0.1
    below = [m for m in rows if m < margin]
    assert all(rows[m]["rest_moves"] > 0.1 for m in below)
