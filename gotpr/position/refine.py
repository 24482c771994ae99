"""From ranked cells to distinct places: lattice search, probabilities, radius, features.

For the best ``top_cells`` cells of a ranking, the observer's position is searched over a
``step_m`` lattice covering their neighbourhoods (:mod:`gotpr.position.lattice`); each
point's score is the structured match seen from it plus ``cell_weight`` times the
ranking's score of the nearest of those cells (so the method's other signals, lexical
and vector, still count). A softmax over the lattice (``temperature``) gives the
probability mass; non-maximum suppression picks distinct places (no two within
``nms_m``), each point's mass goes to its nearest place, and a place's radius holds
``mass`` of its own share.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from gotpr.position.explain import Match, chosen_candidates, explain_chosen
from gotpr.position.extents import point_extents
from gotpr.position.geoms import CityGeometry, node_elements
from gotpr.position.lattice import (
    LatticeParams,
    Objects,
    Scored,
    fine_points,
    join_lines,
    lattice_points,
    score_points,
    view,
)
from gotpr.position.relations import FineParams, FineScorer, fine_notes, said_as_finer
from gotpr.position.robust import LeftOut, RobustParams, leave_one_out, without
from gotpr.position.streets import StreetSegments, street_elements
from gotpr.position.taken import TakenParams, taken_elsewhere
from gotpr.position.wording import plain_word
from gotpr.retrieval.match import (
    MatchParams,
    match_layout,
    names_in_text,
    object_credits,
    object_reach,
    slot_relations,
)
from gotpr.scene.citygraphs import CityGraphs
from gotpr.scene.graph import SceneGraph
from gotpr.spread import (
    SPARE_PEAKS,
    Fine,
    Spread,
    distinct,
    mass_radii,
    nearest,
    non_increasing,
    peaks,
    settle,
)

#: "Why" names a map object as one the text mentions from this label similarity on (the
#: match credits likenesses from ``MatchParams.sim_floor``, lower).
WHY_MIN_SIMILARITY = 0.5


@dataclass(frozen=True)
class RefineParams:
    """Knobs of the refinement (chosen on the hand-written ``tune`` half)."""

    top_cells: int = 6
    #: Candidates per text object: its best label matches among the top cells' nodes.
    max_candidates: int = 24
    cell_weight: float = 0.1
    #: The softmax temperature over lattice scores, chosen on the tune half so that a
    #: place's 68 % radius holds the true spot about as often as it says.
    temperature: float = 0.12
    nms_m: float = 30.0
    #: Places searched on the fine lattice (the best few); the others keep their coarse
    #: lattice point, 10 m apart.
    fine_places: int = 8
    mass: float = 0.68
    #: The match's stated-distance model seen from a point (None: the match's own).
    distance_weight: float | None = 0.8
    distance_tolerance_m: float | None = None
    lattice: LatticeParams = field(default_factory=LatticeParams)
    #: The finer relations ("across", "corner", "between"; :mod:`gotpr.position.relations`).
    fine: FineParams = field(default_factory=FineParams)
    #: An anchored text's places in the order of the mass they hold (False: of their
    #: lattice peaks, the order that puts more top answers near the spot on ``tune``;
    #: the mass shown beside them is then pooled where a lower place holds more, so
    #: that the probability shown never rises down the list).
    order_by_mass: bool = False
    #: Leaving out the one object that does not fit the others
    #: (:mod:`gotpr.position.robust`); None never leaves one out.
    robust: RobustParams | None = field(default_factory=RobustParams)
    #: A candidate another text object names outright counts less for the others
    #: (:mod:`gotpr.position.taken`); None (the default): each object's credits as
    #: they are. Off for now: with it a wrong answer drops the right place of two
    #: asked descriptions in tests/test_ask_relocate.py's city (docs/results.md,
    #: issue 18, ``named4``); ``RefineParams(taken=TakenParams())`` turns it on.
    taken: TakenParams | None = None


@dataclass
class Place:
    """One distinct answer."""

    lat: float
    lon: float
    row: int  # the cell row it came from (nearest top cell centre)
    score: float
    prob: float
    radius_m: float
    matches: list[Match]
    #: Its own share of the mass (``prob`` is that share pooled with the places above it
    #: where it holds more than they do); what asking back starts from.
    mass: float = 0.0


@dataclass
class Refined:
    """The places, the evidence behind the top one (``features``), the lattice behind
    them (``spread``) and ``explain``: for positions the places move to later (answers
    to questions), each one's cell row, score and why here, as the refinement gives
    them (``explain(lats, lons)``)."""

    places: list[Place]
    features: dict[str, float]
    spread: Spread | None = None
    explain: Callable[..., list[tuple[int, float, list[Match]]]] | None = None
    #: The text object left out of the fit as not agreeing with the others (its
    #: label as the text said it), None when every object was kept.
    left_out: str | None = None


class PositionModel:
    """A city's node geometry, ready to place the observer of a description."""

    def __init__(self, city: CityGraphs, geo: CityGeometry):
        self.city, self.geo = city, geo
        nodes = city.nodes
        rows = city.row_of(nodes["cell_id"].to_numpy())
        self.elem_of = node_elements(nodes, rows, city.label_idx.shape, geo)
        # one label per element: its name when it has one, else its kind word
        elem = self.elem_of[rows, nodes["node_id"].to_numpy()]
        seen, first = np.unique(elem, return_index=True)
        first = first[seen >= 0]
        self._label = np.full(len(geo), "", dtype=object)
        self._label[elem[first]] = nodes["label"].to_numpy(dtype=object)[first]
        named = nodes["name"].notna().to_numpy()[first]
        self._named = set(elem[first][named].tolist())
        self.line_group = _line_groups(self._label, self._named, geo.kind)
        # what an explanation calls it: the name, else the everyday word of its kind
        # where the label is the raw tag value ("primary"; "power line" is one already)
        self._shown = self._label.copy()
        keys = nodes["tag_key"].to_numpy(dtype=object)[first]
        values = nodes["tag_value"].to_numpy(dtype=object)[first]
        for e, is_named, key, value in zip(elem[first], named, keys, values, strict=True):
            if is_named or self._label[e] != value:
                continue
            word = plain_word(key, value)
            if word:
                self._shown[e] = word
        self.centres = geo.to_plane(city.lat, city.lon)
        tag_key = nodes["tag_key"].to_numpy(dtype=object)
        tag_value = nodes["tag_value"].to_numpy(dtype=object)
        # a hamlet's or a suburb's node is seen as the disc the place spans
        extent = point_extents(geo.kind, elem, city.term_idx[rows, nodes["node_id"].to_numpy()],
                               city.terms)
        if extent.any():
            geo.extent = extent
        #: The street lines' segments, for "across the street" and "at the corner".
        self.streets = StreetSegments.of(geo, street_elements(geo, tag_key, tag_value, elem))

    @classmethod
    def load(cls, city: CityGraphs, root: Path | None = None) -> PositionModel | None:
        """None for a city built before ``scene_node_geoms`` existed."""
        geo = CityGeometry.load(city.city, float(np.mean(city.lat)), float(np.mean(city.lon)),
                                root)
        return None if geo is None else cls(city, geo)

    def describe(self, elem: int) -> tuple[str, str, int]:
        osm_type, osm_id = self.geo.keys[elem]
        return str(self._shown[elem]), osm_type, osm_id

    def candidates(self, best_of_combo: np.ndarray, rows: np.ndarray, match: MatchParams,
                   params: RefineParams, reach: np.ndarray | None = None) -> Objects:
        """Each text object's best label matches among the nodes the cells ``rows`` are
        matched on: their own scenes and, with ``reach``
        (:func:`~gotpr.retrieval.match.object_reach`), the ring beyond as far as each
        object reaches."""
        layout = match_layout(self.city, match, ring=reach is not None)[0]
        source = layout.source[rows].ravel()
        elem = np.where(source >= 0, self.elem_of.ravel()[np.maximum(source, 0)], -1)
        combos = layout.combo_of[rows].ravel()
        need = layout.need[rows].ravel()
        real = elem >= 0
        elem, combos, need = elem[real], combos[real], need[real]
        n_t = best_of_combo.shape[0]
        credit = best_of_combo[:, combos]  # (T, nodes of the cells)
        if reach is not None:
            credit = credit * (need[None, :] <= reach[:, None])
        t_of, j = np.nonzero(credit > 0)
        e, f = elem[j], credit[t_of, j]
        # per (object, element) its best credit: sorted by object, element, credit down
        order = np.lexsort((-f, e, t_of))
        t_of, e, f = t_of[order], e[order], f[order]
        first = np.ones(len(e), bool)
        first[1:] = (t_of[1:] != t_of[:-1]) | (e[1:] != e[:-1])
        t_of, e, f = t_of[first], e[first], f[first]
        # per object its best ``max_candidates``, credit down (ties: element order)
        order = np.lexsort((-f, t_of))
        t_of, e, f = t_of[order], e[order], f[order]
        sizes = np.bincount(t_of, minlength=n_t)
        rank = np.arange(len(e)) - np.repeat(np.cumsum(sizes) - sizes, sizes)
        keep = rank < params.max_candidates
        t_of, e, f = t_of[keep], e[keep], f[keep]
        bounds = np.cumsum(np.bincount(t_of, minlength=n_t))[:-1]
        per_elem = np.split(e, bounds) if n_t else []
        per_credit = [c.astype(np.float32) for c in np.split(f, bounds)] if n_t else []
        elems = np.unique(np.concatenate(per_elem)) if per_elem else np.zeros(0, np.int64)
        local = [np.searchsorted(elems, e) for e in per_elem]
        return Objects(elems=elems, local=local, credit=per_credit)

    def refine(self, text: SceneGraph, rows: np.ndarray, scores: np.ndarray, sim_fn,
               *, top_k: int, match: MatchParams | None = None,
               params: RefineParams | None = None, credits: tuple | None = None) -> Refined:
        """Distinct places for ``text`` around the ranked cells ``rows`` (best first).

        ``credits`` is :func:`~gotpr.retrieval.match.object_credits` of ``text`` under
        ``match`` when the ranking computed it already (``Retriever.object_credits``);
        None computes it here.
        """
        match = match or MatchParams()
        params = params or RefineParams()
        explain_match = match
        overrides = {k: getattr(params, k) for k in ("distance_weight", "distance_tolerance_m")
                     if getattr(params, k) is not None}
        if overrides:
            match = replace(match, **overrides)
        if credits is None:
            credits = object_credits(text, self.city, sim_fn, match)
        objects, weight, best_of_combo = credits
        head = np.asarray(rows[:params.top_cells])
        head_scores = np.asarray(scores[:params.top_cells], np.float64)
        cand = self.candidates(best_of_combo, head, match, params,
                               object_reach(text, objects, match))
        if params.taken is not None:
            cand = taken_elsewhere(cand, params.taken)
        centres = self.centres[head]
        lat_p = params.lattice
        fine_scorer = self._fine_scorer(text, objects, weight, cand, centres, params)
        relations = slot_relations(text, objects, weight)
        left: LeftOut | None = None  # decided on the coarse lattice, used by every pass

        def total_at(pts: np.ndarray, *, explain: bool = True):
            seen = join_lines(view(pts, self.geo, cand.elems, lat_p),
                              self.line_group[cand.elems])
            scored = score_points(text, objects, weight, cand, seen, match, lat_p,
                                  points=pts, fine=fine_scorer, explain=explain,
                                  relations=relations)
            near = np.argmin(((pts[:, None, :] - centres[None, :, :]) ** 2).sum(axis=2), axis=1)
            total_v = scored.total + params.cell_weight * head_scores[near]
            return without(total_v, scored.loss, left, params.robust), near, seen, scored

        pts = lattice_points(centres, lat_p)
        # the coarse lattice's terms are not explained
        total, _, _, coarse = total_at(pts, explain=False)
        if params.robust is not None:
            left = leave_one_out(total, coarse.loss, params.robust)
            total = without(total, coarse.loss, left, params.robust)
        left_slot = None if left is None else left.slot
        prob = np.exp((total - total.max()) / params.temperature)
        prob /= prob.sum()
        is_anchored = anchored(text)
        if is_anchored:
            # distinct places on the coarse lattice (spares: the fine step moves them)
            picks = peaks(pts, total, top_k + SPARE_PEAKS, params.nms_m)
            searched = np.asarray(picks[:params.fine_places], np.int64)
            fine, pick_of = fine_points(pts[searched], lat_p)
            n_fine = len(fine)
            rest = np.asarray(picks[params.fine_places:], np.int64)
            fine = np.concatenate([fine, pts[rest]])
            pick_of = np.concatenate([pick_of, params.fine_places + np.arange(len(rest))])
            fine_total, fine_near, seen, scored = total_at(fine)
            kept = settle(fine, fine_total, pick_of, top_k, params.nms_m)
        else:
            # Objects related to each other only: nothing says where among them the
            # speaker stands, and the centre of the cell whose view holds them is the
            # best guess there is (a lattice maximum would be an arbitrary point of a
            # plateau). The places are the ranked cells' centres, their mass the lattice's.
            fine = centres
            fine_total, fine_near, seen, scored = total_at(fine)
            kept = distinct(fine, top_k, params.nms_m)  # in the ranking's order
        xy_all = fine[kept]
        owner = nearest(pts, xy_all)
        if is_anchored:
            lat, lon = self.geo.to_latlon(xy_all)
        else:  # the cells' own centres, not their round trip through the plane
            lat, lon = self.city.lat[head[kept]], self.city.lon[head[kept]]
        shares, radii = mass_radii(pts, prob, owner, xy_all, params.mass, lat_p.fine_step_m)
        if not is_anchored or params.order_by_mass:
            # likeliest first, as the probability shown says: for the ranked centres the
            # ranking chose which cells and the lattice's mass says which of them the
            # structure favours; for an anchored text a broad peak holds more than a
            # sharp higher one. Ties keep the order before (the ranking's, the peaks'),
            # so the first answer never carries less mass than another.
            order = np.argsort(-np.asarray(shares), kind="stable")
            kept, lat, lon = kept[order], np.asarray(lat)[order], np.asarray(lon)[order]
            shares, radii = [shares[i] for i in order], [radii[i] for i in order]
            masses = shares
        else:
            # in the order of the peaks: a sharp high peak may own less of the spread
            # than a broad lower one, and neither can be said to be the likelier place;
            # the places out of order share their mass
            masses, shares = shares, non_increasing(shares)
        # What "why" names as the object the text mentions: only a label of that kind. A
        # weak likeness of two kinds ("church" ~ "restaurant") still scores, but a
        # restaurant is not shown as the church.
        least = (WHY_MIN_SIMILARITY - explain_match.sim_floor) / (1.0 - explain_match.sim_floor)

        def why_at(seen_v, scored_v, total_v, at):
            """At the points ``at`` of a pass: their scores, the matches shown, and the
            first point's matches with every credited candidate (what the confidence
            reads; weak likenesses included, they differ from the shown ones only where
            a weak likeness is an object's best, so the shown matches are reused
            otherwise)."""
            here = Scored(total=total_v[at], credit=[f[at] for f in scored_v.credit])
            disp = seen_v.disp_at(at)
            shown_credit = [np.where(c[None, :] >= least, f, 0.0)
                            for f, c in zip(here.credit, cand.credit, strict=True)]
            chosen = chosen_candidates(credit=shown_credit, disp=disp, local=cand.local)
            top_chosen = chosen_candidates(credit=[f[:1] for f in here.credit],
                                           disp=disp[:1], local=cand.local)
            notes = [fine_notes(scored_v.fine, j) for j in at]
            why = functools.partial(explain_chosen, text, objects=objects, elems=cand.elems,
                                    describe=self.describe, match=explain_match,
                                    relations=relations, fine_pairs=said_as_finer(scored_v.fine),
                                    left_out=left_slot)
            shown = why(chosen=chosen, fine=notes)
            if not len(at) or top_chosen[0] == chosen[0]:
                return here, shown, shown[0] if len(at) else []
            return here, shown, why(chosen=top_chosen, fine=notes[:1])[0]

        def explain(lats, lons) -> list[tuple[int, float, list[Match]]]:
            """For places moved by later evidence: each one's cell row (nearest top cell),
            score and why here at its new position."""
            xy = self.geo.to_plane(np.asarray(lats, float), np.asarray(lons, float))
            total_v, near_v, seen_v, scored_v = total_at(xy)
            shown_v = why_at(seen_v, scored_v, total_v, np.arange(len(xy)))[1]
            return list(zip(head[near_v].tolist(), total_v.tolist(), shown_v, strict=True))

        here_scored, shown, top_matches = why_at(seen, scored, fine_total, kept)
        rows_of = head[fine_near[kept]].tolist()
        places = [Place(lat=la, lon=lo, row=r, score=sc, prob=round(sh, 4),
                        radius_m=round(rad, 1), matches=m, mass=round(ms, 4))
                  for la, lo, r, sc, sh, rad, m, ms in zip(
                      lat.tolist(), lon.tolist(), rows_of, fine_total[kept].tolist(), shares,
                      radii, shown, masses, strict=True)]
        features = _features(places, top_matches, text, objects, here_scored, cand, self._named,
                             pts, prob, head_scores, self.city,
                             weight if left is None else np.delete(weight, left.slot))
        features["left_out"] = 0.0 if left is None else left.gain
        pts_lat, pts_lon = self.geo.to_latlon(pts)
        # for evidence that comes later (asking back): the coarse lattice, its places'
        # own points, and how the places share it
        searched_fine = None
        if is_anchored:  # the fine points, for places formed again after more evidence
            f_lat, f_lon = self.geo.to_latlon(fine[:n_fine])
            searched_fine = Fine(xy=fine[:n_fine], lat=np.asarray(f_lat),
                                 lon=np.asarray(f_lon),
                                 logit=fine_total[:n_fine] / params.temperature,
                                 around=searched[pick_of[:n_fine]])
        spread = Spread(lat=pts_lat, lon=pts_lon, logit=total / params.temperature,
                        place_logit=fine_total[kept] / params.temperature,
                        step_m=lat_p.step_m, mass=params.mass,
                        min_radius_m=lat_p.fine_step_m, distinct_m=params.nms_m,
                        xy=pts, fine=searched_fine, wanted=top_k, place_xy=fine[kept])
        return Refined(places=places, features=features, spread=spread, explain=explain,
                       left_out=None if left is None else text.labels[objects[left.slot]])


    def _fine_scorer(self, text, objects, weight, cand, centres, params: RefineParams
                     ) -> FineScorer | None:
        """The description's finer relations ready to score, or None when it has none
        with the observer at one end."""
        if not text.fine:
            return None
        reach = params.lattice.reach_m + params.lattice.clip_m
        scorer = FineScorer(text, objects, weight, cand, self.geo, self.streets,
                            (centres, reach), params.fine)
        return scorer if scorer.active else None


