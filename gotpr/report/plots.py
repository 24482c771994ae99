"""Pictures people would rather look at than tables: cell maps and recall curves."""

from __future__ import annotations

import base64
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

from gotpr.store.atomic import atomic_file  # noqa: E402

_SPLIT_COLOURS = {"train": "#4c72b0", "val": "#dd8452", "test": "#55a868"}


def _save(fig, path: Path) -> Path:
    # Unique per writer: two runs of one city once both wrote ``cells.tmp.png``.
    try:
        with atomic_file(path) as tmp:
            fig.savefig(tmp, dpi=110, bbox_inches="tight", format="png")
    finally:
        plt.close(fig)
    return path


def cell_map(cells: pd.DataFrame, features=None, path: Path | None = None, title: str = "") -> Path:
    """Cells coloured by split over the city's features, as a PNG."""
    fig, ax = plt.subplots(figsize=(7, 7))
    if features is not None and len(features):
        features.plot(ax=ax, color="#bbbbbb", linewidth=0.4, markersize=1)
    for split, colour in _SPLIT_COLOURS.items():
        sub = cells[cells["split"] == split]
        ax.scatter(sub["lon"], sub["lat"], s=8 + sub["n_nodes"] / 2, c=colour,
                   label=f"{split} ({len(sub)})", alpha=0.8, edgecolors="none")
    ax.set_xlabel("lon")
    ax.set_ylabel("lat")
    ax.set_aspect(1 / max(0.05, math.cos(math.radians(float(cells["lat"].mean())))))
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or f"{len(cells)} cells")
    return _save(fig, path)


def recall_curve(recall: pd.DataFrame, path: Path, title: str = "") -> Path:
    """Recall@k lines per method and tier."""
    tiers = sorted(recall["tier"].unique())
    fig, axes = plt.subplots(1, len(tiers), figsize=(4.5 * len(tiers), 3.6), squeeze=False)
    for ax, tier in zip(axes[0], tiers, strict=True):
        sub = recall[recall["tier"] == tier]
        for method, g in sub.groupby("method"):
            g = g.sort_values("k")
            ax.plot(g["k"], g["recall_cell"], marker="o", label=method)
        ax.set_title(f"{title} {tier}".strip())
        ax.set_xlabel("k")
        ax.set_ylabel("recall@k (exact cell)")
        ax.set_ylim(0, 1)
        ax.grid(alpha=0.3)
    axes[0][-1].legend(fontsize=7)
    return _save(fig, path)


#: History keys of a training run drawn as recall curves, and their legend.
_TRAINING_RECALL = {
    "val_recall@1": "val pairs R@1 (vector)", "val_rerank_recall@1": "val pairs R@1 (re-rank)",
    "tune_named_R@10": "dev tune named R@10 (40 m)",
    "tune_name_free_R@10": "dev tune name-free R@10 (40 m)",
    "tune_R@1": "dev tune R@1 (40 m)",
}


def training_curves(history: list[dict], path: Path, title: str = "") -> Path:
    """Loss and validation recall per epoch of a training run (its ``history``), as a PNG.

    Epoch 0, when the history has it, is the model before training (recall only).
    """
    fig, (ax_loss, ax_rec) = plt.subplots(1, 2, figsize=(9, 3.4))
    epochs = [h["epoch"] for h in history]
    losses = [(h["epoch"], h["loss"]) for h in history
              if h.get("loss") is not None and not math.isnan(h["loss"])]
    if losses:
        ax_loss.plot(*zip(*losses, strict=True), marker="o", color="#4c72b0")
    ax_loss.set_xlabel("epoch")
    ax_loss.set_ylabel("training loss")
    ax_loss.grid(alpha=0.3)
    for key, label in _TRAINING_RECALL.items():
        points = [(h["epoch"], h[key]) for h in history
                  if key in h and h[key] is not None and not math.isnan(h[key])]
        if points:
            ax_rec.plot(*zip(*points, strict=True), marker="o", label=label)
    if epochs:
        ax_rec.set_xticks(sorted(set(epochs)))
        ax_loss.set_xticks(sorted(set(epochs)))
    ax_rec.set_xlabel("epoch")
    ax_rec.set_ylabel("recall")
    ax_rec.set_ylim(0, 1)
    ax_rec.grid(alpha=0.3)
    if ax_rec.lines:
        ax_rec.legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def png_markdown(path: Path, alt: str = "plot") -> str:
    """Markdown embedding a PNG as a data URI (shown inline in the Dagster UI)."""
    data = base64.b64encode(Path(path).read_bytes()).decode()
    return f"![{alt}](data:image/png;base64,{data})"


def reliability_diagram(groups: dict[str, pd.DataFrame], path: Path, title: str = "") -> Path:
    """Accuracy against confidence per bin, one panel per group (e.g. tune, check).

    Each value of ``groups`` is :func:`gotpr.evaluate.positions.reliability`'s table
    (``lo, hi, n, mean_confidence, accuracy``); the group's name may carry its ECE.
    """
    fig, axes = plt.subplots(1, len(groups), figsize=(4.2 * len(groups), 4.0), squeeze=False)
    for ax, (name, bins) in zip(axes[0], groups.items(), strict=True):
        filled = bins[bins["n"] > 0]
        width = float((bins["hi"] - bins["lo"]).iloc[0]) if len(bins) else 0.1
        ax.bar(filled["lo"], filled["accuracy"], width=width, align="edge", color="#4c72b0",
               alpha=0.8, edgecolor="white", label="accuracy (within 25 m)")
        ax.plot([0, 1], [0, 1], color="#888888", linestyle="--", linewidth=1,
                label="perfectly calibrated")
        ax.scatter(filled["mean_confidence"], filled["accuracy"], color="#dd8452", s=14,
                   zorder=3, label="bin mean confidence")
        for r in filled.itertuples():
            ax.annotate(str(r.n), (r.lo + width / 2, r.accuracy), ha="center",
                        va="bottom", fontsize=7)
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1.05)
        ax.set_xlabel("confidence (P within 25 m)")
        ax.set_ylabel("share within 25 m")
        ax.set_title(f"{title} {name}".strip(), fontsize=9)
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="upper left")
    return _save(fig, path)
