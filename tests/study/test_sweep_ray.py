"""The CI sweep (scenarios/sweep_ci.toml) headless: serially and on a local Ray instance.

Real episodes (the MuJoCo twin, simulated decoder and voice); the Ray run must give the same
rows as the serial run for the same seeds, wall-clock columns aside.
"""
import json

import pytest

from brave_sim.cli import main
from brave_sim.study.cli import plan_sweep
from brave_sim.study.sweep import WALL_CLOCK_COLUMNS, read_csv, run_sweep

CI = "scenarios/sweep_ci.toml"


class Args:
    scenario, ka, kh, seeds, base_seed, subjects = CI, None, None, None, None, None
    workers, ray_address, serial, limit_s, itr_window_s = None, None, True, None, None
    keep_episodes, backend, settings = False, "sim", []

    def __init__(self, out):
        self.out = out


@pytest.fixture(scope="module")
def serial_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    scenario, job, specs, limit = plan_sweep(Args(out))
    rows, summary = run_sweep(job, specs, out, serial=True, limit_s=limit)
    return out, rows, summary


def comparable(rows):
    return [{k: v for k, v in r.items() if k not in WALL_CLOCK_COLUMNS} for r in rows]


def test_serial_ci_sweep_runs_real_episodes(serial_run):
    out, rows, summary = serial_run
    assert len(rows) == 4 and not any(r["error"] for r in rows), [r["error"] for r in rows]
    assert {(r["ka"], r["kh"]) for r in rows} == {(0.03, 0.0), (0.03, 0.05), (0.05, 0.0), (0.05, 0.05)}
    for r in rows:
        assert r["decisions"] > 0 and 0.0 <= r["online_accuracy"] <= 1.0
        assert r["decoder"] == "simulated (confusion model)"
        assert r["itr_decisions"] < r["decisions"]   # independent decisions only
        # the honest figures: MI at most log2(3) bits a decision, the decoder's travel share
        assert 0.0 <= r["itr_mi_bits_per_decision"] <= 1.585
        assert 0.0 <= r["balanced_online_accuracy"] <= 1.0
        assert 0.0 < r["decoder_travel_share"] <= 1.0     # K_a > 0 in every CI cell
    assert summary["episodes"] == 4
    for part in [summary["best"], *summary["cells"]]:
        assert {"itr_mi_bits_per_min", "decoder_travel_share", "movement_recall",
                "false_movements_per_min", "balanced_online_accuracy",
                "itr_wolpaw_bits_per_min"} <= set(part)
    columns = read_csv(out / "sweep.csv")[0]
    assert {"itr_mi_bits_per_min", "itr_wolpaw_bits_per_min", "decoder_travel_share",
            "movement_recall", "false_movements_per_min", "balanced_online_accuracy"} <= set(columns)


def test_ray_sweep_matches_serial(serial_run, tmp_path, capsys):
    serial_out, _, _ = serial_run
    out = tmp_path / "ray"
    assert main(["sweep", CI, "--out", str(out), "--workers", "2"]) == 0
    err = capsys.readouterr().err
    assert "best K_a=" in err and "\r" not in err
    assert any(line.startswith("[brave sweep] episode") and "4/4" in line for line in err.splitlines())
    assert comparable(read_csv(out / "sweep.csv")) == comparable(read_csv(serial_out / "sweep.csv"))
    summary = json.loads((out / "summary.json").read_text())
    assert set(summary["best"]) >= {"ka", "kh", "success_rate", "ci_low", "ci_high", "median_time_s"}
    assert summary["episodes"] == 4 and "hitl_accuracy_gain" in summary
    assert summary["mode"].startswith("ray")
    for name in ("heatmap_success.png", "heatmap_time.png", "hitl_accuracy.png"):
        assert (out / name).stat().st_size > 1000
