"""Goal selection's figures (brave_sim/metrics/selection.py)."""
import pytest

from brave_sim.metrics.selection import pooled_selection_bits, selection_summary


def test_an_episode_counts_only_the_brains_proposals_and_who_chose_the_grasp():
    proposals = [[0.0, 3.0, 1, "brain", "undone"], [4.0, 10.0, 0, "brain", "confirmed"],
                 [11.0, 11.0, 0, "default", None]]
    s = selection_summary(goal=0, candidates=2, proposals=proposals, success=True)
    assert s["confusion"] == [[1, 1], [0, 0]] and s["brain_proposals"] == 2 and s["brain_right"] == 1
    assert s["first_proposal_right"] is False and s["undone"] == 1
    assert s["selecting_min"] == pytest.approx(9.0 / 60)
    assert s["grasp_chosen_by"] == "brain"
    assert selection_summary(0, 2, proposals, success=False)["grasp_chosen_by"] is None


def test_perfect_choices_pool_to_one_bit_each_per_minute_of_selecting():
    eps = [selection_summary(g, 2, [[0.0, 6.0, g, "brain", "confirmed"]], True) for g in (0, 1, 0, 1)]
    out = pooled_selection_bits(eps)
    assert out["bits_per_decision"] == pytest.approx(1.0)
    assert out["bits_per_min"] == pytest.approx(10.0)  # 4 bits in 24 s
    assert out["accuracy"] == 1.0 and out["seconds_per_decision"] == pytest.approx(6.0)


def test_choices_that_ignore_the_goal_carry_no_bits():
    eps = [selection_summary(g, 2, [[0.0, 5.0, 0, "brain", None]], False) for g in (0, 1, 0, 1)]
    assert pooled_selection_bits(eps)["bits_per_min"] == pytest.approx(0.0)


def test_a_selection_still_open_at_the_end_counts_its_time_and_deciding_nothing_is_zero_bits():
    s = selection_summary(0, 2, [[0.0, 6.0, 0, "brain", "undone"]], False, open_selection_s=54.0)
    assert s["selecting_min"] == pytest.approx(1.0)
    never = selection_summary(1, 2, [], False, open_selection_s=60.0)
    out = pooled_selection_bits([never, never])
    assert out["bits_per_min"] == 0.0 and out["minutes_selecting"] == pytest.approx(2.0)
