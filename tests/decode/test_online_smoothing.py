"""OnlineDecoder evidence accumulation (decoder.smoothing_s): off changes nothing, a one-window
spike at rest does not move the arm, sustained imagery still does."""
import numpy as np
import pytest

from brave_sim.control import HITLController, JointLimits
from brave_sim.decode.online import OnlineDecoder
from brave_sim.interfaces import Chunk
from tests.decode.test_online import _feed, _stream

FS = 125.0
REST, LEFT = [0.2, 0.2, 0.6], [0.9, 0.05, 0.05]  # p(left), p(right), p(rest)


class ScriptedModel:
    """A stand-in for a fitted ensemble (test double, not a decoder): it returns the class
    probabilities it is told to, one row per window it is asked about."""

    classes_ = np.array(["left", "right", "rest"])
    n_channels_ = 16

    def __init__(self, rows):
        self.rows = list(rows)
        self.calls = 0

    def member_probabilities(self, X):
        row = self.rows[min(self.calls, len(self.rows) - 1)]
        self.calls += 1
        return np.asarray([row], float)


def _run(rows, **options):
    """Decisions of a decoder fed by the scripted probabilities, and the base joint they drive."""
    decoder = OnlineDecoder(ScriptedModel(rows), threshold=0.5, hysteresis=0.05, **options)
    limits = JointLimits.default()
    controller = HITLController(0.03, 0.08, limits, np.zeros(7))
    data = np.random.default_rng(0).normal(0, 5, (16, 150 + len(rows) * 9 + 9)).astype(np.float32)
    decisions = []
    for i in range(0, data.shape[1], 1):
        decoder.push(Chunk(data[:, i:i + 1], np.array([i / FS]), {}))
        d = decoder.decide(i / FS)
        if d is not None:
            decisions.append(d)
            controller.step(d)
        if len(decisions) == len(rows):
            break
    return decisions, controller.targets[0]


def test_smoothing_off_gives_the_same_decisions_as_before(fitted_tiny):
    data = _stream(4)
    before = _feed(OnlineDecoder(fitted_tiny, threshold=0.5, hysteresis=0.05), data)
    off = _feed(OnlineDecoder(fitted_tiny, threshold=0.5, hysteresis=0.05, smoothing_s=0.0), data)
    assert len(before) == len(off) > 20
    assert [d.label for d in before] == [d.label for d in off]
    assert [d.probabilities for d in before] == [d.probabilities for d in off]


@pytest.mark.parametrize("kind", ["boxcar", "exponential"])
def test_a_one_window_spike_at_rest_moves_the_arm_only_without_smoothing(kind):
    rows = [REST] * 20 + [LEFT] + [REST] * 20
    decisions, base = _run(rows)
    assert [d.label for d in decisions].count("left") == 1 and base < 0
    decisions, base = _run(rows, smoothing_s=1.0, smoothing_kind=kind)
    assert all(d.label == "idle" for d in decisions) and base == 0


@pytest.mark.parametrize("kind", ["boxcar", "exponential"])
def test_sustained_imagery_still_moves_the_arm_a_little_later(kind):
    rows = [REST] * 20 + [LEFT] * 30
    plain, _ = _run(rows)
    smooth, base = _run(rows, smoothing_s=1.0, smoothing_kind=kind)
    first = [d.label for d in plain].index("left")
    first_smooth = [d.label for d in smooth].index("left")
    assert first_smooth > first  # evidence takes time to accumulate
    assert first_smooth - first <= 15  # but not more than the 1 s window (15 decisions)
    assert [d.label for d in smooth[first_smooth:]] == ["left"] * (len(smooth) - first_smooth)
    assert base < -0.2  # many steps of K_a = 0.03 to the left
    # the Decision carries what the trigger saw: the averaged probabilities
    assert smooth[first_smooth].probabilities["left"] < LEFT[0]


def test_a_fault_restarts_the_average():
    decoder = OnlineDecoder(ScriptedModel([LEFT] * 200), threshold=0.5, hysteresis=0.05,
                            smoothing_s=1.0, decision_rate_hz=None)
    data = np.random.default_rng(1).normal(0, 5, (16, 400)).astype(np.float32)
    for i in range(400):
        decoder.push(Chunk(data[:, i:i + 1], np.array([i / FS]), {"nan": 1} if i == 200 else {}))
        decoder.decide(i / FS)
    assert len(decoder._recent) < FS  # only the decisions since the clean window came back


def test_bad_smoothing_options_are_refused():
    with pytest.raises(ValueError, match="smoothing_s"):
        OnlineDecoder(ScriptedModel([REST]), smoothing_s=-1.0)
    with pytest.raises(ValueError, match="smoothing_kind"):
        OnlineDecoder(ScriptedModel([REST]), smoothing_kind="median")


def test_the_scenario_key_reaches_the_decoder(tiny_bundle):
    from brave_sim.loop.parts import make_decoder
    from brave_sim.scenario import Scenario

    base = Scenario.model_validate({"eeg": {"source": "synthetic"},
                                    "decoder": {"kind": "bundle", "bundle": str(tiny_bundle)}})
    assert make_decoder(base, np.random.default_rng(0)).smoothing_s == 0.0
    smooth = base.with_overrides(decoder__smoothing_s=0.8, decoder__smoothing_kind="exponential")
    decoder = make_decoder(smooth, np.random.default_rng(0))
    assert (decoder.smoothing_s, decoder.smoothing_kind) == (0.8, "exponential")
