"""Benchmark the description parser: milliseconds per description.

Usage::

    python bench/bench_parse.py [-n 500] [--batch-size 64] [--seed 0] [--human]
        [--names CITY]

Parses ``n`` descriptions one call at a time (``parse_description``) and in
``nlp.pipe`` batches (``parse_many``) and prints median and p95 milliseconds
per description. The texts come from a built-in set of varied, realistic
sentences, composed with a fixed seed; when a ``descriptions`` table exists
under ``$GOTPR_WAREHOUSE/parquet/descriptions`` its texts are benchmarked as
well, and its ground truth scored with :func:`gotpr.text.parse_quality.parse_quality`.
``--human`` adds the hand-written dev sets (clean and hurried, issue 21) as sources;
``--names CITY`` parses every source with that built city's names as well (what
``gotpr locate`` does), in extra rows. The spaCy model is loaded once, before any timing.
"""

from __future__ import annotations

import argparse
import random
import statistics
import time

import pandas as pd

from gotpr import settings
from gotpr.text.parse import load_nlp, parse_description, parse_many
from gotpr.text.parse_quality import parse_quality

#: Hand-written descriptions in the shapes people use.
SENTENCES = [
    "The parking is north of the school.",
    "North of the school is a parking.",
    "There is a cafe to the east of the bank.",
    "A bakery lies west of the church, and a pharmacy is south of it.",
    "To my north there is a car park.",
    "East of me is a church.",
    "I'm standing next to a bus stop.",
    "I am outside a pharmacy; there's a car park to my north and a church east of it.",
    "There are a school, a park and a cafe.",
    "A supermarket and a bank are south of the tram stop.",
    "The roadside parking lot is next to St. Mary's church.",
    "Karl-Wilhelm-Straße is south of Tim Hortons.",
    "You'll find a coffee shop just north of the Aldi.",
    "Standing by the fountain, I see the town hall to the south.",
    "The closest thing is a bus stop, with a bakery to its west.",
    "I'm at the corner of King Street and Queen Street, there is a Starbucks north of me.",
    "we are in front of the train station. a kiosk is to our west",
    "Right next to me there's a post office, and further south a big old church.",
    "The hospital lies to the south-west of the fire station, while the police station is "
    "east of it.",
    "Hello! So I'm kind of lost. I can see a big church and there's a Subway sandwich shop "
    "right next to me. Also a park to the west.",
    "On my right is a Lidl supermarket and behind it a car wash.",
    "The museum, the library and the town hall are all east of the square.",
    "The bus stop is in front of the school, which is south of the church.",
    "There's an ALDI supermarket to the north and a Lidl to the south of me.",
]

_OBJECTS = [
    "bakery", "pharmacy", "church", "car park", "bus stop", "school", "playground", "bank",
    "post office", "supermarket", "kiosk", "fountain", "dentist", "hairdresser", "hotel",
    "restaurant", "tram stop", "bicycle parking", "parking lot", "library", "cinema",
    "Westpac branch", "Tim Hortons", "McDonald's", "Marienplatz", "petrol station",
]
_DIRS = ["north", "south", "east", "west", "northeast", "south-west"]
_SHAPES = [
    "The {a} is {d} of the {b}.",
    "{D} of the {b} is a {a}.",
    "There is a {a} to the {d} of the {b}.",
    "A {a} lies {d} of the {b}, and a {c} is {d2} of it.",
    "To my {d} there is a {a}.",
    "{D} of me is a {a}.",
    "I'm standing next to a {a}.",
    "I am outside a {a}; there's a {b} to my {d} and a {c} {d2} of it.",
    "There are a {a}, a {b} and a {c}.",
    "A {a} and a {b} are {d} of the {c}.",
    "I can see a {a} on my left and a {b} across from the {c}.",
]


def builtin_texts(n: int, seed: int) -> list[str]:
    """``n`` descriptions: the hand-written set, then seeded compositions."""
    rng = random.Random(seed)
    texts = list(SENTENCES)
    while len(texts) < n:
        a, b, c = rng.sample(_OBJECTS, 3)
        d, d2 = rng.choice(_DIRS), rng.choice(_DIRS)
        parts = [
            rng.choice(_SHAPES).format(a=a, b=b, c=c, d=d, D=d.capitalize(), d2=d2)
            for _ in range(rng.randint(1, 3))
        ]
        texts.append(" ".join(parts))
    return texts[:n]


def warehouse_descriptions(n: int, seed: int) -> pd.DataFrame | None:
    """Up to ``n`` rows of the descriptions table, or None when it is absent."""
    from gotpr.store import warehouse

    files = warehouse.partition_files("descriptions", settings.warehouse_dir())
    if not files:
        return None
    df = pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)
    if df.empty:
        return None
    return df.sample(n=min(n, len(df)), random_state=seed).reset_index(drop=True)


