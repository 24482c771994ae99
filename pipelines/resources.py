"""Dagster resources: where the warehouse is, which cities exist, how to reach Overpass."""


from pathlib import Path

import dagster as dg

from gotpr import settings
from gotpr.cities import City, get_city


class WarehouseResource(dg.ConfigurableResource):
    """Warehouse root and cities file; empty strings fall back to the environment."""

    root: str = ""
    cities_file: str = ""

    def path(self) -> Path:
        return Path(self.root).resolve() if self.root else settings.warehouse_dir()

    def city(self, name: str) -> City:
        return get_city(name, self.cities_file or None)


class OverpassResource(dg.ConfigurableResource):
    """Live OSM through osmnx; responses cached under the warehouse."""

    endpoint: str = ""
    max_retries: int = 3
    backoff_s: float = 2.0
    timeout_s: float = 180.0


class ModelResource(dg.ConfigurableResource):
    """Embedder: load the committed checkpoint (default) or train a new one."""

    checkpoint: str = ""  # empty: models/gotpr-embedder.pt
    train: bool = False
    epochs: int = 0  # 0: the default of gotpr.model.embedder.train_default
    seed: int = 0


class TextResource(dg.ConfigurableResource):
    """Description generation settings."""

    per_cell: int = 3
    seed: int = 0


class HumanSetResource(dg.ConfigurableResource):
    """Hand-written descriptions to evaluate on: a ``.jsonl`` file or a folder of them."""

    path: str = ""  # empty: the development set in bench/data/human_dev/
