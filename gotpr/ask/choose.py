"""Soft answers: likelihoods, the posterior over candidates, and expected information gain.

An answer is evidence, not a filter: a caller answers wrongly with probability
:data:`ERROR_RATE` (and the candidate's own yes is a probability, see
:mod:`gotpr.ask.questions`), so ``P(yes | c) = e + (1 - 2e) p_yes[c]`` never reaches 0
or 1 and no answer can wipe out a candidate.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

#: Chance that a caller's yes/no is wrong, beyond what the candidates' soft yes already
#: allows for (their position's softness and a caller's vagueness near a question's edge,
#: :mod:`gotpr.ask.questions`): it bounds how far one answer moves the shares. Lower
#: than the 10 % wrong caller the evaluation also runs: the soft yes already spreads
#: much of the doubt an answer carries, and at 0.1 a clear answer left two places at odds
#: of 9 to 1 level (chosen on the tune halves, docs/results.md, nfask).
ERROR_RATE = 0.07
#: Ask while the top answer's confidence is below this (the confidence at which an
#: answer counts as sure).
ASK_BELOW = 0.8
#: After an answer, ask again while the top candidate's share is below this (the shares
#: after answers are not calibrated confidences).
ASK_AFTER_BELOW = 0.8
#: Ask even at a sure confidence when another place holds at least this share of the
#: first one's own mass: the confidence is fitted over all answers, and two places of
#: comparable mass tens of metres apart are the confident near misses it cannot see
#: (the top answer 30-60 m off, the right place the second).
TIE_SHARE = 0.45
#: A question must be worth at least this many bits (jointly with those chosen before it).
MIN_GAIN_BITS = 0.05


def near_tie(masses: Sequence[float] | None) -> bool:
    """Whether another candidate holds :data:`TIE_SHARE` of the first one's mass or more
    (``masses``: the candidates' own masses, the first the answer shown on top)."""
    if masses is None or len(masses) < 2:
        return False
    first = float(masses[0])
    return first > 0 and float(np.max(np.asarray(masses[1:], float))) >= TIE_SHARE * first


def likelihood_yes(p_yes: np.ndarray, error_rate: float = ERROR_RATE) -> np.ndarray:
    return error_rate + (1.0 - 2.0 * error_rate) * np.asarray(p_yes, float)


def posterior(prior: np.ndarray, p_yes: np.ndarray, answers: Sequence[bool | None],
              error_rate: float = ERROR_RATE) -> np.ndarray:
    """``prior`` times each answer's likelihood, normalised; ``None`` (don't know) is skipped.

    ``p_yes`` holds one row per answer (the answered questions, in order).
    """
    post = np.asarray(prior, float).copy()
    for row, ans in zip(np.atleast_2d(p_yes), answers, strict=True):
        if ans is None:
            continue
        ly = likelihood_yes(row, error_rate)
        post *= ly if ans else 1.0 - ly
    total = post.sum()
    return post / total if total > 0 else np.full_like(post, 1.0 / len(post))


def _entropy(p: np.ndarray, axis: int = -1) -> np.ndarray:
    p = np.clip(p, 1e-300, 1.0)
    return -(p * np.log2(p)).sum(axis=axis)


def choose(prior: np.ndarray, p_yes: np.ndarray, *, max_questions: int = 3,
           error_rate: float = ERROR_RATE, min_gain_bits: float | None = None,
           exclude: Sequence[int] = (),
           alike: Sequence[int] | None = None) -> tuple[list[int], list[float]]:
    """Greedy joint expected information gain: rows of ``p_yes`` to ask, best first.

    Each step adds the question whose answer, together with the answers to those
    already chosen, tells the most about the candidate (mutual information
    ``H(answers) - H(answers | candidate)`` under the soft likelihoods). Rows with the
    same ``alike`` value read the same to a person (two unnamed lakes: "Is the lake to
    your north?"), so once one is chosen the others are not. Returns the chosen rows and
    each one's added gain in bits.
    """
    min_gain_bits = MIN_GAIN_BITS if min_gain_bits is None else min_gain_bits
    prior = np.asarray(prior, float)
    ly = likelihood_yes(p_yes, error_rate)                       # (Q, K)
    lik = np.stack([1.0 - ly, ly], axis=1)                       # (Q, 2, K)
    # H(answer | candidate) is a sum over questions (answers independent given the place)
    cond = (prior[None, :] * _entropy(lik, axis=1)).sum(axis=1)  # (Q,)
    joint = np.ones((1, len(prior)))                             # P(outcome | c), outcomes so far
    chosen: list[int] = []
    gains: list[float] = []
    h_joint, h_cond = 0.0, 0.0
    banned = set(exclude)
    for _ in range(max_questions):
        # (Q, O, 2, K) -> P(outcome, a) by mixing over candidates
        mix = np.einsum("ok,qak,k->qoa", joint, lik, prior)
        h = _entropy(mix.reshape(len(ly), -1), axis=1)
        gain = (h - h_joint) - cond
        for q in chosen:
            gain[q] = -np.inf
        for q in banned:
            gain[q] = -np.inf
        if not len(gain):
            break
        best = int(np.argmax(gain))
        if not np.isfinite(gain[best]) or gain[best] < min_gain_bits:
            break
        chosen.append(best)
        gains.append(float(gain[best]))
        if alike is not None:
            banned |= {q for q, group in enumerate(alike) if group == alike[best]}
        h_joint, h_cond = float(h[best]), h_cond + float(cond[best])
        joint = (joint[:, None, :] * lik[best][None, :, :]).reshape(-1, len(prior))
    return chosen, gains
