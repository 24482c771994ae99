"""Where a city's query-side files live in the warehouse, and the embedder checkpoint."""

from __future__ import annotations

from pathlib import Path

from gotpr import settings
from gotpr.errors import NotBuiltError
from gotpr.store import generations, warehouse

_DEFAULT_CHECKPOINT = "gotpr-embedder.pt"


def label_vectors_path(city: str, root: Path | None = None) -> Path:
    return warehouse.partition_file("label_vectors", city, root)


def index_dir(city: str, root: Path | None = None) -> Path:
    """The cell index folder in the city's generation (legacy: under ``artifacts/``)."""
    base = warehouse.root(root)
    gen = generations.resolve(base, city)
    if gen is None:
        return base / "artifacts" / generations.check_city_name(city) / "cell_index"
    return gen / generations.INDEX_DIR


def require_cell_index(city: str, root: Path | None = None) -> Path:
    """The folder of ``city``'s cell index, or a :class:`NotBuiltError` naming what to build."""
    directory = index_dir(city, root)
    if not directory.exists():
        raise NotBuiltError(
            f"city {city!r} has no cell index at {directory}; materialize the "
            f"'cell_index' asset for {city!r} (gotpr build {city})")
    return directory


def index_checkpoint(directory: Path) -> str | None:
    """The checkpoint a cell index was built with (queries must be embedded with the same
    model), or None for an index that does not record it (the committed default)."""
    from gotpr.retrieval.index import read_meta

    return read_meta(directory).get("built_with", {}).get("checkpoint")


def index_term_weight(directory: Path) -> float:
    """The node-feature term weight of the model a cell index was built with (0: label
    features, version 1; an index that does not record it was built with version 1)."""
    from gotpr.retrieval.index import read_meta

    return float(read_meta(directory).get("built_with", {}).get("term_weight", 0.0))


def checkpoint_path(name: str | None = None) -> Path:
    path = Path(name) if name else settings.models_dir() / _DEFAULT_CHECKPOINT
    return path if path.is_absolute() or path.exists() else settings.models_dir() / path
