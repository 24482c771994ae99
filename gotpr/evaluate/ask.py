"""Asking back, measured: success after 0, 1, 2, ... answered questions (issue 18).

For every description of a hand-written set a simulated caller
(:mod:`gotpr.ask.simulate`) standing at the description's spot answers the questions
the locator asks, truthfully or with a share of wrong answers. Reported per split and
named / name-free: success within 25 m and R@1 within 40 m of the top answer after
each number of answers, the mean number of questions answered, and how often no
question was asked when the first answer was already right and confident.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd

from gotpr.ask.simulate import Caller, dialogue
from gotpr.errors import GotprError
from gotpr.scene.geometry import haversine_m

#: Success radius of a position and the R@1 radius of the cell-level tables.
WITHIN_M = 25.0
R1_M = 40.0
ERROR_RATES = (0.0, 0.1)
#: Seeds of a caller who errs (the tables average over them).
NOISY_SEEDS = 3
#: A first answer this confident counts as sure (issue 18: no question for most of those
#: that are right).
SURE = 0.8


def evaluate_asking(locator, queries: pd.DataFrame, *, max_answers: int = 3,
                    error_rates: Sequence[float] = ERROR_RATES, seed: int = 0,
                    noisy_seeds: int = NOISY_SEEDS, method: str = "hybrid") -> pd.DataFrame:
    """One row per description, caller error rate, seed and number of answers allowed.

    A caller who errs is run with ``noisy_seeds`` seeds (``seed``, ``seed + 1``, ...):
    a few dozen answers per set make one seed's share of wrong answers a lottery. The
    tables average over seeds.

    Columns ``id, split, named, error_rate, seed, answers, asked, err_m, within_25,
    r1_40, first_conf, first_right, first_asked``.
    """
    questioner = locator.questioner()
    if questioner is None:

        raise GotprError("this city has no map features table; rebuild it to ask questions")
    records = []
    for q in queries.itertuples():
        for rate, s in [(r, seed + i) for r in error_rates
                        for i in range(noisy_seeds if r > 0 else 1)]:
            caller = Caller(questioner, float(q.lat), float(q.lon), error_rate=rate, seed=s,
                            query_id=str(q.id))
            rounds, asked = dialogue(locator, q.text, caller, max_answers=max_answers,
                                     method=method)
            first = rounds[0]
            conf = _confidence(first)
            first_err = _err(first, q)
            for n, answer in enumerate(rounds):
                err = _err(answer, q)
                records.append({
                    "id": q.id, "split": q.split, "named": bool(q.has_names),
                    "error_rate": rate, "seed": s, "answers": n, "asked": min(asked, n),
                    "err_m": err,
                    "within_25": err <= WITHIN_M, "r1_40": err <= R1_M,
                    "first_conf": conf, "first_right": first_err <= WITHIN_M,
                    "first_asked": bool(first.questions)})
    return pd.DataFrame(records)


#: Most answers a simulated caller gives per description: past a handful the table of
#: successes after 0..N answers is no longer readable and each answer costs a round.
MAX_ANSWERS = 10


def check_max_answers(max_answers: int) -> None:
    """Refuse an ``--ask`` count outside 0..:data:`MAX_ANSWERS` (before any work)."""
    if not 0 <= max_answers <= MAX_ANSWERS:
        raise GotprError(f"--ask must be between 0 and {MAX_ANSWERS} questions, "
                         f"got {max_answers}")


def ask_set(city: str, path, *, max_answers: int, cities_file: str | None = None, root=None,
            error_rates: Sequence[float] = ERROR_RATES, method: str = "hybrid"
            ) -> tuple[pd.DataFrame, pd.DataFrame]:
    """:func:`evaluate_asking` on a hand-written set (the dev set's format) in a built city.

    Returns the :func:`asking_table` over the whole set (``split`` is ``all``) and the
    per-description rows.
    """
    from gotpr.evaluate.human import load_set
    from gotpr.evaluate.positions import check_in_city
    from gotpr.locate.locator import Locator

    check_max_answers(max_answers)
    queries = load_set(path).assign(split="all")
    locator = Locator.open(city, root=root, cities_file=cities_file)
    grid = locator.retriever.city
    check_in_city(queries, grid.lat, grid.lon, city=city)
    per_query = evaluate_asking(locator, queries, max_answers=max_answers,
                                error_rates=error_rates, method=method)
    return asking_table(per_query), per_query


def _confidence(answer) -> float:
    top = answer.results[0]
    conf = getattr(top, "confidence", None)
    return float(conf if conf is not None else (top.prob if top.prob is not None else np.nan))


def _err(answer, q) -> float:
    if not answer.results:
        return np.inf
    top = answer.results[0]
    return float(haversine_m(q.lat, q.lon, top.lat, top.lon))


def asking_table(per_query: pd.DataFrame) -> pd.DataFrame:
    """Per split, names, caller error rate and answers allowed: the success figures."""
    out = []
    if per_query.empty:
        return pd.DataFrame(columns=["split", "names", "error_rate", "answers", "within_25",
                                     "r1_40", "mean_asked", "n"])
    for (split, rate, n_ans), g in per_query.groupby(["split", "error_rate", "answers"]):
        for names, sub in (("named", g[g["named"]]), ("name_free", g[~g["named"]]), ("all", g)):
            out.append({"split": split, "names": names, "error_rate": rate, "answers": n_ans,
                        "within_25": float(sub["within_25"].mean()) if len(sub) else np.nan,
                        "r1_40": float(sub["r1_40"].mean()) if len(sub) else np.nan,
                        "mean_asked": float(sub["asked"].mean()) if len(sub) else np.nan,
                        "n": int(sub["id"].nunique())})
    return pd.DataFrame(out)


def quiet_when_sure(per_query: pd.DataFrame, threshold: float = SURE) -> pd.DataFrame:
    """Among first answers already right (within 25 m) with confidence >= ``threshold``,
    the share that asked no question, per split and names."""
    first = per_query[(per_query["answers"] == 0) & (per_query["error_rate"] == 0)
                      & (per_query["seed"] == per_query["seed"].min())]
    sure = first[first["first_right"] & (first["first_conf"] >= threshold)]
    out = []
    for split, g in sure.groupby("split"):
        for names, sub in (("named", g[g["named"]]), ("name_free", g[~g["named"]]), ("all", g)):
            out.append({"split": split, "names": names, "n_sure_right": len(sub),
                        "no_question": float((~sub["first_asked"]).mean()) if len(sub)
                        else np.nan})
    return pd.DataFrame(out)


def wide(table: pd.DataFrame) -> pd.DataFrame:
    """One row per split, names and error rate; columns per number of answers (printing)."""
    t = table.pivot_table(index=["split", "names", "error_rate"], columns="answers",
                          values=["within_25", "r1_40"]).round(3)
    t.columns = [f"{m}@{a}" for m, a in t.columns]
    last = table["answers"].max()
    asked = table[table["answers"] == last].set_index(["split", "names", "error_rate"])
    t["mean_asked"] = asked["mean_asked"].round(2)
    t["n"] = asked["n"]
    return t
