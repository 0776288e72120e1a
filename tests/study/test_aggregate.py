import json
import math

import numpy as np
import pytest

from brave_sim.study.aggregate import best_cell, gain_cells, summarize
from brave_sim.study.session import pooled_hitl_gain, session_curves
from brave_sim.study.sweep import read_csv, write_outputs


def fake_rows(rng):
    """Rows shaped like EpisodeJob's, with success depending on the gains (made-up numbers)."""
    rows, index = [], 0
    for ka in (0.02, 0.04):
        for kh in (0.0, 0.05):
            p = 0.3 + 8 * ka + 4 * kh           # the (0.04, 0.05) cell is best
            for seed in range(6):
                ok = rng.random() < p
                n = 300
                cwo = int(0.7 * n)
                cw = cwo + (15 if kh else 0)
                rows.append({"index": index, "ka": ka, "kh": kh, "seed": seed, "subject": 1,
                             "success": int(ok), "time_to_grasp_s": 10 + 20 * rng.random() if ok else math.nan,
                             "online_accuracy": 0.7, "itr_bits_per_min": 5.0, "error": "",
                             "_curves": {"t": [0.0, 10.0, 20.0], "n": [1, 150, n],
                                         "correct_with_hitl": [1, cw // 2, cw],
                                         "correct_without_hitl": [1, cwo // 2, cwo],
                                         "duration_s": 20.0}})
                index += 1
    return rows


def test_cells_best_and_summary():
    rows = fake_rows(np.random.default_rng(0))
    cells = gain_cells(rows, limit_s=30.0)
    assert len(cells) == 4 and all(c["episodes"] == 6 for c in cells)
    for c in cells:
        assert c["ci_low"] <= c["success_rate"] <= c["ci_high"]
    best = best_cell(cells)
    assert best["success_rate"] == max(c["success_rate"] for c in cells)
    summary = summarize(rows, limit_s=30.0)
    assert summary["episodes"] == 24
    assert set(summary["best"]) >= {"ka", "kh", "success_rate", "ci_low", "ci_high", "median_time_s"}
    # HITL gain: 15 of 300 decisions = 5 points in the K_h > 0 cells
    gain = pooled_hitl_gain([r for r in rows if r["kh"] > 0])
    assert gain["points"] == pytest.approx(5.0)
    assert pooled_hitl_gain([r for r in rows if r["kh"] == 0])["points"] == pytest.approx(0.0)


def test_time_limit_turns_slow_grasps_into_failures():
    rows = [{"ka": 0.1, "kh": 0.1, "success": 1, "time_to_grasp_s": t, "error": ""} for t in (10.0, 40.0)]
    assert gain_cells(rows, limit_s=30.0)[0]["successes"] == 1
    assert gain_cells(rows, limit_s=None)[0]["successes"] == 2


def test_best_breaks_ties_on_time():
    cells = [{"ka": 1, "kh": 0, "success_rate": 1.0, "median_time_s": 20.0, "ci_low": 0.8},
             {"ka": 2, "kh": 0, "success_rate": 1.0, "median_time_s": 12.0, "ci_low": 0.8}]
    assert best_cell(cells)["ka"] == 2


def test_sessions_chain_episodes_in_seed_order():
    rows = fake_rows(np.random.default_rng(1))[:3]
    s = session_curves(rows)[1]
    assert s["t"].tolist() == [0, 10, 20, 20, 30, 40, 40, 50, 60]
    assert s["n"][-1] == 900
    acc = s["without_hitl"] / s["n"]
    assert acc[-1] == pytest.approx(0.7)


def test_outputs_are_written_and_valid(tmp_path):
    rows = fake_rows(np.random.default_rng(2))
    summary = write_outputs(rows, tmp_path, limit_s=30.0, title="fake")
    for name in ("sweep.csv", "summary.json", "heatmap_success.png", "heatmap_time.png",
                 "hitl_accuracy.png", "curves.json"):
        assert (tmp_path / name).stat().st_size > 0, name
    back = read_csv(tmp_path / "sweep.csv")
    assert len(back) == len(rows) and "_curves" not in back[0]
    assert float(back[3]["ka"]) == rows[3]["ka"]
    def no_nan(token):
        raise AssertionError(f"summary.json holds {token}")

    data = json.loads((tmp_path / "summary.json").read_text(), parse_constant=no_nan)
    assert data["best"]["ka"] == summary["best"]["ka"]
    assert data["episodes"] == 24 and "hitl_accuracy_gain" in data


def test_outcomes_name_how_episodes_ended():
    from brave_sim.study.aggregate import outcome_counts
    rows = [{"success": 1, "time_to_grasp_s": 12.0}, {"success": 1, "time_to_grasp_s": 45.0},
            {"success": 0, "reason": "in progress", "user_phase": "lift"},
            {"success": 0, "reason": "dropped: the object slipped"}, {"error": "boom"}]
    assert outcome_counts(rows, limit_s=30.0) == {"success": 1, "slow": 1, "timeout in lift": 1,
                                                  "dropped": 1, "error": 1}


def test_voice_alone_best_names_the_best_decoder_cell_beside_it(tmp_path):
    """When K_a = 0 wins, summary.json also names the best cell where the decoder moves the
    arm, with its HITL gain, and the HITL plot is drawn for that cell; when a decoder cell wins
    it is its own best_with_decoder (the key a one-cell item-5 sweep is read by)."""
    rows = fake_rows(np.random.default_rng(1))
    for i, seed in enumerate(range(6)):  # a voice-alone cell that always grasps fast
        rows.append({"index": 100 + i, "ka": 0.0, "kh": 0.05, "seed": seed, "subject": 1,
                     "success": 1, "time_to_grasp_s": 5.0, "online_accuracy": 0.7,
                     "itr_bits_per_min": 5.0, "error": ""})
    summary = write_outputs(rows, tmp_path, limit_s=30.0)
    assert summary["best"]["ka"] == 0.0 and math.isnan(summary["hitl_accuracy_gain"])
    top = summary["best_with_decoder"]
    assert top["ka"] > 0 and top["hitl_gain_points"] == pytest.approx(5.0)
    assert summary["hitl_accuracy_plot_cell"] == {"ka": top["ka"], "kh": top["kh"]}
    assert (tmp_path / "hitl_accuracy.png").is_file()
    plain = summarize(fake_rows(np.random.default_rng(1)), 30.0)
    assert plain["best"]["ka"] > 0  # the decoder's best is the best itself
    assert {k: plain["best_with_decoder"][k] for k in ("ka", "kh", "success_rate", "decoder_travel_share")} \
        == {k: plain["best"][k] for k in ("ka", "kh", "success_rate", "decoder_travel_share")}
    voice_only = summarize([r for r in rows if r["ka"] == 0.0], 30.0)
    assert "best_with_decoder" not in voice_only


def test_cells_carry_the_honest_figures_pooled_and_averaged():
    # two episodes of one cell: one decodes perfectly, one always idle; travel 1:3 and 0:1 rad
    perfect = [[10, 0, 0], [0, 10, 0], [0, 0, 10]]
    idle = [[0, 0, 10], [0, 0, 10], [0, 0, 10]]
    rows = [{"ka": 0.01, "kh": 0.1, "success": 1, "time_to_grasp_s": 10.0, "error": "",
             "itr_mi_bits_per_min": 30 * math.log2(3), "itr_confusion": json.dumps(perfect),
             "itr_minutes": 1.0, "decoder_travel_share": 0.25, "decoder_travel_rad": 1.0,
             "voice_travel_rad": 3.0, "pose_travel_rad": 0.0, "movement_recall": 1.0},
            {"ka": 0.01, "kh": 0.1, "success": 1, "time_to_grasp_s": 12.0, "error": "",
             "itr_mi_bits_per_min": 0.0, "itr_confusion": idle, "itr_minutes": 1.0,
             "decoder_travel_share": 0.0, "decoder_travel_rad": 0.0, "voice_travel_rad": 1.0,
             "pose_travel_rad": 0.0, "movement_recall": 0.0}]
    cell = gain_cells(rows)[0]
    assert cell["itr_mi_bits_per_min"] == pytest.approx(15 * math.log2(3))
    assert 0 < cell["itr_mi_pooled_bits_per_min"] < cell["itr_mi_bits_per_min"]
    assert cell["decoder_travel_share"] == pytest.approx(0.125)
    assert cell["decoder_travel_share_pooled"] == pytest.approx(1.0 / 5.0)
    assert cell["movement_recall"] == pytest.approx(0.5) and cell["honest_episodes"] == 2
    summary = summarize(rows)
    assert summary["best"]["decoder_travel_share"] == pytest.approx(0.125)
    assert "itr_mi_bits_per_min" in summary["best"]
