"""The paraphrased tier: a person-like description of the scene seen from the query point.

Private to :mod:`gotpr.text.describe.generator`: :func:`paraphrased_description` leaves
objects out, anchors some on the speaker, links the rest by a spanning forest, points
about one relation in ten the wrong way on purpose and writes the sentences in a varied
order (:mod:`gotpr.text.describe._sentences`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from gotpr.scene.geometry import DIRECTIONS, NEAR, NEXT_TO_TEXT_M, OPPOSITE, direction
from gotpr.text.describe._phrases import everyday_phrase
from gotpr.text.describe._scene import SceneObject, relation, spanning_tree
from gotpr.text.describe._sentences import Writer, pick
from gotpr.text.describe._truth import OBSERVER, Description, Relation

#: Closer than this a compass direction from the observer means nothing: always ``near``.
_ON_M = 2.0
#: Chance that a direction in the paraphrased tier is written wrong on purpose.
_FLIP_P = 0.1


def _wrong_direction(rel: str, rng: np.random.Generator) -> str:
    # Half of human slips swap to the opposite side, the rest to a perpendicular one.
    if rng.random() < 0.5:
        return OPPOSITE[rel]
    return pick([d for d in DIRECTIONS if d not in (rel, OPPOSITE[rel])], rng)


def _observer_relation(obj: SceneObject, rng: np.random.Generator) -> str:
    if obj.dist < _ON_M or (obj.dist <= NEXT_TO_TEXT_M and rng.random() < 0.7):
        return NEAR
    # "node is <dir> of observer": the node's own position is its offset from the observer.
    return direction(obj.east, obj.north)


def paraphrased_description(objs: Sequence[SceneObject], edge_m: float, rng) -> Description:
    """A person-like description of a scene seen from the query point."""
    objs = list(objs)
    if len(objs) > 1:
        n_drop = min(int(rng.integers(1, 3)), len(objs) - 1)
        keep = np.sort(rng.choice(len(objs), size=len(objs) - n_drop, replace=False))
        objs = [objs[i] for i in keep]
    taken: set[str] = set()
    phrases = []
    for o in objs:
        phrases.append(everyday_phrase(o, rng, taken))
        taken.add(phrases[-1].surface)
    n = len(objs)

    # The observer anchors: usually the nearest object, sometimes one more.
    by_dist = sorted(range(n), key=lambda i: (objs[i].dist, objs[i].node_id))
    anchors: list[int] = []
    if n and rng.random() < 0.75:
        anchors.append(by_dist[0])
    if n > 1 and rng.random() < 0.3:
        anchors.append(pick([i for i in range(n) if i not in anchors], rng))
    tree = spanning_tree(objs, edge_m, rng, roots=anchors[:1])
    linked = {i for e in tree for i in e}
    exists = []
    for i in range(n):
        if i not in linked and i not in anchors:
            # An object with no close neighbour is placed relative to the speaker instead.
            (anchors if rng.random() < 0.7 else exists).append(i)

    observer_rel = [Relation(i, OBSERVER, _observer_relation(objs[i], rng)) for i in anchors]
    edge_rel = []
    for child, parent in tree:
        # Mostly the new object is placed relative to the known one, as people do.
        src, dst = (child, parent) if rng.random() < 0.75 else (parent, child)
        edge_rel.append(Relation(src, dst, relation(objs[src], objs[dst])))
    for rel in (*observer_rel, *edge_rel):
        if rel.relation != NEAR and rng.random() < _FLIP_P:
            rel.relation, rel.correct = _wrong_direction(rel.relation, rng), False

    writer = Writer(objs, phrases, rng)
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
