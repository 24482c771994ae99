"""The default answers of every hand-written dev description, to compare two versions.

A speed change must not change answers. ``dump`` answers each description of the clean
and hurried dev sets (every region's file) in its ``dev_<region>`` city with
``gotpr locate``'s default method (or ``--method``) and writes one JSON line per
description: the top-10 answers' position, cell, probability, radius, confidence and
matched objects (why here), and the calibrator's features; with ``--answered N`` also the
answers after each of up to N questions answered by a truthful caller at the
description's spot (:mod:`gotpr.ask.simulate`), so a change to how answers re-rank is
covered too. ``compare`` reads two such
files and lists every description whose answers differ beyond the tolerances (positions
0.1 m, probabilities 1e-6), exiting 1 if any do.

    GOTPR_WAREHOUSE=... GOTPR_CITIES=.../human_dev_cities.toml \
        .venv/bin/python bench/answers_dump.py dump OUT.jsonl
    .venv/bin/python bench/answers_dump.py compare BEFORE.jsonl AFTER.jsonl
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from dataclasses import asdict

#: Tolerances of ``compare``.
_POS_M = 0.1
_PROB = 1e-6
_FEATURE = 1e-5


def _answer_json(answer) -> dict:
    return {"results": [{"cell_id": r.cell_id, "lat": r.lat, "lon": r.lon,
                         "prob": r.prob, "radius_m": r.radius_m,
                         "confidence": r.confidence,
                         "matches": [asdict(m) for m in r.matches]}
                        for r in answer.results],
            "features": answer.features,
            "questions": [q.id for q in answer.questions]}


def dump(out: str, top_k: int, method: str = "hybrid", answered: int = 0) -> None:
    from gotpr.ask.simulate import Caller, dialogue
    from gotpr.evaluate import human
    from gotpr.locate.locator import Locator
    from gotpr.threads import single_thread_inference

    single_thread_inference()
    lines = []
    for region in human.DEV_REGIONS:
        loc = Locator.open(f"{human.DEV_CITY_PREFIX}{region}")
        for name in human.SETS:
            path = human.set_path(name) / f"{region}.jsonl"
            if not path.exists():
                continue
            for _, row in human.load_set(path).iterrows():
                answer = loc.locate(row["text"], top_k=top_k, method=method)
                lines.append(json.dumps({"set": name, "id": row["id"],
                                         **_answer_json(answer)}))
                if not answered:
                    continue
                caller = Caller(loc.questioner(), float(row["lat"]), float(row["lon"]),
                                query_id=str(row["id"]))
                rounds, asked = dialogue(loc, row["text"], caller, max_answers=answered,
                                         top_k=top_k, method=method)
                for n in range(1, asked + 1):
                    lines.append(json.dumps({"set": name, "id": f"{row['id']}+{n}",
                                             **_answer_json(rounds[n])}))
        print(f"{region}: {len(lines)} descriptions so far", flush=True)
    with open(out, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")


def _metres(a: dict, b: dict) -> float:
    from gotpr.scene.geometry import haversine_m

    return float(haversine_m(a["lat"], a["lon"], b["lat"], b["lon"]))


def _close(x, y, tol: float) -> bool:
    if x is None or y is None:
        return x is y
    return abs(float(x) - float(y)) <= tol


def differences(a: dict, b: dict) -> list[str]:
    """What differs between two answers of one description (empty: the same)."""
    out = []
    if len(a["results"]) != len(b["results"]):
        out.append(f"{len(a['results'])} vs {len(b['results'])} results")
    for k, (ra, rb) in enumerate(zip(a["results"], b["results"], strict=False), 1):
        if ra["cell_id"] != rb["cell_id"]:
            out.append(f"#{k} cell {ra['cell_id']} vs {rb['cell_id']}")
        if _metres(ra, rb) > _POS_M:
            out.append(f"#{k} moved {_metres(ra, rb):.2f} m")
        for key, tol in (("prob", _PROB), ("radius_m", _POS_M), ("confidence", _PROB)):
            if not _close(ra[key], rb[key], tol):
                out.append(f"#{k} {key} {ra[key]} vs {rb[key]}")
        if "matches" in ra and "matches" in rb and ra["matches"] != rb["matches"]:
            out.append(f"#{k} matches differ")
    fa, fb = a["features"], b["features"]
    for key in sorted(set(fa) | set(fb)):
        if not _close(fa.get(key), fb.get(key), _FEATURE * max(1.0, abs(fa.get(key) or 0))):
            out.append(f"feature {key} {fa.get(key)} vs {fb.get(key)}")
    if a["questions"] != b["questions"]:
        out.append("questions differ")
    return out


def compare(before: str, after: str) -> int:
    def read(path):
        with open(path, encoding="utf-8") as f:
            return {(r["set"], r["id"]): r for r in map(json.loads, f) if r}

    a, b = read(before), read(after)
    bad = 0
    for key in sorted(set(a) | set(b)):
        if key not in a or key not in b:
            print(f"{key}: only in {'after' if key not in a else 'before'}")
            bad += 1
            continue
        diff = differences(a[key], b[key])
        if diff:
            bad += 1
            print(f"{key[0]} {key[1]}: " + "; ".join(diff[:6]))
    print(f"{len(a)} descriptions compared, {bad} differ")
    return 1 if bad else 0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("dump")
    d.add_argument("out")
    d.add_argument("--top-k", type=int, default=10)
    d.add_argument("--method", default="hybrid", help="the ranking refined (default hybrid)")
    d.add_argument("--answered", type=int, default=0, metavar="N",
                   help="also the answers after 1..N truthful answers (default none)")
    c = sub.add_parser("compare")
    c.add_argument("before")
    c.add_argument("after")
    args = ap.parse_args()
    os.environ.setdefault("HF_HUB_OFFLINE", "1")
    if args.cmd == "dump":
        dump(args.out, args.top_k, args.method, args.answered)
    else:
        sys.exit(compare(args.before, args.after))


if __name__ == "__main__":
    main()
