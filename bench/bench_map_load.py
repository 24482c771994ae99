"""What a served city's map features cost: the questions and the drawing, loaded as serve does.

For one built city, each run is a fresh process that opens the city's
:class:`~gotpr.locate.locator.Locator`, then times building its questions
(``Locator.questioner()``) and its offline map (``svgmap.city_drawing``) and reads the
resident memory they add (after ``malloc_trim``), the ``osm_features`` reads they make and
whether geopandas got imported. ``--checkouts`` compares source trees in one run (runs
interleaved, medians, ratios against the first tree): a checkout older than
``Locator.map_features`` loads its map the way its serve did (``svgmap.CityMap.load``).

    .venv/bin/python bench/bench_map_load.py --city dev_helsinki \\
        --cities-file /tmp/wh/human_dev_cities.toml --checkouts /work/main . --runs 5
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path


def _rss_mb() -> float:
    with open("/proc/self/status", encoding="ascii") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise RuntimeError("no VmRSS in /proc/self/status")


def _settled_rss_mb() -> float:
    import ctypes

    gc.collect()
    ctypes.CDLL("libc.so.6").malloc_trim(0)  # freed memory back to the system first
    return _rss_mb()


def child(city: str, cities_file: str | None) -> dict:
    """One measurement in this process (the source tree on ``sys.path``)."""
    from gotpr.locate.locator import Locator
    from gotpr.report import svgmap
    from gotpr.store import warehouse
    from gotpr.threads import single_thread_inference

    single_thread_inference()
    locator = Locator.open(city, cities_file=cities_file)
    reads = []

    def counted(read):
        def counting(table, *args, **kwargs):
            reads.append(table)
            return read(table, *args, **kwargs)
        return counting

    warehouse.read_table = counted(warehouse.read_table)
    warehouse.read_columns = counted(warehouse.read_columns)
    before = _settled_rss_mb()
    started = time.perf_counter()
    questioner = locator.questioner()
    asked = time.perf_counter()
    if hasattr(svgmap, "city_drawing"):
        drawing = svgmap.city_drawing(locator)
    else:  # a checkout from before Locator.map_features
        drawing = svgmap.CityMap.load(city)
    drawn = time.perf_counter()
    return {"questions_s": asked - started, "map_s": drawn - asked, "total_s": drawn - started,
            "rss_mb": _settled_rss_mb() - before, "features": len(drawing),
            "questions": len(questioner.keys), "osm_reads": reads.count("osm_features"),
            "geopandas": "geopandas" in sys.modules}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--city", required=True)
    ap.add_argument("--cities-file", default=None)
    ap.add_argument("--checkouts", nargs="+", type=Path, default=[Path(".")])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        print(json.dumps(child(args.city, args.cities_file)))
        return
    rows: dict[Path, list[dict]] = {c: [] for c in args.checkouts}
    for _ in range(args.runs):
        for tree in args.checkouts:
            cmd = [sys.executable, __file__, "--child", "--city", args.city]
            if args.cities_file:
                cmd += ["--cities-file", args.cities_file]
            env = dict(os.environ, PYTHONPATH=str(tree.resolve()))
            done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
            rows[tree].append(json.loads(done.stdout.strip().splitlines()[-1]))
    keys = ("questions_s", "map_s", "total_s", "rss_mb")
    first = {k: statistics.median(r[k] for r in rows[args.checkouts[0]]) for k in keys}
    print(f"{args.city}: {args.runs} runs per tree, interleaved; medians, ratio against "
          f"{args.checkouts[0]}")
    print("| tree | features | questions | osm_features reads | geopandas | questions s | "
          "map s | total s | ratio | RSS added MB | ratio | RSS min-max MB |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for tree, runs in rows.items():
        med = {k: statistics.median(r[k] for r in runs) for k in keys}
        rss = [r["rss_mb"] for r in runs]
        print(f"| {tree} | {runs[0]['features']:,} | {runs[0]['questions']:,} | "
              f"{runs[0]['osm_reads']} | {'yes' if runs[0]['geopandas'] else 'no'} | "
              f"{med['questions_s']:.2f} | {med['map_s']:.2f} | {med['total_s']:.2f} | "
              f"{med['total_s'] / first['total_s']:.2f} | {med['rss_mb']:.0f} | "
              f"{med['rss_mb'] / first['rss_mb']:.2f} | {min(rss):.0f}-{max(rss):.0f} |")


if __name__ == "__main__":
    main()
