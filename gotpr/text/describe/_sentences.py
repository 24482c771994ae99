"""Sentences of the paraphrased tier: the shapes people say relations in, and the writer.

Private to :mod:`gotpr.text.describe.generator`: the sentence shapes (object-object,
observer, next to, outside, on, there is), :func:`pick` (one option by the row's
generator) and the :class:`Writer`, which tracks what was mentioned to choose between
introducing ("a car park") and referring back ("the car park").
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from gotpr.scene.geometry import NEAR
from gotpr.text.describe import lexicon
from gotpr.text.describe._phrases import Phrase, cap
from gotpr.text.describe._scene import SceneObject
from gotpr.text.describe._truth import Relation

# Object-object shapes: s = subject phrase, o = object, r = relation word.
_EDGE_SHAPES: tuple[Callable[[str, Phrase, str, str], str], ...] = (
    lambda s, p, r, o: f"{s} {p.be()} {r} of {o}.",
    lambda s, p, r, o: f"{cap(r)} of {o} {p.be()} {s}.",
    lambda s, p, r, o: f"{p.there()} {s} to the {r} of {o}.",
    lambda s, p, r, o: f"{s} {p.lie()} {r} of {o}.",
    lambda s, p, r, o: f"{s} {p.be()} just {r} of {o}.",
    lambda s, p, r, o: f"You can see {s} {r} of {o}.",
    lambda s, p, r, o: f"{s} {p.be()} on the {r} side of {o}.",
)

_EDGE_SHAPES_KNOWN = tuple(s for i, s in enumerate(_EDGE_SHAPES) if i not in (2, 5))

# Observer shapes for "x is <r> of me".
_OBSERVER_SHAPES: tuple[Callable[[str, Phrase, str], str], ...] = (
    lambda x, p, r: f"To my {r} there {p.be()} {x}.",
    lambda x, p, r: f"{p.there()} {x} {r} of me.",
    lambda x, p, r: f"{x} {p.be()} to my {r}.",
    lambda x, p, r: f"I can see {x} to the {r}.",
    lambda x, p, r: f"{cap(r)} of me {p.be()} {x}.",
    lambda x, p, r: f"I have {x} to my {r}.",
    lambda x, p, r: f"{x} {p.be()} {r} of where I'm standing.",
)

_OBSERVER_SHAPES_KNOWN = tuple(s for i, s in enumerate(_OBSERVER_SHAPES) if i not in (0, 1))

_NEAR_SHAPES: tuple[Callable[[str, Phrase], str], ...] = (
    lambda x, p: f"I'm standing next to {x}.",
    lambda x, p: f"I'm right next to {x}.",
    lambda x, p: f"Right beside me {p.be()} {x}.",
    lambda x, p: f"I'm close to {x}.",
)
_OUTSIDE_SHAPES = (lambda x, p: f"I'm outside {x}.", lambda x, p: f"I'm in front of {x}.")
#: Keys of things one stands "outside" (buildings and businesses, not parks or trees).
_OUTSIDE_KEYS = frozenset({"amenity", "shop", "building", "tourism", "office"})
_ON_SHAPES = (lambda x, p: f"I'm standing on {x}.", lambda x, p: f"I'm on {x}.")

_EXIST_SHAPES: tuple[Callable[[str, Phrase], str], ...] = (
    lambda x, p: f"{p.there()} also {x}.",
    lambda x, p: f"I can also see {x}.",
    lambda x, p: f"{x} {p.be()} around here too.",
)


_FIRST_EXIST_SHAPES: tuple[Callable[[str, Phrase], str], ...] = (
    lambda x, p: f"{p.there()} {x} here.",
    lambda x, p: f"I can see {x}.",
)


def pick(options: Sequence, rng: np.random.Generator):
    return options[int(rng.integers(len(options)))]


class Writer:
    """Sentence state for one paraphrased text: phrases and what was mentioned."""

    def __init__(self, objs: Sequence[SceneObject], phrases: Sequence[Phrase], rng):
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
        shape = pick(shapes, self.rng)
        # Shapes that open with the object mention it before the subject.
        if shape is _EDGE_SHAPES[1]:
            o = self.obj(rel.dst)
            return cap(shape(self.subject(rel.src), p, rel.relation, o))
        s = self.subject(rel.src)
        return cap(shape(s, p, rel.relation, self.obj(rel.dst)))

    def pair(self, first: Relation, second: Relation) -> str:
        """Two relations to the same object: "A lies west of B, and C is south of it"."""
        p1, p2, pd_ = self.phrases[first.src], self.phrases[second.src], self.phrases[first.dst]
        s1 = self.subject(first.src)
        o = self.obj(first.dst)
        s2 = self.subject(second.src)
        verb = p1.lie() if self.rng.random() < 0.5 else p1.be()
        return cap(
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
            return cap(pick(shapes, self.rng)(x, p))
        shapes = _OBSERVER_SHAPES_KNOWN if known else _OBSERVER_SHAPES
        return cap(pick(shapes, self.rng)(x, p, rel.relation))

    def exists(self, i: int, first: bool) -> str:
        # "also" and "too" need something said before them.
        shapes = _FIRST_EXIST_SHAPES if first else _EXIST_SHAPES
        return cap(pick(shapes, self.rng)(self.subject(i), self.phrases[i]))
