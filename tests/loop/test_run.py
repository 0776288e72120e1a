"""Whole closed-loop episodes on the MuJoCo twin with the simulated user, decoder and voice."""
import json

import pytest

pytest.importorskip("brave_sim.backends.mujoco_backend")

from brave_sim.cli import main  # noqa: E402
from brave_sim.loop import RunFailed, run_episode  # noqa: E402
from brave_sim.paths import SCENARIOS  # noqa: E402
from brave_sim.record import recorded_entities  # noqa: E402
from brave_sim.report import comparable  # noqa: E402
from brave_sim.scenario import load_scenario  # noqa: E402

SMOKE = SCENARIOS / "ci_smoke.toml"


@pytest.fixture(scope="module")
def smoke_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("smoke")
    summary = run_episode(load_scenario(SMOKE), out, seed=1)
    return out, summary


def test_short_run_with_simulated_decoder_grasps_and_lifts(smoke_run):
    out, summary = smoke_run
    assert summary["success"], summary
    assert summary["time_to_grasp_s"] is not None and summary["time_to_grasp_s"] < 30.0
    assert summary["decoder"] == "simulated (confusion model)"
    assert summary["backend"] == "sim" and summary["seed"] == 1
    assert summary["decisions"] > 0 and 0.5 < summary["online_accuracy"] <= 1.0
    assert set(summary["latency_ms"]) == {"p50", "p99"}
    assert summary["mode_switches"] >= 3  # base -> elbow -> fingers -> elbow
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk == json.loads(json.dumps(summary))


def test_summary_holds_the_honest_figures_of_its_own_event_log(smoke_run):
    from brave_sim.metrics.decisions import decision_metrics, decisions_from_events

    out, summary = smoke_run
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    again = decision_metrics(*decisions_from_events(events), window_s=summary["itr_window_s"])
    for key in ("itr_mi_bits_per_min", "balanced_online_accuracy", "false_movements_per_min"):
        assert summary[key] == pytest.approx(again[key], abs=1e-5)
    assert 0.0 <= summary["itr_mi_bits_per_decision"] <= 1.585
    assert summary["itr_wolpaw_bits_per_min"] == summary["itr_bits_per_min"]
    travel = summary["travel_rad"]
    moved = travel["decoder_rad"] + travel["voice_rad"] + travel["pose_rad"]
    assert moved > 0 and summary["decoder_travel_share"] == pytest.approx(travel["decoder_rad"] / moved,
                                                                          abs=1e-5)


def test_event_log_is_json_lines_with_the_story(smoke_run):
    out, _ = smoke_run
    events = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    kinds = {e["event"] for e in events}
    assert {"start", "decision", "voice", "mode", "intent", "task_success", "end"} <= kinds
    modes = [e["to"] for e in events if e["event"] == "mode"]
    assert modes[:3] == ["elbow", "fingers", "elbow"]
    times = [e["t"] for e in events]
    assert times == sorted(times)


def test_one_seed_gives_one_summary():
    scenario = load_scenario(SMOKE).with_overrides(task__timeout_s=6.0)
    first = run_episode(scenario, None, seed=7)
    second = run_episode(scenario, None, seed=7)
    assert comparable(first) == comparable(second)
    other = run_episode(scenario, None, seed=8)
    assert comparable(other) != comparable(first)


def test_overrides_reach_the_controller():
    summary = run_episode(load_scenario(SMOKE), None, seed=2, ka=0.05, kh=0.02, task__timeout_s=2.0)
    assert (summary["ka"], summary["kh"]) == (0.05, 0.02)
    assert summary["sim_time_s"] == pytest.approx(2.0)


def test_recording_holds_every_entity(tmp_path):
    scenario = load_scenario(SMOKE).with_overrides(task__timeout_s=1.5, record__rerun=True,
                                                   eeg__source="synthetic")
    summary = run_episode(scenario, tmp_path, seed=0)
    assert summary["eeg_source"] == "synthetic"
    entities = recorded_entities(tmp_path / "recording.rrd")
    expected = {"/eeg/raw/C3", "/eeg/filtered/C3", "/eeg/raw/P4", "/eeg/filtered/P4","/decoder/probability/left", "/decoder/probability/right",
                "/decoder/probability/idle", "/decoder/action", "/control/mode",
                "/task/object_height", "/world/base", "/world/forearm", "/world/hand"}
    for joint in ("base", "elbow", "thumb", "little"):
        expected |= {f"/joints/{joint}/{k}" for k in ("target", "smoothed", "actual")}
    assert expected <= entities, expected - entities
    assert any(e.startswith("/world/forearm/") for e in entities)  # geom shapes


def test_cli_run_writes_summary_and_exit_code(tmp_path, capsys):
    code = main(["run", str(SMOKE), "--out", str(tmp_path), "--seed", "1", "--quiet"])
    assert code == 0
    assert json.loads((tmp_path / "summary.json").read_text())["success"]
    assert "grasped and lifted" in capsys.readouterr().out


