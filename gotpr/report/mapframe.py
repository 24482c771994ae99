"""The local metric frame of an offline map: metres east and south of the top answer, so
that one SVG user unit is one metre and circles keep their true radius."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely

#: Metres per degree of latitude (spherical Earth, mean radius).
_M_PER_DEG = math.pi * 6_371_008.8 / 180

#: The radius drawn for an answer that carries none (a cell-centre answer).
DEFAULT_RADIUS_M = 25.0


@dataclass(frozen=True)
class Frame:
    """The local metric frame of one map: metres east (x) and south (y) of an origin.

    Attributes
    ----------
    lat0, lon0
        The origin.
    x0, y0, x1, y1
        The visible extent in frame metres (``y`` grows southwards, as SVG's does).
    """

    lat0: float
    lon0: float
    x0: float
    y0: float
    x1: float
    y1: float

    @property
    def kx(self) -> float:
        return math.cos(math.radians(self.lat0)) * _M_PER_DEG

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def height(self) -> float:
        return self.y1 - self.y0

    def xy(self, lat, lon) -> tuple[np.ndarray, np.ndarray]:
        """Frame coordinates of points given in degrees."""
        return ((np.asarray(lon) - self.lon0) * self.kx,
                (self.lat0 - np.asarray(lat)) * _M_PER_DEG)

    def project(self, geoms: np.ndarray) -> np.ndarray:
        """Geometries from lon/lat into the frame."""
        def to_frame(coords: np.ndarray) -> np.ndarray:
            x, y = self.xy(coords[:, 1], coords[:, 0])
            return np.column_stack([x, y])

        return shapely.transform(geoms, to_frame)

    def lonlat_box(self) -> shapely.Geometry:
        """The visible extent as a lon/lat box (for the spatial index)."""
        return shapely.box(self.lon0 + self.x0 / self.kx, self.lat0 - self.y1 / _M_PER_DEG,
                           self.lon0 + self.x1 / self.kx, self.lat0 - self.y0 / _M_PER_DEG)


def drawn_radius(result) -> float:
    """The radius drawn around an answer: its ``radius_m``, else :data:`DEFAULT_RADIUS_M`."""
    radius = result.radius_m
    return float(radius) if radius and math.isfinite(radius) and radius > 0 else DEFAULT_RADIUS_M


def frame_for(results: Sequence, *, margin_m: float = 60.0, min_span_m: float = 300.0,
              max_span_m: float = 1500.0) -> tuple[Frame, list[int]]:
    """The frame holding the answers' circles plus a margin.

    Answers are taken in rank order while the frame stays within ``max_span_m`` on
    each side; the ranks left out are returned so the map can say so.

    Returns
    -------
    tuple
        ``(frame, ranks_off_map)``.
    """
    if not results:
        raise ValueError("nothing to map: no answers")
    lat0, lon0 = float(results[0].lat), float(results[0].lon)
    origin = Frame(lat0, lon0, 0, 0, 0, 0)
    lo = np.array([np.inf, np.inf])
    hi = -lo
    off = []
    for r in results:
        x, y = origin.xy(float(r.lat), float(r.lon))
        pad = drawn_radius(r) + margin_m
        new_lo = np.minimum(lo, [x - pad, y - pad])
        new_hi = np.maximum(hi, [x + pad, y + pad])
        if np.all(new_hi - new_lo <= max_span_m) or not np.isfinite(lo).all():
            lo, hi = new_lo, new_hi
        else:
            off.append(int(r.rank))
    for axis in (0, 1):  # at least min_span_m, around the middle
        grow = max(0.0, min_span_m - (hi[axis] - lo[axis])) / 2
        lo[axis] -= grow
        hi[axis] += grow
    return Frame(lat0, lon0, float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1])), off
