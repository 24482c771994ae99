"""The IO manager that owns the embedder checkpoint of a warehouse.

The ``embedder`` asset returns a :class:`~gotpr.model.embedder.Trained` model (a fresh
training run) or the :class:`~pathlib.Path` of an existing checkpoint (the committed
default, or one named by ``ModelResource.checkpoint``). Either way the checkpoint the
pipeline uses lands at ``<root>/models/gotpr-embedder.pt`` with its model card beside
it, written aside and renamed, and every asset downstream (``cell_index``,
``evaluation``, ``human_dev_recall``) loads that path, so the index and the
evaluation always use the model that the ``embedder`` asset produced.
"""

from __future__ import annotations

from pathlib import Path

import dagster as dg

from assets.io_manager import warehouse_root
from gotpr.model.checkpoint import copy_checkpoint
from gotpr.model.embedder import Trained, save_trained
from gotpr.report.plots import png_markdown, training_curves
from gotpr.retrieval.paths import checkpoint_path

#: Resource key of :class:`CheckpointIOManager`.
CHECKPOINT_IO = "checkpoint_io_manager"

#: The checkpoint's place in a warehouse; its model card is the same name with ``.md``.
CHECKPOINT = Path("models") / "gotpr-embedder.pt"


class CheckpointIOManager(dg.ConfigurableIOManager):
    """The ``embedder`` output <-> ``<root>/models/gotpr-embedder.pt``."""

    root: str = ""

    def path(self) -> Path:
        return warehouse_root(self.root) / CHECKPOINT

    def handle_output(self, context: dg.OutputContext, obj: Trained | Path) -> None:
        out = self.path()
        extra = {}
        if isinstance(obj, Trained):
            out.parent.mkdir(parents=True, exist_ok=True)
            history = obj.meta.get("history", [])
            curves = training_curves(history, out.with_suffix(".png"), title="embedder training")
            save_trained(obj, out, curves=curves.name)
            extra = {
                "training_curves": dg.MetadataValue.md(png_markdown(curves, "training curves")),
                "history": dg.MetadataValue.json(history),
            }
        else:
            copy_checkpoint(obj, out)
        card = out.with_suffix(".md")
        context.add_output_metadata({
            "checkpoint": dg.MetadataValue.path(str(out)),
            "bytes": out.stat().st_size,
            "model_card": dg.MetadataValue.md(card.read_text(encoding="utf-8")
                                              if card.exists() else "(none)"),
            **extra,
        })

    def load_input(self, context: dg.InputContext) -> Path:
        out = self.path()
        if not out.exists():
            context.log.warning(f"no checkpoint at {out}; using the committed {checkpoint_path()}")
        return resolved_checkpoint(warehouse_root(self.root))


def resolved_checkpoint(root: Path) -> Path:
    """The checkpoint a warehouse's indexes are built with: its own, else the committed
    one (a warehouse built before the embedder asset ran, or by a selection without it,
    uses the committed checkpoint, as the embedder asset would by default)."""
    own = Path(root) / CHECKPOINT
    return own if own.exists() else checkpoint_path()