def time_single(texts: list[str], nlp, **names) -> list[float]:
    out = []
    for text in texts:
        t0 = time.perf_counter()
        parse_description(text, nlp, **names)
        out.append((time.perf_counter() - t0) * 1000)
    return out


def time_batched(texts: list[str], nlp, batch_size: int, **names) -> list[float]:
    """Milliseconds per description of each batch (batch time / batch size)."""
    out = []
    for k in range(0, len(texts), batch_size):
        batch = texts[k : k + batch_size]
        t0 = time.perf_counter()
        parse_many(batch, nlp, batch_size=batch_size, **names)
        out.append((time.perf_counter() - t0) * 1000 / len(batch))
    return out


def rewrite_share(texts: list[str], nlp, names) -> tuple[float, float, float]:
    """p50 of the whole parse and of its rewrite before spaCy, timed text by text in turn,
    and parse / (parse - rewrite): what the rewrite costs against a parse without it."""
    from gotpr.text.parse.clean import clean_text
    from gotpr.text.parse.normalise import normalise

    whole, rewrite = [], []
    for text in texts:
        t0 = time.perf_counter()
        normalise(clean_text(text), names)
        t1 = time.perf_counter()
        parse_description(text, nlp, names=names)
        t2 = time.perf_counter()
        rewrite.append((t1 - t0) * 1000)
        whole.append((t2 - t1) * 1000)
    w, r = statistics.median(whole), statistics.median(rewrite)
    return w, r, w / max(w - r, 1e-9)


def human_texts() -> dict[str, list[str]]:
    """The hand-written dev sets' texts by set."""
    from gotpr.evaluate import human

    root = settings.REPO_ROOT / "bench" / "data"
    return {f"human {name}": human.load_set(root / folder)["text"].tolist()
            for name, folder in (("clean", "human_dev"), ("hurried", "human_hurried"))}


def city_names(city: str):
    """The name vocabulary of a built city (``gotpr locate`` parses with it)."""
    from gotpr.retrieval.vocabulary import name_vocabulary
    from gotpr.scene.citygraphs import CityGraphs

    return name_vocabulary(CityGraphs.load(city))


def _row(source: str, mode: str, ms: list[float], n: int) -> dict:
    ms = sorted(ms)
    return {
        "source": source,
        "mode": mode,
        "n": n,
        "median_ms": round(statistics.median(ms), 2),
        "p95_ms": round(ms[min(len(ms) - 1, int(0.95 * len(ms)))], 2),
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=500, help="descriptions per source")
    ap.add_argument("--batch-size", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--human", action="store_true", help="add the hand-written dev sets")
    ap.add_argument("--names", metavar="CITY", default=None,
                    help="also parse with this built city's names")
    args = ap.parse_args(argv)

    t0 = time.perf_counter()
    nlp = load_nlp()
    load_s = time.perf_counter() - t0
    sources = {"builtin": builtin_texts(args.n, args.seed)}
    table = warehouse_descriptions(args.n, args.seed)
    if table is not None:
        sources["warehouse"] = [str(t) for t in table["text"]]
    if args.human:
        sources.update(human_texts())
    names = city_names(args.names) if args.names else None

    parse_many(sources["builtin"][:32], nlp)  # warm-up: first calls allocate
    rows = []
    for name, texts in sources.items():
        rows.append(_row(name, "single call", time_single(texts, nlp), len(texts)))
        rows.append(
            _row(name, f"nlp.pipe batch {args.batch_size}",
                 time_batched(texts, nlp, args.batch_size), len(texts))
        )
        if names is not None:
            rows.append(_row(name, f"single call, {args.names} names",
                             time_single(texts, nlp, names=names), len(texts)))
    print(f"spaCy model {settings.SPACY_MODEL} loaded in {load_s:.2f} s; "
          f"pipes: {', '.join(nlp.pipe_names)}")
    print(pd.DataFrame(rows).to_string(index=False))
    if names is not None:
        print(f"\nrewrite before spaCy (issue 21), {args.names} names, text by text:")
        for name, texts in sources.items():
            w, r, ratio = rewrite_share(texts, nlp, names)
            print(f"  {name:14s} parse p50 {w:6.2f} ms, rewrite p50 {r:5.3f} ms, "
                  f"parse / (parse - rewrite) {ratio:.3f}")

    if table is not None and {"truth_nodes", "truth_edges", "tier"} <= set(table.columns):
        results = parse_many(sources["warehouse"], nlp, batch_size=args.batch_size)
        print()
        print(parse_quality(table, results).to_string(index=False, float_format="%.3f"))


if __name__ == "__main__":
    main()
