"""One-off ``gotpr locate`` as a user feels it: fresh processes, wall time and peak RSS.

Each round runs, one after another (so a slow spell of the machine falls on all alike):

* the same-run reference, loading spaCy alone (``import spacy; spacy.load(...)``), which
  every one-off query pays;
* ``gotpr locate CITY TEXT --top-k 3`` with a description in the city's own words;
* the same with words the label cache has never seen (the sentence model loads);
* ``--method bm25``, the keyword baseline's one-off;
* fresh processes answering ten hand-written descriptions in a row, each new to them,
  once in order and once reversed, so that the same two texts are the first and the
  tenth query: their mean as the first against their mean as the tenth (the first
  should cost no more), with the sentence model loaded lazily (a one-off) and loaded
  with the city (``gotpr serve``).

Prints the per-round figures and medians over rounds, each wall time also as a multiple of the
spaCy reference, and writes the table to ``<warehouse>/parquet/bench_oneoff/``.

    GOTPR_CITIES=cities.toml .venv/bin/python bench/bench_oneoff.py CITY [--rounds 3]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd

from gotpr import settings
from gotpr.store import warehouse

KNOWN = "I'm outside a cafe, there is a bank to my north and a church east of it"
UNSEEN = "a kiosk next to a fountain, a bandstand to my north"

_GOTPR = str(Path(sys.executable).with_name("gotpr"))
_SPACY = f"import spacy; spacy.load({settings.SPACY_MODEL!r})"
_TEN = """
import json, sys, time
from gotpr.evaluate import human
from gotpr.locate.locator import Locator
from gotpr.threads import single_thread_inference
single_thread_inference()
texts = human.load_set()["text"].tolist()[:10]
if sys.argv[3] == "reverse":
    texts = texts[::-1]
loc = Locator.open(sys.argv[1])
if sys.argv[2] == "preload":
    from gotpr.labels.minilm import load_minilm
    load_minilm()
print(json.dumps([loc.locate(t, top_k=3).timings_ms["total"] for t in texts]))
"""


def _run(argv: list[str]) -> tuple[float, float, str]:
    """Wall seconds, peak RSS (MB) and stdout of one fresh process."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    out = proc.stdout.read()
    _, status, usage = os.wait4(proc.pid, 0)  # wait4: the child's own peak RSS
    wall = time.perf_counter() - t0
    code = os.waitstatus_to_exitcode(status)
    if code:
        raise SystemExit(f"{' '.join(argv[:3])} ... exited {code}")
    return wall, usage.ru_maxrss / 1024, out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("city")
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    locate = [_GOTPR, "locate", args.city, "--top-k", "3"]
    cases = {
        "spacy.load alone (reference)": [sys.executable, "-c", _SPACY],
        "locate, the city's words": locate[:3] + [KNOWN] + locate[3:],
        "locate, unseen words": locate[:3] + [UNSEEN] + locate[3:],
        "locate --method bm25": locate[:3] + [KNOWN] + locate[3:] + ["--method", "bm25"],
    }
    rows = []
    for r in range(args.rounds):
        for case, argv in cases.items():
            wall, rss, _ = _run(argv)
            rows.append({"round": r + 1, "case": case, "wall_s": wall, "peak_rss_mb": rss})
            print(f"round {r + 1}  {case:30s} {wall:6.2f} s  {rss:6.0f} MB", flush=True)
        for mode, how in (("lazy", "sentence model loaded on first need, as a one-off"),
                          ("preload", "sentence model loaded with the city, as serve")):
            # The same two texts first and tenth: forward and reversed in fresh processes.
            fwd, rev = (json.loads(_run([sys.executable, "-c", _TEN, args.city, mode, order]
                                        )[2].strip().splitlines()[-1])
                        for order in ("forward", "reverse"))
            for which, t in (("first", (fwd[0] + rev[0]) / 2), ("tenth", (fwd[-1] + rev[-1]) / 2)):
                rows.append({"round": r + 1, "case": f"{which} query, {how}", "query_ms": t})
            print(f"round {r + 1}  ({mode}) queries 1..10 of a fresh process, ms: "
                  f"{' '.join(f'{t:.1f}' for t in fwd)}; reversed: "
                  f"{' '.join(f'{t:.1f}' for t in rev)}", flush=True)
    table = pd.DataFrame(rows)
    summary = table.groupby("case", sort=False).agg(
        wall_s=("wall_s", "median"), peak_rss_mb=("peak_rss_mb", "median"),
        query_ms=("query_ms", "median")).reset_index()
    ref = float(summary.set_index("case").loc["spacy.load alone (reference)", "wall_s"])
    summary["x_spacy_load"] = summary["wall_s"] / ref
    summary.insert(0, "city", args.city)
    with pd.option_context("display.width", 160):
        print(summary.round(3).to_string(index=False))
    warehouse.write_table("bench_oneoff", "all", summary)


if __name__ == "__main__":
    main()
