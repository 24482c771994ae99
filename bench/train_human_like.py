"""Train the embedder on person-like (and generated) texts of the training regions (issue 19).

Reads the dev-region cities of a warehouse built by ``bench/bench_human.py`` (cells,
scene nodes/edges/terms, osm features), keeps train/val-split cells farther than
``--exclude-m`` from every hand-written development spot (tune and check, every set:
clean, hurried and the held-out ``more`` and ``fresh``, so that their places stay unseen;
``--exclude-sets``), writes person-like sentences for them
(:mod:`gotpr.model.human_like`) and, with ``--generated-per-cell``, generated-tier
descriptions of the same cells (:func:`gotpr.text.describe.generate_descriptions`),
parses each with the real parser, and continues training the committed checkpoint (or
``--init``) under a wall-clock cap. After every epoch the development set's ``tune``
recall of the vectors is measured (:class:`gotpr.evaluate.dev_recall.TuneRecall`). Writes
the checkpoint, its model card and the training curves (PNG).

    nice -n 15 .venv/bin/python bench/train_human_like.py --out /tmp/learned/gotpr-embedder.pt
"""

from __future__ import annotations

import argparse
import json
import os
import pickle
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pandas as pd

REGIONS = ["krems", "helsinki", "andorra", "liechtenstein", "bayreuth"]
_TIERS = ("paper", "jittered", "paraphrased")


def _generated_pairs(city, tables, keep, *, per_cell, share, seed, nlp, max_cells):
    """Generated-tier pairs of the kept train/val cells (at most ``max_cells`` of them, a
    seeded ``share`` of each tier)."""
    from gotpr.scene.build import FeatureSet
    from gotpr.scene.citygraphs import CityGraphs
    from gotpr.text.describe import generate_descriptions
    from gotpr.text.parse import parse_many

    cells = tables["cells"]
    ok = keep & cells["split"].isin(["train", "val"]).to_numpy()
    rows = np.flatnonzero(ok)
    if len(rows) > max_cells:
        ok = np.zeros(len(cells), bool)
        ok[np.random.default_rng(seed + 1).choice(rows, size=max_cells, replace=False)] = True
    desc = generate_descriptions(city, cells[ok], tables["scene_nodes"],
                                 FeatureSet(tables["osm_features"]).view, k=per_cell,
                                 seed=seed)
    rng = np.random.default_rng(seed)
    desc = desc[rng.random(len(desc)) < share].reset_index(drop=True)
    parsed = parse_many(desc["text"].tolist(), nlp=nlp)
    graphs = CityGraphs.from_tables(city, cells, tables["scene_nodes"], tables["scene_edges"],
                                    tables["scene_node_terms"])
    row_of = dict(zip(graphs.cell_ids.tolist(), range(len(graphs)), strict=True))
    split = dict(zip(cells["cell_id"].astype(int), cells["split"], strict=True))
    out: dict[str, list] = {"train": [], "val": []}
    maps: dict[int, object] = {}
    for cid, result in zip(desc["cell_id"].astype(int), parsed, strict=True):
        if result.graph.n_nodes == 0:
            continue
        if cid not in maps:
            maps[cid] = graphs.graph(row_of[cid])
        out[split[cid]].append((result.graph, maps[cid], f"{city}:{cid}"))
    return out["train"], out["val"], desc["tier"].value_counts().to_dict()


def _fresh_maps(warehouse: Path, pairs: list) -> list:
    """The pairs with their map graphs made again from the tables (what
    :meth:`CityGraphs.graph` gives now, terms included), one object per cell."""
    from gotpr.scene.citygraphs import CityGraphs

    by_city: dict[str, CityGraphs] = {}
    made: dict[str, object] = {}
    out = []
    for text, _, key in pairs:
        if key not in made:
            city, cid = key.rsplit(":", 1)
            if city not in by_city:
                by_city[city] = CityGraphs.load(city, warehouse)
            graphs = by_city[city]
            made[key] = graphs.graph(int(graphs.row_of(np.array([int(cid)]))[0]))
        out.append((text, made[key], key))
    return out


