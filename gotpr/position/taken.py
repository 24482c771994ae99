"""A map object another text object names outright is not also the vaguer one.

"the bridge over the giessen, hotel landhaus am giessen ~30m w": the map's hotel
*Landhaus am Giessen* is a fair match of the text's "giessen" (a word of its name) and
the exact one of "hotel landhaus am giessen". Two things the text names apart are two
things on the map, so a candidate another text object matches outright (at
``TakenParams.outright`` or more) counts for the others, whose match of it is weaker by
more than ``margin``, only ``share`` of their credit: softly, so that a text naming one
thing twice ("the CIAM, the water interpretation centre") still finds it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gotpr.position.lattice import Objects


@dataclass(frozen=True)
class TakenParams:
    """Knobs of :func:`taken_elsewhere` (chosen on the hand-written ``tune`` halves)."""

    outright: float = 0.9
    margin: float = 0.1
    share: float = 0.5


def taken_elsewhere(cand: Objects, params: TakenParams) -> Objects:
    """``cand`` with each candidate's credit scaled by ``params.share`` for the text
    objects that match it worse (by more than ``margin``) than another text object
    matches it outright; the elements and their order are unchanged."""
    if len(cand.local) < 2 or not len(cand.elems):
        return cand
    best = np.zeros(len(cand.elems), np.float32)
    for loc, credit in zip(cand.local, cand.credit, strict=True):
        np.maximum.at(best, loc, credit)
    share = np.float32(params.share)
    out = []
    for loc, credit in zip(cand.local, cand.credit, strict=True):
        top = best[loc]
        taken = (top >= params.outright) & (credit < top - params.margin)
        out.append(np.where(taken, credit * share, credit).astype(np.float32))
    return Objects(elems=cand.elems, local=cand.local, credit=out)
