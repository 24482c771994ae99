"""The node and edge accumulator of one parsed text."""

from __future__ import annotations

from dataclasses import dataclass, field

from gotpr.scene.geometry import NEAR
from gotpr.scene.graph import OBSERVER_LABEL, FineRelation
from gotpr.text.parse.words import DIAGONAL_AXES


@dataclass
class Builder:
    """Accumulates nodes and edges for one text."""

    labels: list[str] = field(default_factory=list)
    index: dict[str, int] = field(default_factory=dict)
    edges: list[tuple[int, int, str]] = field(default_factory=list)
    seen: set = field(default_factory=set)
    observer: int | None = None
    dist: dict[int, float] = field(default_factory=dict)
    fine: list[FineRelation] = field(default_factory=list)
    #: Per pair of a ``near`` edge, whether every phrase that gave it only said a side
    #: of the speaker ("behind me", "to my left"); see :meth:`drop_sided_near`.
    sided: dict[tuple[int, int], bool] = field(default_factory=dict)

    def node(self, label: str, fresh: bool = False) -> int:
        """Node of a label; ``fresh`` makes a new one even if the label exists.

        Later mentions of the label refer to the newest node with it.
        """
        key = label.casefold()
        if fresh or key not in self.index:
            self.index[key] = len(self.labels)
            self.labels.append(label)
        return self.index[key]

    def obs(self) -> int:
        if self.observer is None:
            self.observer = len(self.labels)
            self.labels.append(OBSERVER_LABEL)
        return self.observer

    def edge(self, src: int, dst: int, rel: str, sided: bool = False) -> None:
        if src == dst:
            return
        if rel == NEAR:
            pair = (min(src, dst), max(src, dst))
            self.sided[pair] = self.sided.get(pair, True) and sided
        if rel in DIAGONAL_AXES:
            for axis in DIAGONAL_AXES[rel]:
                self.edge(src, dst, axis)
            return
        key = (min(src, dst), max(src, dst), rel) if rel == NEAR else (src, dst, rel)
        if key not in self.seen:
            self.seen.add(key)
            self.edges.append((src, dst, rel))

    def drop_sided_near(self) -> None:
        """Drop the ``near`` edges said only as a side of the speaker ("train tracks
        behind me to the southeast") where the same pair has a compass direction: with
        no heading known the side says no more than the direction, and read as ``near``
        it pulls the speaker onto a thing the text puts at no distance."""
        directed = {(min(s, d), max(s, d)) for s, d, r in self.edges if r != NEAR}
        drop = {p for p, only in self.sided.items() if only and p in directed}
        if drop:
            self.edges = [e for e in self.edges
                          if e[2] != NEAR or (min(e[0], e[1]), max(e[0], e[1])) not in drop]

    def fine_relation(self, kind: str, figure: int, grounds: tuple[int, ...],
                      via: int | None = None) -> None:
        """Keep a finer relation once; its pairs are edges through :meth:`edge`."""
        if figure in grounds or not grounds or via == figure:
            return
        rel = FineRelation(kind=kind, figure=figure, grounds=tuple(grounds), via=via)
        if rel not in self.fine:
            self.fine.append(rel)
