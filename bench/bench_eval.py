"""Evaluation benchmark: the three target-city extracts end to end, beside the paper.

Builds each city through Dagster (all assets, committed embedder), then prints
recall@1/3/5/10 per tier and method, latency p50/p95 (parse excluded and
included), pairs scored per second, queries/s beside ``bm25``'s and single-call
p50 beside parse alone (same run), and sizes per 1000 cells, and writes the
combined tables to ``<warehouse>/parquet/bench_eval_*``. For the full
evaluation, run ``gotpr evaluate CITY --full`` first and pass ``--skip-build``.

    .venv/bin/python bench/bench_eval.py [--cities karlsruhe_kitti sydney_cbd toronto_downtown]
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

import pandas as pd

from gotpr import settings
from gotpr.store import warehouse

TARGETS = {
    "karlsruhe_kitti": "karlsruhe-kitti-0005.osm.bz2",
    "sydney_cbd": "sydney-cbd.osm.bz2",
    "toronto_downtown": "toronto-downtown.osm.bz2",
}


def cities_file(directory: Path) -> Path:
    osm = settings.shared_dir() / "osm"
    body = "".join(f'[cities.{name}]\nsource = "{osm / f}"\nspacing_m = 50\n\n'
                   for name, f in TARGETS.items())
    path = directory / "bench_cities.toml"
    path.write_text(body, encoding="utf-8")
    return path


def throughput_ratios(timings: pd.DataFrame) -> pd.DataFrame:
    """Per city and method, queries/s of the batched evaluation beside ``bm25``'s in the
    same run, and the single-call p50 beside parse alone (the references a reader can
    measure on their own machine)."""
    out = []
    for city, t in timings.groupby("city", sort=False):
        by = t.set_index("method")
        bm25 = by["queries_per_s"].get("bm25", float("nan"))
        for method, row in by.iterrows():
            out.append({"city": city, "method": method, "queries_per_s": row["queries_per_s"],
                        "x_bm25_queries_per_s": row["queries_per_s"] / bm25,
                        "p50_ms": row["p50_ms"], "parse_p50_ms": row["parse_p50_ms"],
                        "p50_over_parse": row["p50_ms"] / row["parse_p50_ms"]})
    return pd.DataFrame(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--cities", nargs="*", default=list(TARGETS))
    parser.add_argument("--skip-build", action="store_true", help="reuse built cities")
    parser.add_argument("--select", default="all",
                        help="asset groups to (re)build, as for `gotpr build --select`")
    args = parser.parse_args()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    cities = cities_file(Path(tempfile.mkdtemp()))
    from pipelines.build import build_city

    for city in args.cities:
        if not args.skip_build:
            build_city(city, cities_file=str(cities), select=args.select)
    frames = {t: pd.concat([warehouse.read_table(t, c) for c in args.cities])
              for t in ("recall", "timings", "sizes", "parse_quality")}
    from gotpr.evaluate.tiers import PAPER

    with pd.option_context("display.width", 220, "display.max_rows", 500,
                           "display.max_columns", 30):
        r = frames["recall"]
        for col in ("recall_cell", "recall_within_m"):
            wide = r.pivot_table(index=["city", "tier", "method"], columns="k",
                                 values=col).round(3)
            wide["n_queries"] = r.groupby(["city", "tier", "method"])["n_queries"].first()
            print(f"\n== {col} ==\n{wide.to_string()}")
        print("\n== timings (ms per query; pairs scored per second) ==")
        print(frames["timings"].round(3).to_string(index=False))
        print("\n== throughput beside the same run's references ==")
        print(throughput_ratios(frames["timings"]).round(3).to_string(index=False))
        print("\n== sizes ==")
        print(frames["sizes"].round(3).to_string(index=False))
        print("\n== parse quality ==")
        print(frames["parse_quality"].round(3).to_string(index=False))
        print("\n== the paper (city scale) ==")
        print(pd.DataFrame(PAPER).T.to_string())
    for t, frame in frames.items():
        warehouse.write_table(f"bench_eval_{t}", "all", frame)


if __name__ == "__main__":
    main()