def anchored(text: SceneGraph) -> bool:
    """Whether the description places its speaker: a relation to the observer or a
    stated distance (else it only relates objects to each other)."""
    return bool(text.distances) or (text.observer is not None and any(
        text.observer in (src, dst) for src, dst, _ in text.edges))


class RememberLast:
    """A label-similarity function that keeps its last answer.

    The ranking's structured match and the refinement ask for the same rows (the
    description's labels against the city's terms) one after the other; wrapped once,
    the second ask costs nothing. Other attributes are the wrapped object's.
    """

    def __init__(self, sim_fn):
        self._fn = sim_fn
        self._key = None
        self._value = None

    def __call__(self, text_labels, map_labels):
        key = (tuple(text_labels), id(map_labels))
        if key != self._key:
            self._value = self._fn(text_labels, map_labels)
            self._key = key
        return self._value

    def __getattr__(self, name):
        return getattr(self._fn, name)


def _line_groups(label: np.ndarray, named: set[int], kind: np.ndarray) -> np.ndarray:
    """Per element, the number of the named line it is a piece of (-1: none): the line
    elements sharing a name (a street or river mapped as several ways) are one group."""
    group = np.full(len(label), -1, np.int64)
    lines = sorted(e for e in named if kind[e] == "line")
    if lines:
        _, ids = np.unique(np.asarray([str(label[e]) for e in lines], dtype=object),
                           return_inverse=True)
        group[lines] = ids
    return group


