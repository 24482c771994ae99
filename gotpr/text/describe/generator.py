"""Seeded English descriptions of cells, with their ground truth.

Three tiers (see docs/design.md, *Evaluation protocol*):

``paper``
    The authors' protocol: up to ``n_objects`` nodes of the cell's own graph,
    one template sentence per edge of a spanning set ("The parking is north of
    the school."), map labels verbatim. Query point = cell point.
``jittered``
    What the authors' code really did: the scene seen from a point moved up to
    10 m off the cell point, features within 25 m, edges under 25 m, same
    templates.
``paraphrased``
    Jittered, then written as a person would: everyday words from
    :mod:`gotpr.text.describe.lexicon`, names about half the time (street names in
    the spellings people type), 1-2 objects left out, about one relation in
    ten pointing the wrong way, varied sentence shapes, and observer-centric
    phrases ("to my north there is a car park", "I'm standing next to a
    chemist").

Ground truth holds what the text *says*: ``truth_nodes`` lists each mentioned
node as ``{"id", "label", "surface", "osm_type", "osm_id"}`` (``id`` is the
node id of the described scene: the cell's node id for ``paper``, the view's
for the jittered tiers; ``osm_type``/``osm_id`` link both to the map), and
``truth_edges`` lists ``{"src", "dst", "relation", "correct"}`` where the edge
reads "src is <relation> of dst", ``-1`` is the observer, and ``correct`` is
False only for a direction written wrong on purpose.

Every row draws from its own generator seeded by :func:`row_seed`, so a row
depends only on (seed, city, cell, tier, k) and the scene, never on which other
cells or tiers were generated with it.

This module draws the rows (seeds, tiers, the table); what it writes with are private
modules beside it: ``_scene`` (the objects seen from the query point, the spanning
forest), ``_truth`` (what a text states), ``_phrases`` (noun phrases),
``_templates`` (the template tiers' text), ``_sentences`` (the paraphrased tier's
sentence shapes and writer) and ``_paraphrase`` (the paraphrased tier).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence

import numpy as np
import pandas as pd

from gotpr.errors import EmptyAreaError
from gotpr.store.schema import DESCRIPTIONS
from gotpr.text.describe._paraphrase import paraphrased_description
from gotpr.text.describe._scene import (
    DescribeError,
    SceneObject,
    ViewFn,
    choose,
    jitter_point,
    scene_objects,
    visible_objects,
)
from gotpr.text.describe._templates import template_description

TIERS: tuple[str, ...] = ("paper", "jittered", "paraphrased")

#: Edge threshold of the scene seen from a jittered point (authors: 25 m).
_VIEW_EDGE_M = 25.0

_CELL_COLUMNS = ("cell_id", "lat", "lon", "split")


__all__ = ["TIERS", "DescribeError", "SceneObject", "generate_descriptions", "row_seed",
           "template_description"]


# --------------------------------------------------------------------------- seeds


def row_seed(seed: int, city: str, cell_id: int, tier: str, k: int) -> int:
    """Per-row seed: a stable 63-bit hash of the run seed and the row's identity.

    A hash (not ``hash()``, which is salted per process) keeps rows identical
    across runs, machines and Python versions.
    """
    key = f"{int(seed)}|{city}|{int(cell_id)}|{tier}|{int(k)}".encode()
    return int.from_bytes(hashlib.blake2b(key, digest_size=8).digest(), "big") & (2**63 - 1)


# --------------------------------------------------------------------------- tables


def _check_args(tiers: Sequence[str], k: int, n_objects: int, edge_m: float, view) -> None:
    unknown = [t for t in tiers if t not in TIERS]
    if unknown:
        raise DescribeError(f"unknown description tiers {unknown}; known: {list(TIERS)}")
    if not tiers:
        raise DescribeError("no description tiers given")
    if k < 1:
        raise DescribeError(f"k must be at least 1 description per cell and tier, got {k}")
    if n_objects < 1:
        raise DescribeError(f"n_objects must be at least 1, got {n_objects}")
    if not edge_m > 0:
        raise DescribeError(f"edge_m must be positive, got {edge_m}")
    if view is None and any(t != "paper" for t in tiers):
        raise DescribeError("the jittered and paraphrased tiers need a view function")


def _describe_row(city, cell, tier, k_i, cell_objs, view, seed, edge_m, n_objects) -> dict | None:
    rs = row_seed(seed, city, cell["cell_id"], tier, k_i)
    rng = np.random.default_rng(rs)
    lat, lon = float(cell["lat"]), float(cell["lon"])
    if tier == "paper":
        desc = template_description(choose(cell_objs, n_objects, rng), edge_m, rng)
    else:
        lat, lon = jitter_point(lat, lon, rng)
        seen = choose(visible_objects(view, lat, lon), n_objects, rng)
        if tier == "jittered":
            desc = template_description(seen, _VIEW_EDGE_M, rng)
        else:
            desc = paraphrased_description(seen, _VIEW_EDGE_M, rng)
    if not desc.objects:
        return None  # nothing to describe from here: no query rather than an empty text
    return {
        "city": city,
        "query_id": f"{int(cell['cell_id'])}-{tier}-{k_i}",
        "cell_id": int(cell["cell_id"]),
        "split": cell["split"],
        "tier": tier,
        "text": desc.text,
        "lat": lat,
        "lon": lon,
        "seed": rs,
        "truth_nodes": json.dumps(desc.truth_nodes(), ensure_ascii=False),
        "truth_edges": json.dumps(desc.truth_edges(), ensure_ascii=False),
    }


def generate_descriptions(
    city: str,
    cells: pd.DataFrame,
    nodes: pd.DataFrame,
    view: ViewFn | None,
    *,
    k: int = 3,
    tiers: Sequence[str] = TIERS,
    seed: int = 0,
    edge_m: float = 50.0,
    n_objects: int = 6,
) -> pd.DataFrame:
    """Seeded descriptions of a city's cells with their ground truth.

    Parameters
    ----------
    city
        City name; rows of ``cells`` and ``nodes`` of other cities are ignored.
    cells
        ``cells`` table rows (``cell_id, lat, lon, split``); one set of
        descriptions per row, so pass only the test cells to get test queries.
    nodes
        ``scene_nodes`` rows of those cells (positions relative to the cell point).
    view
        ``view(lat, lon, radius_m)`` -> scene-node rows seen from any point;
        needed by the jittered and paraphrased tiers only.
    k
        Descriptions per cell and tier (``query_id`` ``"<cell>-<tier>-<0..k-1>"``).
    tiers
        Any of ``"paper"``, ``"jittered"``, ``"paraphrased"``.
    seed
        Run seed; each row derives its own with :func:`row_seed`.
    edge_m
        Edge threshold of the cell graph for the paper tier (the jittered
        tiers use 25 m, as the authors did).
    n_objects
        Objects drawn per description (6 in the paper).

    Returns
    -------
    DataFrame
        Exactly the :data:`gotpr.store.schema.DESCRIPTIONS` columns, ordered by cell,
        tier (as given) and k. Same inputs give an identical frame.

    Raises
    ------
    EmptyAreaError
        ``cells`` holds no cell of ``city``.
    DescribeError
        Bad arguments or missing columns.
    """
    _check_args(tiers, k, n_objects, edge_m, view)
    missing = [c for c in _CELL_COLUMNS if c not in cells.columns]
    if missing:
        raise DescribeError(f"cells lack columns {missing}")
    city_cells = cells[cells["city"] == city] if "city" in cells.columns else cells
    if city_cells.empty:
        raise EmptyAreaError(f"no cells of city {city!r} to describe")
    city_nodes = nodes[nodes["city"] == city] if "city" in nodes.columns else nodes
    if "cell_id" not in city_nodes.columns:
        raise DescribeError("scene nodes lack column 'cell_id'")
    wanted = set(city_cells["cell_id"].astype(int))
    by_cell = {
        int(cid): scene_objects(group)
        for cid, group in city_nodes[city_nodes["cell_id"].isin(wanted)].groupby("cell_id")
    }
    rows = []
    for cell in city_cells.sort_values("cell_id", kind="stable").to_dict("records"):
        objs = by_cell.get(int(cell["cell_id"]), [])
        for tier in tiers:
            for k_i in range(k):
                row = _describe_row(city, cell, tier, k_i, objs, view, seed, edge_m, n_objects)
                if row is not None:
                    rows.append(row)
    return _frame(rows)


def _frame(rows: list[dict]) -> pd.DataFrame:
    frame = pd.DataFrame(rows, columns=DESCRIPTIONS.names)
    return frame.astype(
        {"cell_id": "int32", "lat": "float64", "lon": "float64", "seed": "int64"}
    ).reset_index(drop=True)