def _build_data(args, spots):
    from gotpr.evaluate import human
    from gotpr.model.human_like import far_from, human_like_pairs
    from gotpr.retrieval.vocabulary import name_vocabulary
    from gotpr.store import warehouse
    from gotpr.text.parse import load_nlp, parse_many

    nlp = load_nlp()

    def make_parse(graphs):
        names = name_vocabulary(graphs)
        return lambda texts: parse_many(texts, nlp=nlp, names=names)

    train, val, stats_all, where = [], [], {}, {}
    for region in REGIONS:
        city = human.DEV_CITY_PREFIX + region
        tables = {t: warehouse.read_table(t, city, args.warehouse)
                  for t in ("cells", "scene_nodes", "scene_edges", "scene_node_terms")}
        cells = tables["cells"].sort_values("cell_id").reset_index(drop=True)
        tables["cells"] = cells
        s = spots[spots["region"] == region]
        keep = far_from(cells, s["lat"].to_numpy(), s["lon"].to_numpy(), args.exclude_m)
        tr, va, stats = human_like_pairs(city, tables, make_parse=make_parse,
                                         per_cell=args.per_cell, max_cells=args.max_cells,
                                         seed=args.seed, keep=keep)
        stats.update(cells_kept=int((keep & cells["split"].isin(["train", "val"])).sum()),
                     human_train_pairs=len(tr), human_val_pairs=len(va))
        if args.generated_per_cell:
            tables["osm_features"] = warehouse.read_table("osm_features", city,
                                                          args.warehouse)
            g_tr, g_va, tiers = _generated_pairs(
                city, tables, keep, per_cell=args.generated_per_cell,
                share=args.generated_share, seed=args.seed, nlp=nlp,
                max_cells=args.max_cells)
            stats.update(generated_train_pairs=len(g_tr), generated_val_pairs=len(g_va),
                         generated_tiers=tiers)
            tr, va = tr + g_tr, va + g_va
        print(city, stats, flush=True)
        stats_all[region] = stats
        lat0 = float(cells["lat"].mean())
        for cid, lat, lon in cells[["cell_id", "lat", "lon"]].itertuples(index=False):
            where[f"{city}:{cid}"] = (
                (lon - float(cells["lon"].mean())) * 111_320 * np.cos(np.radians(lat0))
                + 1e6 * len(stats_all), (lat - lat0) * 110_540)
        train += tr
        val += va
    return train, val, stats_all, where


