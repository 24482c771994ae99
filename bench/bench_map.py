"""The offline map (issue 16): how long drawing an answer's neighbourhood takes, and its size.

For each built dev-region city (``bench/bench_human.py`` builds them into
``$GOTPR_WAREHOUSE``, default ``/tmp/gotpr_human_wh``; read-only here) it loads the
city's map geometry once, answers each hand-written description of the region with
the default method and draws the top-k answers' neighbourhood
(:func:`gotpr.report.svgmap.render_svg`), printing per city: load time, locate p50
(the same-run reference), render p50/p90, their ratio, SVG size p50/max and the
frame's span. ``--shot FILE.png`` also writes the ``--map`` page of one description
and screenshots it in headless Chromium (``/usr/bin/chromium``).

    .venv/bin/python bench/bench_map.py [--regions krems helsinki] [--n 20] [--k 5]
        [--shot docs/img/offline_map.png --shot-region helsinki --shot-id he-001]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path


def _p(values: list[float], q: float) -> float:
    values = sorted(values)
    return values[min(len(values) - 1, int(round(q * (len(values) - 1))))]


def _screenshot(html: str, png: Path) -> None:
    from playwright.sync_api import sync_playwright

    page_file = png.with_suffix(".html")
    page_file.write_text(html, encoding="utf-8")
    try:
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path="/usr/bin/chromium", headless=True)
            page = browser.new_page(viewport={"width": 1000, "height": 900})
            page.goto(page_file.resolve().as_uri())
            page.screenshot(path=str(png), full_page=True)
            browser.close()
    finally:
        page_file.unlink(missing_ok=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--regions", nargs="*", default=None)
    ap.add_argument("--n", type=int, default=20, help="descriptions per region")
    ap.add_argument("--k", type=int, default=5)
    ap.add_argument("--shot", type=Path, default=None)
    ap.add_argument("--shot-region", default="helsinki")
    ap.add_argument("--shot-id", default=None, help="the description to screenshot")
    args = ap.parse_args()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    os.environ.setdefault("GOTPR_WAREHOUSE", str(Path(tempfile.gettempdir()) / "gotpr_human_wh"))
    from gotpr.evaluate import human
    from gotpr.locate.locator import Locator
    from gotpr.report.mappage import answer_page
    from gotpr.report.svgmap import DrawableFeatures, frame_for, render_svg
    from gotpr.store.features import OsmFeatures

    cities_file = str(Path(os.environ["GOTPR_WAREHOUSE"]) / "human_dev_cities.toml")
    queries = human.load_set()
    regions = args.regions or sorted(queries["region"].unique())
    rows = []
    for region in regions:
        city = human.DEV_CITY_PREFIX + region
        started = time.perf_counter()
        city_map = DrawableFeatures.from_features(OsmFeatures.load(city))
        load_ms = (time.perf_counter() - started) * 1000
        locator = Locator.open(city, cities_file=cities_file)
        texts = queries[queries["region"] == region].head(args.n)
        locate_ms, render_ms, size_kb, span_m = [], [], [], []
        for _, q in texts.iterrows():
            started = time.perf_counter()
            answer = locator.locate(q["text"], top_k=args.k)
            locate_ms.append((time.perf_counter() - started) * 1000)
            started = time.perf_counter()
            svg = render_svg(city_map, answer.results)
            render_ms.append((time.perf_counter() - started) * 1000)
            size_kb.append(len(svg.encode("utf-8")) / 1024)
            frame, _ = frame_for(answer.results)
            span_m.append(max(frame.width, frame.height))
            if args.shot and region == args.shot_region and (
                    args.shot_id in (None, q["id"])):
                args.shot.parent.mkdir(parents=True, exist_ok=True)
                _screenshot(answer_page(answer, city_map, text=q["text"]), args.shot)
                print(f"screenshot of {q['id']}: {args.shot}")
                args.shot = None
        rows.append((city, len(city_map), load_ms, len(texts), statistics.median(locate_ms),
                     statistics.median(render_ms), _p(render_ms, 0.9),
                     statistics.median(render_ms) / statistics.median(locate_ms),
                     statistics.median(size_kb), max(size_kb), statistics.median(span_m)))
    head = ("city", "features", "load ms", "n", "locate p50 ms", "render p50 ms",
            "render p90 ms", "render/locate", "SVG p50 KB", "SVG max KB", "span p50 m")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        print(f"| {r[0]} | {r[1]:,} | {r[2]:.0f} | {r[3]} | {r[4]:.1f} | {r[5]:.1f} | "
              f"{r[6]:.1f} | {r[7]:.2f} | {r[8]:.0f} | {r[9]:.0f} | {r[10]:.0f} |")


if __name__ == "__main__":
    main()
