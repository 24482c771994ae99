"""Whether a generation is whole: the files its manifest lists, an index of its own cells."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from gotpr.store._genpaths import INDEX_DIR, PART, TABLES_DIR, read_manifest


def cells_fingerprint(cells_file: Path) -> str | None:
    """A hash of a cells table's ids and positions: an index belongs to exactly these cells."""
    import numpy as np
    import pyarrow.parquet as pq

    if not Path(cells_file).is_file():
        return None
    table = pq.read_table(cells_file, columns=["cell_id", "lat", "lon"])
    digest = hashlib.sha256()
    for name in ("cell_id", "lat", "lon"):
        column = table.column(name).combine_chunks().to_numpy(zero_copy_only=False)
        digest.update(np.ascontiguousarray(column).tobytes())
    return f"sha256:{digest.hexdigest()[:32]}"


def index_ids(index: Path) -> list | None:
    import numpy as np

    try:
        return np.load(index / "ids.npy", allow_pickle=False).tolist()
    except (OSError, ValueError):
        return None


def problems(gen: Path) -> list[str]:
    """What is wrong with a generation: missing files its manifest lists, an index of
    other cells than its table. Empty when it is whole (a staging folder has no manifest
    yet: only its index is checked against its cells)."""
    import pyarrow.parquet as pq

    gen = Path(gen)
    found = []
    manifest = read_manifest(gen)
    for table in manifest.get("tables", {}):
        if not (gen / TABLES_DIR / table / PART).is_file():
            found.append(f"table {table} is missing ({gen / TABLES_DIR / table / PART})")
    index = gen / INDEX_DIR
    cells_file = gen / TABLES_DIR / "cells" / PART
    if manifest.get("cell_index") and not (index / "index.json").is_file():
        found.append(f"the cell index is missing ({index})")
    if (index / "index.json").is_file() and cells_file.is_file():
        ids = index_ids(index)
        cells = pq.read_table(cells_file, columns=["cell_id"]).column("cell_id").to_pylist()
        if ids is None:
            found.append(f"the cell index's ids are unreadable ({index / 'ids.npy'})")
        elif sorted(ids) != sorted(cells):
            found.append(f"the cell index holds {len(ids)} cells, the cells table "
                         f"{len(cells)} (the index was built from other cells)")
        else:
            recorded = index_fingerprint(index)
            if recorded is not None and recorded != cells_fingerprint(cells_file):
                found.append("the cell index was built from other cells than the cells table "
                             "(same ids, other positions)")
    return found


def index_fingerprint(index: Path) -> str | None:
    try:
        meta = json.loads((index / "index.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return (meta.get("built_with") or {}).get("cells_fingerprint")
