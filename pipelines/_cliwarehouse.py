"""The ``gotpr`` commands that read the warehouse: ``sql``, ``describe``, ``doctor``.
Private to :mod:`pipelines.cli`, which parses their arguments."""

from __future__ import annotations

import os
import sys
import threading
from pathlib import Path

from gotpr.errors import GotprError
from pipelines._cliprint import EXIT_ERROR, EXIT_INTERRUPTED, one_line, print_frame


def cmd_sql(args) -> int:
    from gotpr.store.sql import EXAMPLES_DIR, query

    text = args.query
    if text.endswith(".sql") and not text.lstrip().lower().startswith(("select", "with")):
        path = Path(text)
        if not path.exists():
            path = EXAMPLES_DIR / text
        if not path.is_file():
            raise GotprError(f"no such SQL file: {text} (looked in the current folder and "
                             f"{EXAMPLES_DIR})")
        text = path.read_text(encoding="utf-8")
    try:
        frame = query(text)
    except (KeyboardInterrupt, GotprError) as exc:
        if any(t.name == "gotpr-sql" and t.is_alive() for t in threading.enumerate()):
            # DuckDB did not stop in time and would hold the interpreter's exit: leave now.
            stopped = isinstance(exc, KeyboardInterrupt)
            print(f"gotpr: error: {'interrupted' if stopped else one_line(exc)}",
                  file=sys.stderr, flush=True)
            sys.stdout.flush()
            os._exit(EXIT_INTERRUPTED if stopped else EXIT_ERROR)
        raise
    print_frame(frame, args.format)
    return 0


def cmd_describe(args) -> int:
    from gotpr.store import warehouse

    frame = warehouse.read_table("descriptions", args.city)
    rows = frame[frame["cell_id"] == args.cell_id]
    if rows.empty:
        raise GotprError(f"city {args.city!r} has no descriptions for cell {args.cell_id}")
    for r in rows.itertuples():
        print(f"[{r.tier} {r.query_id}] ({r.lat:.6f}, {r.lon:.6f})\n  {r.text}\n")
    return 0


def cmd_doctor(args) -> int:
    """Leftovers of killed writes and builds (removed with --fix), and each city's
    generation checked whole: tables its manifest lists, an index of its own cells.
    Never removes a published generation or the only copy of a table."""
    from gotpr.store import generations, warehouse

    base = warehouse.root()
    stale = warehouse.leftovers(stale_only=True)
    kept = [p for p in warehouse.leftovers(only_copies=True) if warehouse.only_copy(p)]
    abandoned, broken = [], []
    top = base / "cities"
    for city in sorted(p.name for p in top.iterdir() if p.is_dir()) if top.is_dir() else []:
        claim = generations.read_claim(base, city)
        live = claim.get("staging") if generations.claim_live(claim) else None
        abandoned += [p for p in generations.stagings(base, city) if p.name != live]
        name = generations.current_name(base, city)
        gen = generations.current(base, city)
        if name and gen is None:
            broken.append((city, f"CURRENT names {name}, which is missing"))
        elif gen is not None:
            broken += [(city, problem) for problem in generations.problems(gen)]
    for path in [*stale, *abandoned]:
        if args.fix:
            warehouse.remove_path(path)
        print(f"{'removed' if args.fix else 'stale'}: {path}")
    for path in kept:
        print(f"kept: {path} is the only copy of {path.name.split('.old-')[0].lstrip('.')}; "
              f"rename it back or rebuild")
    for city, problem in broken:
        print(f"city {city}: {problem}; run `gotpr build {city}` to repair it")
    if not (stale or abandoned or kept or broken):
        print(f"warehouse {base}: no leftovers of killed writes, every city whole")
    return 1 if broken or kept or ((stale or abandoned) and not args.fix) else 0
