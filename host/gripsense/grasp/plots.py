"""Loss curves like the paper's Fig. 7/8 (matplotlib, Agg, imported only when plotting)."""

from __future__ import annotations

from pathlib import Path


def plot_loss_curves(curves: dict, path: str | Path, title: str, panels: dict | None = None) -> Path:
    """One line per run (label -> history list of {epoch, train_loss}); with `panels`
    (panel title -> labels) one subplot per panel, as Fig. 7(a)/(b)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = panels or {title: list(curves)}
    fig, axes = plt.subplots(1, len(panels), figsize=(5.5 * len(panels), 4), squeeze=False)
    for ax, (panel, labels) in zip(axes[0], panels.items()):
        for label in labels:
            history = curves[label]
            ax.plot([h["epoch"] for h in history], [h["train_loss"] for h in history], label=label)
        ax.set_title(panel)
        ax.set_xlabel("epoch")
        ax.set_ylabel("training loss (Euclidean: distance, geodesic: rad)")
        ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
