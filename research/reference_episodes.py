"""Reference episodes: digests of a fixed set of runs, to check a refactor changes no figure.

`python -m research.reference_episodes --out REF.json` runs each case below (every shipped
scenario that needs no bundle built first, plus variants covering each control design, the
replay path with the shipped cohort bundle and the measured voice model) and writes, per case,
its summary (timing keys dropped) and a SHA-256 of its event log (timing fields dropped).
`--compare REF.json` runs them again and exits 1 naming every case and key that differs.
Bit-for-bit only holds on one machine and one set of library builds: compare on the machine
that wrote REF.json.
"""
from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REPLAY = "intent-replay:" + str(ROOT.parent / "shared/data/eeg/eegmmidb16/S002/S002R12.edf")
COHORT = str(ROOT / "models/eegmmidb_cohort")

#: name -> (scenario file, seed, overrides)
CASES = {
    "ci_smoke": ("scenarios/ci_smoke.toml", 1, {}),
    "grasp_synthetic": ("scenarios/grasp_synthetic.toml", 0, {"task__timeout_s": 30.0}),
    "grasp_synthetic_s3": ("scenarios/grasp_synthetic.toml", 3, {"task__timeout_s": 20.0, "eeg__subject": 2}),
    "grasp_simulated_decoder": ("scenarios/grasp_simulated_decoder.toml", 0, {}),
    "curve_temporal": ("scenarios/curve_temporal.toml", 5, {}),
    "sweep_simulated": ("scenarios/sweep_simulated.toml", 2, {}),
    "sweep_ci": ("scenarios/sweep_ci.toml", 4, {}),
    "voice_gated_sim": ("scenarios/ci_smoke.toml", 6, {"control__design": "voice_gated", "control__gate_margin": 0.2}),
    "velocity_sim": ("scenarios/ci_smoke.toml", 7, {"control__design": "velocity", "control__evidence_leak": 0.5}),
    "speech_clips": ("scenarios/ci_smoke.toml", 9, {"voice__kind": "speech", "task__timeout_s": 25.0}),
    "replay_cohort_bundle": ("scenarios/brain_replay.toml", 3,
                             {"eeg__source": REPLAY, "decoder__bundle": COHORT, "task__timeout_s": 30.0}),
    "replay_cohort_adapt": ("scenarios/brain_replay.toml", 8,
                            {"eeg__source": REPLAY, "decoder__bundle": COHORT, "task__timeout_s": 20.0,
                             "decoder__adapt": True, "decoder__adaptation": "recentre"}),
}

#: summary keys that measure the machine, not the episode
TIMING = {"wall_time_s", "realtime_factor", "setup_s", "loop_cpu_s", "decode_latency_ms",
          "decoder_latency_ms", "video", "video_error"}


def _strip(obj):
    if isinstance(obj, dict):
        return {k: _strip(v) for k, v in obj.items()
                if k not in TIMING and "latency_ms" not in k and "wall" not in k and "_cpu" not in k}
    if isinstance(obj, list):
        return [_strip(v) for v in obj]
    if isinstance(obj, str):  # paths under this checkout, wherever it lies
        return obj.replace(str(ROOT), "<root>")
    return obj


def run_case(name: str) -> dict:
    from brave_sim.loop import run_episode
    from brave_sim.scenario import load_scenario

    path, seed, overrides = CASES[name]
    with tempfile.TemporaryDirectory() as tmp:
        try:
            scenario = load_scenario(ROOT / path, {"record__rerun": False, **overrides})
            summary = run_episode(scenario, Path(tmp), seed=seed)
        except Exception as exc:  # noqa: BLE001 - a case that fails is a result too
            return {"error": f"{type(exc).__name__}: {exc}"}
        events = Path(tmp, "events.jsonl")
        digest = hashlib.sha256()
        n = 0
        if events.exists():
            for line in events.read_text().splitlines():
                digest.update(json.dumps(_strip(json.loads(line)), sort_keys=True).encode())
                n += 1
    return {"summary": _strip(summary), "events_sha256": digest.hexdigest(), "events": n}


def _diff(a, b, where=""):
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                out.append(f"{where}{k}: only in {'reference' if k in a else 'this run'}")
            else:
                out += _diff(a[k], b[k], f"{where}{k}.")
        return out
    return [] if a == b else [f"{where.rstrip('.')}: {a!r} -> {b!r}"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", help="write the digests here")
    ap.add_argument("--compare", help="compare with these digests; exit 1 on any difference")
    ap.add_argument("--cases", default=",".join(CASES), help="comma-separated case names")
    args = ap.parse_args(argv)
    names = [c for c in args.cases.split(",") if c]
    unknown = [c for c in names if c not in CASES]
    if unknown:
        print(f"unknown case(s): {', '.join(unknown)} (known: {', '.join(CASES)})", file=sys.stderr)
        return 2
    results = {}
    for name in names:
        results[name] = run_case(name)
        r = results[name]
        print(f"{name}: " + (r["error"] if "error" in r else
                             f"success={r['summary'].get('success')} t={r['summary'].get('time_to_grasp_s')} "
                             f"events={r['events']}"), flush=True)
    if args.out:
        Path(args.out).write_text(json.dumps(results, indent=1, sort_keys=True))
    if args.compare:
        ref = json.loads(Path(args.compare).read_text())
        bad = 0
        for name in names:
            diffs = _diff(ref.get(name, {}), results[name])
            if diffs:
                bad += 1
                print(f"DIFFERS {name}:\n  " + "\n  ".join(diffs[:20]))
        print(f"{len(names) - bad} of {len(names)} cases identical")
        return 1 if bad else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
