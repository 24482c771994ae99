"""Rebuild only the ``cell_index`` of some built cities, with the warehouse's checkpoint.

For comparing checkpoints (issue 19): put a checkpoint at ``<warehouse>/models/
gotpr-embedder.pt`` (its card beside it), then rebuild the cities' indexes with it; the
other tables stay as they are.

    GOTPR_WAREHOUSE=/tmp/wh .venv/bin/python bench/reindex_cells.py --cities-file \\
        /tmp/wh/human_dev_cities.toml dev_krems dev_helsinki
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("cities", nargs="+")
    ap.add_argument("--cities-file", type=Path, required=True)
    args = ap.parse_args()
    import dagster as dg

    from gotpr.store.sql import refresh_views
    from pipelines.definitions import build_definitions, materialize

    root = Path(os.environ["GOTPR_WAREHOUSE"])
    for city in args.cities:
        result = materialize(build_definitions(str(args.cities_file), root),
                             selection=dg.AssetSelection.assets("cell_index"),
                             partition_key=city, instance=dg.DagsterInstance.ephemeral(),
                             raise_on_error=True)
        print(city, "rebuilt" if result.success else "FAILED", flush=True)
    refresh_views(root)


if __name__ == "__main__":
    main()
