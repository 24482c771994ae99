"""Shared fixtures: real OSM extracts from ``$GOTPR_SHARED/osm`` and a scratch warehouse."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from gotpr import settings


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
