"""Recall of the learned vectors on the development set's ``tune`` half, for training curves.

Training (``gotpr train``, the ``embedder`` asset, ``bench/train_human_like.py``) calls a
:class:`TuneRecall` after every epoch: it ranks every cell of each built development
city by the model's self-only cosine (the ``candidates`` method without the index) for
the ``tune`` rows of the hand-written sets and reports recall within 40 m, named and
name-free apart. The ``check`` half is never read here, so a curve can be used to choose
an epoch or a learning rate without looking at what judges the choice.

Texts are parsed once (with each city's names, as :func:`gotpr.evaluate.human.evaluate`
parses them); label vectors come from each city's own cache, read-only.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from gotpr.evaluate import human
from gotpr.labels.vectors import LabelVectors
from gotpr.retrieval.paths import label_vectors_path
from gotpr.scene.citygraphs import CityGraphs
from gotpr.scene.graph import SceneGraph
from gotpr.store import warehouse


def tune_rows(sets: Sequence[str] = ("clean", "hurried")) -> pd.DataFrame:
    """The ``tune`` rows of the hand-written sets, each with its ``set`` name."""
    rows = pd.concat([human.load_set(human.set_path(name)).assign(set=name) for name in sets],
                     ignore_index=True)
    return rows[rows["split"] == "tune"]


def parsed_in_city(rows: pd.DataFrame, graphs: CityGraphs, nlp) -> tuple[pd.DataFrame, list]:
    """The rows answerable in ``graphs``' city and their parses with the city's names
    (as :func:`gotpr.evaluate.human.evaluate` parses them)."""
    from gotpr.retrieval.vocabulary import name_vocabulary
    from gotpr.text.parse import parse_many

    queries = human.rows_in_city(rows, graphs.lat, graphs.lon)
    if queries.empty:
        return queries, []
    return queries, parse_many(queries["text"].tolist(), nlp=nlp,
                               names=name_vocabulary(graphs))


@dataclass
class _City:
    graphs: list[SceneGraph]
    lat: np.ndarray
    lon: np.ndarray
    vectors: LabelVectors
    queries: pd.DataFrame  # tune rows of this city: lat, lon, named, set
    texts: list[SceneGraph]


class TuneRecall:
    """``tune(model) -> {"tune_R@1", "tune_R@10", "tune_named_R@10", ...}``.

    Parameters
    ----------
    root
        Warehouse holding the development cities (``dev_<region>``, built with
        ``bench/bench_human.py`` or ``gotpr build``); cities not built there are skipped.
    cities
        Cities to rank in instead of the development cities: each takes the ``tune``
        rows whose spot has one of its cell points within 40 m.
    sets
        Hand-written sets to read (``clean``, ``hurried``).
    log
        Called with a line per city loaded.
    """

    def __init__(self, root: Path | None = None, cities: Sequence[str] | None = None,
                 sets: Sequence[str] = ("clean", "hurried"),
                 log: Callable[[str], None] = print):
        from gotpr.text.parse import load_nlp

        rows = tune_rows(sets)
        nlp = None
        self.cities: dict[str, _City] = {}
        if cities is None:
            regions = sorted(rows["region"].dropna().unique())
            wanted = {human.DEV_CITY_PREFIX + r: rows[rows["region"] == r] for r in regions}
        else:
            wanted = {c: rows for c in cities}
        for city, candidates in wanted.items():
            if not all(warehouse.has_table(t, city, root)
                       for t in ("cells", "scene_nodes", "scene_edges")):
                continue
            graphs = CityGraphs.load(city, root)
            if human.rows_in_city(candidates, graphs.lat, graphs.lon).empty:
                continue
            nlp = nlp or load_nlp()
            queries, parsed = parsed_in_city(candidates, graphs, nlp)
            self.cities[city] = _City(
                graphs=graphs.graphs(), lat=graphs.lat, lon=graphs.lon,
                vectors=LabelVectors(label_vectors_path(city, root), read_only=True),
                queries=queries[["lat", "lon", "has_names", "set"]].reset_index(drop=True),
                texts=[p.graph for p in parsed])
            log(f"tune recall: {city}, {len(graphs)} cells, {len(queries)} tune rows")

    def __bool__(self) -> bool:
        return bool(self.cities)

    @property
    def n_queries(self) -> int:
        return sum(len(c.queries) for c in self.cities.values())

    def __call__(self, model) -> dict[str, float]:
        """Recall within 40 m at 1 and 10 of the self-only vectors, all / named / name-free."""
        from gotpr.model.modules import embed_graphs

        firsts, named = [], []
        for c in self.cities.values():
            builder = model.config.builder(c.vectors.vectors)
            cells = embed_graphs(model, builder, c.graphs, batch_size=512)
            texts = embed_graphs(model, builder, c.texts, batch_size=512)
            order = np.argsort(-(texts @ cells.T), axis=1, kind="stable")[:, :10]
            for q, rows in zip(c.queries.itertuples(), order, strict=True):
                firsts.append(human.first_hit(rows, q.lat, q.lon, c.lat, c.lon, 10))
                named.append(bool(q.has_names))
        first, named = np.asarray(firsts), np.asarray(named, bool)
        out: dict[str, float] = {}
        for key, mask in (("", np.ones_like(named)), ("named_", named),
                          ("name_free_", ~named)):
            for k in (1, 10):
                out[f"tune_{key}R@{k}"] = float((first[mask] <= k).mean()) if mask.any() \
                    else float("nan")
        return out
