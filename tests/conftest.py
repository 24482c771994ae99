"""Shared fixtures: real OSM extracts from ``$GOTPR_SHARED/osm`` and a scratch warehouse."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

from gotpr import settings

# The test cities, written once per session: test modules pass TEST_CITIES to
# pipelines.definitions.build_definitions (see pipeline_defs below).
TEST_ROOT = Path(tempfile.mkdtemp(prefix="gotpr-tests-"))
_OSM = settings.shared_dir() / "osm"


def _write_test_cities() -> Path:
    kitti = _OSM / "karlsruhe-kitti-0005.osm.bz2"
    truncated = TEST_ROOT / "truncated.osm.bz2"
    if kitti.exists():
        truncated.write_bytes(kitti.read_bytes()[: kitti.stat().st_size // 2])
    path = TEST_ROOT / "cities.toml"
    path.write_text(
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
bbox = [48.4085, 15.6000, 48.4115, 15.6065]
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
    return path


TEST_CITIES = _write_test_cities()


def pipeline_defs(warehouse: Path | None = None, cities_file: Path | None = None):
    """The pipeline's Definitions for the test cities (or ``cities_file``) on ``warehouse``."""
    from pipelines.definitions import build_definitions

    return build_definitions(cities_file or TEST_CITIES, warehouse)


@pytest.fixture(scope="session", autouse=True)
def _run_time_settings():
    """The settings the CLI and the library read when they run, for the whole session: the
    test cities (``gotpr locate kitti`` in-process and in subprocesses), and no Dagster
    instance kept (``gotpr build`` records into .dagster_home/ by default). Nothing reads
    them at import: the definitions of a test come from :func:`pipeline_defs`."""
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


@pytest.fixture()
def warehouse(tmp_path, monkeypatch) -> Path:
    """A fresh, empty warehouse folder set as ``GOTPR_WAREHOUSE`` for the test."""
    root = tmp_path / "warehouse"
    root.mkdir()
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(root))
    return root
