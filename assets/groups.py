"""The Dagster asset groups: their names, spelled once here and imported by the assets,
jobs, schedules and the Dask location, and the words ``gotpr build --select`` accepts.
No Dagster import, so checking ``--select`` is instant."""

from __future__ import annotations

from gotpr.errors import GotprError

#: OSM features, cells and scene graphs (steps 1-3).
WAREHOUSE_GROUP = "city_warehouse"
#: Generated descriptions and their parsed text graphs (steps 4-5).
TEXT_GROUP = "text"
#: Label vectors, the embedder and the per-city cell index (steps 6-8).
RETRIEVAL_GROUP = "retrieval"
#: Recall, timings and sizes per city, the human dev recall and the cross-city report.
EVALUATION_GROUP = "evaluation"

#: ``--select`` word -> Dagster asset group.
GROUPS = {
    "warehouse": WAREHOUSE_GROUP,
    "text": TEXT_GROUP,
    "retrieval": RETRIEVAL_GROUP,
    "evaluation": EVALUATION_GROUP,
}


def parse_select(select: str) -> list[str]:
    """The groups named by ``select`` ("all" or a comma-separated list), checked.

    Raises
    ------
    GotprError
        Naming the unknown words and the valid ones.
    """
    if select.strip() == "all":
        return list(GROUPS)
    groups = [g.strip() for g in select.split(",") if g.strip()]
    unknown = [g for g in groups if g not in GROUPS]
    if unknown or not groups:
        raise GotprError(f"--select: unknown group(s) {', '.join(map(repr, unknown)) or '(none)'}"
                         f"; choose all or from {', '.join(GROUPS)} (comma separated)")
    return groups
