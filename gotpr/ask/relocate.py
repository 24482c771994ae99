"""Answers as evidence on the position, not only on the places: re-weigh the lattice.

A place is a peak of the refinement's lattice (:mod:`gotpr.position.refine`), and its
probability is the mass of the lattice points nearest to it. An answer says something
about every point: "yes, a pharmacy within about 30 m" holds at the points near the
pharmacy, wherever the place's peak was. So each point's log-probability gets the
answers' log-likelihood there (soft, as in :mod:`gotpr.ask.choose`), each place's mass
is summed again over its points, and a place moves to its best point when the answers
favour it over the peak: a near miss 40 m from the true spot moves to where the
answered thing really is.

Or (:func:`reform`, the default) the places the answers changed are formed again from
the re-weighed lattice, as the refinement formed them from the description alone
(:mod:`gotpr.spread`): distinct peaks of the mass after the answers, each put at the
best of the finer points searched around it, every point's mass to its nearest new
place. A place the answers left as it was (its own points read alike, or the mass about
it kept: :func:`standing`) stands where the refinement put it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr

from gotpr.ask import choose
from gotpr.ask.questions import Questioner, reach_for, soften
from gotpr.spread import SPARE_PEAKS, Spread, disc_mass, mass_radii, nearest, peaks, settle

#: A place moves to one of its points only where the answers favour that point over its
#: peak by more than this (nats): a near-equal pull is no reason to move.
MOVE_NATS = 0.2
#: Where places that end up within the distinct-place distance merge: at the best of
#: their positions after the answers (True) or at the likeliest place's (False).
MERGE_AT_BEST = True
#: Places formed again after the answers (:func:`reform`) stand at the peaks of the
#: re-weighed mass seen through a disc this share of the distinct-place distance
#: across (the disc each place stands for), not of the points' own probabilities: after
#: the answers the mass often sits spread over a few metres beside a lone likelier point.
REFORM_DISC = 0.5
#: Merged places whose standings (scores after the answers) lie within this many nats
#: stand where the most mass after the answers lies within :data:`MERGE_DISC` of the
#: distinct-place distance (about one lattice step) of one of their positions: a lone
#: point's score alone does not decide a near tie, the points around it do.
MERGE_TIE_NATS = 0.5
MERGE_DISC = 0.34
#: After the answers, the places whose mass lies within this many nats of the top
#: place's share their mass in proportion to the mass within :data:`REFORM_DISC` of the
#: distinct-place distance of where each stands (a near tie is decided by the mass
#: about each place, not by which place the points between them happen to be nearest).
TIE_ORDER_NATS = 0.3
#: Places formed again (:func:`reform`) re-form only where the answers changed a place:
#: a place stands where the refinement put it (and keeps its points) when the answers
#: read its own points alike (:func:`told_apart` under :data:`STAND_TOLD_NATS`) or left
#: the mass about it as it was (:func:`mass_change` under :data:`STAND_KEPT_NATS`),
#: both over the disc of :data:`REFORM_DISC` of the distinct-place distance it stands
#: for. Otherwise re-forming would move a place the answers said nothing new about,
#: only because the disc judges its points otherwise than the refinement's finer search.
STAND_TOLD_NATS = 0.25
STAND_KEPT_NATS = 0.2


@dataclass(frozen=True)
class Reweighed:
    """A spread and the answers' log-likelihood at each of its points, computed once for
    everything that reads the lattice after the answers (the places' masses, the next
    questions' yes shares).

    ``keys`` and ``values`` are the answers with a yes or no (don't knows left out).
    """

    spread: Spread
    keys: tuple[str, ...]
    values: tuple[bool, ...]
    error_rate: float
    #: ``log P(answers | point)`` per lattice point (zeros without answers).
    ll: np.ndarray

    @classmethod
    def of(cls, questioner: Questioner, spread: Spread, keys: Sequence[str],
           values: Sequence[bool], *, error_rate: float = choose.ERROR_RATE) -> Reweighed:
        keys, values = tuple(keys), tuple(values)
        ll = log_likelihood(questioner, keys, values, spread.lat, spread.lon,
                            softness=spread.step_m / 2.0, error_rate=error_rate)
        return cls(spread=spread, keys=keys, values=values, error_rate=error_rate, ll=ll)

    @property
    def softness(self) -> float:
        """How uncertain an answer at a lattice point is (metres): half the spacing, the
        point standing for the square around it."""
        return self.spread.step_m / 2.0

    def at(self, questioner: Questioner, lats, lons) -> np.ndarray:
        """The answers' log-likelihood at other positions, as uncertain as a point's."""
        return log_likelihood(questioner, self.keys, self.values, lats, lons,
                              softness=self.softness, error_rate=self.error_rate)


@dataclass
class Moved:
    """The places after the answers: position, mass (share of the lattice's), radius, and
    ``alive`` (False for a place merged into a likelier one it moved next to)."""

    lat: np.ndarray
    lon: np.ndarray
    mass: np.ndarray
    radius_m: np.ndarray
    alive: np.ndarray


def log_likelihood(questioner: Questioner, keys: Sequence[str], values: Sequence[bool],
                   lats, lons, *, softness: float,
                   error_rate: float = choose.ERROR_RATE) -> np.ndarray:
    """Sum over the answers of ``log P(answer | position)`` at each of the positions,
    each position uncertain by ``softness`` metres."""
    lats = np.atleast_1d(np.asarray(lats, float))
    out = np.zeros(len(lats))
    if not keys:
        return out
    margin = questioner.key_margins(list(keys), lats, lons, reach_m=reach_for(softness))
    p_yes = ndtr(margin / soften(softness, keys))  # -inf margin: a clear no
    ly = choose.likelihood_yes(p_yes, error_rate)
    for row, value in zip(ly, values, strict=True):
        out += np.log(row if value else 1.0 - row)
    return out


def relocate(questioner: Questioner, lats, lons, lattice: Reweighed) -> Moved:
    """The places ``(lats, lons)`` (those of ``lattice.spread``, in its ``place_logit``
    order) after the answers that re-weighed the lattice.

    A lattice point stands for the square around it, so its answers are uncertain by
    half the spacing (and so are the places' own points'). Each lattice point belongs to
    its nearest place (as in the refinement). A place's
    own point counts as good as the best of its points before the answers (it is the
    peak the refinement chose); a point of its own replaces it only where the answers
    favour that point by more than the description does the peak (and by
    :data:`MOVE_NATS`).
    """
    spread = lattice.spread
    plane = questioner.map.to_plane
    xy_c = plane(lats, lons)
    xy_p = plane(spread.lat, spread.lon)
    n = len(xy_c)
    owner = np.argmin(((xy_p[:, None, :] - xy_c[None, :, :]) ** 2).sum(axis=2), axis=1)
    ll_p = lattice.ll
    ll_c = lattice.at(questioner, lats, lons)
    top = float(spread.logit.max())
    post_p = np.exp(spread.logit - top + ll_p)
    best_own = np.full(n, -np.inf)
    np.maximum.at(best_own, owner, spread.logit)
    peak = np.maximum(np.asarray(spread.place_logit, float), best_own) + ll_c
    new_xy = xy_c.copy()
    new_lat = np.asarray(lats, float).copy()
    new_lon = np.asarray(lons, float).copy()
    score = spread.logit + ll_p
    # each place's standing after the answers: its peak's, or the point it moved to
    standing = peak.copy()
    for k in range(n):
        mine = np.flatnonzero(owner == k)
        if not len(mine):
            continue
        j = mine[int(np.argmax(score[mine]))]
        if score[j] > peak[k] + MOVE_NATS:
            new_xy[k] = xy_p[j]
            new_lat[k], new_lon[k] = spread.lat[j], spread.lon[j]
            standing[k] = score[j]
    mass = np.bincount(owner, weights=post_p, minlength=n)
    total = mass.sum()
    mass = mass / total if total > 0 else np.full(n, 1.0 / max(n, 1))
    alive = np.ones(n, bool)
    into = np.arange(n)
    for k in np.argsort(-mass, kind="stable"):
        if not alive[k]:
            continue
        close = alive & (np.linalg.norm(new_xy - new_xy[k], axis=1) < spread.distinct_m)
        close[k] = False
        if close.any():
            if MERGE_AT_BEST:
                # the merged place stands where the best of them stood
                group = np.flatnonzero(close | (np.arange(n) == k))
                b = group[int(np.argmax(standing[group]))]
                if np.ptp(standing[group]) < MERGE_TIE_NATS:
                    # a near tie of their points: where more of the mass lies about it
                    near = [post_p[np.linalg.norm(xy_p - new_xy[g], axis=1)
                                   <= MERGE_DISC * spread.distinct_m].sum() for g in group]
                    b = group[int(np.argmax(near))]
                new_xy[k] = new_xy[b]
                new_lat[k], new_lon[k] = new_lat[b], new_lon[b]
            mass[k] += mass[close].sum()
            mass[close] = 0.0
            alive[close] = False
            into[close] = k
    if TIE_ORDER_NATS > 0 and alive.any():
        # the top place's near tie shares its mass by the mass about where each stands
        top_m = mass[alive].max()
        tie = np.flatnonzero(alive & (mass > 0)
                             & (np.log(top_m) - np.log(np.maximum(mass, 1e-300)) < TIE_ORDER_NATS))
        if len(tie) > 1:
            near = disc_mass(new_xy[tie], xy_p, post_p, REFORM_DISC * spread.distinct_m)
            if near.sum() > 0:
                mass[tie] = near / near.sum() * mass[tie].sum()
    # each point's mass stays with the place its own place merged into
    radius = np.asarray(mass_radii(xy_p, post_p, into[owner], new_xy, spread.mass,
                                   spread.min_radius_m)[1])
    return Moved(lat=new_lat, lon=new_lon, mass=mass, radius_m=radius, alive=alive)


def _in_discs(at: np.ndarray, pts: np.ndarray, radius_m: float) -> np.ndarray:
    """``(len(at), len(pts))``: 1.0 where a point lies within ``radius_m`` of a position."""
    return (((at[:, None, :] - pts[None, :, :]) ** 2).sum(axis=2)
             <= radius_m * radius_m).astype(float)


def told_apart(spread: Spread, ll: np.ndarray, n: int, radius_m: float) -> np.ndarray:
    """How far the answers tell each place's own lattice points apart (nats): the
    standard deviation of their log-likelihood ``ll`` over the points within
    ``radius_m`` of each of the first ``n`` places (``spread.place_xy``), weighed by the
    points' probability before the answers; 0 for a place without points."""
    inside = _in_discs(np.asarray(spread.place_xy, float)[:n], spread.xy, radius_m)
    w = np.exp(spread.logit - float(spread.logit.max()))
    total = np.maximum(inside @ w, 1e-300)
    mean = (inside @ (w * ll)) / total
    var = ((inside * (ll[None, :] - mean[:, None]) ** 2) @ w) / total
    return np.sqrt(np.maximum(var, 0.0))


def mass_change(spread: Spread, ll: np.ndarray, n: int, radius_m: float) -> np.ndarray:
    """How far the answers moved each place's share of the lattice (nats): the log of
    its share after them over its share before, both of the points within ``radius_m``
    of each of the first ``n`` places (``spread.place_xy``)."""
    inside = _in_discs(np.asarray(spread.place_xy, float)[:n], spread.xy, radius_m)
    before = np.exp(spread.logit - float(spread.logit.max()))
    after = before * np.exp(ll - float(ll.max()))
    return (np.log(inside @ (after / after.sum()) + 1e-300)
            - np.log(inside @ (before / before.sum()) + 1e-300))


def standing(spread: Spread, ll: np.ndarray, n: int) -> np.ndarray:
    """Which of the first ``n`` places the answers (log-likelihood ``ll`` per lattice
    point) leave as they were: their own points read alike, or the mass about them kept
    (:data:`STAND_TOLD_NATS`, :data:`STAND_KEPT_NATS`)."""
    radius = REFORM_DISC * spread.distinct_m
    return ((told_apart(spread, ll, n, radius) < STAND_TOLD_NATS)
            | (np.abs(mass_change(spread, ll, n, radius)) < STAND_KEPT_NATS))


def reform(questioner: Questioner, lats, lons, lattice: Reweighed, *,
           disc_m: float | None = None, stand: bool = True) -> Moved:
    """The places formed again from the lattice after the answers, in the slots of the
    places ``(lats, lons)`` they replace (those of ``lattice.spread``).

    As the refinement forms them (:func:`gotpr.spread.peaks`, :func:`~gotpr.spread.settle`,
    on the spread's own plane and distinct-place distance): up to as many places as
    there were, from as many distinct peaks as it took, each at the best point
    searched around it (a peak the refinement searched finely keeps its fine points,
    their scores re-weighed too; another stands at its lattice point), every lattice
    point's mass to its nearest place. Peaks and points are judged by the re-weighed
    mass within ``disc_m`` of them (:func:`gotpr.spread.disc_mass`; None:
    :data:`REFORM_DISC` of the distinct-place distance; 0: by their own
    log-probabilities, the refinement's way, which gives its places back without
    answers). With ``stand``, a place the answers left as it was (:func:`standing`: its
    own points read alike, or the mass about it kept) stands where it stood, in its own
    slot, and no new peak is taken among the lattice points nearest to it; the rest are
    formed again (False: every place is formed again). A new place lies among the
    points of a place formed again, so it may stand a little nearer a standing place
    than the distinct-place distance. Each new place, likeliest first, takes the slot of
    the nearest old place not taken yet; slots left over are not places any more
    (``alive`` False, no mass).
    Where the places are fixed sites (``spread.fine`` None: the ranked cells' centres),
    they stay, and only the masses are summed again.
    """
    spread = lattice.spread
    lats, lons = np.asarray(lats, float), np.asarray(lons, float)
    n = len(lats)
    logit = spread.logit + lattice.ll
    prob = np.exp(logit - float(logit.max()))
    prob = prob / prob.sum()
    plane = questioner.map.to_plane
    if spread.fine is None or spread.xy is None:
        owner = nearest(plane(spread.lat, spread.lon), plane(lats, lons))
        mass = np.bincount(owner, weights=prob, minlength=n)
        radius = mass_radii(plane(spread.lat, spread.lon), prob, owner, plane(lats, lons),
                            spread.mass, spread.min_radius_m)[1]
        return Moved(lat=lats.copy(), lon=lons.copy(), mass=mass,
                     radius_m=np.asarray(radius), alive=np.ones(n, bool))
    fine = spread.fine
    disc = REFORM_DISC * spread.distinct_m if disc_m is None else float(disc_m)
    stand = (standing(spread, lattice.ll, n)
             if stand and lattice.keys and spread.place_xy is not None else np.zeros(n, bool))
    stand_xy = np.asarray(spread.place_xy, float)[:n][stand]

    def judged(xy, own):  # what a peak or a point is judged by
        if disc <= 0:
            return own
        # the disc's mass first, the point's own log-probability only between equals
        return np.log(disc_mass(xy, spread.xy, prob, disc) + 1e-300) + 1e-6 * (own - top)

    top = float(logit.max())
    lattice_score = judged(spread.xy, logit)
    if len(stand_xy):
        # the standing places keep their points: no new peak among them
        mine = nearest(spread.xy, np.asarray(spread.place_xy, float)[:n])
        lattice_score = np.where(stand[mine], -np.inf, lattice_score)
    picks = np.asarray(peaks(spread.xy, lattice_score,
                             max(spread.wanted, n) + SPARE_PEAKS, spread.distinct_m), np.int64)
    searched = np.isin(fine.around, picks)
    bare = picks[~np.isin(picks, fine.around)]
    slot = {int(p): g for g, p in enumerate(picks)}
    group = np.array([slot[int(a)] for a in fine.around[searched]]
                     + [slot[int(p)] for p in bare], np.int64)
    own = np.concatenate([fine.logit[searched] + lattice.at(
        questioner, fine.lat[searched], fine.lon[searched]), logit[bare]])
    xy = np.concatenate([fine.xy[searched], spread.xy[bare]])
    score = judged(xy, own)
    lat = np.concatenate([fine.lat[searched], spread.lat[bare]])
    lon = np.concatenate([fine.lon[searched], spread.lon[bare]])
    free = n - int(stand.sum())
    kept = (settle(xy, score, group, free, spread.distinct_m) if free and len(picks)
            else np.zeros(0, np.int64))
    kept = kept[np.isfinite(score[kept])]
    at = np.concatenate([stand_xy, xy[kept]])
    owner = nearest(spread.xy, at)
    shares, radii = mass_radii(spread.xy, prob, owner, at, spread.mass, spread.min_radius_m)
    out = Moved(lat=lats.copy(), lon=lons.copy(), mass=np.zeros(n), radius_m=np.full(n, np.nan),
                alive=np.zeros(n, bool))
    n_stand = len(stand_xy)
    for j, k in enumerate(np.flatnonzero(stand)):  # in their own slots, where they stood
        out.mass[k], out.radius_m[k], out.alive[k] = shares[j], radii[j], True
    # each new place into the slot of the nearest old one still free, likeliest first
    old = plane(lats, lons)
    new = plane(lat[kept], lon[kept])
    for j in np.argsort(-np.asarray(shares[n_stand:]), kind="stable"):
        d = np.linalg.norm(old - new[j], axis=1)
        d[out.alive] = np.inf
        k = int(np.argmin(d))
        out.lat[k], out.lon[k] = lat[kept[j]], lon[kept[j]]
        out.mass[k], out.radius_m[k], out.alive[k] = (shares[n_stand + j], radii[n_stand + j],
                                                      True)
    return out
