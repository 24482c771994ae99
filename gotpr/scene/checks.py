"""Invariants of the scene tables, as plain functions (Dagster asset checks wrap them).

Each returns ``(n_bad, message)``: zero bad rows means the check passes.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from gotpr.scene.geometry import direction


def cells_have_min_nodes(cells: pd.DataFrame, nodes: pd.DataFrame, min_nodes: int):
    counts = nodes.groupby("cell_id").size().reindex(cells["cell_id"], fill_value=0)
    bad = int((counts < min_nodes).sum())
    bad += int((counts.to_numpy() != cells["n_nodes"].to_numpy()).sum())
    return bad, f"{bad} cells with fewer than {min_nodes} nodes or a wrong n_nodes"


def edges_within_cell(nodes: pd.DataFrame, edges: pd.DataFrame):
    keys = pd.MultiIndex.from_frame(nodes[["cell_id", "node_id"]])
    src_ok = pd.MultiIndex.from_arrays([edges["cell_id"], edges["src"]]).isin(keys)
    dst_ok = pd.MultiIndex.from_arrays([edges["cell_id"], edges["dst"]]).isin(keys)
    bad = int((~(src_ok & dst_ok)).sum())
    return bad, f"{bad} edges reference a node outside their own cell"


def relations_match_positions(nodes: pd.DataFrame, edges: pd.DataFrame):
    pos = nodes.set_index(["cell_id", "node_id"])[["east_m", "north_m"]]
    a = pos.loc[pd.MultiIndex.from_arrays([edges["cell_id"], edges["src"]])].to_numpy(float)
    b = pos.loc[pd.MultiIndex.from_arrays([edges["cell_id"], edges["dst"]])].to_numpy(float)
    d = a - b
    expected = np.array([direction(e, n) for e, n in d], dtype=object)
    bad = int((expected != edges["relation"].to_numpy()).sum())
    return bad, f"{bad} edges whose relation disagrees with the node positions"


def positions_finite(nodes: pd.DataFrame):
    cols = ["east_m", "north_m", "dist_m", "bearing"]
    bad = int((~np.isfinite(nodes[cols].to_numpy(float))).any(axis=1).sum())
    return bad, f"{bad} nodes with a NaN or infinite position"


def positions_within_radius(nodes: pd.DataFrame, radius_m: float):
    r = np.hypot(nodes["east_m"].to_numpy(float), nodes["north_m"].to_numpy(float))
    bad = int((r > radius_m + 1e-3).sum())
    return bad, f"{bad} nodes farther than {radius_m:g} m from their cell point"
