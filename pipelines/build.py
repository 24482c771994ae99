"""``gotpr build`` and ``gotpr evaluate``: materialize one city's assets in-process through Dagster.

One build per city at a time: the build holds the city's lock file and a second
one fails at once naming the holder. Dagster's own log (tens of lines per step,
stacks on failure) goes to a file; a failure comes back as one
:class:`BuildError` naming the step, its error and that file.
"""

from __future__ import annotations

import os
import sys
import time
from contextlib import contextmanager
from pathlib import Path

from assets.groups import GROUPS, parse_select
from gotpr import cancel, settings
from gotpr.cities import get_city
from gotpr.errors import BuildError, BuildInterrupted, ExtractError, WarehouseError
from gotpr.store import generations, locks, warehouse

__all__ = ["GROUPS", "build_city", "run_evaluation", "train_model"]


def dagster_instance():
    import dagster as dg

    # Runs go to the warehouse's instance (settings.dagster_home), the one `dagster dev`
    # opens with the same GOTPR_WAREHOUSE, so a build's materializations, metadata and
    # check results are there when the UI starts.
    home = settings.dagster_home()
    if home is None:
        return dg.DagsterInstance.ephemeral()
    home.mkdir(parents=True, exist_ok=True)
    os.environ["DAGSTER_HOME"] = str(home)
    return dg.DagsterInstance.get()


def check_writable(folder: Path, what: str) -> Path:
    """Create ``folder`` and prove a file can be written there, or say why not."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".write-probe{locks.unique_suffix()}"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise WarehouseError(f"{what} {folder} is not writable: {exc.strerror or exc}") from exc
    return folder


def _log_path(city: str) -> Path:
    folder = settings.log_dir()
    try:
        check_writable(folder, "log folder")
    except WarehouseError:
        import tempfile

        folder = Path(tempfile.gettempdir()) / "gotpr-logs"
        folder.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    return folder / f"build-{city}-{stamp}-{os.getpid()}.log"


@contextmanager
def _output_to(path: Path):
    """Send stdout and stderr to ``path``: the file descriptors (C code, child processes)
    and ``sys.stdout``/``sys.stderr`` (which a caller may have replaced, as pytest does)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = os.dup(1), os.dup(2)
    streams = sys.stdout, sys.stderr
    with open(path, "a", encoding="utf-8", buffering=1) as log:
        os.dup2(log.fileno(), 1)
        os.dup2(log.fileno(), 2)
        sys.stdout = sys.stderr = log
        try:
            yield
        finally:
            log.flush()
            sys.stdout, sys.stderr = streams
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])


def _root_error(info) -> tuple[str, str]:
    """``(class name, message)`` of the innermost cause of a Dagster error."""
    while info is not None and getattr(info, "cause", None) is not None:
        info = info.cause
    if info is None:
        return "Error", "unknown error"
    lines = (info.message or "").strip().splitlines()
    text = lines[0] if lines else info.cls_name or "error"
    # Dagster writes "module.Class: message"; our own errors need no class to be clear.
    head, sep, rest = text.partition(": ")
    if sep and head.rsplit(".", 1)[-1] == info.cls_name:
        text = rest if head.startswith("gotpr.") else f"{info.cls_name}: {rest}"
    return info.cls_name or "Error", text


def _kept(city: str) -> str:
    """What a failed build leaves readers: the generation that stays current."""
    name = generations.current_name(warehouse.root(), city)
    if name is None:
        return "nothing was published (the city has no generation yet)"
    return f"generation {name} stays current"


def _failure(result, city: str, log: Path) -> BuildError:
    failures = [e for e in result.all_events if e.event_type_value == "STEP_FAILURE"]
    if not failures:
        # A stop signal between two steps fails the run, not a step: Dagster records it
        # on the run failure alone ("Execution was interrupted unexpectedly").
        run_errors = [getattr(e.event_specific_data, "error", None)
                      for e in result.all_events if e.is_run_failure]
        if any("Interrupt" in _root_error(info)[0] for info in run_errors if info):
            return BuildInterrupted(f"build of {city!r} interrupted between steps; "
                                    f"{_kept(city)} (Dagster log {log})")
        return BuildError(f"build of {city!r} failed; {_kept(city)}; see the Dagster log {log}")
    event = failures[0]
    cls, message = _root_error(event.event_specific_data.error)
    if "Interrupt" in cls:
        return BuildInterrupted(f"build of {city!r} interrupted in step {event.step_key}; "
                                f"{_kept(city)} (Dagster log {log})")
    return BuildError(f"build of {city!r} failed in step {event.step_key}: {message}; "
                      f"{_kept(city)} (Dagster log {log})")


