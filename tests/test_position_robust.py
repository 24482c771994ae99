"""One wrong statement: the object that does not fit the others is left out of the lattice's
fit (issue 16/18), on hand-placed geometry; the real-city cases are in
tests/test_position_robust_city.py."""

import numpy as np
import pytest
import shapely
from conftest import geoms_table

from gotpr.position.geoms import CityGeometry
from gotpr.position.lattice import LatticeParams, Objects, score_points, view
from gotpr.position.robust import RobustParams, leave_one_out, without
from gotpr.retrieval.match import MatchParams
from gotpr.scene.graph import SceneGraph

LAT0, LON0 = 48.41, 15.60
#: A kiosk 20 m north of the spot, a bench 20 m east, a fountain 20 m south, a tree 20 m west.
PLACED = {"kiosk": (0, 20), "bench": (20, 0), "fountain": (0, -20), "tree": (-20, 0)}


@pytest.fixture(scope="module")
def square():
    shapes = [("point", shapely.Point(*xy)) for xy in PLACED.values()]
    return CityGeometry.from_arrow(geoms_table(shapes, LAT0, LON0), LAT0, LON0)


def _grid(geo):
    """Lattice points 5 m apart within 50 m of the spot, and their offsets in metres."""
    xs, ys = np.meshgrid(np.arange(-50, 51, 5.0), np.arange(-50, 51, 5.0))
    offsets = np.column_stack([xs.ravel(), ys.ravel()])
    return geo.to_plane(np.full(1, LAT0), np.full(1, LON0))[0] + offsets, offsets


def _text(said: dict[str, str], distances: dict[str, float] | None = None, extra=()):
    """``said``: label -> where it lies from the speaker ("north", "east", ...); ``extra``:
    labels of objects the map does not hold (no candidates)."""
    labels = [*said, *extra, "observer"]
    obs = len(labels) - 1
    edges = [(labels.index(k), obs, d) for k, d in said.items()]
    dist = {labels.index(k): m for k, m in (distances or {}).items()}
    return SceneGraph(labels=labels, edges=edges, observer=obs, distances=dist)


def _fit(geo, text, weights: dict[str, float] | None = None):
    """The lattice's scores of ``text``; ``weights``: label -> the object's weight (1)."""
    objects = [i for i in range(text.n_nodes) if i != text.observer]
    known = list(PLACED)
    local = [np.array([known.index(text.labels[i])]) if text.labels[i] in PLACED
             else np.zeros(0, np.int64) for i in objects]
    cand = Objects(elems=np.arange(len(PLACED)), local=local,
                   credit=[np.ones(len(loc), np.float32) for loc in local])
    pts, offsets = _grid(geo)
    seen = view(pts, geo, cand.elems, LatticeParams())
    weight = np.asarray([(weights or {}).get(text.labels[i], 1.0) for i in objects])
    scored = score_points(text, objects, weight, cand, seen, MatchParams(), LatticeParams())
    return scored, offsets


def _best(total, offsets) -> float:
    """How far the nearest of the best points lies from the spot, in metres (within the
    compass slack a few points fit alike)."""
    top = total >= total.max() - 1e-5
    return float(np.hypot(offsets[top, 0], offsets[top, 1]).min())


CORRECT = {"kiosk": "north", "bench": "east", "fountain": "south", "tree": "west"}


def test_each_object_s_loss_is_what_it_costs_the_total(square):
    scored, _ = _fit(square, _text(CORRECT, {"kiosk": 20.0}))
    # observer relations only: the label mean and the relation mean each reach 1
    full = 1.0 + MatchParams().relation_weight
    np.testing.assert_allclose(scored.total + scored.loss.sum(axis=1), full, atol=1e-5)
    assert (scored.loss >= -1e-6).all()


def test_a_correct_description_keeps_every_object_and_its_spot(square):
    scored, offsets = _fit(square, _text(CORRECT))
    assert _best(scored.total, offsets) < 1.0
    assert leave_one_out(scored.total, scored.loss, RobustParams()) is None


def test_a_swapped_direction_is_left_out_and_the_spot_found_again(square):
    swapped = _text({**CORRECT, "tree": "east"})
    # the tree weighs most (a rare word): the full fit follows its wrong direction
    scored, offsets = _fit(square, swapped, {"tree": 3.0})
    assert _best(scored.total, offsets) >= 10.0
    left = leave_one_out(scored.total, scored.loss, RobustParams())
    assert left is not None and swapped.labels[left.slot] == "tree"
    assert left.gain >= RobustParams().margin
    fixed = without(scored.total, scored.loss, left, RobustParams())
    assert _best(fixed, offsets) < 1.0


def test_an_object_the_map_lacks_is_not_what_is_left_out(square):
    # a church no candidate stands for costs the same everywhere: leaving it out moves
    # nothing, so it is never the object left out
    scored, offsets = _fit(square, _text(CORRECT, extra=("church",)))
    assert leave_one_out(scored.total, scored.loss, RobustParams()) is None
    assert _best(scored.total, offsets) < 1.0
    swapped = _text({**CORRECT, "tree": "east"}, extra=("church",))
    scored, offsets = _fit(square, swapped)
    left = leave_one_out(scored.total, scored.loss, RobustParams())
    assert left is not None and swapped.labels[left.slot] == "tree"


def test_two_objects_are_too_few_to_leave_one_out(square):
    scored, _ = _fit(square, _text({"kiosk": "north", "tree": "east"}))
    assert leave_one_out(scored.total, scored.loss, RobustParams()) is None
    two = RobustParams(min_objects=2, clear=0.0)
    assert leave_one_out(scored.total, scored.loss, two) is not None
