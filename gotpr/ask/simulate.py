"""A simulated caller: answers each question from the map at the true spot.

The caller evaluates the question's key with the same map functions the candidates
use (:meth:`gotpr.ask.questions.Questioner.truth`, softness 0) at the description's
own coordinates, and gets it wrong with probability ``error_rate``. Its errors come
from a generator seeded by the description's id, so a run is reproducible.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from gotpr.ask.questions import Questioner


@dataclass
class Caller:
    questioner: Questioner
    lat: float
    lon: float
    error_rate: float = 0.0
    seed: int = 0
    query_id: str = ""

    def __post_init__(self):
        h = hashlib.sha256(f"{self.seed}|{self.query_id}".encode()).digest()[:8]
        self._rng = np.random.default_rng(int.from_bytes(h, "big"))

    def answer(self, key: str) -> bool:
        """The map's yes or no at the true spot, flipped with probability ``error_rate``."""
        (truth,) = self.questioner.truth(self.lat, self.lon, [key])
        wrong = self._rng.random() < self.error_rate
        return truth != wrong


def dialogue(locator, text: str, caller: Caller, *, max_answers: int, top_k: int = 5,
             method: str = "hybrid") -> list:
    """The answers after 0, 1, ... ``max_answers`` answered questions.

    Each round the caller answers the first question asked and the description is
    located again with all the answers so far; when no question is asked (confident,
    or nothing tells the candidates apart) the dialogue stops and the last answer
    stands for the remaining rounds. Returns one :class:`~gotpr.locate.locator.Answer`
    per round (``max_answers + 1``) and the number of questions answered.
    """
    answers: list[tuple[str, bool]] = []
    answer = locator.locate(text, top_k=top_k, method=method)
    rounds = [answer]
    for _ in range(max_answers):
        if not answer.questions:
            break
        q = answer.questions[0]
        answers.append((q.id, caller.answer(q.key)))
        answer = locator.locate(text, top_k=top_k, method=method, answers=answers)
        rounds.append(answer)
    asked = len(rounds) - 1
    rounds += [rounds[-1]] * (max_answers + 1 - len(rounds))
    return rounds, asked