def test_fault_inside_a_run_is_logged_and_the_arm_made_safe(tmp_path, monkeypatch):
    from brave_sim.backends import mujoco_backend

    calls = {"advance": 0, "safe": 0}
    real_advance, real_safe = mujoco_backend.MujocoBackend.advance, mujoco_backend.MujocoBackend.safe

    def failing_advance(self, dt):  # fault injection: the 50th physics step breaks
        calls["advance"] += 1
        if calls["advance"] == 50:
            raise RuntimeError("injected fault")
        return real_advance(self, dt)

    def counting_safe(self):
        calls["safe"] += 1
        return real_safe(self)

    monkeypatch.setattr(mujoco_backend.MujocoBackend, "advance", failing_advance)
    monkeypatch.setattr(mujoco_backend.MujocoBackend, "safe", counting_safe)
    with pytest.raises(RunFailed, match="injected fault") as info:
        run_episode(load_scenario(SMOKE), tmp_path, seed=0)
    assert info.value.exit_code == 1 and "\n" not in str(info.value)
    assert calls["safe"] == 1
    events = [json.loads(line) for line in (tmp_path / "events.jsonl").read_text().splitlines()]
    assert [e["event"] for e in events[-3:]] == ["error", "safe", "end"]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert not summary["success"] and "injected fault" in summary["error"]


def test_video_flag_films_the_twin(tmp_path):
    scenario = load_scenario(SMOKE).with_overrides(task__timeout_s=0.4, record__width=64,
                                                   record__height=48)
    summary = run_episode(scenario, tmp_path, seed=0, video=True)
    video = tmp_path / "episode.mp4"
    assert summary["video"] == str(video) and video.stat().st_size > 0
    import imageio.v2 as imageio

    assert imageio.get_reader(video).count_frames() >= 5  # 15 fps x 0.4 s


@pytest.mark.hardware
def test_serial_backend_against_the_simulated_firmware(tmp_path):
    """The same loop on wall time drives the compiled firmware in simavr over its pty."""
    from brave_sim.backends.firmware_sim import HARNESS, FirmwareSim

    if not HARNESS.exists():
        pytest.skip("firmware simulator not built (make -C firmware)")
    # 4 s of wall time: ~60 decisions at 15 Hz on an idle host; a late tick skips decisions, so
    # the bound of 20 leaves a busy host a third of the rate (and simavr time to turn the base)
    scenario = load_scenario(SMOKE).with_overrides(task__timeout_s=4.0)
    with FirmwareSim("uno", build=False) as sim:
        summary = run_episode(scenario, tmp_path, seed=1, backend="serial", port=sim.port)
    assert summary["backend"] == "serial" and summary["error"] is None
    assert summary["decisions"] >= 20
    arm = [json.loads(line) for line in (tmp_path / "events.jsonl").read_text().splitlines()
           if '"arm"' in line]
    assert arm[-1]["positions"][0] > 0.05  # the base turned toward the cup on the real wire


def test_real_decoder_bundle_runs_in_the_loop(tmp_path):
    """Synthetic EEG -> streaming filter -> the shipped bundle's OnlineDecoder -> the HITL law."""
    from brave_sim.paths import MODELS

    bundle = MODELS / "default"
    if not (bundle / "manifest.json").exists():
        pytest.skip("no shipped decoder bundle in models/default yet")
    scenario = load_scenario(SMOKE).with_overrides(
        eeg__source="synthetic", decoder__kind="bundle", decoder__bundle=str(bundle),
        task__timeout_s=3.0)
    summary = run_episode(scenario, tmp_path, seed=0)
    assert summary["decoder"].startswith("bundle ") and summary["error"] is None
    assert summary["decisions"] > 10 and summary["latency_ms"]["p50"] is not None


def test_demo_runs_the_real_pipeline_and_grasps(tmp_path):
    """`make demo`: synthetic EEG of a held-out subject -> filters -> ICA -> the shipped ensemble."""
    scenario = load_scenario(SCENARIOS / "grasp_synthetic.toml")
    assert scenario.decoder.kind == "bundle" and scenario.eeg.source == "synthetic"
    if not scenario.resolve(scenario.decoder.bundle).joinpath("manifest.json").exists():
        pytest.skip("no shipped decoder bundle in models/default yet")
    trained_on = json.loads(scenario.resolve(scenario.decoder.bundle).joinpath("manifest.json")
                            .read_text())["data"].get("train_subjects", [])
    assert scenario.eeg.subject not in trained_on and scenario.eeg.cohort_seed is not None
    summary = run_episode(scenario.with_overrides(record__rerun=False), tmp_path, seed=0)
    assert summary["success"], summary
    assert summary["decoder"].startswith("bundle ") and summary["decisions"] > 100


def test_rejections_cancel_wrong_actions_and_lift_accuracy_with_hitl():
    """A decoder that mostly goes the wrong way: the user says "no", whole actions are cancelled,
    and the decisions left standing match the intent more often than all decoded labels do."""
    confusion = [[0.2, 0.7, 0.1], [0.7, 0.2, 0.1], [0.1, 0.1, 0.8]]  # rows true left/right/idle
    scenario = load_scenario(SMOKE).with_overrides(task__timeout_s=12.0, decoder__confusion=confusion,
                                                   decoder__threshold=0.0)
    summary = run_episode(scenario, None, seed=2)
    assert summary["rejections"] >= 2 and summary["cancelled_decisions"] > 0
    assert summary["executed_accuracy"] > summary["online_accuracy"] + 0.03
    assert summary["accuracy_with_hitl"] >= summary["online_accuracy"]
    by_intent = summary["online_accuracy_by_intent"]
    assert sum(v["decisions"] for v in by_intent.values()) == summary["decisions"]
