"""Where a city's generations lie and what one holds: the layout's names, the current
generation, the published and staging folders (:mod:`gotpr.store.generations`)."""

from __future__ import annotations

import json
import re
from pathlib import Path

from gotpr.errors import WarehouseError

CURRENT = "CURRENT"
CLAIM = "BUILD.json"
MANIFEST = "MANIFEST.json"
TABLES_DIR = "tables"
INDEX_DIR = "cell_index"
PART = "part-0.parquet"
#: Folder of a city holding one lock file per generation that readers hold (:func:`hold`).
HOLDS_DIR = "holds"
#: The tables of a refresh whose superseded versions stay queryable (``<table>_history``).
HISTORY_TABLES: tuple[str, ...] = (
    "osm_features", "cells", "scene_nodes", "scene_edges", "scene_node_terms",
    "scene_node_geoms",
)

#: A published generation's folder name, and a build's staging folder name.
GEN = re.compile(r"^gen-(\d{6})$")
STAGING = re.compile(r"^\.gen-(\d{6})\.staging-([0-9A-Za-z-]+)$")
#: City names that can be folder names: no separators, no ``..``.
CITY_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")


def check_city_name(city: str) -> str:
    """``city`` when it is a plain name; a :class:`WarehouseError` for ``../x`` and the like."""
    if not isinstance(city, str) or not CITY_NAME.match(city) or ".." in city:
        raise WarehouseError(f"not a city name: {city!r} (letters, digits, '_', '-', '.')")
    return city


def city_root(base: Path, city: str) -> Path:
    return Path(base) / "cities" / check_city_name(city)


def generation_number(folder: Path) -> int | None:
    match = GEN.match(folder.name) or STAGING.match(folder.name)
    return int(match[1]) if match else None


def current(base: Path, city: str) -> Path | None:
    """The published generation ``CURRENT`` names, or None (never built, or it is gone)."""
    folder = city_root(base, city)
    try:
        name = (folder / CURRENT).read_text(encoding="utf-8").strip()
    except FileNotFoundError:
        return None
    if not GEN.match(name):
        return None
    gen = folder / name
    return gen if gen.is_dir() else None


def current_name(base: Path, city: str) -> str | None:
    """What ``CURRENT`` says, whether or not that folder exists."""
    try:
        return (city_root(base, city) / CURRENT).read_text(encoding="utf-8").strip() or None
    except FileNotFoundError:
        return None


def cities(base: Path) -> list[str]:
    """Cities with a current generation."""
    top = Path(base) / "cities"
    if not top.is_dir():
        return []
    return sorted(p.name for p in top.iterdir()
                  if p.is_dir() and CITY_NAME.match(p.name) and current(base, p.name))


def generations(base: Path, city: str) -> list[Path]:
    """Published generation folders of ``city``, oldest first."""
    folder = city_root(base, city)
    if not folder.is_dir():
        return []
    return sorted((p for p in folder.iterdir() if GEN.match(p.name) and p.is_dir()),
                  key=lambda p: p.name)


def stagings(base: Path, city: str) -> list[Path]:
    folder = city_root(base, city)
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if STAGING.match(p.name))


def published_path(path: Path) -> Path:
    """Where a file written in a staging generation lies once the generation is published
    (``.gen-000008.staging-<run>/x`` -> ``gen-000008/x``); other paths unchanged."""
    parts = list(Path(path).parts)
    for i, part in enumerate(parts):
        match = STAGING.match(part)
        if match:
            parts[i] = f"gen-{match[1]}"
    return Path(*parts)


def read_manifest(gen: Path) -> dict:
    try:
        return json.loads((Path(gen) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
