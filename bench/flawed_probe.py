"""Descriptions with one wrong statement, against the correct ones they were made from.

``bench/data/flawed_probe`` holds descriptions written from ``tune`` rows of the clean and
hurried sets with one thing made wrong on purpose (``kind``: a direction swapped, a
distance doubled, an object added that is not within 120 m; ``source`` names the row,
``flaw`` says what is wrong). Each is answered, and so is its source's correct text,
with the refinement as it is and with leaving one object out switched off
(:mod:`gotpr.position.robust`); the table gives, per kind and text, the top answer's
share within 10 m and 25 m, its median error, how often an object was left out and the
mean confidence.

    GOTPR_WAREHOUSE=... GOTPR_CITIES=.../human_dev_cities.toml \\
        .venv/bin/python bench/flawed_probe.py [--per-row]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np
import pandas as pd

PROBE = Path(__file__).resolve().parent / "data" / "flawed_probe"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-row", action="store_true", help="print every row's errors")
    args = ap.parse_args()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    from gotpr.evaluate import human
    from gotpr.locate.locator import Locator
    from gotpr.position.refine import RefineParams
    from gotpr.scene.geometry import haversine_m
    from gotpr.threads import single_thread_inference

    single_thread_inference()
    probe = human.load_set(PROBE)
    sources = pd.concat([human.load_set(human.set_path(n)) for n in ("clean", "hurried")])
    sources = sources.set_index("id")
    ways = {"robust": RefineParams(), "plain": RefineParams(robust=None)}
    records = []
    for region, rows in probe.groupby("region", sort=True):
        loc = Locator.open(f"{human.DEV_CITY_PREFIX}{region}")
        for row in rows.itertuples():
            texts = {"flawed": row.text, "correct": sources.loc[row.source, "text"]}
            for which, text in texts.items():
                for way, params in ways.items():
                    loc.refine_params = params
                    answer = loc.locate(text, top_k=5, ask_questions=False)
                    top = answer.results[0]
                    records.append({
                        "id": row.id, "source": row.source, "kind": row.kind, "text": which,
                        "way": way,
                        "err_m": float(haversine_m(row.lat, row.lon, top.lat, top.lon)),
                        "left_out": answer.features.get("left_out", 0.0) > 0,
                        "confidence": np.nan if top.confidence is None else top.confidence})
    df = pd.DataFrame(records)

    def measures(g: pd.DataFrame) -> pd.Series:
        return pd.Series({"n": len(g), "within_10m": (g["err_m"] <= 10).mean(),
                          "within_25m": (g["err_m"] <= 25).mean(),
                          "median_m": g["err_m"].median(), "left_out": g["left_out"].mean(),
                          "confidence": g["confidence"].mean()})

    with pd.option_context("display.width", 200, "display.max_rows", 200):
        table = pd.concat([df.groupby(["text", "kind", "way"]).apply(measures),
                           df.assign(kind="all").groupby(["text", "kind", "way"])
                           .apply(measures)])
        print("== descriptions with one wrong statement (flawed) and their sources (correct) ==")
        print(table.round(3).to_string())
        if args.per_row:
            wide = df.pivot_table(index=["id", "source", "kind"], columns=["text", "way"],
                                  values="err_m")
            print(wide.round(1).to_string())


if __name__ == "__main__":
    main()
