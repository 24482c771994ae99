"""The scene a description is written of: map features seen from a query point.

Private to :mod:`gotpr.text.describe.generator`: scene-node rows as
:class:`SceneObject` (:func:`scene_objects`), the jittered query point
(:func:`jitter_point`) and what it sees (:func:`visible_objects`), the objects drawn
(:func:`choose`), the spanning forest the text follows (:func:`spanning_tree`) and the
map relation between two objects (:func:`relation`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from gotpr.errors import GotprError
from gotpr.scene.geometry import direction, offset_latlon

#: Largest offset of a jittered query point from the cell point (authors: ~10 m).
_JITTER_M = 10.0
#: Radius of the scene seen from a jittered point (authors: 25 m).
_VIEW_RADIUS_M = 25.0
#: Radii tried, in order, when fewer than 2 features lie within _VIEW_RADIUS_M.
_FALLBACK_RADII_M: tuple[float, ...] = (40.0, 60.0)

#: A ``view(lat, lon, radius_m)`` returning scene-node rows positioned relative to the point.
ViewFn = Callable[[float, float, float], pd.DataFrame]

_NODE_COLUMNS = ("node_id", "label", "tag_key", "tag_value", "east_m", "north_m")


class DescribeError(GotprError):
    """Arguments or input tables unfit for generating descriptions."""


@dataclass(frozen=True)
class SceneObject:
    """One map feature as seen from the query point (metres east/north of it)."""

    node_id: int
    label: str
    name: str | None
    tag_key: str
    tag_value: str
    east: float
    north: float
    osm_type: str | None = None
    osm_id: int | None = None

    @property
    def dist(self) -> float:
        return math.hypot(self.east, self.north)

    @property
    def typed(self) -> bool:
        """Whether the feature has a type word besides its name."""
        return bool(self.tag_value) and self.tag_key != "name"


def jitter_point(lat: float, lon: float, rng: np.random.Generator, max_m: float = _JITTER_M):
    """A point uniform in the disc of radius ``max_m`` around ``(lat, lon)``."""
    # sqrt of a uniform radius fraction gives uniform density over the disc's area.
    r = max_m * math.sqrt(rng.random())
    theta = 2.0 * math.pi * rng.random()
    return offset_latlon(lat, lon, r * math.sin(theta), r * math.cos(theta))


def scene_objects(frame: pd.DataFrame) -> list[SceneObject]:
    """Scene-node rows as :class:`SceneObject`, ordered by node id."""
    missing = [c for c in _NODE_COLUMNS if c not in frame.columns]
    if missing:
        raise DescribeError(f"scene nodes lack columns {missing}")
    # Plain lists per column: DataFrame row access costs milliseconds per scene.
    n = len(frame)
    col = {c: frame[c].tolist() if c in frame.columns else [None] * n for c in (
        *_NODE_COLUMNS, "name", "osm_type", "osm_id")}
    out = []
    for r in range(n):
        name, osm_id, osm_type = col["name"][r], col["osm_id"][r], col["osm_type"][r]
        key, value = col["tag_key"][r], col["tag_value"][r]
        out.append(
            SceneObject(
                node_id=int(col["node_id"][r]),
                label=str(col["label"][r]),
                name=name if isinstance(name, str) and name.strip() else None,
                tag_key=key if isinstance(key, str) else "",
                tag_value=value if isinstance(value, str) else "",
                east=float(col["east_m"][r]),
                north=float(col["north_m"][r]),
                osm_type=osm_type if isinstance(osm_type, str) else None,
                osm_id=None if osm_id is None or pd.isna(osm_id) else int(osm_id),
            )
        )
    return sorted(out, key=lambda o: o.node_id)


def visible_objects(view: ViewFn, lat: float, lon: float) -> list[SceneObject]:
    """Features seen from a query point, as the authors' jittered queries saw them.

    Fewer than 2 features within 25 m make no graph, so (unlike the authors,
    who dropped such queries) the radius grows through _FALLBACK_RADII_M until
    2 are visible; a cell always has 6 nodes within 50 m of a point at most
    10 m away, so 60 m suffices.
    """
    objs: list[SceneObject] = []
    for radius in (_VIEW_RADIUS_M, *_FALLBACK_RADII_M):
        objs = scene_objects(view(lat, lon, radius))
        if len(objs) >= 2:
            break
    return objs


def choose(objs: Sequence[SceneObject], n: int, rng: np.random.Generator) -> list[SceneObject]:
    """``n`` objects drawn without replacement (all when fewer), in node order."""
    if len(objs) <= n:
        return list(objs)
    picked = np.sort(rng.choice(len(objs), size=n, replace=False))
    return [objs[i] for i in picked]


def spanning_tree(
    objs: Sequence[SceneObject],
    edge_m: float,
    rng: np.random.Generator,
    roots: Iterable[int] = (),
) -> list[tuple[int, int]]:
    """A random spanning forest over pairs closer than ``edge_m``.

    Returns ``(child, parent)`` index pairs, ordered so that every parent is
    already mentioned when its child is introduced (readable text). Trees
    grow from ``roots`` first, then from random nodes; each grows by a random
    frontier edge, which mixes chains and stars.
    """
    n = len(objs)
    adj: list[list[int]] = [[] for _ in range(n)]
    for i in range(n):
        for j in range(i + 1, n):
            d = math.hypot(objs[i].east - objs[j].east, objs[i].north - objs[j].north)
            if d < edge_m:
                adj[i].append(j)
                adj[j].append(i)
    roots = [r for r in roots if 0 <= r < n]
    order = list(dict.fromkeys([*roots, *(int(i) for i in rng.permutation(n))]))
    rank: dict[int, int] = {}
    edges: list[tuple[int, int]] = []
    for root in order:
        if root in rank:
            continue
        rank[root] = len(rank)
        frontier = [(v, root) for v in adj[root]]
        while frontier:
            child, parent = frontier.pop(int(rng.integers(len(frontier))))
            if child in rank:
                continue
            rank[child] = len(rank)
            edges.append((child, parent))
            frontier += [(w, child) for w in adj[child] if w not in rank]
    # Stable by the parent's arrival: siblings sit together, parents come first.
    return sorted(edges, key=lambda e: rank[e[1]])


def relation(a: SceneObject, b: SceneObject) -> str:
    """Map relation "a is <rel> of b"."""
    return direction(a.east - b.east, a.north - b.north)
