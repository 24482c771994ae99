"""The parse of every hand-written dev description, to review what a parser change moves.

``dump`` parses each description of the four hand-written sets (clean, hurried, more,
fresh; every region's file) with its ``dev_<region>`` city's names, as ``gotpr locate``
does, and writes one JSON line per description: the text as read, the objects, the edges,
the distances and the finer relations. ``compare`` reads two such files and prints every
description whose parse differs, before and after. The ``check`` halves of the held-out
sets (``more``, ``fresh``) are never printed: ``compare`` gives only how many of them
changed, so that no decision is made on one of their rows.

    GOTPR_WAREHOUSE=... python bench/parse_dump.py dump OUT.jsonl
    python bench/parse_dump.py compare BEFORE.jsonl AFTER.jsonl
"""

from __future__ import annotations

import argparse
import json

#: Sets whose check half stays held out (never printed row by row).
_HELD_OUT = {"more", "fresh"}
_SETS = ("clean", "hurried", "more", "fresh")


def _parse_json(result) -> dict:
    g = result.graph
    lab = g.labels
    return {"read": result.text, "reason": result.reason,
            "nodes": list(lab),
            "edges": sorted(f"{lab[s]} {r} {lab[d]}" for s, d, r in g.edges),
            "dist": {lab[k]: v for k, v in sorted(g.distances.items())},
            "fine": sorted(f"{f.kind} {lab[f.figure]} <- {[lab[x] for x in f.grounds]}"
                           + (f" via {lab[f.via]}" if f.via is not None else "")
                           for f in g.fine)}


def dump(out: str) -> None:
    from gotpr.evaluate import human
    from gotpr.retrieval.retriever import Retriever
    from gotpr.retrieval.vocabulary import name_vocabulary
    from gotpr.text.parse import load_nlp, parse_many

    nlp = load_nlp()
    lines = []
    for region in sorted(human.DEV_REGIONS):
        names = name_vocabulary(Retriever.open(human.DEV_CITY_PREFIX + region,
                                               need_model=False).city)
        for name in _SETS:
            path = human.set_path(name) / f"{region}.jsonl"
            if not path.exists():
                continue
            rows = human.load_set(path)
            parsed = parse_many(rows["text"].tolist(), nlp=nlp, names=names)
            for row, p in zip(rows.itertuples(), parsed, strict=True):
                lines.append(json.dumps({"set": name, "id": row.id, "split": row.split,
                                         "text": row.text, **_parse_json(p)},
                                        ensure_ascii=False))
        print(f"{region}: {len(lines)} descriptions so far", flush=True)
    with open(out, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")


def compare(before: str, after: str) -> int:
    def read(path):
        with open(path, encoding="utf-8") as f:
            return {(d["set"], d["id"]): d for d in map(json.loads, f) if d}

    a, b = read(before), read(after)
    changed, hidden = 0, {}
    keys = ("read", "nodes", "edges", "dist", "fine", "reason")
    for key in sorted(a.keys() & b.keys()):
        x, y = a[key], b[key]
        if all(x[k] == y[k] for k in keys):
            continue
        changed += 1
        if x["set"] in _HELD_OUT and x["split"] == "check":
            hidden[x["set"]] = hidden.get(x["set"], 0) + 1
            continue
        print(f"== {x['set']} {x['id']} ({x['split']}): {x['text']}")
        for k in keys:
            if x[k] != y[k]:
                if k in ("nodes", "edges", "fine"):
                    gone = [v for v in x[k] if v not in y[k]]
                    new = [v for v in y[k] if v not in x[k]]
                    print(f"   {k}: - {gone}\n   {' ' * len(k)}  + {new}")
                else:
                    print(f"   {k}: {x[k]!r}\n   {' ' * len(k)}-> {y[k]!r}")
    print(f"{changed} of {len(a.keys() & b.keys())} parses changed"
          + "".join(f"; {n} in {s} check (not shown)" for s, n in sorted(hidden.items())))
    return 1 if changed else 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("dump")
    d.add_argument("out")
    c = sub.add_parser("compare")
    c.add_argument("before")
    c.add_argument("after")
    args = ap.parse_args()
    if args.cmd == "dump":
        dump(args.out)
    else:
        raise SystemExit(compare(args.before, args.after))


if __name__ == "__main__":
    main()
