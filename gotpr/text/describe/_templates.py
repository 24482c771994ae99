"""The template tiers' text: one "The X is <rel> of the Y." per spanning-set edge.

Private to :mod:`gotpr.text.describe.generator` (which re-exports
:func:`template_description`), for the ``paper`` and ``jittered`` tiers.
"""

from __future__ import annotations

from collections.abc import Sequence

from gotpr.text.describe._phrases import Phrase, article, cap, map_phrase
from gotpr.text.describe._scene import SceneObject, relation, spanning_tree
from gotpr.text.describe._truth import Description, Relation


def template_description(objs: Sequence[SceneObject], edge_m: float, rng) -> Description:
    """Paper/jittered text: one "The X is <rel> of the Y." per spanning-set edge."""
    objs = list(objs)
    phrases = [map_phrase(o) for o in objs]
    sentences, relations = [], []
    linked: set[int] = set()
    for child, parent in spanning_tree(objs, edge_m, rng):
        src, dst = (child, parent) if rng.random() < 0.5 else (parent, child)
        rel = relation(objs[src], objs[dst])
        a, b = phrases[src], phrases[dst]
        sentences.append(cap(f"{_the(a)} {a.be()} {rel} of {_the(b)}."))
        relations.append(Relation(src, dst, rel))
        linked |= {src, dst}
    for i, p in enumerate(phrases):
        if i not in linked:
            sentences.append(_there_is(p))
    surfaces = {i: p.surface for i, p in enumerate(phrases)}
    return Description(" ".join(sentences), objs, surfaces, relations)


def _the(p: Phrase) -> str:
    # The paper templates put "the" before every label, names included ("the Lidl"),
    # unless the name brings its own ("The Domain").
    if p.kind == "name" and p.surface.lower().startswith("the "):
        return p.surface
    return f"the {p.surface}"


def _there_is(p: Phrase) -> str:
    if p.kind == "name" or p.kind == "mass":
        return cap(f"There is {p.surface}.")
    if p.plural:
        return f"There are {p.surface}."
    return f"There is {article(p.surface)} {p.surface}."
