"""Training pairs whose text side looks like what people write (issue 19).

The generated tiers describe a cell with the map's own labels, every object, one
label per node. People name a few objects (3-6), say kinds and everyday words rather
than the map's label ("a cafe" for ``cafe``, "a church" for a ``place of worship``),
leave names out, place things from themselves ("about 30 m to my north"), misspell
and abbreviate, and get a detail wrong now and then. :func:`human_like_text` writes
one such sentence per cell from the cell's scene nodes and their terms
(``scene_node_terms``); :func:`human_like_pairs` runs every sentence through the real
parser (:func:`gotpr.text.parse.parse_description`), so the model is trained on the
parser's output, mistakes included, and pairs it with the cell's map graph.

Only the cells a training run may see are used: the caller passes the cells (a
``split`` of ``train``/``val``) and the spots to keep away from (the hand-written
development set's spots, tune and check alike).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from gotpr.scene.citygraphs import CityGraphs
from gotpr.scene.graph import SceneGraph

Pair = tuple[SceneGraph, SceneGraph, str]

_DIRECTIONS = ("north", "northeast", "east", "southeast", "south", "southwest", "west",
               "northwest")
_ABBREVIATIONS = {"street": "st", "road": "rd", "parking": "pkg", "building": "bldg",
                  "restaurant": "resto", "station": "stn", "avenue": "ave",
                  "about": "abt", "metres": "m"}
#: Labels too generic or too common to be what a person picks out first.
_DULL = {"tree", "building", "service", "footway", "street lamp", "yes", "path", "driveway",
         "residential", "unclassified", "steps", "kerb", "crossing"}


@dataclass(frozen=True)
class HumanLikeParams:
    """Shares of the variations :func:`human_like_text` applies (each a probability)."""

    drop_names: float = 0.5
    use_term: float = 0.6
    stated_distance: float = 0.4
    misspell_word: float = 0.04
    abbreviate: float = 0.3
    wrong_detail: float = 0.1
    min_objects: int = 3
    max_objects: int = 6


def _direction(bearing: float) -> str:
    return _DIRECTIONS[int(((bearing % 360) + 22.5) // 45) % 8]


def _misspell(word: str, rng: np.random.Generator) -> str:
    if len(word) < 5 or not word.isalpha():
        return word
    i = int(rng.integers(1, len(word) - 2))
    if rng.random() < 0.5:
        return word[:i] + word[i + 1] + word[i] + word[i + 2:]  # swapped letters
    return word[:i] + word[i + 1:]  # dropped letter


def _noisy_words(text: str, params: HumanLikeParams, rng: np.random.Generator) -> str:
    abbreviate = rng.random() < params.abbreviate
    out = []
    for word in text.split(" "):
        bare = word.rstrip(".,")
        tail = word[len(bare):]
        if abbreviate and bare.lower() in _ABBREVIATIONS:
            bare = _ABBREVIATIONS[bare.lower()]
        elif rng.random() < params.misspell_word:
            bare = _misspell(bare, rng)
        out.append(bare + tail)
    return " ".join(out)


def _object_phrase(row, terms: list[str], *, named: bool, params: HumanLikeParams,
                   rng: np.random.Generator) -> str:
    name = row.name if isinstance(row.name, str) and row.name else None
    if named and name is not None and rng.random() < 0.7:
        return name if name == row.label or rng.random() < 0.5 else f"the {name} {row.label}"
    words = [t for t in terms if t != name]
    noun = str(rng.choice(words)) if words and rng.random() < params.use_term else row.label
    if noun == name:  # the node's label is its name (a street): say what it is instead
        noun = str(rng.choice(words)) if words else "street"
    article = "an" if noun[:1].lower() in "aeiou" else "a"
    return f"{article} {noun}"


def _place(row, *, params: HumanLikeParams, rng: np.random.Generator, wrong: bool) -> str:
    bearing = float(row.bearing) + (float(rng.choice([90, 135, 180, 225, 270])) if wrong
                                    else float(rng.normal(0, 15)))
    direction = _direction(bearing)
    if rng.random() < params.stated_distance:
        metres = max(5, int(round(float(row.dist_m) * rng.uniform(0.7, 1.3) / 5) * 5))
        return f"about {metres} m {direction}" if rng.random() < 0.5 else \
            f"about {metres} metres to the {direction}"
    if float(row.dist_m) < 15 and rng.random() < 0.5:
        return "right next to me"
    return str(rng.choice([f"to the {direction}", f"just {direction} of me",
                           f"a bit {direction}", f"to my {direction}"]))


def human_like_text(nodes: pd.DataFrame, terms: dict[tuple[str, int], list[str]], *,
                    rng: np.random.Generator, params: HumanLikeParams = HumanLikeParams(),
                    decoys: Sequence[str] = ()) -> tuple[str, dict]:
    """One person-like description of a cell from its scene nodes.

    Parameters
    ----------
    nodes
        The cell's ``scene_nodes`` rows (label, name, osm_type, osm_id, dist_m, bearing).
    terms
        ``(osm_type, osm_id) -> [term, ...]`` of the city (``scene_node_terms``, names
        included under their kind ``name``).
    decoys
        Labels of the city to draw a wrong object from (the "wrong detail" of a few texts).

    Returns
    -------
    text, info
        The sentence and what was done: ``named`` (names allowed), ``objects`` (how
        many the text mentions), ``terms_used`` (objects said with a term, not the
        label), ``wrong`` (a wrong detail was put in).
    """
    named = rng.random() >= params.drop_names
    # prefer distinctive objects, as a person would; one per label
    order = nodes.assign(_dull=nodes["label"].isin(_DULL),
                         _r=rng.random(len(nodes))).sort_values(["_dull", "_r"])
    order = order.drop_duplicates("label")
    k = int(rng.integers(params.min_objects, params.max_objects + 1))
    chosen = order.head(k)
    wrong = bool(rng.random() < params.wrong_detail)
    wrong_at = int(rng.integers(0, max(len(chosen), 1))) if wrong else -1
    parts, used = [], 0
    for i, row in enumerate(chosen.itertuples(index=False)):
        node_terms = terms.get((row.osm_type, int(row.osm_id)), [])
        phrase = _object_phrase(row, node_terms, named=named, params=params, rng=rng)
        used += phrase not in (row.label, f"a {row.label}", f"an {row.label}")
        bad_direction = i == wrong_at and (not decoys or rng.random() < 0.5)
        if i == wrong_at and not bad_direction:
            phrase = f"a {rng.choice(list(decoys))}"
        parts.append(f"{phrase} {_place(row, params=params, rng=rng, wrong=bad_direction)}")
    opener = str(rng.choice(["I'm standing here and there's", "I can see", "There's",
                             "Next to me is", "I'm by"]))
    text = f"{opener} {parts[0]}." if parts else "I'm here."
    rest = parts[1:]
    if rest:
        listed = rest[0] if len(rest) == 1 else ", ".join(rest[:-1]) + " and " + rest[-1]
        lead = str(rng.choice(["Also", "There's also", "Plus", ""]))
        listed = f"{lead} {listed}" if lead else listed[:1].upper() + listed[1:]
        text += f" {listed}."
    return _noisy_words(text, params, rng), {"named": named, "objects": len(chosen),
                                            "terms_used": used, "wrong": wrong}


def far_from(cells: pd.DataFrame, lats: np.ndarray, lons: np.ndarray,
             radius_m: float) -> np.ndarray:
    """Mask of the cells farther than ``radius_m`` from every spot ``(lats, lons)``."""
    if len(lats) == 0:
        return np.ones(len(cells), dtype=bool)
    lat = np.radians(cells["lat"].to_numpy())[:, None]
    lon = np.radians(cells["lon"].to_numpy())[:, None]
    dlat = lat - np.radians(np.asarray(lats))[None, :]
    dlon = (lon - np.radians(np.asarray(lons))[None, :]) * np.cos(lat)
    dist = 6_371_000.0 * np.sqrt(dlat ** 2 + dlon ** 2)
    return (dist > radius_m).all(axis=1)


def human_like_pairs(city: str, tables: dict[str, pd.DataFrame], *,
                     make_parse: Callable[[CityGraphs], Callable],
                     per_cell: int = 2, max_cells: int = 2000, seed: int = 0,
                     params: HumanLikeParams = HumanLikeParams(),
                     keep: np.ndarray | None = None) -> tuple[list[Pair], list[Pair], dict]:
    """Pairs (parsed person-like text, map graph, ``"city:cell_id"``) of one city.

    Parameters
    ----------
    tables
        The city's ``cells``, ``scene_nodes``, ``scene_edges`` and ``scene_node_terms``.
    make_parse
        ``make_parse(city_graphs) -> parse``, where ``parse(texts) -> [ParseResult]`` is
        the real parser with the city's names (as a query of that city is parsed;
        :func:`gotpr.text.parse.parse_many` batches it).
    keep
        Mask over ``cells``: the cells that may be used (split train/val and away from
        the development spots); all train/val cells when None.

    Returns
    -------
    train, val, stats
        Pairs of train- and val-split cells, and counts (texts, empty parses, names
        dropped, terms used, wrong details, objects per text).
    """
    rng = np.random.default_rng(seed)
    cells = tables["cells"].sort_values("cell_id").reset_index(drop=True)
    graphs = CityGraphs.from_tables(city, cells, tables["scene_nodes"], tables["scene_edges"],
                                    tables["scene_node_terms"])
    parse = make_parse(graphs)
    ok = cells["split"].isin(["train", "val"]).to_numpy()
    if keep is not None:
        ok &= keep
    rows = np.flatnonzero(ok)
    if len(rows) > max_cells:
        rows = np.sort(rng.choice(rows, size=max_cells, replace=False))
    t = tables["scene_node_terms"]
    terms: dict[tuple[str, int], list[str]] = {}
    for osm_type, osm_id, term, kind in t[["osm_type", "osm_id", "term", "kind"]].itertuples(
            index=False):
        if kind != "name":
            terms.setdefault((osm_type, int(osm_id)), []).append(term)
    nodes = tables["scene_nodes"]
    by_cell = dict(tuple(nodes.groupby("cell_id")))
    decoys = nodes["label"].drop_duplicates().sample(frac=1.0, random_state=seed).head(200)
    out: dict[str, list[Pair]] = {"train": [], "val": []}
    stats = {"texts": 0, "empty": 0, "named": 0, "terms_used": 0, "wrong": 0, "objects": []}
    written: list[tuple[int, int, str]] = []
    for r in rows:
        cell_id = int(cells.at[r, "cell_id"])
        cell_nodes = by_cell.get(cell_id)
        if cell_nodes is None or len(cell_nodes) < 2:
            continue
        for _ in range(per_cell):
            text, info = human_like_text(cell_nodes, terms, rng=rng, params=params,
                                         decoys=decoys.tolist())
            stats["texts"] += 1
            stats["named"] += info["named"]
            stats["terms_used"] += info["terms_used"]
            stats["wrong"] += info["wrong"]
            stats["objects"].append(info["objects"])
            written.append((int(r), cell_id, text))
    parsed = parse([text for _, _, text in written])
    map_graphs: dict[int, SceneGraph] = {}
    for (r, cell_id, _), result in zip(written, parsed, strict=True):
        if result.graph.n_nodes == 0:
            stats["empty"] += 1
            continue
        if r not in map_graphs:
            map_graphs[r] = graphs.graph(r)
        out[str(cells.at[r, "split"])].append((result.graph, map_graphs[r],
                                               f"{city}:{cell_id}"))
    stats["objects"] = float(np.mean(stats["objects"])) if stats["objects"] else 0.0
    return out["train"], out["val"], stats
