"""Warm p50 of choosing the questions on the hand-written texts that are asked, beside
parse alone in the same run (issue 18's timing target: <= 20 ms p50).

``bench/bench_locate.py --human`` takes its ``ask`` p50 over every text, and most texts ask
nothing; this takes it over the texts whose answer carries questions. Every text of the
clean and hurried sets in each dev city, twice, after five warm-up queries::

    GOTPR_WAREHOUSE=WH GOTPR_CITIES=WH/human_dev_cities.toml bench/bench_ask_time.py [REGION ...]
"""

from __future__ import annotations

import statistics
import sys

import pandas as pd

from gotpr import Locator
from gotpr.evaluate import human
from gotpr.threads import single_thread_inference

ROUNDS = 2
WARM_UP = 5


def main(regions: list[str]) -> None:
    single_thread_inference()  # times as `gotpr locate` answers
    rows = pd.concat([human.load_set(human.set_path(name)) for name in ("clean", "hurried")])
    for region in regions:
        city = human.DEV_CITY_PREFIX + region
        loc = Locator.open(city)
        texts = list(rows[rows["region"] == region]["text"])
        for text in texts[:WARM_UP]:
            loc.locate(text, top_k=5)
        ask, parse, asked = [], [], 0
        for round_ in range(ROUNDS):
            for text in texts:
                answer = loc.locate(text, top_k=5)
                parse.append(answer.timings_ms["parse"])
                if answer.questions:
                    ask.append(answer.timings_ms["ask"])
                    asked += round_ == 0
        if not ask:
            print(f"{city}: no text was asked about")
            continue
        a, p = statistics.median(ask), statistics.median(parse)
        print(f"{city}: {len(texts)} texts x {ROUNDS}, {asked} asked; choosing p50 on the "
              f"asked texts {a:.2f} ms, parse alone p50 {p:.2f} ms ({a / p:.2f} x parse)",
              flush=True)


if __name__ == "__main__":
    main(sys.argv[1:] or ["helsinki", "krems"])
