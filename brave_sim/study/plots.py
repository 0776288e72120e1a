"""The study's figures: success and time heatmaps over (K_a, K_h), cumulative accuracy curves,
and the bit budget's waterfall (where a decoder's bits/min go between offline and the arm)."""
from __future__ import annotations

import math
import warnings
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # headless: the sweep runs on machines without a display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from brave_sim.metrics.episode import resample_curve  # noqa: E402


def _grid(cells: list[dict], key: str):
    kas = sorted({c["ka"] for c in cells})
    khs = sorted({c["kh"] for c in cells})
    grid = np.full((len(khs), len(kas)), np.nan)
    for c in cells:
        v = c.get(key)
        grid[khs.index(c["kh"]), kas.index(c["ka"])] = np.nan if v is None else float(v)
    return kas, khs, grid


def heatmap(cells: list[dict], key: str, path: Path, title: str, label: str,
            fmt: str = "{:.2f}", cmap: str = "viridis", best: dict | None = None,
            vmin=None, vmax=None) -> Path:
    """One value per gain pair as a coloured grid, each cell annotated, the best one outlined."""
    kas, khs, grid = _grid(cells, key)
    # wide enough for the title even on a 2 x 2 grid
    fig, ax = plt.subplots(figsize=(max(1.1 * len(kas) + 2.5, 5.8), 0.8 * len(khs) + 2.0), dpi=110)
    image = ax.imshow(np.ma.masked_invalid(grid), origin="lower", cmap=cmap, aspect="auto",
                      vmin=vmin, vmax=vmax)
    ax.set_xticks(range(len(kas)), [f"{k:g}" for k in kas])
    ax.set_yticks(range(len(khs)), [f"{k:g}" for k in khs])
    ax.set_xlabel("K_a (rad per decoded action)")
    ax.set_ylabel("K_h (rad per voice nudge)")
    ax.set_title(title, fontsize=10)
    ax.set_facecolor("0.85")  # cells without a value (e.g. no successful grasp) stay grey
    for (i, j), v in np.ndenumerate(grid):
        if not math.isfinite(v):
            ax.text(j, i, "none", ha="center", va="center", color="0.3", fontsize=8)
            continue
        r, g, b, _ = image.cmap(image.norm(v))
        dark = 0.299 * r + 0.587 * g + 0.114 * b < 0.5
        ax.text(j, i, fmt.format(v), ha="center", va="center", fontsize=8,
                color="white" if dark else "black")
    if best is not None:
        j, i = kas.index(best["ka"]), khs.index(best["kh"])
        ax.add_patch(plt.Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, edgecolor="red", lw=2))
    fig.colorbar(image, ax=ax, label=label)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def accuracy_curves(sessions: dict[int, dict], path: Path, title: str, points: int = 300) -> Path:
    """Cumulative accuracy over each subject's session, with and without HITL corrections;
    thin lines per subject, the bold line their mean on a common time axis."""
    fig, ax = plt.subplots(figsize=(6.8, 4.2), dpi=110)
    horizon = max((float(s["t"][-1]) for s in sessions.values() if len(s["t"])), default=0.0)
    grid = np.linspace(0.0, horizon, points)
    for key, name, colour in (("with_hitl", "with HITL corrections", "tab:green"),
                              ("without_hitl", "without HITL (decoder alone)", "tab:grey")):
        curves = []
        for s in sessions.values():
            acc = s[key] / s["n"]
            curve = resample_curve(s["t"], acc, grid, until=float(s["t"][-1]))
            curves.append(curve)
            if len(sessions) > 1:
                ax.plot(grid / 60.0, 100 * curve, color=colour, alpha=0.25, lw=0.8)
        with warnings.catch_warnings():  # grid points past every session's end: nan, not noise
            warnings.simplefilter("ignore", RuntimeWarning)
            mean = np.nanmean(np.vstack(curves), axis=0) if curves else grid * np.nan
        ax.plot(grid / 60.0, 100 * mean, color=colour, lw=2.2, label=name)
    ax.set_xlabel("time in session (min; episodes chained in seed order)")
    ax.set_ylabel("cumulative accuracy vs intent (%)")
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.set_title(title, fontsize=10)
    ax.legend(loc="lower right")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def bit_waterfall(steps: list[tuple[str, float]], title: str, ylabel: str = "bits / min"):
    """A bar per step of the bit budget, each labelled with its value and its share of the step
    before it; returns the figure (the caller saves it or hands it to a report)."""
    values = [float(v) if v is not None and np.isfinite(float(v)) else np.nan for _, v in steps]
    fig, ax = plt.subplots(figsize=(8.0, 4.0), layout="constrained")
    colors = ["#4c72b0"] * 2 + ["#dd8452"] + ["#55a868"] * max(0, len(values) - 3)
    bars = ax.bar(range(len(values)), np.nan_to_num(values), color=colors[:len(values)])
    for i, (bar, v) in enumerate(zip(bars, values)):
        text = "n/a" if not np.isfinite(v) else f"{v:.2f}"
        if i and np.isfinite(v) and np.isfinite(values[i - 1]) and values[i - 1] > 0:
            text += f"\n({100 * v / values[i - 1]:.0f}% of the last)"
        ax.text(bar.get_x() + bar.get_width() / 2, 0 if not np.isfinite(v) else v, text, ha="center",
                va="bottom", fontsize=8)
    ax.set_xticks(range(len(values)), [label for label, _ in steps], rotation=15, ha="right", fontsize=8)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.margins(y=0.25)
    return fig
