"""The evaluation figures: confusion matrices, t-SNE of each model's features, window-size sweep."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from sklearn.manifold import TSNE  # noqa: E402
from sklearn.preprocessing import StandardScaler  # noqa: E402


def _grid(n: int, size: float = 3.2):
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(size * cols, size * rows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.axis("off")
    return fig, axes.flat


def plot_confusions(results: dict, path: Path, title: str = "") -> Path:
    """One row-normalised confusion matrix per model, with its accuracy and kappa."""
    models = {k: v for k, v in results["models"].items() if v.get("available", True) and "confusion" in v}
    classes = results["classes"]
    fig, axes = _grid(max(len(models), 1))
    for ax, (name, entry) in zip(axes, models.items()):
        cm = np.asarray(entry["confusion"], float)
        norm = cm / np.maximum(cm.sum(1, keepdims=True), 1)
        ax.imshow(norm, vmin=0, vmax=1, cmap="Blues")
        for i in range(len(classes)):
            for j in range(len(classes)):
                ax.text(j, i, f"{norm[i, j]:.2f}\n({int(cm[i, j])})", ha="center", va="center", fontsize=8,
                        color="white" if norm[i, j] > 0.6 else "black")
        ax.set_xticks(range(len(classes)), classes)
        ax.set_yticks(range(len(classes)), classes)
        ax.set_xlabel("predicted")
        ax.set_ylabel("true")
        ax.set_title(f"{name}: acc {entry['accuracy']:.2f}, κ {entry['kappa']:.2f}", fontsize=9)
    fig.suptitle(title or f"confusion matrices ({results['protocol']}, {results['n_folds']} folds)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_tsne(features: dict[str, dict], classes, path: Path, seed: int = 0, title: str = "") -> Path:
    """2-D t-SNE of each model's features of held-out windows, coloured by true class."""
    fig, axes = _grid(max(len(features), 1))
    axes = list(axes)
    colours = plt.get_cmap("tab10")
    for ax, (name, entry) in zip(axes, features.items()):
        feats = StandardScaler().fit_transform(np.asarray(entry["features"], float))
        y = np.asarray(entry["y"])
        perplexity = float(min(30, max(2, (len(y) - 1) / 3)))
        emb = TSNE(n_components=2, perplexity=perplexity, init="pca", random_state=seed).fit_transform(feats)
        for c, label in enumerate(classes):
            rows = y == label
            ax.scatter(emb[rows, 0], emb[rows, 1], s=4, alpha=0.6, color=colours(c), label=label)
        ax.set_title(f"{name} ({feats.shape[1]} features)", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    if features:
        axes[0].legend(markerscale=3, fontsize=8)
    fig.suptitle(title or "t-SNE of held-out windows' features", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_sweep(sweep: dict, path: Path, title: str = "") -> Path:
    """Accuracy and single-window inference time per model against the window length."""
    fig, (acc_ax, time_ax) = plt.subplots(1, 2, figsize=(10, 3.8))
    for name, by_window in sweep.items():
        if not by_window:
            continue
        seconds = [v["seconds"] for v in by_window.values()]
        acc_ax.plot(seconds, [v["accuracy"] for v in by_window.values()], "o-", label=name)
        time_ax.plot(seconds, [v["p50_ms"] for v in by_window.values()], "o-", label=name)
    acc_ax.set_xlabel("window length (s)")
    acc_ax.set_ylabel("accuracy (held-out windows)")
    acc_ax.axhline(0.5, color="grey", lw=0.5, ls="--")
    time_ax.set_xlabel("window length (s)")
    time_ax.set_ylabel("inference time, one window (ms, p50)")
    time_ax.set_yscale("log")
    acc_ax.legend(fontsize=8)
    fig.suptitle(title or "window-size sweep", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)
