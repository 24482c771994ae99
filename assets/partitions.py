"""City partitions: one static partition per configured city."""

from __future__ import annotations

from pathlib import Path

import dagster as dg

from gotpr.cities import load_cities


def city_partitions(cities_file: Path | str | None = None) -> dg.StaticPartitionsDefinition:
    """One partition per city of the shipped file and ``cities_file`` (None: shipped only,
    or ``$GOTPR_CITIES`` when the caller has not resolved it)."""
    return dg.StaticPartitionsDefinition(sorted(load_cities(cities_file)))
