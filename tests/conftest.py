"""Shared fixtures: real OSM extracts from ``$GOTPR_SHARED/osm``, the test cities, scratch
warehouses and one built KITTI warehouse for the whole session.

Nothing is written at import: the test cities file is written by :func:`pytest_configure`
(before collection, so test modules may name :data:`TEST_CITIES`) and removed at the end.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from pathlib import Path
from typing import NamedTuple

import pytest

from gotpr import settings

#: Where the session's test cities live; written by pytest_configure, not at import.
TEST_ROOT = Path(tempfile.gettempdir()) / f"gotpr-tests-{os.getpid()}"
#: The test cities: test modules pass it to pipelines.definitions.build_definitions
#: (see pipeline_defs below); subprocesses find it through GOTPR_CITIES.
TEST_CITIES = TEST_ROOT / "cities.toml"
_OSM = settings.shared_dir() / "osm"
#: A few blocks of Krems (``krems.osm.gz``), small enough to build in a test.
KREMS_BBOX = (48.4085, 15.6000, 48.4115, 15.6065)


def _write_test_cities() -> Path:
    TEST_ROOT.mkdir(parents=True, exist_ok=True)
    kitti = _OSM / "karlsruhe-kitti-0005.osm.bz2"
    truncated = TEST_ROOT / "truncated.osm.bz2"
    if kitti.exists():
        truncated.write_bytes(kitti.read_bytes()[: kitti.stat().st_size // 2])
    TEST_CITIES.write_text(
        f"""
[cities.kitti]
source = "{kitti}"
spacing_m = 50

[cities.sydney_cbd]
source = "{_OSM / 'sydney-cbd.osm.bz2'}"
spacing_m = 50

[cities.toronto_downtown]
source = "{_OSM / 'toronto-downtown.osm.bz2'}"
spacing_m = 50

[cities.krems_dev]
source = "{_OSM / 'krems.osm.gz'}"
bbox = {list(KREMS_BBOX)}
spacing_m = 50

[cities.kitti_empty]
source = "{kitti}"
bbox = [49.0300, 8.4500, 49.0310, 8.4510]
spacing_m = 50

[cities.broken]
source = "{truncated}"
spacing_m = 50
""",
        encoding="utf-8",
    )
    return TEST_CITIES


def pytest_configure(config):
    _restore_stop_signals()
    _write_test_cities()


def _restore_stop_signals() -> None:
    """SIGINT and SIGTERM as an interactive shell would give them, whoever started pytest.

    A background job of a non-interactive shell starts with both ignored, and every child
    inherits that: Dask workers, the ``tail`` processes Dagster mirrors step logs with
    (which then outlive their step, each teardown waiting out its timeout) and the CLI
    processes the signal tests send signals to.
    """
    import signal

    if signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if signal.getsignal(signal.SIGTERM) == signal.SIG_IGN:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def pytest_unconfigure(config):
    shutil.rmtree(TEST_ROOT, ignore_errors=True)


def pipeline_defs(warehouse: Path | None = None, cities_file: Path | None = None):
    """The pipeline's Definitions for the test cities (or ``cities_file``) on ``warehouse``."""
    from pipelines.definitions import build_definitions

    return build_definitions(cities_file or TEST_CITIES, warehouse)


@pytest.fixture(scope="session", autouse=True)
def _run_time_settings():
    """The settings the CLI and the library read when they run, for the whole session: the
    test cities (``gotpr locate kitti`` in-process and in subprocesses), and no Dagster
    instance kept (``gotpr build`` records into the warehouse's dagster_home/ by default).
    Nothing reads them at import: the definitions of a test come from
    :func:`pipeline_defs`."""
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("GOTPR_CITIES", str(TEST_CITIES))
        patch.setenv("GOTPR_DAGSTER_EPHEMERAL", "1")
        yield


def _shared_file(relative: str) -> Path:
    path = settings.shared_dir() / relative
    if not path.exists():
        if os.environ.get("GOTPR_REQUIRE_SHARED") == "1":
            pytest.fail(f"shared data file missing: {path} (GOTPR_REQUIRE_SHARED=1)")
        pytest.skip(f"shared data file missing: {path}")
    return path


@pytest.fixture(scope="session")
def shared_osm():
    """Return a function mapping an extract name (``"krems.osm.gz"``) to its path."""
    return lambda name: _shared_file(f"osm/{name}")


