"""Dagster resources: where the warehouse is, which cities exist, how to reach Overpass."""


from pathlib import Path

import dagster as dg
from pydantic import PrivateAttr

from gotpr import settings
from gotpr.cities import City, get_city, load_cities, training_cities
from gotpr.errors import CityConfigError, WarehouseError
from gotpr.store import generations

#: The asset that publishes a city's generation; every run that writes a city includes it.
PUBLISH_ASSET = "snapshots"


def run_city(context) -> str | None:
    """The city partition of the run a resource is set up for (None: no single city)."""
    try:
        run = context.run
    except Exception:  # noqa: BLE001  a context built outside any run has none
        return None
    return run.tags.get("dagster/partition") if run is not None else None


def _run_steps(instance, run) -> set[str] | None:
    """The step keys a run executes, or None when the run does not say."""
    if run.step_keys_to_execute is not None:
        return set(run.step_keys_to_execute)
    if instance is None or not run.execution_plan_snapshot_id:
        return None
    plan = instance.get_execution_plan_snapshot(run.execution_plan_snapshot_id)
    return {step.key for step in plan.steps} if plan is not None else None


def join_build(context, root: Path) -> str | None:
    """Take part in the run's build of its city (see :func:`gotpr.store.generations.join`):
    the city's lock, taken inside the pipeline whichever way the run started (``gotpr
    build``, ``dagster dev``, ``dagster asset materialize``, the schedule, Dask).
    Returns the city joined, or None for a run of no single city."""
    city = run_city(context)
    if not city:
        return None
    run = context.run
    steps = _run_steps(context.instance, run)
    if steps is not None and PUBLISH_ASSET not in steps:
        raise WarehouseError(
            f"a run that writes city {city!r} must include the {PUBLISH_ASSET!r} asset, which "
            f"publishes what it built (add it to the selection)")
    generations.join(root, city, run.run_id, instance=context.instance)
    return city


class WarehouseResource(dg.ConfigurableResource):
    """Warehouse root and cities file; empty strings fall back to the environment."""

    root: str = ""
    cities_file: str = ""
    _joined: str | None = PrivateAttr(default=None)

    def path(self) -> Path:
        return Path(self.root).resolve() if self.root else settings.warehouse_dir()

    def setup_for_execution(self, context: dg.InitResourceContext) -> None:
        self._joined = join_build(context, self.path())

    def teardown_after_execution(self, context: dg.InitResourceContext) -> None:
        if self._joined:
            generations.leave(self.path(), self._joined)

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
    lr: float = 0.0  # 0: the default of gotpr.model.train.train_embedder
    # Recall on the hand-written set's tune half each epoch, in the cities named here
    # (empty: the development cities dev_<region>, where built in the warehouse).
    tune_recall: bool = True
    tune_cities: list[str] = []


class TextResource(dg.ConfigurableResource):
    """Description generation settings."""

    per_cell: int = 3
    seed: int = 0


class HumanSetResource(dg.ConfigurableResource):
    """Hand-written descriptions to evaluate on: a ``.jsonl`` file or a folder of them."""

    path: str = ""  # empty: the development set in bench/data/human_dev/
