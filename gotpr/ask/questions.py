"""Yes/no questions made from what the map says around the candidate places.

A question is a predicate on the map around a point, under a stable key
(``near|pharmacy``, ``street|street|Bay Street``, ``in|in a park``,
``dir|church:St. Veit|north``, ``dir|way/123|north`` for an unnamed landmark,
``side|Bay Street|north`` for the side of a street one stands on, ``toward|main
road|north`` for a kind seen a short way off): the same
key is asked of every candidate and of the simulated caller. Each key has a *margin*
at a point, in metres, positive for yes (``30 - distance`` for "within about 30 m",
the depth inside a park, the sideways distance into a compass sector). Around a
candidate the answer is soft: its position is uncertain by a few metres (its
``softness``), so a pharmacy 28 m away is a yes with a probability near one half. At
the true spot (softness 0) it is the plain yes or no the map gives.
"""

from __future__ import annotations

import functools
import hashlib
import re
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import shapely
from scipy.special import ndtr

from gotpr.ask.surroundings import NameableFeatures
from gotpr.ask.words import article, fold

#: "within about 30 m".
NEAR_M = 30.0
#: On a street: its centre line this close.
STREET_M = 12.0
#: On a path, a bridge, a tram street (a line setting).
LINE_M = 6.0
#: A landmark is asked about from at most this far, and from no closer than
#: :data:`LANDMARK_MIN_M` (right beside it, its direction is no help).
LANDMARK_M = 200.0
LANDMARK_MIN_M = 15.0
#: A named street's or a kind's direction ("Is there a main road to your north?") is
#: asked about from at most this far: a street is seen from nearer than a church.
TOWARD_M = 80.0
#: Compass sectors (centre bearing) of the direction questions.
SECTORS = {"north": 0.0, "east": 90.0, "south": 180.0, "west": 270.0}
#: How uncertain a caller's own yes or no is near a question's edge (metres, by the
#: key's kind): "within about 30 m" said of a thing 31 m off, "to your north" of one
#: just past the sector's edge. Added (in quadrature) to a position's softness wherever
#: an answer is weighed, never at the caller's own spot.
#: Only "within about 30 m" is vague: softer directions (8 m) lost more answers that
#: helped than they saved on the tune halves (docs/results.md, firstans).
VAGUENESS_M = {"near": 6.0, "named": 6.0, "dir": 0.0, "side": 0.0, "toward": 0.0,
               "street": 0.0, "on": 0.0, "in": 0.0}
#: Marks an area key in the reach table: its margin is the depth inside, else minus
#: the distance.
_AREA = -1.0

_ID = re.compile(r"^q([0-9a-f]{3})([0-9a-f]{6})$")


@functools.lru_cache(maxsize=64)
def city_tag(city: str) -> str:
    return hashlib.sha1(city.encode("utf-8")).hexdigest()[:3]


@functools.lru_cache(maxsize=65536)
def question_id(city: str, key: str) -> str:
    """A stable short id: ``q`` + 3 hex digits of the city + 6 of the question's key."""
    return "q" + city_tag(city) + hashlib.sha1(key.encode("utf-8")).hexdigest()[:6]


def id_city_part(qid: str) -> str | None:
    """The city part of a well-formed question id, or None for a malformed one."""
    m = _ID.match(qid)
    return m.group(1) if m else None


