"""Checkpoint I/O of :class:`gotpr.model.modules.GraphEmbedder` (format ``gotpr-embedder/1``).

A checkpoint is a ``torch.save`` of a plain dict ``{"format", "config",
"state_dict", "meta"}`` (no pickled classes), so it loads with
``weights_only=True``; ``models/gotpr-embedder.pt`` is one.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import torch

from gotpr.errors import CheckpointError
from gotpr.model.modules import GraphEmbedder, ModelConfig
from gotpr.store.atomic import atomic_file

_CHECKPOINT_FORMAT = "gotpr-embedder/1"

_META_SCALARS = (str, int, float, bool, type(None))


def _check_meta(value, where: str = "meta") -> None:
    if isinstance(value, _META_SCALARS):
        return
    if isinstance(value, dict):
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"{where}: keys must be str, got {type(k).__name__}")
            _check_meta(v, f"{where}[{k!r}]")
        return
    if isinstance(value, list | tuple):
        for i, v in enumerate(value):
            _check_meta(v, f"{where}[{i}]")
        return
    raise TypeError(f"{where}: {type(value).__name__} cannot go in a weights-only checkpoint")


def save_checkpoint(
    model: GraphEmbedder, path: str | os.PathLike, meta: dict | None = None
) -> Path:
    """Write state dict, config and ``meta`` to ``path`` atomically.

    ``meta`` may hold only str/int/float/bool/None, lists, tuples and
    str-keyed dicts, so that the file loads with ``weights_only=True``.
    """
    meta = dict(meta or {})
    _check_meta(meta)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "format": _CHECKPOINT_FORMAT,
        "config": model.config.to_dict(),
        "state_dict": {k: v.detach().cpu().clone() for k, v in model.state_dict().items()},
        "meta": meta,
    }
    with atomic_file(path) as tmp:
        torch.save(payload, tmp)
    return path


def load_checkpoint(
    path: str | os.PathLike, *, in_dim: int | None = None
) -> tuple[GraphEmbedder, dict]:
    """Load a checkpoint written by :func:`save_checkpoint` (weights only).

    Parameters
    ----------
    path
        Checkpoint file.
    in_dim
        If given, the label-vector width the caller will feed; a checkpoint
        trained on another width is refused.

    Returns
    -------
    model, meta
        The model in eval mode and the stored metadata.

    Raises
    ------
    CheckpointError
        If the file is missing, unreadable or corrupt, not a gotpr embedder
        checkpoint, or its weights do not fit its configuration.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint not found: {path}")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # noqa: BLE001 - any failure to unpickle means a bad file
        raise CheckpointError(f"checkpoint {path} is corrupt or not a torch file: {exc}") from exc
    if not isinstance(payload, dict) or payload.get("format") != _CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path} is not a {_CHECKPOINT_FORMAT} checkpoint")
    for key in ("config", "state_dict", "meta"):
        if key not in payload:
            raise CheckpointError(f"checkpoint {path} lacks {key!r}")
    try:
        config = ModelConfig.from_dict(payload["config"])
        model = GraphEmbedder(config)
    except (TypeError, ValueError) as exc:
        raise CheckpointError(f"checkpoint {path} has an invalid config: {exc}") from exc
    if in_dim is not None and config.in_dim != in_dim:
        raise CheckpointError(
            f"checkpoint {path} expects {config.in_dim}-d label vectors, caller has {in_dim}-d"
        )
    try:
        model.load_state_dict(payload["state_dict"], strict=True)
    except (RuntimeError, TypeError, AttributeError) as exc:
        raise CheckpointError(f"checkpoint {path} does not fit its model config: {exc}") from exc
    model.eval()
    return model, payload["meta"]


def copy_checkpoint(source: str | os.PathLike, target: str | os.PathLike) -> Path:
    """Copy a checkpoint, its model card and its training curves (same name, ``.md`` and
    ``.png``, if present) atomically."""
    source, target = Path(source), Path(target)
    for suffix in (".pt", ".md", ".png"):
        src, dst = source.with_suffix(suffix), target.with_suffix(suffix)
        if src.exists() and src.resolve() != dst.resolve():
            with atomic_file(dst) as tmp:
                shutil.copyfile(src, tmp)
    return target
