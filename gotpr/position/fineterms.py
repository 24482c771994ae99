"""A scored finer relation ("across", "corner", "between") and what it does to the
``near`` edges of its pairs, for the lattice's score and the explanation alike; the
scoring itself is :mod:`gotpr.position.relations`."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class Term:
    """One scored finer relation: ``credit`` ``(P,)`` for the lattice's relation mean
    with ``weight``, ``geom`` ``(P,)`` the geometric agreement alone (for the
    explanation), ``slot`` the text object whose match reports it, ``words`` the
    relation in words."""

    credit: np.ndarray
    geom: np.ndarray
    weight: float
    slot: int
    words: str
    pairs: tuple[tuple[int, int], ...]
    #: Whether it takes the place of its pairs' ``near`` edges in the relation mean
    #: (else it is a bonus on top of the mean: a relation that holds all around adds
    #: the same everywhere and does not dilute the others).
    replaces: bool = False


# What a finer relation does to the ``near`` edges of its pairs (the parser writes
# "across the street from the bakery" as a ``near`` edge and an "across" relation),
# decided here and read by the lattice's score and the explanation alike:
# - the score leaves out the ``near`` edges of the relations that replace them
#   (:attr:`Term.replaces`; a bonus relation keeps its ``near``: it still counts);
# - the explanation words every such pair as the text said it ("across the street"),
#   never as a "next to" the text did not say, whether its ``near`` still counts or not.
#   Explaining a bonus relation's ``near`` as "next to" too was measured (issue 16's
#   "prepared once" results): a "failed next to" beside "held across the street", and
#   the confidence's held share moved for 20 of 271 dev texts (hurried tune ECE worse).


def replaced_near(terms: list[Term]) -> frozenset[tuple[int, int]]:
    """The ``near`` pairs (sorted node pairs) the score leaves out: those of the
    relations that stand in for them."""
    return frozenset(p for t in terms if t.replaces for p in t.pairs)


def said_as_finer(terms: list[Term]) -> frozenset[tuple[int, int]]:
    """The ``near`` pairs (sorted node pairs) the explanation words as their finer
    relations, not as "next to": those of every relation scored or explained."""
    return frozenset(p for t in terms for p in t.pairs)


#: A finer relation "holds" from a point when its geometric agreement is at least this.
FINE_HOLDS = 0.5


def fine_notes(terms: list[Term], j: int) -> dict[int, tuple[list[str], list[str]]]:
    """Per text-object slot the finer relations that hold and fail at point ``j``."""
    out: dict[int, tuple[list[str], list[str]]] = {}
    for t in terms:
        held, failed = out.setdefault(t.slot, ([], []))
        (held if t.geom[j] >= FINE_HOLDS else failed).append(t.words)
    return out
