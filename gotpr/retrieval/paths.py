"""Where a city's query-side files live in the warehouse, and the embedder checkpoint."""

from __future__ import annotations

import hashlib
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


def checkpoint_record(path: Path) -> str:
    """How an index records the checkpoint it was built with: a checkpoint of the models
    folder by its name there (the index then follows the checkout when it moves or is
    cloned again), any other by its absolute path."""
    path = path.resolve()
    models = settings.models_dir()
    return path.name if path.parent == models else str(path)


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return "sha256:" + digest.hexdigest()


def recorded_checkpoint(directory: Path) -> Path | None:
    """The checkpoint a cell index records, where it is now; None when it records none.

    An index built before the record was relative names the absolute path of the models
    folder it was built from; when that folder is gone (a removed worktree, a moved
    checkout) the file of the same name in this installation's models folder stands in,
    if its content is the recorded one (or no content hash was recorded).

    Raises
    ------
    NotBuiltError
        The recorded checkpoint is nowhere, or the stand-in is another model.
    """
    from gotpr.retrieval.index import read_meta

    built_with = read_meta(directory).get("built_with", {})
    name = built_with.get("checkpoint")
    if name is None:
        return None
    # a bare name is one of the models folder (checkpoint_record), never a file of the
    # working directory
    path = Path(name) if Path(name).is_absolute() else settings.models_dir() / name
    digest = built_with.get("checkpoint_sha256")
    if not path.exists():
        here = settings.models_dir() / Path(name).name
        if here.exists() and (digest is None or file_sha256(here) == digest):
            return here
        raise NotBuiltError(
            f"the cell index at {directory} was built with the checkpoint {name}, which is "
            f"not there (nor the same model in {settings.models_dir()}); rebuild the index "
            "(gotpr build CITY) or pass the checkpoint it was built with")
    return path
