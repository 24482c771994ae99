"""Checks shared by the tests of the hand-written sets' files (a set's README promises)."""

from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd

from gotpr.evaluate import human
from gotpr.scene.geometry import haversine_m

FIELDS = {"id", "region", "lat", "lon", "text", "has_names"}
PREFIX = {"krems": "kr", "helsinki": "he", "andorra": "an", "liechtenstein": "li",
          "bayreuth": "by"}


def capitalised_inside_sentences(text: str) -> list[str]:
    """Words written with a capital that do not start a sentence (names, in these sets)."""
    words = []
    for sentence in re.split(r"(?<=[.!?;])\s+", text):
        words += [w for w in sentence.split()[1:] if w[:1].isupper() and w not in ("I", "I'm")]
    return words


def check_files(folder: Path, *, fields: set[str], id_mark: str) -> None:
    """Each line of each region's file has the fields (and perhaps a ``flaw``), its file's
    region, and an id ``<region prefix>-<id_mark>...``."""
    for path in sorted(folder.glob("*.jsonl")):
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            row = json.loads(line)
            assert fields <= set(row) <= fields | {"flaw"}, (path.name, n)
            assert row["region"] == path.stem, (path.name, n)
            assert row["id"].startswith(f"{PREFIX[path.stem]}-{id_mark}"), (path.name, n)


def check_inside_dev_cities(q: pd.DataFrame, tmp_path: Path) -> None:
    """Every spot lies in the area its dev city is built over (the builds' cities file)."""
    cities = tomllib.loads(human.write_dev_cities(tmp_path / "cities.toml").read_text())
    for region, rows in q.groupby("region"):
        s, w, n, e = cities["cities"][human.DEV_CITY_PREFIX + region]["bbox"]
        inside = rows["lat"].between(s, n) & rows["lon"].between(w, e)
        assert inside.all(), rows.loc[~inside, "id"].tolist()


def check_spots_apart(q: pd.DataFrame, others: pd.DataFrame, *, from_others_m: float,
                      from_own_m: float) -> None:
    """Every spot keeps ``from_others_m`` from the other sets' spots of its region and
    ``from_own_m`` from its own set's."""
    for row in q.itertuples():
        old = others[others["region"] == row.region]
        gap = haversine_m(row.lat, row.lon, old["lat"].to_numpy(), old["lon"].to_numpy())
        assert float(np.min(gap)) >= from_others_m, (row.id, float(np.min(gap)))
        own = q[(q["region"] == row.region) & (q["id"] != row.id)]
        gap = haversine_m(row.lat, row.lon, own["lat"].to_numpy(), own["lon"].to_numpy())
        assert float(np.min(gap)) >= from_own_m, (row.id, float(np.min(gap)))


def readme_counts(folder: Path, n_counts: int) -> dict[str, list[int]]:
    """The README's counts table: region (and ``all``) -> its ``n_counts`` integers."""
    table = {}
    for line in (folder / "README.md").read_text(encoding="utf-8").splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == n_counts + 1 and cells[0] in {*human.DEV_REGIONS, "all"}:
            table[cells[0]] = [int(c) for c in cells[1:]]
    assert set(table) == {*human.DEV_REGIONS, "all"}
    return table
