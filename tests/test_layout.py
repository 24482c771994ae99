"""The nodes a cell is matched on: its own scene and the ring beyond it, on a real extract
and on hand-placed cells."""

import numpy as np
import pytest
from handplaced import hand_placed_cells

from gotpr.cities import City
from gotpr.osm.extract import read_extract
from gotpr.retrieval.ged import exact_similarity
from gotpr.retrieval.match import MatchParams, match_scores, matched_nodes, object_reach
from gotpr.scene.cells import build_scene_tables
from gotpr.scene.citygraphs import CityGraphs
from gotpr.scene.geometry import EARTH_RADIUS_M
from gotpr.scene.graph import SceneGraph

RING_M = 90.0


@pytest.fixture(scope="module")
def kitti(shared_osm):
    """The KITTI patch's scene tables on a 50 m grid, with its feature set."""
    feats = read_extract(shared_osm("karlsruhe-kitti-0005.osm.bz2"))
    b = feats.total_bounds
    city = City(name="t", source="x", spacing_m=50)
    cells, nodes, edges, fs = build_scene_tables(city, feats, (b[1], b[0], b[3], b[2]))
    return CityGraphs.from_tables("t", cells, nodes, edges), fs


def test_the_own_layout_is_the_cells_first_nodes(kitti):
    city, _ = kitti
    lay = city.layout(96)
    combo_of = city.term_combos()[1]
    w = min(96, combo_of.shape[1])
    assert np.array_equal(lay.combo_of, combo_of[:, :w])
    assert np.array_equal(lay.pos, city.pos[:, :w])
    real = city.term_idx[:, :w, 0] >= 0
    assert np.array_equal(lay.source >= 0, real)
    assert lay.ring_m is None and not lay.need.any()


def test_ring_nodes_are_other_cells_things_beyond_the_scene(kitti):
    """Every ring node is a feature of another cell's scene, not of this one's, once, at
    the nearest point the other scenes give it: never nearer than the feature's true
    nearest point, and exactly there for a point feature."""
    city, fs = kitti
    lay = city.layout(96, RING_M)
    width = city.label_idx.shape[1]
    nodes = city.nodes
    row_of_node = city.row_of(nodes["cell_id"].to_numpy())
    key_at = np.full(city.label_idx.shape, "", dtype=object)
    key_at[row_of_node, nodes["node_id"].to_numpy()] = (
        nodes["osm_type"].astype(str) + "/" + nodes["osm_id"].astype(str)).to_numpy()
    n_ring = 0
    for row in range(len(city)):
        cols = np.arange(lay.own[row], lay.width)
        cols = cols[lay.source[row, cols] >= 0]
        if not len(cols):
            continue
        src = lay.source[row, cols]
        src_row, src_col = src // width, src % width
        assert (src_row != row).all()
        keys = key_at[src_row, src_col]
        assert len(set(keys)) == len(keys)
        assert not set(keys) & set(key_at[row][key_at[row] != ""])
        dist = np.hypot(lay.pos[row, cols, 0], lay.pos[row, cols, 1])
        assert (dist > 50.0).all() and (dist <= RING_M + 0.01).all()
        assert np.allclose(lay.need[row, cols], dist, atol=0.01)
        # the true nearest points from this cell's point, as a wider scene would have them
        seen = fs.nodes_around([city.lat[row]], [city.lon[row]], RING_M + 5.0)
        truth = dict(zip(seen["osm_type"].astype(str) + "/" + seen["osm_id"].astype(str),
                         seen["dist_m"], strict=True))
        for key, d, r, c in zip(keys, dist, src_row, src_col, strict=True):
            assert truth[key] <= d + 0.2
            if np.hypot(*city.pos[r, c]) < 0.05 and key.startswith("node/"):
                assert abs(truth[key] - d) < 0.5
        n_ring += len(cols)
    assert n_ring > len(city)  # most cells see something beyond their scene


