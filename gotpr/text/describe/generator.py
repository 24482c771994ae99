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
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
import pandas as pd

from gotpr.errors import EmptyAreaError, GotprError
from gotpr.scene.geometry import (
    DIRECTIONS,
    NEAR,
    NEXT_TO_TEXT_M,
    OPPOSITE,
    direction,
    offset_latlon,
)
from gotpr.store.schema import DESCRIPTIONS
from gotpr.text.describe import lexicon

TIERS: tuple[str, ...] = ("paper", "jittered", "paraphrased")

#: Largest offset of a jittered query point from the cell point (authors: ~10 m).
_JITTER_M = 10.0
#: Radius and edge threshold of the scene seen from a jittered point (authors: 25 m).
_VIEW_RADIUS_M = 25.0
_VIEW_EDGE_M = 25.0
#: Radii tried, in order, when fewer than 2 features lie within _VIEW_RADIUS_M.
_FALLBACK_RADII_M: tuple[float, ...] = (40.0, 60.0)
#: Closer than this a compass direction from the observer means nothing: always ``near``.
_ON_M = 2.0
#: Chance that a named feature is called by its name rather than its type word.
_NAME_P = 0.5
#: Chance that a direction in the paraphrased tier is written wrong on purpose.
_FLIP_P = 0.1

_OBSERVER = -1

#: A ``view(lat, lon, radius_m)`` returning scene-node rows positioned relative to the point.
_ViewFn = Callable[[float, float, float], pd.DataFrame]

_NODE_COLUMNS = ("node_id", "label", "tag_key", "tag_value", "east_m", "north_m")
_CELL_COLUMNS = ("cell_id", "lat", "lon", "split")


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


@dataclass
class Relation:
    """Relation "src is <relation> of dst" between scene indices (_OBSERVER = observer)."""

    src: int
    dst: int
    relation: str
    correct: bool = True


@dataclass
class Description:
    """A text and what it states: mentioned objects (scene indices) and relations."""

    text: str
    objects: list[SceneObject]
    surfaces: dict[int, str]
    relations: list[Relation] = field(default_factory=list)

    def truth_nodes(self) -> list[dict]:
        return [
            {
                "id": o.node_id,
                "label": o.label,
                "surface": self.surfaces[i],
                "osm_type": o.osm_type,
                "osm_id": o.osm_id,
            }
            for i, o in enumerate(self.objects)
        ]

    def truth_edges(self) -> list[dict]:
        def nid(i: int) -> int:
            return _OBSERVER if i == _OBSERVER else self.objects[i].node_id

        return [
            {"src": nid(r.src), "dst": nid(r.dst), "relation": r.relation, "correct": r.correct}
            for r in self.relations
        ]


# --------------------------------------------------------------------------- seeds, scenes


def row_seed(seed: int, city: str, cell_id: int, tier: str, k: int) -> int:
    """Per-row seed: a stable 63-bit hash of the run seed and the row's identity.

    A hash (not ``hash()``, which is salted per process) keeps rows identical
    across runs, machines and Python versions.
    """
    key = f"{int(seed)}|{city}|{int(cell_id)}|{tier}|{int(k)}".encode()
    return int.from_bytes(hashlib.blake2b(key, digest_size=8).digest(), "big") & (2**63 - 1)


def _jitter_point(lat: float, lon: float, rng: np.random.Generator, max_m: float = _JITTER_M):
    """A point uniform in the disc of radius ``max_m`` around ``(lat, lon)``."""
    # sqrt of a uniform radius fraction gives uniform density over the disc's area.
    r = max_m * math.sqrt(rng.random())
    theta = 2.0 * math.pi * rng.random()
    return offset_latlon(lat, lon, r * math.sin(theta), r * math.cos(theta))


def _scene_objects(frame: pd.DataFrame) -> list[SceneObject]:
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


