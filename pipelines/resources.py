"""Dagster resources: where the warehouse is, which cities exist, how to reach Overpass."""


from pathlib import Path

import dagster as dg

from gotpr import settings
from gotpr.cities import City, get_city, load_cities, training_cities
from gotpr.errors import CityConfigError


class WarehouseResource(dg.ConfigurableResource):
    """Warehouse root and cities file; empty strings fall back to the environment."""

    root: str = ""
    cities_file: str = ""

    def path(self) -> Path:
        return Path(self.root).resolve() if self.root else settings.warehouse_dir()

    def city(self, name: str) -> City:
        return get_city(name, self.cities_file or None)

    def training_cities(self, names: list[str] | None = None) -> list[City]:
        """The cities whose role (train or both) makes them training regions, or those of
        them called ``names``; a name that is not a training city is a CityConfigError."""
        cities = training_cities(load_cities(self.cities_file or None))
        if not names:
            return cities
        known = {c.name: c for c in cities}
        unknown = [n for n in names if n not in known]
        if unknown:
            raise CityConfigError(f"not a training city (role train or both): "
                                  f"{', '.join(unknown)}; training cities: "
                                  f"{', '.join(known) or '(none)'}")
        return [known[n] for n in names]


class OverpassResource(dg.ConfigurableResource):
    """Live OSM through osmnx; responses cached under the warehouse."""

    endpoint: str = ""
    max_retries: int = 3
    backoff_s: float = 2.0
    timeout_s: float = 180.0


class ModelResource(dg.ConfigurableResource):
    """Embedder: load the committed checkpoint (default) or train a new one."""

    checkpoint: str = ""  # empty: models/gotpr-embedder.pt
    train: bool = False  # train on the training cities' train/val cells
    epochs: int = 0  # 0: the default of gotpr.model.embedder.train_from_pairs
    per_cell: int = 1  # descriptions per cell and tier used for training
    max_cells: int = 2000  # train/val cells sampled per training city
    regions: list[str] = []  # training cities to use; empty: every city of role train/both
    seed: int = 0


class TextResource(dg.ConfigurableResource):
    """Description generation settings."""

    per_cell: int = 3
    seed: int = 0


class HumanSetResource(dg.ConfigurableResource):
    """Hand-written descriptions to evaluate on: a ``.jsonl`` file or a folder of them."""

    path: str = ""  # empty: the development set in bench/data/human_dev/
