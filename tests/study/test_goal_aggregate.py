"""A goal-selection sweep's summary: the loop's bits over the brain's proposals per subject,
who chose the grasps, and voice alone on the same seeds beside the decoder's cell."""
import json
import math

import pytest

from brave_sim.study.aggregate import summarize
from brave_sim.study.sweep import read_csv, write_outputs


def rows():
    """Two subjects x 4 seeds, K_a = 0 (voice alone) and 0.01. Subject 0's brain picks the goal
    every time in 0.25 min; subject 1's never decides in its 1 min of selecting."""
    out, i = [], 0
    for ka in (0.0, 0.01):
        for seed in range(4):
            for subject in (0, 1):
                goal = seed % 2
                row = {"index": i, "ka": ka, "kh": 0.12, "seed": seed, "subject": subject,
                       "time_to_grasp_s": 8.0, "online_accuracy": 0.5, "itr_bits_per_min": 0.0, "error": "",
                       "sim_time_s": 60.0}
                if ka == 0:
                    row.update(success=int(goal == 0), goal_confusion=[[0, 0], [0, 0]], goal_selecting_min=0.0,
                               goal_brain_proposals=0, goal_brain_right=0, goal_first_right=goal == 0,
                               goal_undone=0, goal_chosen_by="default" if goal == 0 else "")
                elif subject == 0:
                    confusion = [[1, 0], [0, 0]] if goal == 0 else [[0, 0], [0, 1]]
                    row.update(success=1, goal_confusion=confusion, goal_selecting_min=0.25,
                               goal_brain_proposals=1, goal_brain_right=1, goal_first_right=True,
                               goal_undone=0, goal_chosen_by="brain")
                else:
                    row.update(success=0, time_to_grasp_s=math.nan, goal_confusion=[[0, 0], [0, 0]],
                               goal_selecting_min=1.0, goal_brain_proposals=0, goal_brain_right=0,
                               goal_first_right=None, goal_undone=0, goal_chosen_by="")
                out.append(row)
                i += 1
    return out


def test_the_decoders_cell_carries_the_loops_bits_and_voice_alone_stands_beside_it(tmp_path):
    summary = summarize(rows(), limit_s=60.0)
    top = summary["best_with_decoder"]
    goal = top["goal_selection"]
    # subject 0: 4 perfect binary choices (1 bit each) in 1 min; subject 1: none in 4 min
    assert goal["per_subject"]["0"]["bits_per_min"] == pytest.approx(4.0)
    assert goal["per_subject"]["1"]["bits_per_min"] == 0.0
    assert top["bits_per_min"] == pytest.approx(2.0)  # the median over the two subjects
    assert goal["bits_per_min_pooled"] == pytest.approx(4.0 / 5.0)
    assert goal["grasps_chosen_by_brain"] == 4 and goal["accuracy"] == 1.0
    assert summary["voice_alone"]["success_rate"] == pytest.approx(0.5)
    assert top["success_rate"] == pytest.approx(0.5)
    # what summary.json and sweep.csv keep of it (the bit budget reads the rows back)
    write_outputs(rows(), tmp_path, limit_s=60.0)
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["voice_alone"]["episodes"] == 8 and on_disk["best_with_decoder"]["bits_per_min"] == 2.0
    back = read_csv(tmp_path / "sweep.csv")
    assert json.loads(back[-1]["goal_confusion"]) == [[0, 0], [0, 0]] and back[-1]["goal_chosen_by"] == ""


def test_voice_alone_goal_selection_prints_no_decoder_figures():
    """At K_a = 0 the choosing user imagines nothing: the decoder's idle is always "right", so
    its accuracy and Wolpaw rate must not be printed as figures of the cell."""
    from brave_sim.study.aggregate import summarize
    from brave_sim.study.cli import honest_line

    rows = [{"ka": 0.0, "kh": 0.12, "seed": s, "subject": 0, "success": s % 2 == 0, "time_to_grasp_s": 6.0,
             "goal_confusion": [[0, 0], [0, 0]], "goal_selecting_min": 0.0, "goal_brain_proposals": 0,
             "goal_brain_right": 0, "goal_first_right": True, "goal_undone": 0, "goal_chosen_by": "default",
             "balanced_online_accuracy": 1.0, "itr_wolpaw_bits_per_min": 79.2}
            for s in range(4)]
    line = honest_line(summarize(rows, 60.0)["best"])
    assert "voice alone" in line and "Wolpaw" not in line and "balanced" not in line


def test_the_best_goal_selection_cell_prints_its_goal_figures_not_decision_accuracy():
    from brave_sim.study.aggregate import summarize
    from brave_sim.study.cli import honest_line

    rows = [{"ka": 0.01, "kh": 0.12, "seed": s, "subject": 0, "success": True, "time_to_grasp_s": 9.0,
             "goal_confusion": [[1, 0], [0, 0]] if s % 2 else [[0, 0], [0, 1]], "goal_selecting_min": 0.1,
             "goal_brain_proposals": 1, "goal_brain_right": 1, "goal_first_right": True, "goal_undone": 0,
             "goal_chosen_by": "brain", "balanced_online_accuracy": 0.3, "itr_wolpaw_bits_per_min": 17.0,
             "decoder_travel_share": 1.0}
            for s in range(4)]
    best = summarize(rows, 60.0)["best"]
    assert "goal_selection" in best
    line = honest_line(best)
    assert "chose the goal" in line and "Wolpaw" not in line and "balanced" not in line