def test_ring_point_features_within_reach_are_all_there(kitti):
    """A point feature of some scene between 50 m and the ring's radius of a cell point
    is in that cell's ring (the cut at ``max_nodes`` aside)."""
    city, _ = kitti
    lay = city.layout(None, RING_M)
    nodes = city.nodes
    lat0, lon0 = float(np.mean(city.lat)), float(np.mean(city.lon))

    def plane(lat, lon):
        return np.column_stack([np.radians(lon - lon0) * EARTH_RADIUS_M * np.cos(np.radians(lat0)),
                                np.radians(lat - lat0) * EARTH_RADIUS_M])

    centre = plane(city.lat, city.lon)
    rows = city.row_of(nodes["cell_id"].to_numpy())
    xy = centre[rows] + nodes[["east_m", "north_m"]].to_numpy(float)
    points = (nodes["osm_type"] == "node").to_numpy()
    width = city.label_idx.shape[1]
    for row in range(0, len(city), 7):
        d = np.hypot(*(xy - centre[row]).T)
        own = set(nodes["osm_id"].to_numpy()[(rows == row) & points])
        want = set(nodes["osm_id"].to_numpy()[points & (d > 50.5) & (d < RING_M - 0.5)]) - own
        src = lay.source[row, lay.own[row]:]
        src = src[src >= 0]
        got = set(city.nodes.set_index(["cell_id", "node_id"]).loc[
            list(zip(city.cell_ids[src // width], src % width, strict=True)),
            "osm_id"].to_numpy()) if len(src) else set()
        assert want <= got


# Cell 1 stands 50 m north of cell 0; the bus stop lies 10 m south of cell 0, so 60 m
# from cell 1's point: outside its scene, in its ring.
CELLS = {
    0: (0.0, [(1, "bus stop", 0.0, -10.0), (2, "bench", 5.0, 5.0)]),
    1: (50.0, [(2, "bench", 5.0, -45.0), (3, "tree", 0.0, 5.0)]),
    2: (400.0, [(4, "tree", 0.0, 5.0), (5, "bench", 3.0, 3.0)]),
}
RING = MatchParams(ring_m=RING_M, ring_credit=0.6, ring_slack_m=30.0)
OWN = MatchParams(ring_m=None)


def _said(metres):
    g = SceneGraph(["bus stop", "tree", "observer"], edges=[(0, 2, "south"), (1, 2, "near")],
                   observer=2)
    if metres is not None:
        g.distances[0] = metres
    return g


def test_a_stated_distance_reaches_into_the_ring_and_nothing_else_does():
    city = hand_placed_cells(CELLS)
    far = _said(55.0)
    plain = match_scores(far, city, exact_similarity, params=OWN)
    ring = match_scores(far, city, exact_similarity, params=RING)
    assert plain[1] < plain[0]  # cell 1 cannot see the bus stop in its own scene
    assert ring[1] > plain[1] and ring[1] > ring[2]
    assert ring[0] == pytest.approx(plain[0]) and ring[2] == pytest.approx(plain[2])
    # no stated distance, or one the spot's offset cannot stretch to 60 m: no ring
    for metres in (None, 10.0):
        g = _said(metres)
        assert object_reach(g, [0, 1], RING) is None
        assert np.array_equal(match_scores(g, city, exact_similarity, params=RING),
                              match_scores(g, city, exact_similarity, params=OWN))


def test_ring_credit_falls_with_distance_and_the_sparse_form_equals_the_dense():
    city = hand_placed_cells(CELLS)
    g = _said(55.0)
    nodes, credit = matched_nodes(g, city, exact_similarity, [1], RING)
    lay = city.layout(RING.max_nodes, RING_M, RING.far_m)
    col = nodes[0, 0]
    assert col >= lay.own[1] and lay.pos[1, col] == pytest.approx((0.0, -60.0), abs=0.05)
    # 0.9 at the scene's 50 m, 0.6 at the ring's 90 m: 60 m is a quarter of the way
    assert credit[0, 0] == pytest.approx(0.9 - 0.3 * 10 / 40, abs=1e-4)
    sparse = match_scores(g, city, exact_similarity, params=RING)
    dense = match_scores(g, city, exact_similarity, params=RING, dense=True)
    assert np.array_equal(sparse, dense)
