"""Fine-tune the embedder on person-like texts of the training regions (issue 19 trial).

Reads the dev-region cities of a warehouse built by ``bench/bench_human.py`` (cells,
scene nodes/edges/terms), keeps train/val-split cells farther than ``--exclude-m`` from
every hand-written development spot (tune and check, both sets), writes person-like
sentences for them (:mod:`gotpr.model.human_like`), parses each with the real parser,
and continues training the committed checkpoint under a wall-clock cap. Writes the
checkpoint and its model card.

    nice -n 15 .venv/bin/python bench/train_human_like.py --out /tmp/learned/gotpr-embedder.pt
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
import pandas as pd

REGIONS = ["krems", "helsinki", "andorra", "liechtenstein", "bayreuth"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--warehouse", type=Path, default=Path("/tmp/gotpr_human_wh"))
    ap.add_argument("--per-cell", type=int, default=2)
    ap.add_argument("--max-cells", type=int, default=800)
    ap.add_argument("--epochs", type=int, default=6)
    ap.add_argument("--max-seconds", type=float, default=600.0)
    ap.add_argument("--exclude-m", type=float, default=150.0)
    ap.add_argument("--lr", type=float, default=5e-4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--neighbour-batches", action="store_true",
                    help="half the batches are tiles of neighbouring cells (hard negatives)")
    args = ap.parse_args()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    import torch

    from gotpr.evaluate import human
    from gotpr.labels.vectors import LabelVectors
    from gotpr.model.checkpoint import load_checkpoint, save_checkpoint
    from gotpr.model.embedder import write_model_card
    from gotpr.model.human_like import far_from, human_like_pairs
    from gotpr.model.modules import n_parameters
    from gotpr.model.train import train_embedder
    from gotpr.retrieval.paths import checkpoint_path
    from gotpr.retrieval.vocabulary import name_vocabulary
    from gotpr.text.parse import load_nlp, parse_many

    torch.set_num_threads(2)
    nlp = load_nlp()
    spots = pd.concat([human.load_set(human.set_path(n)) for n in ("clean", "hurried")])

    def make_parse(graphs):
        names = name_vocabulary(graphs)
        return lambda texts: parse_many(texts, nlp, names=names)

    t0 = time.perf_counter()
    train, val, stats_all, where = [], [], {}, {}
    for region in REGIONS:
        city = human.DEV_CITY_PREFIX + region
        tables = {t: pd.read_parquet(args.warehouse / "parquet" / t / f"city={city}")
                  for t in ("cells", "scene_nodes", "scene_edges", "scene_node_terms")}
        cells = tables["cells"].sort_values("cell_id").reset_index(drop=True)
        tables["cells"] = cells
        s = spots[spots["region"] == region]
        keep = far_from(cells, s["lat"].to_numpy(), s["lon"].to_numpy(), args.exclude_m)
        tr, va, stats = human_like_pairs(city, tables, make_parse=make_parse,
                                         per_cell=args.per_cell, max_cells=args.max_cells,
                                         seed=args.seed, keep=keep)
        stats.update(cells_kept=int((keep & cells["split"].isin(["train", "val"])).sum()),
                     train_pairs=len(tr), val_pairs=len(va))
        print(city, stats, flush=True)
        stats_all[region] = stats
        lat0 = float(cells["lat"].mean())
        for cid, lat, lon in cells[["cell_id", "lat", "lon"]].itertuples(index=False):
            where[f"{city}:{cid}"] = (
                (lon - float(cells["lon"].mean())) * 111_320 * np.cos(np.radians(lat0))
                + 1e6 * len(stats_all), (lat - lat0) * 110_540)
        train += tr
        val += va
    data_s = time.perf_counter() - t0
    vectors = LabelVectors(args.out.parent / "label_vectors.parquet")
    base, base_meta = load_checkpoint(checkpoint_path())
    t1 = time.perf_counter()

    def progress(epoch, step, loss):
        if step % 20 == 0:
            print(f"epoch {epoch} step {step} loss {loss:.4f}", flush=True)

    model, history = train_embedder(train, vectors.vectors, epochs=args.epochs, lr=args.lr,
                                    seed=args.seed, val_pairs=val, progress=progress,
                                    init=base, max_seconds=args.max_seconds,
                                    positions=np.array([where[k] for _, _, k in train])
                                    if args.neighbour_batches else None)
    vectors.save()
    train_s = time.perf_counter() - t1
    for h in history:
        print(json.dumps(h), flush=True)
    meta = {
        "regions": [human.DEV_CITY_PREFIX + r for r in REGIONS],
        "cells_per_region": {r: s["cells_kept"] for r, s in stats_all.items()},
        "train_pairs": len(train), "val_pairs": len(val), "per_cell": args.per_cell,
        "tiers": ["human_like (gotpr.model.human_like, parsed)"],
        "epochs": len(history), "batch_size": 128, "seed": args.seed, "loss": "infonce",
        "lr": args.lr, "init": "models/gotpr-embedder.pt (fine-tuned)",
        "exclude_m": args.exclude_m, "neighbour_batches": args.neighbour_batches,
        "data_stats": stats_all,
        "parameters": n_parameters(model), "data_seconds": round(data_s, 1),
        "train_seconds": round(train_s, 1), "torch_threads": torch.get_num_threads(),
        "machine": "x86_64, 2 shared CPU cores, nice 15", "history": history,
        "base_meta_train_pairs": base_meta.get("train_pairs"),
    }
    meta = json.loads(json.dumps(meta))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    save_checkpoint(model, args.out, meta)
    write_model_card(meta, args.out.with_suffix(".md"), args.out.name)
    print(f"wrote {args.out}: data {data_s:.0f} s, training {train_s:.0f} s", flush=True)


if __name__ == "__main__":
    main()
