"""`brave sweep`: the K_a x K_h grasp study, every gain pair x seed x subject one headless episode."""
from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

from brave_sim.atomic import write_json_atomic
from brave_sim.errors import BraveError
from brave_sim.progress import Progress, add_quiet_flag

EXAMPLE = """\
example (3 x 3 gains, 2 seeds, 2 subjects: 36 episodes on local Ray):
  brave sweep scenarios/sweep_simulated.toml --ka 0:0.04:3 --kh 0:0.2:3 --seeds 2 --subjects 0,1 --out runs/sweep"""


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Defaults in the option help, the example epilog as written."""


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep", help="sweep the HITL gains K_a, K_h over seeds and subjects (headless, on Ray)",
        description=__doc__.splitlines()[0], epilog=EXAMPLE, formatter_class=_HelpFormatter)
    p.add_argument("scenario", help="scenario TOML (a [sweep] table in it gives grid defaults)")
    p.add_argument("--ka", help="K_a values: a list 0.01,0.02 or a range start:stop:count")
    p.add_argument("--kh", help="K_h values: a list 0,0.05 or a range start:stop:count")
    p.add_argument("--seeds", type=int, help="seeds per gain pair and subject (default: the file's, else 3)")
    p.add_argument("--base-seed", type=int, help="first seed (default: the file's, else 0)")
    p.add_argument("--subjects", help="subjects, e.g. 0,1,4 or 0-9 (default: the scenario's)")
    p.add_argument("--out", required=True, type=Path, help="output folder")
    p.add_argument("--workers", type=int, default=None,
                   help="local Ray worker processes (default: one per core)")
    p.add_argument("--ray-address", default=None,
                   help="join a Ray cluster: the head's HOST:PORT as `ray start --head` prints it")
    p.add_argument("--serial", action="store_true", help="run in this process, no Ray")
    p.add_argument("--limit-s", type=float, default=None,
                   help="success only if grasped within this many seconds (default: the file's, else 30)")
    p.add_argument("--itr-window-s", type=float, default=None,
                   help="EEG window per decision: decisions this far apart count as independent "
                        "for the ITR (default: the decoder bundle's window, else 1 s)")
    p.add_argument("--keep-episodes", action="store_true",
                   help="keep each episode's summary.json and events.jsonl under OUT/episodes/")
    p.add_argument("--set", dest="settings", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario key in every episode, e.g. decoder__adapt=true "
                        "or user__reaction_delay_s=0.5 (repeatable; values parsed as TOML)")
    p.add_argument("--backend", default="sim", choices=("sim",), help="arm back-end (the twin only)")
    p.add_argument("--no-build", action="store_true",
                   help="do not build missing decoder bundles with the scenario's decoder.bundle_command "
                        "(first use); say which command would")
    add_quiet_flag(p)
    p.set_defaults(func=run_sweep_command)


def parse_settings(items) -> dict:
    """`--set section__key=value` pairs; the value is read as a TOML value (true, 0.5, "text")."""
    import tomllib

    out = {}
    for item in items or []:
        key, sep, text = str(item).partition("=")
        key = key.strip()
        if not sep or not key:
            raise BraveError(f"--set {item!r} must look like section__key=value.")
        if key in ("ka", "kh", "subject", "control__ka", "control__kh", "eeg__subject"):
            raise BraveError(f"--set {key} is what the sweep varies; use --ka, --kh or --subjects.")
        try:
            value = tomllib.loads(f"v = {text.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            value = text.strip()  # a bare word: keep it as text
        out[key] = value
    return out


def plan_sweep(args):
    """Scenario, job and specs from the arguments; every bad value is one BraveError sentence."""
    from brave_sim.study.episode import EpisodeJob
    from brave_sim.study.grid import build_grid, parse_subjects, parse_values
    from brave_sim.scenario import check_files
    from brave_sim.study.first_use import build_missing_bundles
    from brave_sim.study.sweep_file import _as_text, load_sweep_file

    if not getattr(args, "no_build", True) and Path(args.scenario).is_file():
        build_missing_bundles(Path(args.scenario),
                              log=(lambda m: None) if getattr(args, "quiet", False) else print)
    scenario, defaults = load_sweep_file(args.scenario)
    settings = parse_settings(getattr(args, "settings", []))
    if settings:
        scenario = scenario.with_overrides(**settings)
        check_files(scenario, Path(args.scenario).name)
    ka_text = args.ka if args.ka is not None else _as_text(defaults.ka)
    kh_text = args.kh if args.kh is not None else _as_text(defaults.kh)
    if ka_text is None or kh_text is None:
        raise BraveError("give --ka and --kh (or a [sweep] table with ka and kh in the scenario file).")
    ka_values, kh_values = parse_values(ka_text, "ka"), parse_values(kh_text, "kh")
    subjects = parse_subjects(args.subjects if args.subjects is not None
                              else _as_text(defaults.subjects))
    per_subject = defaults.subject_overrides
    if subjects is None:
        subjects = tuple(range(len(per_subject))) if per_subject else (scenario.eeg.subject,)
    if per_subject and max(subjects) >= len(per_subject):
        raise BraveError(f"--subjects goes up to {max(subjects)} but the scenario's [sweep] "
                         f"subject_overrides lists {len(per_subject)} (subjects 0-{len(per_subject) - 1}).")
    seeds = args.seeds if args.seeds is not None else defaults.seeds
    base_seed = args.base_seed if args.base_seed is not None else defaults.base_seed
    if args.workers is not None and args.workers < 1:
        raise BraveError("--workers must be at least 1.")
    itr_window_s = args.itr_window_s if args.itr_window_s is not None else decoder_window_s(scenario)
    if itr_window_s <= 0:
        raise BraveError("--itr-window-s must be positive.")
    limit = args.limit_s if args.limit_s is not None else defaults.success_limit_s
    if limit is not None and limit <= 0:
        raise BraveError("--limit-s must be positive.")
    # every value must make a valid scenario: fail now, not in episode 317
    for ka in ka_values:
        scenario.with_overrides(ka=ka)
    for kh in kh_values:
        scenario.with_overrides(kh=kh)
    for subject in subjects:
        variant = scenario.with_overrides(subject=subject, **(per_subject[subject] if per_subject else {}))
        check_files(variant, Path(args.scenario).name)
    specs = build_grid(ka_values, kh_values, seeds, subjects, base_seed)
    keep = args.out.resolve() / "episodes" if args.keep_episodes else None
    job = EpisodeJob(scenario, backend=args.backend, keep_dir=keep, itr_window_s=itr_window_s,
                     overrides={"record__rerun": False, "record__video": False},
                     subject_overrides=per_subject)
    return scenario, job, specs, limit


def decoder_window_s(scenario) -> float:
    """Length of the EEG window behind each decision: the bundle's, or 1 s for the decoder model."""
    if scenario.decoder.kind == "bundle":
        from brave_sim.decode.bundle import verify_bundle

        manifest = verify_bundle(scenario.resolve(scenario.decoder.bundle))
        return float(manifest["window"]) / float(manifest["sfreq"])
    return 1.0


