"""Shared fixtures: real OSM extracts from ``$GOTPR_SHARED/osm`` and a scratch warehouse."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

from gotpr import settings

# Dagster's city partitions are read from GOTPR_CITIES when pipelines is imported,
# so the test cities file must exist before any test module imports it.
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
os.environ["GOTPR_CITIES"] = str(TEST_CITIES)
# `gotpr build` records into .dagster_home/ by default; tests keep nothing unless they set
# DAGSTER_HOME themselves (subprocesses inherit this).
os.environ["GOTPR_DAGSTER_EPHEMERAL"] = "1"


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