def _saving(validate, out: Path, save, *, first: int):
    """``validate`` that also writes the model it is given, numbered by call from
    ``first`` (0: the model before training is validated first)."""
    calls = iter(range(first, 10_000))

    def run(model):
        record = validate(model)
        epoch = next(calls)
        save(model, out.with_name(f"{out.stem}-epoch{epoch}.pt"),
             {"epoch_checkpoint": epoch, **record})
        return record

    return run


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--warehouse", type=Path, default=Path("/tmp/gotpr_human_wh"))
    ap.add_argument("--per-cell", type=int, default=2, help="person-like texts per cell")
    ap.add_argument("--max-cells", type=int, default=800)
    ap.add_argument("--generated-per-cell", type=int, default=0,
                    help="generated descriptions per cell and tier mixed in (0: none)")
    ap.add_argument("--generated-share", type=float, default=1.0,
                    help="keep this share of the generated descriptions (seeded)")
    ap.add_argument("--pairs-cache", type=Path, default=None,
                    help="pickle of the parsed pairs: read when present, else written")
    ap.add_argument("--label-seed", type=Path, nargs="*", default=[],
                    help="label-vector caches to copy into the training cache first "
                         "(the warehouse's city caches are always added)")
    ap.add_argument("--init", default="", help="checkpoint to fine-tune (default: the "
                    "committed one; 'none': a fresh model)")
    ap.add_argument("--epochs", type=int, default=6)
    ap.add_argument("--max-seconds", type=float, default=600.0)
    ap.add_argument("--exclude-m", type=float, default=150.0)
    ap.add_argument("--exclude-sets", nargs="+", default=["clean", "hurried", "more", "fresh"],
                    help="hand-written sets whose spots the training cells keep away from "
                         "(the committed checkpoint was made with clean hurried: 'more' "
                         "and 'fresh' did not exist)")
    ap.add_argument("--lr", type=float, default=5e-4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--neighbour-batches", action="store_true",
                    help="half the batches are tiles of neighbouring cells (hard negatives)")
    ap.add_argument("--keep-best", default="",
                    help="tune-recall key to keep the best epoch by (e.g. tune_R@10)")
    ap.add_argument("--no-tune-recall", action="store_true")
    ap.add_argument("--skip-epoch0", action="store_true",
                    help="no tune recall before training (known from an earlier run)")
    ap.add_argument("--save-epochs", action="store_true",
                    help="also write each validated epoch's checkpoint beside --out "
                         "(STEM-epochN.pt), to measure epochs other than the kept one")
    ap.add_argument("--term-weight", type=float, default=None,
                    help="node features of version 2 with this term weight (the init's "
                         "weights are kept; default: the init's features)")
    args = ap.parse_args()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    import torch

    from gotpr.evaluate import human
    from gotpr.evaluate.dev_recall import TuneRecall
    from gotpr.labels.vectors import LabelVectors
    from gotpr.model.checkpoint import load_checkpoint, save_checkpoint
    from gotpr.model.embedder import write_model_card
    from gotpr.model.modules import GraphEmbedder, ModelConfig, n_parameters
    from gotpr.model.train import train_embedder
    from gotpr.report.plots import training_curves
    from gotpr.retrieval.paths import checkpoint_path, label_vectors_path

    torch.set_num_threads(2)
    spots = pd.concat([human.load_set(human.set_path(n)) for n in args.exclude_sets])
    t0 = time.perf_counter()
    if args.pairs_cache is not None and args.pairs_cache.exists():
        with args.pairs_cache.open("rb") as f:
            train, val, stats_all, where = pickle.load(f)
        train, val = _fresh_maps(args.warehouse, train), _fresh_maps(args.warehouse, val)
        print(f"pairs from {args.pairs_cache} (map graphs made again)", flush=True)
    else:
        train, val, stats_all, where = _build_data(args, spots)
        if args.pairs_cache is not None:
            with args.pairs_cache.open("wb") as f:
                pickle.dump((train, val, stats_all, where), f)
    data_s = time.perf_counter() - t0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    vectors = LabelVectors(args.out.parent / "label_vectors.parquet")
    seeds = list(args.label_seed) + [
        path for path in (label_vectors_path(human.DEV_CITY_PREFIX + r, args.warehouse)
                          for r in REGIONS) if path.exists()]
    for path in seeds:
        print(f"label seed {path}: +{vectors.merge_from(path)}", flush=True)
    t_lab = time.perf_counter()
    labels = sorted({lab for t, m, _ in train + val for lab in t.labels + m.labels})
    vectors.vectors(labels)
    vectors.save()
    print(f"{len(labels)} labels, {vectors.n_encoded} encoded in "
          f"{time.perf_counter() - t_lab:.0f} s", flush=True)
    if args.init == "none":
        base, base_meta = None, {}
    else:
        base, base_meta = load_checkpoint(checkpoint_path(args.init or None))
        if args.term_weight is not None and args.term_weight != base.config.term_weight:
            state = base.state_dict()
            base = GraphEmbedder(ModelConfig(**{**asdict(base.config),
                                                "term_weight": args.term_weight}))
            base.load_state_dict(state)
    validate = None if args.no_tune_recall else TuneRecall(args.warehouse)
    if validate is not None and args.save_epochs:
        validate = _saving(validate, args.out, save_checkpoint,
                            first=1 if args.skip_epoch0 else 0)
    t1 = time.perf_counter()

    def progress(epoch, step, loss):
        if step % 20 == 0:
            print(f"{time.strftime('%H:%M:%S')} epoch {epoch} step {step} loss {loss:.4f}",
                  flush=True)

    model, history = train_embedder(train, vectors.vectors, epochs=args.epochs, lr=args.lr,
                                    seed=args.seed, val_pairs=val, progress=progress,
                                    init=base, max_seconds=args.max_seconds,
                                    positions=np.array([where[k] for _, _, k in train])
                                    if args.neighbour_batches else None,
                                    validate=validate, keep_best=args.keep_best or None,
                                    validate_first=not args.skip_epoch0)
    train_s = time.perf_counter() - t1
    for h in history:
        print(json.dumps(h), flush=True)
    meta = {
        "regions": [human.DEV_CITY_PREFIX + r for r in REGIONS],
        "cells_per_region": {r: s["cells_kept"] for r, s in stats_all.items()},
        "train_pairs": len(train), "val_pairs": len(val), "per_cell": args.per_cell,
        "tiers": ["human_like (gotpr.model.human_like, parsed)"]
        + ([f"{t} ({args.generated_per_cell} per cell, share {args.generated_share})"
            for t in _TIERS] if args.generated_per_cell else []),
        "epochs": len([h for h in history if h["epoch"] > 0]), "batch_size": 128,
        "seed": args.seed, "loss": "infonce", "lr": args.lr,
        "init": (args.init or "models/gotpr-embedder.pt") + " (fine-tuned)"
        if args.init != "none" else "fresh",
        "exclude_m": args.exclude_m, "exclude_sets": list(args.exclude_sets),
        "neighbour_batches": args.neighbour_batches,
        "keep_best": args.keep_best, "data_stats": stats_all,
        "term_weight": model.config.term_weight,
        "parameters": n_parameters(model), "data_seconds": round(data_s, 1),
        "train_seconds": round(train_s, 1), "torch_threads": torch.get_num_threads(),
        "machine": "x86_64, 2 shared CPU cores, nice 15", "history": history,
        "base_meta_train_pairs": base_meta.get("train_pairs"),
    }
    meta = json.loads(json.dumps(meta))
    save_checkpoint(model, args.out, meta)
    curves = training_curves(history, args.out.with_suffix(".png"), title=args.out.stem)
    write_model_card(meta, args.out.with_suffix(".md"), args.out.name, curves=curves.name)
    print(f"wrote {args.out}: data {data_s:.0f} s, training {train_s:.0f} s", flush=True)


if __name__ == "__main__":
    main()