def run_sweep_command(args) -> int:
    from rich.console import Console

    from brave_sim.study.sweep import run_sweep

    scenario, job, specs, limit = plan_sweep(args)
    console = Console(stderr=True)
    mode = "serially" if args.serial else (f"on Ray at {args.ray_address}" if args.ray_address
                                           else f"on local Ray x{args.workers or os.cpu_count()}")
    if not args.quiet:
        console.print(f"sweep {scenario.name}: {len(specs)} episodes {mode} -> {args.out}")
    started = time.perf_counter()
    failures = []
    with Progress("brave sweep", quiet=args.quiet) as progress:
        task = progress.task(len(specs), "episodes")

        def on_result(row):
            if row.get("error"):
                failures.append(row)
            task.advance(description=episode_label(row, task.completed + 1, len(specs), len(failures)))
            if task.completed == len(specs):
                task.close()  # the outputs are written next

        rows, summary = run_sweep(
            job, specs, args.out, serial=args.serial, workers=args.workers,
            ray_address=args.ray_address, limit_s=limit, on_result=on_result, title=scenario.name,
            extra={"scenario": scenario.name, "decoder": decoder_label(scenario),
                   "eeg_source": scenario.eeg.source, "itr_window_s": job.itr_window_s,
                   "user": ("simulated choosing user (model)" if scenario.control.design == "goal_select"
                            else "simulated user (model)"),
                   "settings": parse_settings(getattr(args, "settings", []))})
    wall = time.perf_counter() - started
    summary_path = args.out / "summary.json"
    data = json.loads(summary_path.read_text())
    data["sweep_wall_s"] = round(wall, 2)
    data["episodes_per_min"] = round(60.0 * len(specs) / wall, 2) if wall > 0 else None
    write_json_atomic(summary_path, data, indent=2, sort_keys=True)
    best = summary["best"]
    gain = ("no HITL gain at K_a = 0 (the decoder moves nothing)" if best["ka"] == 0
            else f"HITL accuracy gain {summary['hitl_accuracy_gain']:+.1f} points")
    console.print(
        f"best K_a={best['ka']:g} K_h={best['kh']:g}: success {best['success_rate']:.0%} "
        f"[{best['ci_low']:.0%}, {best['ci_high']:.0%}] over {best['episodes']} episodes, "
        f"median time {best['median_time_s']:.1f} s; {gain}; {len(specs)} episodes in {wall:.0f} s")
    console.print(f"  at the best cell: {honest_line(best)}")
    top = summary.get("best_with_decoder")
    if top and best["ka"] == 0:
        console.print(
            f"best with the decoder moving the arm: K_a={top['ka']:g} K_h={top['kh']:g}: success "
            f"{top['success_rate']:.0%} [{top['ci_low']:.0%}, {top['ci_high']:.0%}], HITL accuracy "
            f"gain {top['hitl_gain_points']:+.1f} points")
        console.print(f"  at that cell: {honest_line(top)}")
    goal = (top or {}).get("goal_selection")
    if goal and goal["decisions"]:
        console.print(f"  goal selection: {goal['bits_per_min']:.2f} bits/min in the loop (median over "
                      f"subjects; {goal['decisions']} proposals by the brain, {goal['accuracy']:.0%} right, "
                      f"{goal['seconds_per_decision']:.1f} s each)")
    alone = summary.get("voice_alone")
    if alone:
        console.print(f"  voice alone, same seeds: success {alone['success_rate']:.0%} "
                      f"[{alone['ci_low']:.0%}, {alone['ci_high']:.0%}] over {alone['episodes']} episodes")
    if failures:
        console.print(f"[yellow]{len(failures)} episodes failed, e.g.: {failures[0]['error']}[/yellow]")
    return 1 if len(failures) == len(specs) else 0


