"""A city's map features on a local plane, and what lies around any point.

The same :meth:`NameableFeatures.around` serves the candidate places (to make questions) and
the simulated caller at the true spot (to answer them), so a question means the same
thing on both sides. Only features some question can name are kept (see
:mod:`gotpr.ask.words`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely

from gotpr.ask import words
from gotpr.scene.geometry import EARTH_RADIUS_M
from gotpr.store.features import OsmFeatures


@dataclass
class Nearby:
    """Features around one point: indices into the map's features, metres and degrees.

    ``dist`` is to the feature's nearest part (0 on or inside it), ``bearing`` the compass
    bearing of that part (NaN at distance 0, and NaN unless landmarks were asked for),
    ``depth`` how far inside an area the point
    lies (0 outside or for points and lines).
    """

    idx: np.ndarray
    dist: np.ndarray
    bearing: np.ndarray
    depth: np.ndarray


class NameableFeatures:
    """The features of one city that a question can name, on a local metric plane, for
    questions and for the simulated caller.

    Parameters
    ----------
    features
        The city's ``osm_features`` (:class:`gotpr.store.features.OsmFeatures`).
    """

    def __init__(self, features: OsmFeatures):
        info = [_describe(t) for t in features.tag_dicts()]
        keep = np.array([any(v[:5]) or bool(v[6]) for v in info], bool)
        geoms = features.geoms[keep]
        ok = ~(shapely.is_missing(geoms) | shapely.is_empty(geoms)) if len(geoms) else keep[:0]
        info = [v for v, k in zip(info, keep, strict=True) if k]
        info = [v for v, k in zip(info, ok, strict=True) if k]
        geoms = geoms[ok]
        self.osm_type = features.osm_type[keep][ok]
        self.osm_id = features.osm_id[keep][ok]
        self.name = [t[5] for t in info]
        self.nouns = [t[0] for t in info]
        self.area = [t[1] for t in info]
        self.lines = [t[2] for t in info]
        self.street = [t[3] for t in info]
        self.landmark = [t[4] for t in info]
        self.toward = [t[6] for t in info]
        if len(geoms):
            minx, miny, maxx, maxy = shapely.total_bounds(geoms)
        else:
            minx = miny = maxx = maxy = 0.0
        self.lat0, self.lon0 = (miny + maxy) / 2, (minx + maxx) / 2
        self._kx = math.radians(1) * EARTH_RADIUS_M * math.cos(math.radians(self.lat0))
        self._ky = math.radians(1) * EARTH_RADIUS_M
        # Equirectangular about the city's centre: over a few km its distances are off
        # by well under a metre, and it needs no projection library on the query path.
        self.geoms = shapely.transform(
            geoms, lambda xy: np.column_stack([(xy[:, 0] - self.lon0) * self._kx,
                                               (xy[:, 1] - self.lat0) * self._ky]))
        self.is_area = np.isin(shapely.get_type_id(self.geoms), (3, 6))
        # a point feature's own coordinates: its nearest part from anywhere
        self.point_xy_ok = shapely.get_type_id(self.geoms) == 0
        self.point_xy = np.zeros((len(self.geoms), 2))
        if self.point_xy_ok.any():
            self.point_xy[self.point_xy_ok] = shapely.get_coordinates(
                self.geoms[self.point_xy_ok])
        self.boundary = np.array([shapely.boundary(g) if a else None
                                  for g, a in zip(self.geoms, self.is_area, strict=True)],
                                 dtype=object)
        # what a direction question may point at: a landmark, a named street, a kind
        # seen from a short way off
        self.is_landmark = np.array([lm is not None or st is not None or bool(tw)
                                     for lm, st, tw in zip(self.landmark, self.street,
                                                           self.toward, strict=True)], bool)
        self.tree = shapely.STRtree(self.geoms)
        # Landmarks are asked about from farther away; their own small tree keeps that
        # query from visiting every shop within 200 m.
        self.landmark_idx = np.flatnonzero(self.is_landmark)
        self.landmark_tree = shapely.STRtree(self.geoms[self.landmark_idx])
        # streets and kinds are pointed at from nearer than landmarks: their own tree
        # keeps a 200 m look for landmarks from measuring every street in it
        far = np.array([lm is not None for lm in self.landmark], bool)
        self.far_idx = np.flatnonzero(far)
        self.far_tree = shapely.STRtree(self.geoms[self.far_idx])
        self.near_idx = np.flatnonzero(self.is_landmark & ~far)
        self.near_tree = shapely.STRtree(self.geoms[self.near_idx])

    def __len__(self) -> int:
        return len(self.geoms)

    def to_plane(self, lats, lons) -> np.ndarray:
        lats, lons = np.atleast_1d(np.asarray(lats, float)), np.atleast_1d(np.asarray(lons, float))
        return np.column_stack([(lons - self.lon0) * self._kx, (lats - self.lat0) * self._ky])

    def measure(self, points: np.ndarray, xy: np.ndarray, p_idx: np.ndarray,
                f_idx: np.ndarray, *, bearings: bool, depths: bool = True
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For pairs of a point ``points[p_idx]`` (on the plane at ``xy[p_idx]``) and a
        feature ``f_idx``: the distance to the feature's nearest part, that part's compass
        bearing (NaN at distance 0, and NaN unless ``bearings``: only direction questions
        need it) and how far inside an area the point lies (0 outside, or for points and
        lines, or unless ``depths``)."""
        geoms, pts = self.geoms[f_idx], points[p_idx]
        dist = shapely.distance(geoms, pts)
        if bearings:
            bearing = self.bearings(points, xy, p_idx, f_idx, dist)
        else:
            bearing = np.full(len(dist), np.nan)
        depth = np.zeros(len(f_idx))
        inside = (dist == 0) & self.is_area[f_idx]
        if depths and inside.any():
            depth[inside] = shapely.distance(
                np.asarray(list(self.boundary[f_idx[inside]]), dtype=object), pts[inside])
        return dist, bearing, depth

    def bearings(self, points: np.ndarray, xy: np.ndarray, p_idx: np.ndarray,
                 f_idx: np.ndarray, dist: np.ndarray) -> np.ndarray:
        """The compass bearing from each point ``points[p_idx]`` to the nearest part of
        feature ``f_idx`` (``dist`` apart; NaN at distance 0).

        A point feature's nearest part is the point itself: only the other features'
        nearest parts are searched for.
        """
        bearing = np.full(len(dist), np.nan)
        away = dist > 0
        if not away.any():
            return bearing
        p_idx, f_idx = p_idx[away], f_idx[away]
        near = np.empty((len(f_idx), 2))
        single = self.point_xy_ok[f_idx]
        near[single] = self.point_xy[f_idx[single]]
        other = ~single
        if other.any():
            # each shortest line's second end, on the feature
            near[other] = shapely.get_coordinates(shapely.shortest_line(
                points[p_idx[other]], self.geoms[f_idx[other]]))[1::2]
        d = near - xy[p_idx]
        bearing[away] = np.degrees(np.arctan2(d[:, 0], d[:, 1])) % 360.0
        return bearing

    def pairs(self, lats, lons, radius_m: float, *, landmarks: bool = False,
              near_m: float | None = None, bearings: bool | None = None,
              keep: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`around` for all points at once: ``(point, feature, dist, bearing,
        depth)`` per pair, sorted by point, then feature. ``bearings`` (default: with
        ``landmarks``) False leaves the bearings NaN, for a caller that measures them
        for the few pairs it keeps (:meth:`bearings`); ``keep`` (a flag per feature)
        leaves out the features it does not flag before measuring."""
        xy = self.to_plane(lats, lons)
        points = shapely.points(xy)
        if not len(self) or not len(points):
            nothing = np.zeros(0)
            return np.zeros(0, np.int64), np.zeros(0, np.int64), nothing, nothing, nothing
        if landmarks:
            p_far, f_far = self.far_tree.query(points, predicate="dwithin", distance=radius_m)
            p_near, f_near = self.near_tree.query(
                points, predicate="dwithin", distance=radius_m if near_m is None else near_m)
            p_idx = np.concatenate([p_far, p_near])
            f_idx = np.concatenate([self.far_idx[f_far], self.near_idx[f_near]])
        else:
            p_idx, f_idx = self.tree.query(points, predicate="dwithin", distance=radius_m)
        if keep is not None:
            wanted = keep[f_idx]
            p_idx, f_idx = p_idx[wanted], f_idx[wanted]
        order = np.lexsort((f_idx, p_idx))
        p_idx, f_idx = p_idx[order].astype(np.int64), f_idx[order].astype(np.int64)
        dist, bearing, depth = self.measure(
            points, xy, p_idx, f_idx, bearings=landmarks if bearings is None else bearings)
        return p_idx, f_idx, dist, bearing, depth

    def around(self, lats, lons, radius_m: float, *, landmarks: bool = False,
               near_m: float | None = None) -> list[Nearby]:
        """For each point, the features (``landmarks``: the direction targets only) within
        ``radius_m`` of it (any part of them); with ``landmarks`` and ``near_m``, the
        targets that are no landmark (streets, kinds) within ``near_m`` only."""
        n = len(np.atleast_1d(np.asarray(lats, float)))
        p_idx, f_idx, dist, bearing, depth = self.pairs(lats, lons, radius_m,
                                                        landmarks=landmarks, near_m=near_m)
        bounds = np.searchsorted(p_idx, np.arange(n + 1))
        out = []
        for i in range(n):
            s = slice(bounds[i], bounds[i + 1])
            out.append(Nearby(f_idx[s], dist[s], bearing[s], depth[s]))
        return out


def _describe(tags: dict) -> tuple:
    """``(nouns, area setting, line settings, street, landmark noun, name, toward kinds)``
    of a feature."""
    # a name tagged with several values ("Retzer Bundesstraße;Ringstraße") is asked as
    # either of them
    name = " or ".join(part.strip() for part in str(tags.get("name", "")).split(";")
                       if part.strip()) or None
    word = words.street_word(tags)
    street = (word, name) if word and name else None
    nouns = words.kind_nouns(tags)
    area = words.area_setting(tags)
    lines = words.line_settings(tags)
    landmark = words.landmark_noun(tags)
    return nouns, area, lines, street, landmark, name, words.toward_kinds(tags)
