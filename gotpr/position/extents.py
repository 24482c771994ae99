"""Points that stand for areas: a settlement's or a district's name on one map node.

OSM maps a hamlet, a village, a suburb or a neighbourhood as a ``place=*`` node at some
point of it, rarely at the spot a writer stands: "in Muckenreuth" or "just north of the
hamlet" is said from anywhere in or around it. Seen from the lattice, such a node is a
disc of the kind's usual half-width (:data:`PLACE_EXTENT_M`): its distance is to the
disc's edge (zero inside, where the text is "in" it), its direction still that of the
node. Areas mapped as areas keep their own outline.
"""

from __future__ import annotations

import numpy as np

#: A ``place=*`` point's half-width, metres: what the kind usually spans around its node
#: (the place values as the city's terms write them; "farm" and "square" are left out:
#: those words are kinds of other things too).
PLACE_EXTENT_M = {
    "isolated dwelling": 30.0, "city block": 50.0, "hamlet": 60.0, "locality": 60.0,
    "neighbourhood": 150.0, "village": 250.0, "quarter": 250.0, "suburb": 400.0,
    "borough": 800.0, "town": 800.0, "city": 1500.0,
}


#: Inside the disc the node stays this far off (at most its distance), in its own
#: direction: "just north of the hamlet" still says which side of its node.
INSIDE_M = 3.0


def point_extents(kind: np.ndarray, elem: np.ndarray, node_terms: np.ndarray,
                  terms: list[str]) -> np.ndarray:
    """``(E,)`` the half-width of each element that is a settlement's or district's
    point (0 elsewhere).

    ``kind`` is each element's geometry kind, ``elem`` the element of each scene node
    row (-1 where the geometry table lacks it), ``node_terms`` ``(N, K)`` each row's
    term indices into ``terms`` (-1 pads; :attr:`CityGraphs.term_idx`).
    """
    extent = np.zeros(len(kind), np.float32)
    width = np.array([PLACE_EXTENT_M.get(t, 0.0) for t in terms] + [0.0], np.float32)
    per_row = width[np.where(node_terms >= 0, node_terms, len(terms))].max(axis=1) \
        if node_terms.size else np.zeros(len(elem), np.float32)
    ok = (elem >= 0) & (per_row > 0)
    ok[ok] &= kind[elem[ok]] == "point"
    np.maximum.at(extent, elem[ok], per_row[ok])
    return extent


def shrink(dist: np.ndarray, east: np.ndarray, north: np.ndarray,
           extent: np.ndarray) -> None:
    """Seen from each point, every column of positive ``extent`` as a disc that wide: its
    distance less the extent (at least 0) and its offset shortened alike, in place.
    ``dist``, ``east``, ``north`` are ``(P, E)``, ``extent`` ``(E,)``."""
    cols = np.flatnonzero(extent > 0)
    if not len(cols):
        return
    d = dist[:, cols]
    seen = np.isfinite(d)
    at = np.where(seen, d, 0.0)  # an unseen candidate (at infinity) stays unseen
    left = np.maximum(at - extent[cols][None, :], np.minimum(at, np.float32(INSIDE_M)))
    scale = (left / np.maximum(at, 1e-6)).astype(np.float32)
    dist[:, cols] = np.where(seen, left, d)
    east[:, cols] *= scale
    north[:, cols] *= scale