def episode_label(row: dict, done: int, total: int, failed: int) -> str:
    """What the progress display says after an episode finished (episodes finish out of order)."""
    what = (f"episode {done}/{total} K_a={float(row.get('ka', 0)):g} K_h={float(row.get('kh', 0)):g} "
            f"seed {row.get('seed')} subject {row.get('subject')}")
    return what + (f", {failed} failed" if failed else "")


def honest_line(cell: dict) -> str:
    """The honest decision figures of a cell, and who moved the arm, in one line."""
    def num(key, spec):
        value = cell.get(key)
        return "n/a" if value is None or value != value else format(value, spec)

    if cell.get("goal_select_voice_alone"):  # nothing imagined, nothing proposed: no decoder figure
        return ("goal selection without a brain proposal (voice alone: the user imagines nothing, "
                "so the decoder's figures say nothing)")
    if cell.get("goal_selection"):  # the 15 Hz decisions move nothing: the chosen goals do
        return (f"the brain chose the goal of {num('decoder_travel_share', '.0%')} of the joint travel "
                "(goal selection: its proposals are the decisions)")
    return (f"{num('itr_mi_bits_per_min', '.1f')} bits/min (mutual information; Wolpaw's "
            f"{num('itr_wolpaw_bits_per_min', '.1f')}), balanced accuracy "
            f"{num('balanced_online_accuracy', '.2f')}, movement recall {num('movement_recall', '.2f')}, "
            f"{num('false_movements_per_min', '.1f')} false movements/min at rest, decoder "
            f"{num('decoder_travel_share', '.0%')} of the joint travel")


def decoder_label(scenario) -> str:
    """What decided in these episodes, as the summary should name it."""
    cfg = scenario.decoder
    if cfg.kind == "simulated" and cfg.model == "temporal":
        accuracy = ("as fitted" if cfg.temporal_accuracy is None
                    else f"balanced accuracy {cfg.temporal_accuracy:g}")
        return f"simulated (temporal model, fit {cfg.fit_subject}, {accuracy})"
    if cfg.kind == "simulated":
        return "simulated (confusion model)"
    return f"bundle {scenario.decoder.bundle}"