def build_city(city_name: str, *, cities_file: str | None = None, select: str = "all",
               evaluation: str = "quick"):
    """Materialize the selected asset groups of ``city_name``; returns the Dagster result.

    ``evaluation`` picks the plan of the evaluation group: ``quick`` (default, a
    seeded sample, no GED) or ``full`` (see :class:`gotpr.evaluate.tiers.EvalPlan`).

    Raises
    ------
    GotprError
        An unknown group or city, an unwritable warehouse, a grid over the
        limit, or a city another build holds (:class:`LockedError`).
    BuildError
        A step failed; the message names it, its error and the log file.
    BuildInterrupted
        SIGTERM or SIGINT stopped the build; finished partitions are kept.
    """
    groups = parse_select(select)
    # An unknown city fails here, with the list of known ones.
    city = get_city(city_name, cities_file)
    if not city.is_live and not Path(city.source).is_file():
        # a link whose chain never ends in a file (a loop, or a target that is gone)
        why = ("a symbolic link that leads to no file (a loop or a missing target)"
               if Path(city.source).is_symlink() else "extract not found")
        raise ExtractError(f"city {city_name!r} ({city.origin}): {why}: {city.source}")
    if city.bbox is not None:  # an extract's own bounds are checked when its grid is made
        from gotpr.scene.cells import check_grid

        check_grid(city.bbox, spacing_m=city.spacing_m, n_cells=city.n_cells, city=city.name)
    root = check_writable(warehouse.root(), "warehouse folder (GOTPR_WAREHOUSE)")
    lock = locks.FileLock(warehouse.lock_path(f"build.city={city_name}", root),
                          f"city {city_name!r}", doing="built")
    with lock:
        # A Dagster run (dagster dev, the schedule) may hold the city without this lock.
        generations.check_free(root, city_name)
        for leftover in warehouse.leftovers(root, city=city_name):
            warehouse.remove_path(leftover)
        try:
            result, elapsed, log = _materialize(city_name, groups, evaluation, cities_file,
                                                root)
        finally:  # the run took the city's claim in this process; an unpublished one goes
            generations.release(root, city_name)
    if not result.success:
        raise _failure(result, city_name, log)
    _summary(city_name, elapsed, log)
    return result


def _materialize(city_name: str, groups: list[str], evaluation: str = "quick",
                 cities_file: str | None = None, root: Path | None = None):
    import dagster as dg

    from pipelines.definitions import build_definitions, materialize
    from pipelines.jobs import evaluation_run_config

    # The embedder and the cross-city report are not per city: they are loaded or
    # materialized on their own (``dagster asset materialize --select embedder``).
    selection = (dg.AssetSelection.groups(*(GROUPS[g] for g in groups))
                 - dg.AssetSelection.assets("embedder", "evaluation_report")
                 # the last step of every city run: it publishes the run's generation
                 | dg.AssetSelection.assets("snapshots"))
    log = _log_path(city_name)
    started = time.perf_counter()
    try:
        with _output_to(log), cancel.watching():
            result = materialize(
                build_definitions(cities_file, root),
                selection=selection,
                partition_key=city_name,
                instance=dagster_instance(),
                run_config=evaluation_run_config(evaluation) if "evaluation" in groups else None,
                raise_on_error=False,
            )
    except (KeyboardInterrupt, dg.DagsterExecutionInterruptedError) as exc:
        raise BuildInterrupted(f"build of {city_name!r} interrupted; {_kept(city_name)} "
                               f"(Dagster log {log})") from exc
    return result, time.perf_counter() - started, log


