"""The ``gotpr`` commands that answer descriptions: ``parse``, ``locate``, ``serve``.
Private to :mod:`pipelines.cli`, which parses their arguments."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from gotpr.errors import GotprError
from pipelines._cliprint import print_frame


def cmd_parse(args) -> int:
    from gotpr.text.parse import parse_description

    result = parse_description(args.text)
    g = result.graph
    out = {**g.to_json(), "reason": result.reason}
    if args.json:
        print(json.dumps(out, ensure_ascii=False))
    else:
        for n in out["nodes"]:
            print(f"node {n['id']}: {n['label']}" + (" (observer)" if n["observer"] else ""))
        for s, d, r in g.edges:
            words = "near" if r == "near" else f"{r} of"
            print(f"edge: {g.labels[s]} is {words} {g.labels[d]}")
        if result.reason:
            print(f"note: {result.reason}")
    return 0


#: Answers whose "why here" lines ``gotpr locate`` prints (``--json`` carries every one).
_WHY_SHOWN = 3


def cmd_locate(args) -> int:
    import time

    from gotpr.locate.locator import Locator, check_request
    from gotpr.threads import single_thread_inference

    # Before the city and the models load (seconds): a typo is refused at once.
    check_request(args.method, args.top_k)
    from gotpr.ask.session import check_answers, parse_answers

    # each --answer one answer or a comma-separated list of them, as /locate takes them
    answers = [a for arg in args.answer or [] for a in parse_answers(arg)]
    check_answers(args.city, answers)
    single_thread_inference()  # one query: threads would only add hand-offs
    started = time.perf_counter()
    locator = Locator.open(args.city, cities_file=args.cities_file)
    load_s = time.perf_counter() - started
    answer = locator.locate(args.text, top_k=args.top_k, method=args.method,
                            answers=answers)
    if args.map:
        from gotpr.report.mappage import write_map
        from gotpr.report.svgmap import city_drawing

        # the locator's features: the generation its answers come from
        write_map(answer, Path(args.map), text=args.text, city_map=city_drawing(locator))
    if args.json:
        print(json.dumps(answer.to_json(), ensure_ascii=False))
        return 0
    import pandas as pd

    from gotpr.position.explain import why_lines

    shown = ["rank", "lat", "lon", "radius_m", "prob", "confidence", "cell_id", "score"]
    rows = [{k: getattr(r, k) for k in shown} for r in answer.results]
    for row in rows:  # degrees to the decimetre, not six significant digits (10 m)
        row["lat"], row["lon"] = f"{row['lat']:.6f}", f"{row['lon']:.6f}"
        # only the top answer carries a confidence: the others show none, not nan
        row["confidence"] = "" if row["confidence"] is None else f"{row['confidence']:.2f}"
    print_frame(pd.DataFrame(rows))
    for r in answer.results[:_WHY_SHOWN]:
        lines = why_lines(r.matches)
        if lines:
            print(f"why #{r.rank}: " + "\n        ".join(lines))
    print("timings (ms): " + ", ".join(f"{k} {v:.2f}" for k, v in answer.timings_ms.items())
          + f" (loading the city and models once: {load_s:.1f} s)")
    for note in answer.notes:
        print(f"note: {note}")
    for q in answer.questions:
        print(f"question {q.id}: {q.text} (yes at {len(q.splits)} of the candidates; answer "
              f"with --answer {q.id}=yes|no|dontknow)")
    return 0


def cmd_serve(args) -> int:
    from gotpr.serve import check_port, load_cities, serve

    if not args.request_budget > 0:
        raise GotprError(f"--request-budget must be > 0 seconds, got {args.request_budget:g}")
    check_port(args.host, args.port)  # before the cities load: a busy port fails at once
    locators = load_cities(args.city, cities_file=args.cities_file)
    check_port(args.host, args.port)
    heavy = " (ged and rerank_all offered)" if args.allow_heavy else ""
    print(f"gotpr: serving {', '.join(locators)} on http://{args.host}:{args.port}/{heavy}",
          file=sys.stderr, flush=True)
    try:
        serve(locators, host=args.host, port=args.port, log_level=args.log_level,
              allow_heavy=args.allow_heavy, budget_s=args.request_budget)
    except KeyboardInterrupt:  # SIGINT/SIGTERM after uvicorn's graceful shutdown
        pass
    return 0
