"""A city's street lines, prepared once for the finer relations.

"Across the street" needs the street lines between a point and an object, "at the
corner" where two streets meet (:mod:`gotpr.position.relations`). Which elements are
streets, and their segments, depend on the city alone: :class:`StreetSegments` gathers
them when the city's geometry is loaded (:class:`gotpr.position.refine.PositionModel`),
so that a query only picks those about its top cells (:meth:`StreetSegments.near`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gotpr.position.geoms import CityGeometry

#: OSM highway values that are streets one crosses ("across the street"), and that make
#: a corner where two of them meet; paths, tracks and steps are left out.
STREET_VALUES = frozenset({
    "motorway", "trunk", "primary", "secondary", "tertiary", "unclassified", "residential",
    "service", "living_street", "pedestrian", "road", "motorway_link", "trunk_link",
    "primary_link", "secondary_link", "tertiary_link", "busway"})


def street_elements(geo: CityGeometry, tag_key: np.ndarray, tag_value: np.ndarray,
                    elem: np.ndarray) -> np.ndarray:
    """Sorted elements of ``geo`` that are street lines, from the scene nodes' tags
    (``elem`` the element of each node row; -1 where the table lacks it)."""
    ok = (elem >= 0) & (tag_key == "highway") & np.isin(tag_value, list(STREET_VALUES))
    e = np.unique(elem[ok])
    return e[geo.kind[e] == "line"] if len(e) else e.astype(np.int64)


@dataclass(frozen=True)
class StreetSegments:
    """A city's street lines as segments, gathered once with the city: a query only
    picks those near its cells (:meth:`near`).

    Attributes
    ----------
    elems
        ``(L,)`` the street elements, sorted (:func:`street_elements`).
    a, b
        ``(S, 2)`` their segments' ends, element by element, each element's in order.
    elem
        ``(S,)`` the element of each segment.
    lo_x, lo_y, hi_x, hi_y
        ``(S,)`` each segment's bounding box.
    """

    elems: np.ndarray
    a: np.ndarray
    b: np.ndarray
    elem: np.ndarray
    lo_x: np.ndarray
    lo_y: np.ndarray
    hi_x: np.ndarray
    hi_y: np.ndarray

    @classmethod
    def of(cls, geo: CityGeometry, elems: np.ndarray) -> StreetSegments:
        elems = np.asarray(elems, np.int64)
        seg, owner = geo.segments_of(elems)
        tab = geo.table
        return cls(elems=elems, a=geo.seg_a[seg], b=geo.seg_b[seg], elem=elems[owner],
                   lo_x=tab.lo_x[seg], lo_y=tab.lo_y[seg], hi_x=tab.hi_x[seg],
                   hi_y=tab.hi_y[seg])

    def near(self, centres: np.ndarray, reach: float
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(a, b, elem)`` of the segments that touch the square of half-side ``reach``
        around any of ``centres``."""
        keep = in_boxes(self.lo_x, self.lo_y, self.hi_x, self.hi_y, centres, reach)
        return self.a[keep], self.b[keep], self.elem[keep]


def in_boxes(lo_x, lo_y, hi_x, hi_y, centres: np.ndarray, reach: float) -> np.ndarray:
    """Which of the boxes ``lo``-``hi`` overlap the square of half-side ``reach`` around
    any of ``centres``."""
    keep = np.zeros(len(lo_x), bool)
    for (x0, y0), (x1, y1) in zip(centres - reach, centres + reach, strict=True):
        keep |= (hi_x >= x0) & (hi_y >= y0) & (lo_x <= x1) & (lo_y <= y1)
    return keep


def segments_near(geo: CityGeometry, elems: np.ndarray, centres: np.ndarray, reach: float):
    """Segments ``(a, b, owner)`` of ``elems`` (owner: position in ``elems``) that touch
    the square of half-side ``reach`` around any of ``centres`` (the top cells lie
    anywhere in a city: one box around all of them could hold most of its streets)."""
    seg, owner = geo.segments_of(elems)
    tab = geo.table
    keep = in_boxes(tab.lo_x[seg], tab.lo_y[seg], tab.hi_x[seg], tab.hi_y[seg], centres,
                     reach)
    seg = seg[keep]
    return geo.seg_a[seg], geo.seg_b[seg], owner[keep]