def _features(places, top_matches, text, objects, here_scored, cand, named, pts, prob,
              head_scores, city, weight):
    """Uncalibrated evidence behind the top answer (the calibrator's inputs);
    ``top_matches`` are its matches before "why" leaves out the weak ones."""
    top = places[0]
    second = places[1] if len(places) > 1 else None
    matched = [float(f[0].max()) if f.shape[1] else 0.0 for f in here_scored.credit]
    held = sum(len(m.held) for m in top_matches)
    failed = sum(len(m.failed) for m in top_matches)
    # A name matched: a text object that says a name of the city, credited by a named
    # map object. A kind word ("a cafe", "bus stop") whose best match happens to be a
    # named object is no name matched: the feature is the text's evidence, not the map's.
    says_name = names_in_text(text, objects, city)
    names = 0.0
    for t, f in enumerate(here_scored.credit):
        if says_name[t] and f.shape[1] and f[0].max() >= 0.8:
            best = int(cand.elems[cand.local[t][int(np.argmax(f[0]))]])
            names = max(names, float(best in named))
    xy = pts[int(np.argmax(prob))]
    spread = float(np.sqrt((prob * ((pts - xy) ** 2).sum(axis=1)).sum()))
    own = np.asarray([p.mass for p in places], float)
    shown_held = [sum(len(m.held) for m in p.matches) for p in places[:2]]
    return {
        # the places' own masses, not the pooled shares shown
        "top_prob": float(top.mass),
        "prob_margin": float(top.mass - (second.mass if second else 0.0)),
        "score_margin": float(top.score - (second.score if second else top.score - 1.0)),
        "radius_m": float(top.radius_m),
        "spread_m": spread,
        "n_objects": float(len(objects)),
        "n_matched": float(sum(m > 0 for m in matched)),
        "mean_credit": float(np.mean(matched)) if matched else 0.0,
        "n_relations": float(len(text.edges)),
        "held_frac": float(held / (held + failed)) if held + failed else 0.0,
        "names_matched": names,
        # how many of the city's cells would hold every object said (but the one left
        # out), were the objects spread independently: each object's weight is the IDF
        # of its best term, the log of one over the share of cells holding it (a name:
        # about one cell)
        "fits_expected": float(len(city) * np.exp(-float(np.sum(weight)))),
        "cell_margin": float(head_scores[0] - head_scores[1]) if len(head_scores) > 1 else 0.0,
        "lattice_score": float(top.score),
        # How many places the description fits about equally: the effective number of
        # the places by their own masses (one over the sum of the squared shares; 1 when
        # one place holds it all). A generic text ("a bench, a bus stop") spreads its mass
        # over several places that each fit, which the top place's share alone does not say.
        "places_eff": float(own.sum() ** 2 / (own ** 2).sum()) if (own > 0).any() else 1.0,
        # The stated relations that hold at the top place beyond those that hold at the
        # second (their shown matches; the top's own count when there is no second): 0
        # where the second place fits the text as well as the first.
        "held_lead": float(shown_held[0] - (shown_held[1] if len(shown_held) > 1 else 0)),
    }