def reach_margin(reach: np.ndarray, dist: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """A feature's margin for a key with ``reach`` (metres, or :data:`_AREA`): the reach
    less the distance, for an area the depth inside it (else minus the distance)."""
    return np.where(reach == _AREA, np.where(dist == 0, depth, -dist), reach - dist)


def sector_margin(dist: np.ndarray, bearing: np.ndarray, centre: np.ndarray,
                  limit: np.ndarray | float = LANDMARK_M) -> np.ndarray:
    """A landmark's margin for the compass sector about ``centre`` (degrees): the
    sideways metres into the sector, and no more than the distance ``limit`` leaves."""
    off = np.abs((bearing - centre + 180.0) % 360.0 - 180.0)
    return np.minimum(dist * np.radians(45.0 - off), limit - dist)


def vagueness(key: str) -> float:
    """How uncertain a caller's answer to ``key`` is near its edge (:data:`VAGUENESS_M`)."""
    return VAGUENESS_M.get(key.partition("|")[0], 0.0)


def reach_for(softness: float) -> float:
    """How far past a key's edge to look for features when answers are as uncertain as
    ``softness`` (three times it, widened by the largest :func:`vagueness`)."""
    return 3.0 * float(np.hypot(softness, max(VAGUENESS_M.values())))


def soften(softness: float, keys: Sequence[str]) -> np.ndarray:
    """``softness`` (metres) widened by each key's :func:`vagueness`, as a column: one
    row per key, to divide a ``(len(keys), points)`` array of margins by."""
    v = np.array([vagueness(k) for k in keys], float)
    return np.hypot(float(softness), v)[:, None]


def holds_kind(name: str, noun: str) -> bool:
    """Whether ``name`` holds its kind ``noun`` as a whole word, in any case and with or
    without accents ("Grace Hotel", a hotel; "Café Star Light", a cafe): the question
    then says the name alone, not the kind twice."""
    return bool(noun) and re.search(rf"(?<!\w){re.escape(fold(noun))}(?!\w)",
                                    fold(name)) is not None


@dataclass
class Pool:
    """Every question the map supports around the candidates, and how each would answer.

    ``p_yes[q, c]`` is the chance that candidate ``c``'s position answers yes to
    ``keys[q]``; ``texts[q]`` the question in plain English.
    """

    keys: list[str]
    texts: list[str]
    p_yes: np.ndarray


class Questioner:
    """Every question a city's map can support, indexed for fast margins at many points.

    Built once per city: each feature lists its question keys with the reach (metres)
    that makes a yes (:data:`NEAR_M`, :data:`STREET_M`, :data:`LINE_M`) or the area mark.
    """

    def __init__(self, city_map: NameableFeatures):
        self.map = city_map
        self.keys: list[str] = []
        self.texts: list[str] = []
        key_of: dict[str, int] = {}

        def key_id(key: str, text: str) -> int:
            if key not in key_of:
                key_of[key] = len(self.keys)
                self.keys.append(key)
                self.texts.append(text)
            return key_of[key]

        indptr, ids, reach = [0], [], []
        # direction targets: per feature (``dir_ptr``) its entries, each with a key per
        # compass sector and how far off it is asked about
        dir_ptr, dir_keys, dir_limit = [0], [], []

        def toward(ref: str, what: str, limit: float, within: str = "") -> None:
            dir_keys.append([key_id(f"{ref}|{word}", f"Is {what} to your {word}{within}?")
                             for word in SECTORS])
            dir_limit.append(limit)

        for f in range(len(city_map)):
            name = city_map.name[f]
            for noun in city_map.nouns[f]:
                a = article(noun)
                ids.append(key_id(f"near|{noun}", f"Is there {a} {noun} within about 30 m of you?"))
                reach.append(NEAR_M)
                if name:
                    said = (f"Is {name} within about 30 m of you?" if holds_kind(name, noun)
                            else f"Is there {a} {noun} called {name} within about 30 m "
                                 f"of you?")
                    ids.append(key_id(f"named|{noun}|{name}", said))
                    reach.append(NEAR_M)
            if city_map.area[f] is not None:
                ids.append(key_id(f"in|{city_map.area[f]}", f"Are you {city_map.area[f]}?"))
                reach.append(_AREA)
            for phrase in city_map.lines[f]:
                ids.append(key_id(f"on|{phrase}", f"Are you {phrase}?"))
                reach.append(LINE_M)
            if city_map.street[f] is not None:
                word, sname = city_map.street[f]
                ids.append(key_id(f"street|{word}|{sname}",
                                  f"Are you on {sname}?" if holds_kind(sname, word)
                                  else f"Are you on {article(word)} {word} called {sname}?"))
                reach.append(STREET_M)
            indptr.append(len(ids))
            if city_map.landmark[f] is not None:
                noun = city_map.landmark[f]
                what = (name if name and holds_kind(name, noun)
                        else f"the {noun} {name}" if name else f"the {noun}")
                # a named landmark is one thing however many elements map it (a hotel's
                # node and its building); an unnamed one is its element
                ref = (f"{noun}:{name}" if name
                       else f"{city_map.osm_type[f]}/{int(city_map.osm_id[f])}")
                toward(f"dir|{ref}", what, LANDMARK_M)
            if city_map.street[f] is not None:  # which side of a street
                word, sname = city_map.street[f]
                toward(f"side|{sname}", sname if holds_kind(sname, word)
                       else f"the {word} called {sname}", TOWARD_M)
            for noun in city_map.toward[f]:
                toward(f"toward|{noun}", f"there {article(noun)} {noun}", TOWARD_M,
                       f", within about {TOWARD_M:.0f} m")
            dir_ptr.append(len(dir_keys))
        self.indptr = np.asarray(indptr, np.int64)
        self.key_ids = np.asarray(ids, np.int64)
        self.reach = np.asarray(reach, float)
        self.dir_ptr = np.asarray(dir_ptr, np.int64)
        self.dir_keys = np.asarray(dir_keys, np.int64).reshape(-1, len(SECTORS))
        self.dir_limit = np.asarray(dir_limit, float)
        self.dir_feature = np.repeat(np.arange(len(city_map)), np.diff(self.dir_ptr))
        self._flat_feature = np.repeat(np.arange(len(city_map)), np.diff(self.indptr))
        # each key's place in the keys' sorted order (a pool lists its keys so)
        self._text_rank = np.empty(len(self.keys), np.int64)
        self._text_rank[sorted(range(len(self.keys)), key=self.keys.__getitem__)] = (
            np.arange(len(self.keys)))
        self._centres = np.array(list(SECTORS.values()))
        self.key_of = key_of
        #: Per key id, the features that carry it and a tree over them (built on use).
        self._by_key: dict[int, tuple] = {}

    def margins(self, lats: Sequence[float], lons: Sequence[float], reach_m: float = 0.0,
                *, only: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(point, key, margin)`` triples, one per point and key seen around it (the
        best margin of its features); a key absent at a point is a clear no there.

        ``reach_m`` widens the search so that a soft answer near its threshold still sees
        the feature. ``only`` (key ids) keeps the triples of those keys alone, and
        measures only the features that carry one of them.
        """
        pts, keys, xs = [], [], []
        keep_near = keep_dir = wanted = None
        if only is not None:
            wanted = np.zeros(len(self.keys), bool)
            wanted[np.asarray(only, np.int64)] = True
            keep_near, keep_dir = self._carriers(wanted)
        p_i, f_i, dist, _, depth = self.map.pairs(lats, lons, NEAR_M + reach_m, keep=keep_near)
        if len(f_i):
            # every key of every feature seen, one entry per (pair, key)
            counts = self.indptr[f_i + 1] - self.indptr[f_i]
            rep = np.repeat(np.arange(len(f_i)), counts)
            flat = (np.repeat(self.indptr[f_i] - np.cumsum(counts) + counts, counts)
                    + np.arange(counts.sum()))
            if wanted is not None:  # the other keys of the features measured
                mine = wanted[self.key_ids[flat]]
                rep, flat = rep[mine], flat[mine]
            pts.append(p_i[rep])
            keys.append(self.key_ids[flat])
            xs.append(reach_margin(self.reach[flat], dist[rep], depth[rep]))
        # the direction targets: bearings only for the pairs some sector is asked from
        xy = self.map.to_plane(lats, lons)
        p_i, f_i, dist, _, _ = self.map.pairs(lats, lons, LANDMARK_M + reach_m,
                                              landmarks=True, near_m=TOWARD_M + reach_m,
                                              bearings=False, keep=keep_dir)
        ok = dist >= LANDMARK_MIN_M  # (a bearing is NaN only at distance 0)
        p_i, f_i, dist = p_i[ok], f_i[ok], dist[ok]
        counts = self.dir_ptr[f_i + 1] - self.dir_ptr[f_i]
        rep = np.repeat(np.arange(len(f_i)), counts)
        entry = (np.repeat(self.dir_ptr[f_i] - np.cumsum(counts) + counts, counts)
                 + np.arange(counts.sum()))
        # each target within its own distance limit (and the soft answers' reach)
        near = dist[rep] <= self.dir_limit[entry] + reach_m
        if wanted is not None:
            near &= wanted[self.dir_keys[entry]].any(axis=1)
        if near.any():
            rep, entry = rep[near], entry[near]
            used = np.flatnonzero(np.bincount(rep, minlength=len(f_i)))
            bearing = np.full(len(f_i), np.nan)
            bearing[used] = self.map.bearings(shapely.points(xy), xy, p_i[used], f_i[used],
                                              dist[used])
            x = sector_margin(dist[rep][:, None], bearing[rep][:, None],
                              self._centres[None, :], self.dir_limit[entry][:, None])
            p_x, k_x, x = np.repeat(p_i[rep], x.shape[1]), self.dir_keys[entry].ravel(), x.ravel()
            if wanted is not None:  # the other sectors of the targets measured
                mine = wanted[k_x]
                p_x, k_x, x = p_x[mine], k_x[mine], x[mine]
            pts.append(p_x)
            keys.append(k_x)
            xs.append(x)
        if not pts:
            return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
        # best margin per (point, key), the pairs in order
        n_keys = len(self.keys)
        pk = np.concatenate(pts) * n_keys + np.concatenate(keys)
        order = np.argsort(pk, kind="stable")
        pk = pk[order]
        starts = np.flatnonzero(np.r_[True, pk[1:] != pk[:-1]])
        x = np.maximum.reduceat(np.concatenate(xs)[order], starts)
        pk = pk[starts]
        return pk // n_keys, pk % n_keys, x

    def _carriers(self, wanted: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per feature, whether it carries a ``wanted`` key (a flag per key id) among its
        keys near by, and among its direction targets."""
        n = len(self.indptr) - 1
        near = np.bincount(self._flat_feature[wanted[self.key_ids]], minlength=n) > 0
        far = np.bincount(self.dir_feature[wanted[self.dir_keys].any(axis=1)],
                          minlength=n) > 0
        return near, far

    def pool(self, lats: Sequence[float], lons: Sequence[float],
             softness: Sequence[float]) -> Pool:
        """The questions some candidate would answer yes to, with every candidate's chance.

        Keys are sorted, so the pool (and the ids) are the same for the same candidates.
        """
        softness = np.asarray(softness, float)
        p, k, x = self.margins(lats, lons, reach_for(float(softness.max(initial=0.0))))
        yes_ids = np.flatnonzero(np.bincount(k[x > 0], minlength=len(self.keys)))  # in order
        by_text = np.argsort(self._text_rank[yes_ids])     # the keys' (unique) text order
        row_of = np.empty(len(yes_ids), np.int64)
        row_of[by_text] = np.arange(len(yes_ids))
        at = np.minimum(np.searchsorted(yes_ids, k), max(len(yes_ids) - 1, 0))
        keep = (yes_ids[at] == k) if len(yes_ids) else np.zeros(len(k), bool)
        out = np.zeros((len(yes_ids), len(softness)))
        s = softness[p[keep]]
        if any(VAGUENESS_M.values()):
            vague = np.array([vagueness(self.keys[i]) for i in yes_ids])
            s = np.where(s > 0, np.hypot(s, vague[at[keep]]), s)
        xk = x[keep]
        out[row_of[at[keep]], p[keep]] = np.where(s > 0, ndtr(xk / np.maximum(s, 1e-9)),
                                                  (xk > 0).astype(float))
        ids = yes_ids[by_text]
        ids = ids.tolist()
        return Pool(keys=[self.keys[i] for i in ids], texts=[self.texts[i] for i in ids],
                    p_yes=out)

    def _features_of(self, kid: int) -> tuple:
        """``(features, reach or sector, tree, is_direction, distance limit)`` of one key
        id."""
        if kid not in self._by_key:
            hit = np.flatnonzero(self.key_ids == kid)
            limit = np.zeros(len(hit))
            if len(hit):
                feats, extra, direction = self._flat_feature[hit], self.reach[hit], False
            else:
                e, j = np.nonzero(self.dir_keys == kid)
                feats, extra, direction = self.dir_feature[e], j.astype(float), True
                limit = self.dir_limit[e]
            tree = shapely.STRtree(self.map.geoms[feats]) if len(feats) else None
            self._by_key[kid] = (feats, extra, tree, direction, limit)
        return self._by_key[kid]

    def key_margins(self, keys: Sequence[str], lats: Sequence[float], lons: Sequence[float],
                    reach_m: float = 0.0) -> np.ndarray:
        """``(len(keys), points)`` margins of a few keys at many points (the same margins
        as :meth:`margins`); ``-inf`` where no feature of the key is within reach.

        For scoring many positions (a lattice) by the answers given: it looks only at
        the features that carry the answered keys.
        """
        xy = self.map.to_plane(lats, lons)
        pts = shapely.points(xy)
        out = np.full((len(keys), len(pts)), -np.inf)
        for r, key in enumerate(keys):
            kid = self.key_of.get(key)
            if kid is None or not len(pts):
                continue
            feats, extra, tree, direction, limit = self._features_of(kid)
            if tree is None:
                continue
            p_i, f_i = tree.query(pts, predicate="dwithin", distance=(
                float(limit.max()) + reach_m if direction
                else float(np.where(extra == _AREA, 0.0, extra).max()) + NEAR_M + reach_m))
            dist, bearing, depth = self.map.measure(pts, xy, p_i, feats[f_i],
                                                    bearings=direction, depths=not direction)
            if direction:
                x = sector_margin(dist, bearing, self._centres[extra[f_i].astype(int)],
                                  limit[f_i])
                ok = dist >= LANDMARK_MIN_M
                p_i, x = p_i[ok], x[ok]
            else:
                x = reach_margin(extra[f_i], dist, depth)
            np.maximum.at(out[r], p_i, x)
        return out

    def truth(self, lat: float, lon: float, keys: Sequence[str]) -> list[bool]:
        """What the map says at one exact point for each key (the simulated caller)."""
        _, k, x = self.margins([lat], [lon])
        yes = {self.keys[i] for i in k[x > 0]}
        return [key in yes for key in keys]
