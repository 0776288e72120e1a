"""Pool several `brave sweep` runs of one scenario (blocks of seeds, the decoder cell and voice
alone) into one folder with the sweep's own summary code, so the pooled summary.json has every
cell, `best` and `best_with_decoder` exactly as one sweep over all of them would.

    python -m research.study.round7.pool --out docs/results/study/round7/replay_pooled \
        runs/round7/replay_b1 runs/round7/replay_b2 ... [--limit 30]

Reads each run's rows.jsonl (the typed rows as the episodes finished); writes OUT/summary.json and
OUT/sweep.csv (the figures and curves the sweep writes beside them are left out).
"""
from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from pathlib import Path

from brave_sim.errors import BraveError
from brave_sim.study.sweep import write_outputs


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", type=Path)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--limit", type=float, default=30.0)
    args = p.parse_args(argv)
    rows, seen = [], set()
    for run in args.runs:
        for line in (run / "rows.jsonl").read_text().splitlines():
            row = json.loads(line)
            key = (row["ka"], row["kh"], row["seed"], row["subject"])
            if key in seen:
                raise BraveError(f"{run}: episode {key} is in two of the runs; pool disjoint runs only.")
            seen.add(key)
            rows.append(row)
    with tempfile.TemporaryDirectory() as tmp:
        summary = write_outputs(rows, Path(tmp), limit_s=args.limit,
                                extra={"pooled_from": [str(r) for r in args.runs]})
        args.out.mkdir(parents=True, exist_ok=True)
        for name in ("summary.json", "sweep.csv"):
            shutil.copy(Path(tmp) / name, args.out / name)
    top = summary.get("best_with_decoder") or summary["best"]
    figures = {key: top[key] for key in ("ka", "kh", "success_rate", "decoder_travel_share")}
    print(f"{len(rows)} episodes, {len(summary['cells'])} cells; best_with_decoder {figures}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
