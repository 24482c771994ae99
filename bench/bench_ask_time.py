"""Warm p50 of choosing the questions on the hand-written texts that are asked, beside
parse alone in the same run (issue 18's timing target: <= 20 ms p50).

``bench/bench_locate.py --human`` takes its ``ask`` p50 over every text, and most texts ask
nothing; this takes it over the texts whose answer carries questions. Every text of the
clean and hurried sets in each dev city, twice, after five warm-up queries::

    GOTPR_WAREHOUSE=WH GOTPR_CITIES=WH/human_dev_cities.toml bench/bench_ask_time.py [REGION ...]

``--cpu`` also times the same two stages in the thread's CPU time (``time.thread_time``):
on a machine shared with other work the wall times grow with the load, the CPU time of
the query's own work much less, so before/after pairs measured at different loads stay
comparable.
"""

from __future__ import annotations

import argparse
import statistics
import time

import pandas as pd

from gotpr import Locator
from gotpr.evaluate import human
from gotpr.locate import locator as locate
from gotpr.threads import single_thread_inference

ROUNDS = 2
WARM_UP = 5


def _cpu_hooks() -> dict[str, float]:
    """Thread CPU milliseconds of the last query's parse and choosing, by wrapping the
    two calls the locator makes for them (measurement only: results are untouched)."""
    last = {"parse": 0.0, "ask": 0.0}

    def timed(stage, fn):
        def run(*args, **kwargs):
            t0 = time.thread_time()
            try:
                return fn(*args, **kwargs)
            finally:
                last[stage] = (time.thread_time() - t0) * 1000
        return run

    locate.parse_description = timed("parse", locate.parse_description)
    locate.Locator._ask = timed("ask", locate.Locator._ask)
    return last


def main(regions: list[str], cpu: bool = False) -> None:
    single_thread_inference()  # times as `gotpr locate` answers
    last = _cpu_hooks() if cpu else None
    rows = pd.concat([human.load_set(human.set_path(name)) for name in ("clean", "hurried")])
    for region in regions:
        city = human.DEV_CITY_PREFIX + region
        loc = Locator.open(city)
        texts = list(rows[rows["region"] == region]["text"])
        for text in texts[:WARM_UP]:
            loc.locate(text, top_k=5)
        ask, parse, asked = [], [], 0
        ask_cpu, parse_cpu = [], []
        for round_ in range(ROUNDS):
            for text in texts:
                answer = loc.locate(text, top_k=5)
                parse.append(answer.timings_ms["parse"])
                if last is not None:
                    parse_cpu.append(last["parse"])
                if answer.questions:
                    ask.append(answer.timings_ms["ask"])
                    asked += round_ == 0
                    if last is not None:
                        ask_cpu.append(last["ask"])
        if not ask:
            print(f"{city}: no text was asked about")
            continue
        a, p = statistics.median(ask), statistics.median(parse)
        line = (f"{city}: {len(texts)} texts x {ROUNDS}, {asked} asked; choosing p50 on the "
                f"asked texts {a:.2f} ms, parse alone p50 {p:.2f} ms ({a / p:.2f} x parse)")
        if last is not None:
            a, p = statistics.median(ask_cpu), statistics.median(parse_cpu)
            line += f"; CPU time: choosing {a:.2f} ms, parse {p:.2f} ms ({a / p:.2f} x parse)"
        print(line, flush=True)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("regions", nargs="*", default=["helsinki", "krems"])
    parser.add_argument("--cpu", action="store_true",
                        help="also the thread CPU time of choosing and of parse")
    args = parser.parse_args()
    main(args.regions, cpu=args.cpu)
