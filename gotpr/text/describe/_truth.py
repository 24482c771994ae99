"""What a description states: the objects it mentions and the relations between them.

Private to :mod:`gotpr.text.describe.generator`: :class:`Relation` (between scene
indices, :data:`OBSERVER` for the speaker) and :class:`Description` (the text, its
objects and surfaces, and the ground-truth rows they give).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from gotpr.text.describe._scene import SceneObject

OBSERVER = -1


@dataclass
class Relation:
    """Relation "src is <relation> of dst" between scene indices (OBSERVER = observer)."""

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
            return OBSERVER if i == OBSERVER else self.objects[i].node_id

        return [
            {"src": nid(r.src), "dst": nid(r.dst), "relation": r.relation, "correct": r.correct}
            for r in self.relations
        ]
