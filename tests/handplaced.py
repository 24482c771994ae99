"""Hand-placed cells for tests of what a cell's scene and ring hold: cells on one meridian,
each with its objects at given offsets from its point."""

from __future__ import annotations

import numpy as np
import pandas as pd

from gotpr.scene.citygraphs import CityGraphs
from gotpr.scene.geometry import EARTH_RADIUS_M


def hand_placed_cells(cells: dict[int, tuple[float, list[tuple[int, str, float, float]]]]
                      ) -> CityGraphs:
    """A city "t" of ``{cell: (north_m, [(osm_id, label, east_m, north_m)])}``: each cell
    stands ``north_m`` north of the equator on the prime meridian, its objects at the
    offsets given (metres from the cell's point), no edges."""
    rows = [{"city": "t", "cell_id": c, "node_id": i, "osm_type": "node", "osm_id": oid,
             "label": lab, "name": None, "tag_key": "amenity", "tag_value": lab,
             "east_m": e, "north_m": n, "dist_m": float(np.hypot(e, n)), "bearing": 0.0}
            for c, (_, objs) in cells.items() for i, (oid, lab, e, n) in enumerate(objs)]
    lat = [np.degrees(north / EARTH_RADIUS_M) for north, _ in cells.values()]
    frame = pd.DataFrame({"city": "t", "cell_id": list(cells), "lat": lat, "lon": 0.0,
                          "n_nodes": [len(v[1]) for v in cells.values()], "split": "test"})
    edges = pd.DataFrame(columns=["city", "cell_id", "src", "dst", "relation", "dist_m"])
    return CityGraphs.from_tables("t", frame, pd.DataFrame(rows), edges)