def _visible_objects(view: _ViewFn, lat: float, lon: float) -> list[SceneObject]:
    """Features seen from a query point, as the authors' jittered queries saw them.

    Fewer than 2 features within 25 m make no graph, so (unlike the authors,
    who dropped such queries) the radius grows through _FALLBACK_RADII_M until
    2 are visible; a cell always has 6 nodes within 50 m of a point at most
    10 m away, so 60 m suffices.
    """
    objs: list[SceneObject] = []
    for radius in (_VIEW_RADIUS_M, *_FALLBACK_RADII_M):
        objs = _scene_objects(view(lat, lon, radius))
        if len(objs) >= 2:
            break
    return objs


def choose(objs: Sequence[SceneObject], n: int, rng: np.random.Generator) -> list[SceneObject]:
    """``n`` objects drawn without replacement (all when fewer), in node order."""
    if len(objs) <= n:
        return list(objs)
    picked = np.sort(rng.choice(len(objs), size=n, replace=False))
    return [objs[i] for i in picked]


def _spanning_tree(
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


def _relation(a: SceneObject, b: SceneObject) -> str:
    """Map relation "a is <rel> of b"."""
    return direction(a.east - b.east, a.north - b.north)


# --------------------------------------------------------------------------- noun phrases


@dataclass(frozen=True)
class _Phrase:
    """How an object is written: surface words and grammatical kind (name/sg/pl/mass)."""

    surface: str
    kind: str

    def indefinite(self) -> str:
        if self.kind == "name":
            return self.surface
        if self.kind in ("pl", "mass"):
            return f"some {self.surface}"
        return f"{_article(self.surface)} {self.surface}"

    def definite(self) -> str:
        return self.surface if self.kind == "name" else f"the {self.surface}"

    @property
    def plural(self) -> bool:
        return self.kind == "pl"

    def be(self) -> str:
        return "are" if self.plural else "is"

    def lie(self) -> str:
        return "lie" if self.plural else "lies"

    def there(self) -> str:
        return "There are" if self.plural else "There's"

    def pronoun(self) -> str:
        return "them" if self.plural else "it"


def _article(word: str) -> str:
    """The indefinite article by sound ("an ATM", "a university"), for map words."""
    if word.isupper():  # initialisms read letter by letter: "an ATM", "a GP practice"
        return "an" if word[:1] in "AEFHILMNORSX" else "a"
    low = word.lower()
    if low.startswith(("uni", "use", "usu", "eu", "one", "once")):
        return "a"  # "a university", "a one-way street"
    if low.startswith(("hour", "honest", "heir")):
        return "an"
    return "an" if low[:1] in "aeiou" else "a"


def _cap(text: str) -> str:
    """Sentence case; also folds the doubled stop of an abbreviation at the end ("Str..")."""
    if text.endswith(".."):
        text = text[:-1]
    return text[:1].upper() + text[1:]


def _map_phrase(obj: SceneObject) -> _Phrase:
    """The map's own label as a phrase (paper and jittered tiers)."""
    if obj.name:
        return _Phrase(obj.label, "name")
    return _Phrase(obj.label, lexicon.grammatical_number(obj.label))


def _everyday_phrase(obj: SceneObject, rng: np.random.Generator, taken: set[str]) -> _Phrase:
    """An everyday phrase for an object: its name (~_NAME_P) or a type word."""
    if obj.name and (not obj.typed or rng.random() < _NAME_P):
        surface = obj.name
        if lexicon.is_way_name(obj.tag_key):
            variants = lexicon.street_name_variants(obj.name)
            if len(variants) > 1 and rng.random() < 0.5:
                surface = variants[int(rng.integers(1, len(variants)))]
        return _Phrase(surface, "name")
    words = lexicon.everyday_words(obj.tag_key, obj.tag_value, None if obj.name else obj.label)
    # Prefer a word not yet used for another object: "the house north of the house" confuses.
    fresh = [w for w in words if w not in taken] or list(words)
    word = fresh[int(rng.integers(len(fresh)))]
    return _Phrase(word, lexicon.grammatical_number(word))


# --------------------------------------------------------------------------- template tiers


def template_description(objs: Sequence[SceneObject], edge_m: float, rng) -> Description:
    """Paper/jittered text: one "The X is <rel> of the Y." per spanning-set edge."""
    objs = list(objs)
    phrases = [_map_phrase(o) for o in objs]
    sentences, relations = [], []
    linked: set[int] = set()
    for child, parent in _spanning_tree(objs, edge_m, rng):
        src, dst = (child, parent) if rng.random() < 0.5 else (parent, child)
        rel = _relation(objs[src], objs[dst])
        a, b = phrases[src], phrases[dst]
        sentences.append(_cap(f"{_the(a)} {a.be()} {rel} of {_the(b)}."))
        relations.append(Relation(src, dst, rel))
        linked |= {src, dst}
    for i, p in enumerate(phrases):
        if i not in linked:
            sentences.append(_there_is(p))
    surfaces = {i: p.surface for i, p in enumerate(phrases)}
    return Description(" ".join(sentences), objs, surfaces, relations)


def _the(p: _Phrase) -> str:
    # The paper templates put "the" before every label, names included ("the Lidl"),
    # unless the name brings its own ("The Domain").
    if p.kind == "name" and p.surface.lower().startswith("the "):
        return p.surface
    return f"the {p.surface}"


def _there_is(p: _Phrase) -> str:
    if p.kind == "name" or p.kind == "mass":
        return _cap(f"There is {p.surface}.")
    if p.plural:
        return f"There are {p.surface}."
    return f"There is {_article(p.surface)} {p.surface}."


# --------------------------------------------------------------------------- paraphrased tier

# Object-object shapes: s = subject phrase, o = object, r = relation word.
_EDGE_SHAPES: tuple[Callable[[str, _Phrase, str, str], str], ...] = (
    lambda s, p, r, o: f"{s} {p.be()} {r} of {o}.",
    lambda s, p, r, o: f"{_cap(r)} of {o} {p.be()} {s}.",
    lambda s, p, r, o: f"{p.there()} {s} to the {r} of {o}.",
    lambda s, p, r, o: f"{s} {p.lie()} {r} of {o}.",
    lambda s, p, r, o: f"{s} {p.be()} just {r} of {o}.",
    lambda s, p, r, o: f"You can see {s} {r} of {o}.",
    lambda s, p, r, o: f"{s} {p.be()} on the {r} side of {o}.",
)

_EDGE_SHAPES_KNOWN = tuple(s for i, s in enumerate(_EDGE_SHAPES) if i not in (2, 5))

# Observer shapes for "x is <r> of me".
_OBSERVER_SHAPES: tuple[Callable[[str, _Phrase, str], str], ...] = (
    lambda x, p, r: f"To my {r} there {p.be()} {x}.",
    lambda x, p, r: f"{p.there()} {x} {r} of me.",
    lambda x, p, r: f"{x} {p.be()} to my {r}.",
    lambda x, p, r: f"I can see {x} to the {r}.",
    lambda x, p, r: f"{_cap(r)} of me {p.be()} {x}.",
    lambda x, p, r: f"I have {x} to my {r}.",
    lambda x, p, r: f"{x} {p.be()} {r} of where I'm standing.",
)

_OBSERVER_SHAPES_KNOWN = tuple(s for i, s in enumerate(_OBSERVER_SHAPES) if i not in (0, 1))

_NEAR_SHAPES: tuple[Callable[[str, _Phrase], str], ...] = (
    lambda x, p: f"I'm standing next to {x}.",
    lambda x, p: f"I'm right next to {x}.",
    lambda x, p: f"Right beside me {p.be()} {x}.",
    lambda x, p: f"I'm close to {x}.",
)
_OUTSIDE_SHAPES = (lambda x, p: f"I'm outside {x}.", lambda x, p: f"I'm in front of {x}.")
#: Keys of things one stands "outside" (buildings and businesses, not parks or trees).
_OUTSIDE_KEYS = frozenset({"amenity", "shop", "building", "tourism", "office"})
_ON_SHAPES = (lambda x, p: f"I'm standing on {x}.", lambda x, p: f"I'm on {x}.")

_EXIST_SHAPES: tuple[Callable[[str, _Phrase], str], ...] = (
    lambda x, p: f"{p.there()} also {x}.",
    lambda x, p: f"I can also see {x}.",
    lambda x, p: f"{x} {p.be()} around here too.",
)


_FIRST_EXIST_SHAPES: tuple[Callable[[str, _Phrase], str], ...] = (
    lambda x, p: f"{p.there()} {x} here.",
    lambda x, p: f"I can see {x}.",
)


def _pick(options: Sequence, rng: np.random.Generator):
    return options[int(rng.integers(len(options)))]


def _wrong_direction(rel: str, rng: np.random.Generator) -> str:
    # Half of human slips swap to the opposite side, the rest to a perpendicular one.
    if rng.random() < 0.5:
        return OPPOSITE[rel]
    return _pick([d for d in DIRECTIONS if d not in (rel, OPPOSITE[rel])], rng)


class _Writer:
    """Sentence state for one paraphrased text: phrases and what was mentioned."""

    def __init__(self, objs: Sequence[SceneObject], phrases: Sequence[_Phrase], rng):
        self.objs, self.phrases, self.rng = objs, phrases, rng
        self.mentioned: set[int] = set()

    def subject(self, i: int) -> str:
        # First mention introduces ("a car park"), later ones refer back ("the car park").
        p = self.phrases[i]
        if i in self.mentioned:
            return p.definite()
        self.mentioned.add(i)
        others = self.mentioned - {i}
        if p.kind == "sg" and any(self.phrases[j].surface == p.surface for j in others):
            return f"another {p.surface}"
        return p.indefinite()

    def obj(self, i: int) -> str:
        # People say "east of the bank" even for a bank they have not mentioned.
        self.mentioned.add(i)
        return self.phrases[i].definite()

    def edge(self, rel: Relation) -> str:
        p = self.phrases[rel.src]
        # "There's the car park ..." reads wrong for something already introduced.
        shapes = _EDGE_SHAPES if rel.src not in self.mentioned else _EDGE_SHAPES_KNOWN
        shape = _pick(shapes, self.rng)
        # Shapes that open with the object mention it before the subject.
        if shape is _EDGE_SHAPES[1]:
            o = self.obj(rel.dst)
            return _cap(shape(self.subject(rel.src), p, rel.relation, o))
        s = self.subject(rel.src)
        return _cap(shape(s, p, rel.relation, self.obj(rel.dst)))

    def pair(self, first: Relation, second: Relation) -> str:
        """Two relations to the same object: "A lies west of B, and C is south of it"."""
        p1, p2, pd_ = self.phrases[first.src], self.phrases[second.src], self.phrases[first.dst]
        s1 = self.subject(first.src)
        o = self.obj(first.dst)
        s2 = self.subject(second.src)
        verb = p1.lie() if self.rng.random() < 0.5 else p1.be()
        return _cap(
            f"{s1} {verb} {first.relation} of {o}, and {s2} {p2.be()} "
            f"{second.relation} of {pd_.pronoun()}."
        )

    def observer(self, rel: Relation) -> str:
        i = rel.src
        p, o = self.phrases[i], self.objs[i]
        known = i in self.mentioned
        x = self.subject(i)
        if rel.relation == NEAR:
            shapes = list(_NEAR_SHAPES)
            if lexicon.is_way_name(o.tag_key):
                shapes += _ON_SHAPES
            elif p.kind in ("sg", "name") and o.tag_key in _OUTSIDE_KEYS:
                shapes += _OUTSIDE_SHAPES
            return _cap(_pick(shapes, self.rng)(x, p))
        shapes = _OBSERVER_SHAPES_KNOWN if known else _OBSERVER_SHAPES
        return _cap(_pick(shapes, self.rng)(x, p, rel.relation))

    def exists(self, i: int, first: bool) -> str:
        # "also" and "too" need something said before them.
        shapes = _FIRST_EXIST_SHAPES if first else _EXIST_SHAPES
        return _cap(_pick(shapes, self.rng)(self.subject(i), self.phrases[i]))


def _observer_relation(obj: SceneObject, rng: np.random.Generator) -> str:
    if obj.dist < _ON_M or (obj.dist <= NEXT_TO_TEXT_M and rng.random() < 0.7):
        return NEAR
    # "node is <dir> of observer": the node's own position is its offset from the observer.
    return direction(obj.east, obj.north)


def _paraphrased_description(objs: Sequence[SceneObject], edge_m: float, rng) -> Description:
    """A person-like description of a scene seen from the query point."""
    objs = list(objs)
    if len(objs) > 1:
        n_drop = min(int(rng.integers(1, 3)), len(objs) - 1)
        keep = np.sort(rng.choice(len(objs), size=len(objs) - n_drop, replace=False))
        objs = [objs[i] for i in keep]
    taken: set[str] = set()
    phrases = []
    for o in objs:
        phrases.append(_everyday_phrase(o, rng, taken))
        taken.add(phrases[-1].surface)
    n = len(objs)

    # The observer anchors: usually the nearest object, sometimes one more.
    by_dist = sorted(range(n), key=lambda i: (objs[i].dist, objs[i].node_id))
    anchors: list[int] = []
    if n and rng.random() < 0.75:
        anchors.append(by_dist[0])
    if n > 1 and rng.random() < 0.3:
        anchors.append(_pick([i for i in range(n) if i not in anchors], rng))
    tree = _spanning_tree(objs, edge_m, rng, roots=anchors[:1])
    linked = {i for e in tree for i in e}
    exists = []
    for i in range(n):
        if i not in linked and i not in anchors:
            # An object with no close neighbour is placed relative to the speaker instead.
            (anchors if rng.random() < 0.7 else exists).append(i)

    observer_rel = [Relation(i, _OBSERVER, _observer_relation(objs[i], rng)) for i in anchors]
    edge_rel = []
    for child, parent in tree:
        # Mostly the new object is placed relative to the known one, as people do.
        src, dst = (child, parent) if rng.random() < 0.75 else (parent, child)
        edge_rel.append(Relation(src, dst, _relation(objs[src], objs[dst])))
    for rel in (*observer_rel, *edge_rel):
        if rel.relation != NEAR and rng.random() < _FLIP_P:
            rel.relation, rel.correct = _wrong_direction(rel.relation, rng), False

    writer = _Writer(objs, phrases, rng)
    observer_first = rng.random() < 0.6
    obs_text = [writer.observer(r) for r in observer_rel] if observer_first else []
    edge_text = []
    j = 0
    while j < len(edge_rel):
        cur = edge_rel[j]
        nxt = edge_rel[j + 1] if j + 1 < len(edge_rel) else None
        if (
            nxt is not None
            and nxt.dst == cur.dst
            and cur.src not in writer.mentioned
            and nxt.src not in writer.mentioned
            and rng.random() < 0.5
        ):
            edge_text.append(writer.pair(cur, nxt))
            j += 2
        else:
            edge_text.append(writer.edge(cur))
            j += 1
    if not observer_first:
        obs_text = [writer.observer(r) for r in observer_rel]
    parts = [*obs_text, *edge_text] if observer_first else [*edge_text, *obs_text]
    exist_text = [writer.exists(i, first=not parts and j == 0) for j, i in enumerate(exists)]
    text = " ".join([*parts, *exist_text])
    return Description(
        text, objs, {i: p.surface for i, p in enumerate(phrases)}, [*observer_rel, *edge_rel]
    )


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
        lat, lon = _jitter_point(lat, lon, rng)
        seen = choose(_visible_objects(view, lat, lon), n_objects, rng)
        if tier == "jittered":
            desc = template_description(seen, _VIEW_EDGE_M, rng)
        else:
            desc = _paraphrased_description(seen, _VIEW_EDGE_M, rng)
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
    view: _ViewFn | None,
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
        int(cid): _scene_objects(group)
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