class Region(NamedTuple):
    """A one-city pipeline of its own: its warehouse, cities file and Definitions."""

    root: Path
    cities: Path
    defs: object


def krems_region(base: Path, city: str, *, role: str) -> Region:
    """The pipeline of one test city ``city``, the :data:`KREMS_BBOX` blocks of Krems with
    ``role`` (``train``, ``both``), under the empty folder ``base`` (nothing built yet)."""
    cities = base / "cities.toml"
    cities.write_text(f"""
[cities.{city}]
source = "{_shared_file('osm/krems.osm.gz')}"
bbox = {list(KREMS_BBOX)}
spacing_m = 50
role = "{role}"
""", encoding="utf-8")
    root = base / "wh"
    return Region(root, cities, pipeline_defs(root, cities))


@pytest.fixture()
def warehouse(tmp_path, monkeypatch) -> Path:
    """A fresh, empty warehouse folder set as ``GOTPR_WAREHOUSE`` for the test."""
    root = tmp_path / "warehouse"
    root.mkdir()
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(root))
    return root


class Built(NamedTuple):
    """A warehouse built through Dagster: its root and the in-process run's result."""

    root: Path
    result: object


@pytest.fixture(scope="session")
def kitti_built(tmp_path_factory) -> Built:
    """The KITTI patch built once for the session through Dagster with the pipeline's real
    resources: every per-city asset (warehouse, text, retrieval, quick evaluation, human dev
    recall) but the cross-city report, one description per cell and tier.

    READ-ONLY: tests that write (a table, an index file, an evaluation) take
    :func:`kitti_copy` instead.
    """
    _shared_file("osm/karlsruhe-kitti-0005.osm.bz2")
    import dagster as dg

    from assets.resources import TextResource
    from pipelines.definitions import materialize

    root = tmp_path_factory.mktemp("kitti_wh")
    result = materialize(
        pipeline_defs(root),
        dg.AssetSelection.all() - dg.AssetSelection.assets("evaluation_report"),
        partition_key="kitti", resources={"text": TextResource(per_cell=1)},
    )
    assert result.success
    return Built(root, result)


@pytest.fixture(scope="session")
def krems_dev_built(tmp_path_factory) -> Built:
    """The small ``krems_dev`` test city built once for the session through Dagster, with its
    ``human_dev_recall`` asset (the hand-written set's recall and the simulated caller's
    asking in its metadata) and the committed embedder. READ-ONLY."""
    import dagster as dg

    from pipelines.definitions import materialize

    _shared_file("osm/krems.osm.gz")
    root = tmp_path_factory.mktemp("krems_dev_wh")
    selection = (dg.AssetSelection.groups("city_warehouse", "retrieval")
                 | dg.AssetSelection.assets("human_dev_recall")) - dg.AssetSelection.assets(
        "embedder")
    result = materialize(pipeline_defs(root), selection, partition_key="krems_dev")
    assert result.success
    return Built(root, result)


@pytest.fixture()
def kitti_copy(kitti_built, tmp_path) -> Path:
    """A private copy of :func:`kitti_built`'s warehouse, for a test that writes into it."""
    copy = tmp_path / "kitti_wh"
    shutil.copytree(kitti_built.root, copy)
    return copy


def geoms_table(shapes, lat0: float, lon0: float):
    """A ``scene_node_geoms`` table (Arrow) of ``(kind, shape)`` pairs, each shape given in
    metres east/north of ``(lat0, lon0)``; osm ids 1, 2, ... in order."""
    import numpy as np
    import pandas as pd
    import pyarrow as pa
    import shapely

    from gotpr.position.geoms import TABLE, coordinate_lists
    from gotpr.scene.geometry import offset_latlon
    from gotpr.store import schema

    shapes = list(shapes)

    def to_lonlat(xy):
        out = [offset_latlon(lat0, lon0, float(x), float(y)) for x, y in xy]
        return np.array([[lon, lat] for lat, lon in out])

    geoms = np.array([shapely.transform(g, to_lonlat) for _, g in shapes])
    kinds = np.array([k for k, _ in shapes], dtype=object)
    coords, parts = coordinate_lists(geoms, kinds == "polygon")
    frame = pd.DataFrame({"city": "hand", "osm_type": "way",
                          "osm_id": np.arange(1, len(geoms) + 1), "kind": kinds,
                          "geometry": shapely.to_wkb(geoms), "coords": coords, "parts": parts})
    return pa.Table.from_pandas(frame, schema=schema.TABLES[TABLE], preserve_index=False)