def train_model(*, cities_file: str | None = None, epochs: int = 6, per_cell: int = 1,
                max_cells: int = 2000, seed: int = 0, regions: list[str] | None = None,
                out: Path | None = None) -> Path:
    """Materialize the ``embedder`` asset retrained on the training cities' tables.

    The training cities (role ``train`` or ``both``) must have been built
    (``gotpr build CITY --select warehouse,text``); the checkpoint lands in the
    warehouse (``models/gotpr-embedder.pt``, used by every later ``cell_index`` and
    evaluation) and, with ``out``, is also copied there with its model card.
    ``regions`` picks some of the training cities (default: all of them).

    Raises
    ------
    NotBuiltError
        A training city lacks one of the tables training reads; the message lists the
        builds to run.
    BuildError
        Training failed; the message names the error and the Dagster log.
    """
    from assets.checkpoint_io import CHECKPOINT
    from assets.resources import ModelResource, WarehouseResource
    from gotpr.errors import NotBuiltError
    from gotpr.model.checkpoint import copy_checkpoint
    from gotpr.model.training_data import TRAINING_TABLES
    from pipelines.definitions import build_definitions, materialize

    root = check_writable(warehouse.root(), "warehouse folder (GOTPR_WAREHOUSE)")
    model = ModelResource(train=True, epochs=epochs, per_cell=per_cell, max_cells=max_cells,
                          seed=seed, regions=list(regions or []))
    store = WarehouseResource(root=str(root), cities_file=str(cities_file or ""))
    missing = [c.name for c in store.training_cities(model.regions)
               if not all(warehouse.has_table(t, c.name, root) for t in TRAINING_TABLES)]
    if missing:
        raise NotBuiltError("training cities not built: " + ", ".join(missing) + "; run "
                            + "; ".join(f"gotpr build {c} --select warehouse,text"
                                        for c in missing))
    log = _log_path("embedder")
    with _output_to(log), cancel.watching():
        result = materialize(build_definitions(cities_file, root), selection=["embedder"],
                             instance=dagster_instance(), resources={"model": model},
                             raise_on_error=False)
    if not result.success:
        raise _failure(result, "embedder", log)
    trained = root / CHECKPOINT
    if out is not None:
        copy_checkpoint(trained, out)
    return trained


def run_evaluation(city_name: str, *, mode: str = "full", cities_file: str | None = None,
                   progress: bool = True):
    """Materialize one city's evaluation assets in-process (``gotpr evaluate``); returns
    the Dagster result.

    Dagster's console log is silenced (a failure is raised as itself) so the
    progress bar stays readable; the run's events are in the result (and in
    ``dagster dev`` with DAGSTER_HOME).

    Raises
    ------
    GotprError
        An unknown city or mode, or a city not built up to its cell index
        (:class:`NotBuiltError`, naming what to build).
    """
    from gotpr.errors import GotprError
    from gotpr.evaluate.tiers import EvalPlan
    from gotpr.retrieval.paths import require_cell_index

    get_city(city_name, cities_file)  # an unknown city fails here, with the list of known ones
    EvalPlan.named(mode)  # an unknown mode too, before Dagster starts
    require_cell_index(city_name)
    import dagster as dg

    from pipelines.definitions import build_definitions, materialize
    from pipelines.jobs import EVALUATION_ASSETS, evaluation_run_config

    config = evaluation_run_config(mode, progress)
    config["loggers"] = {"console": {"config": {"log_level": "CRITICAL"}}}
    try:
        return materialize(
            build_definitions(cities_file),
            selection=dg.AssetSelection.assets(*EVALUATION_ASSETS, "snapshots"),
            partition_key=city_name,
            instance=dagster_instance(),
            run_config=config,
            raise_on_error=True,
        )
    except dg.DagsterUserCodeExecutionError as exc:
        # A NotBuiltError inside the step reads best as itself, not as a Dagster trace.
        if isinstance(exc.user_exception, GotprError):
            raise exc.user_exception from None
        raise


def _summary(city: str, elapsed: float, log: Path) -> None:
    import pyarrow.parquet as pq
    from rich.console import Console
    from rich.table import Table
    from rich.text import Text

    gen = generations.current_name(warehouse.root(), city) or "none"
    table = Table(title=f"{city}: built in {elapsed:.1f} s (generation {gen})")
    table.add_column("table")
    table.add_column("rows", justify="right")
    table.add_column("bytes", justify="right")
    for name in warehouse.tables():
        path = warehouse.partition_file(name, city)
        if path.exists():
            rows = pq.ParquetFile(path).metadata.num_rows
            table.add_row(Text(name), f"{rows:,}", f"{path.stat().st_size:,}")
    console = Console(stderr=True)
    console.print(table)
    console.print(f"Dagster log: {log}", soft_wrap=True, markup=False, highlight=False)
