"""Asset groups ``gotpr build --select`` accepts; no Dagster import, so checking is instant."""

from __future__ import annotations

from gotpr.errors import GotprError

#: ``--select`` word -> Dagster asset group.
GROUPS = {
    "warehouse": "city_warehouse",
    "text": "text",
    "retrieval": "retrieval",
    "evaluation": "evaluation",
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
