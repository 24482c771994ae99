"""Argument units: object phrases from noun chunks and loose nouns, the observer and
pronouns, and the labels of object phrases.
"""

from __future__ import annotations

from dataclasses import dataclass

from gotpr.text.parse._brands import brand_kind
from gotpr.text.parse._labels import (
    access_phrase,
    another_part,
    generic_label,
    negated,
    phrase_label,
    settlement_idiom,
    state_phrase,
)
from gotpr.text.parse._phrases import (
    comma_items,
    contiguous_runs,
    glue,
    merge_names,
    merge_overlaps,
    nominal,
    split_at_commas,
    split_at_slash,
    split_brand_pairs,
    trim_run,
)
from gotpr.text.parse.words import (
    OBJECT_ME,
    OBSERVER_NOUNS,
    OBSERVER_POSS,
    OBSERVER_PRONOUNS,
    REF_WORDS,
)


@dataclass
class Unit:
    """An argument candidate: an object phrase, the observer or a pronoun."""

    kind: str  # "obj" | "obs" | "ref"
    start: int
    end: int  # exclusive token index
    root: int
    label: str = ""
    fresh: bool = False  # "another bank": a new object with a known label
    node: int | None = None
    carrier: bool = False  # "a bus stop on Pitt St": the street the object before is on
    along: bool = False  # "across it", "along it": a pronoun that names a way
    inside: bool = False  # "I'm in it": a pronoun of a thing one is in
    modifier: bool = False  # "a car park behind the church": the church only places it


def find_units(doc, low: list[str], consumed: list[bool]) -> list[Unit]:
    """Object phrases, observer phrases and pronouns, in text order."""
    runs: list[list[int]] = []
    in_chunk = [False] * len(doc)
    for chunk in doc.noun_chunks:
        idx = [t.i for t in chunk if not consumed[t.i]]
        for t in chunk:
            in_chunk[t.i] = True
        if not idx:
            continue
        # Keep one contiguous run: the one holding the head if it survived.
        parts = contiguous_runs(idx)
        run = next((r for r in parts if chunk.root.i in r), parts[0])
        if consumed[chunk.root.i] and len(run) > 1 and doc[run[-1]].tag_ == "POS":
            run = run[:-1]  # "the school's north": the possessor is the unit
        runs.extend(split_at_commas(doc, run))
        runs.extend(comma_items(doc, parts, run))
    # Nouns the chunker missed (tagger slips, fragments).
    loose = [
        t.i
        for t in doc
        if not in_chunk[t.i] and not consumed[t.i] and nominal(doc, t, consumed)
    ]
    # An adjective between two such nouns belongs to them: "The CG-1 main road runs ..."
    # (the tagger took "road" for a part of the verb's phrase).
    bridged = [t.i for t in doc if 0 < t.i < len(doc) - 1 and t.pos_ == "ADJ"
               and not in_chunk[t.i] and not consumed[t.i]
               and t.i - 1 in loose and t.i + 1 in loose]
    # An adjective right before such a noun is its modifier: "a main road runs north"
    # (the chunker left both out when it took "road" for a part of the verb's phrase).
    loose_set = set(loose)
    bridged += [t.i for t in doc if t.i + 1 < len(doc) and t.pos_ == "ADJ"
                and t.i + 1 in loose_set and t.i - 1 not in loose_set
                and not in_chunk[t.i] and not consumed[t.i] and t.whitespace_]
    runs.extend(contiguous_runs(sorted(loose + bridged)))
    for k, run in enumerate(runs):
        runs[k] = trim_run(doc, run, consumed)
    runs = [r for r in runs if r]
    runs = merge_names(doc, merge_overlaps([glue(doc, r, consumed) for r in runs]), consumed)
    runs = [r for r in (trim_run(doc, r, consumed) for r in runs) if r]
    runs = [part for r in runs for part in split_at_slash(doc, r)]
    runs = [part for r in runs for part in split_brand_pairs(doc, r)]

    units: list[Unit] = []
    covered = [False] * len(doc)
    for run in runs:
        unit = _unit_from_span(doc, run)
        if unit is not None:
            units.append(unit)
            for i in run:
                covered[i] = True
    # Pronouns that are not inside a chunk that became a unit.
    for t in doc:
        if covered[t.i] or consumed[t.i]:
            continue
        if low[t.i] in OBSERVER_PRONOUNS and (t.pos_ == "PRON" or low[t.i] in OBJECT_ME):
            units.append(Unit("obs", t.i, t.i + 1, t.i))
        elif low[t.i] in REF_WORDS and (t.pos_ == "PRON" or t.tag_ == "WDT"):
            units.append(Unit("ref", t.i, t.i + 1, t.i, label=low[t.i]))
    units.sort(key=lambda u: u.start)
    units = _stand_ins(doc, low, units, covered, consumed)
    _mark_carriers(low, units)
    _mark_modifiers(doc, low, units)
    return units


#: Words between an object and the way it is on: "on the corner of", "along the".
_CARRIER_WORDS = {"the", "corner", "cnr", "of"}
#: Words before a pronoun that make it a way's ("across it", "along it").
_ALONG = {"across", "along", "down", "up", "cross", "crossing", "over", "on", "onto", "off"}


def _mark_carriers(low: list[str], units: list[Unit]) -> None:
    """Mark the ways other objects are said to be on ("a bus stop on Pitt St"): "next
    to it" after them is the object, not its street; and the pronouns that name a way."""
    for a, c in zip(units, units[1:], strict=False):
        if a.kind != "obj" or c.kind != "obj":
            continue
        between = low[a.end:c.start]
        if a.carrier and between in (["and"], ["&"], ["/"]):
            c.carrier = True  # "on the corner of George and King": both
        elif between and between[0] in ("on", "along") and all(
                w in _CARRIER_WORDS for w in between[1:]):
            c.carrier = True
    for u in units:
        if u.kind == "ref" and u.start > 0 and low[u.start - 1] in _ALONG:
            u.along = True


#: Words before a pronoun that make it a thing the speaker is in ("I'm in it").
_INSIDE = {"in", "inside", "into", "within"}


def _mark_modifiers(doc, low: list[str], units: list[Unit]) -> None:
    """Mark the objects that only place the object said right before them, inside its
    noun phrase ("a car park behind the church"), and the pronouns of a thing one is in:
    "..., I'm in it" is the car park, what the phrase is about, not the church."""
    for a, c in zip(units, units[1:], strict=False):
        if a.kind == "obj" and c.kind == "obj":
            tok = doc[c.root]
            if tok.dep_ != "pobj":
                continue
            up = tok.head  # the preposition, and its adverb ("next to", "right behind")
            for _ in range(2):
                if up.dep_ not in ("prep", "advmod") or up.head.i == up.i:
                    break
                up = up.head
            c.modifier = up.i == a.root
    for u in units:
        if u.kind == "ref" and u.start > 0 and low[u.start - 1] in _INSIDE:
            u.inside = True


#: Words before "one" that make it no stand-in for a noun ("no one", "each one").
_NOT_STAND_IN = {"no", "any", "every", "each", "which", "some", "at", "no-"}
#: Labels that stand for the noun said before them ("others about 40 m north").
_OTHERS = {"others", "other ones", "the others", "rest", "the rest"}


def _stand_ins(doc, low: list[str], units: list[Unit], covered: list[bool],
               consumed: list[bool]) -> list[Unit]:
    """"one" and "others" standing for the noun said before them: "Between big buildings:
    one just north of me, an eight-storey one to the north-west" names two more buildings,
    "Small streets all around: one about 20 m south, others about 40 m north" more
    streets. Each is a new object with that noun (after the words that describe it: an
    "eight-storey building"); without a common noun before, "one" is nothing."""
    out: list[Unit] = []
    for u in units:
        if u.kind == "obj" and u.label.casefold() in _OTHERS:
            head = _head_noun(out)
            if head is not None:
                u.label, u.fresh = _plural(head), True
        out.append(u)
    for t in doc:
        other = low[t.i] == "other" and t.i > 0 and low[t.i - 1] == "the"  # "the other"
        if not (low[t.i] in ("one", "ones") and t.pos_ in ("NUM", "NOUN", "PRON") or other) \
                or covered[t.i] or consumed[t.i]:
            continue
        nxt = doc[t.i + 1] if t.i + 1 < len(doc) else None
        if (nxt is not None and (nxt.pos_ in ("NOUN", "PROPN", "ADJ", "NUM")
                                 and not consumed[nxt.i] or nxt.lower_ in ("of", "-"))) \
                or (t.i > 0 and low[t.i - 1] in _NOT_STAND_IN):
            continue
        before = sorted((u for u in out if u.end <= t.i), key=lambda u: u.start)
        mod = before[-1] if before and before[-1].end == t.i and before[-1].kind == "obj" \
            else None
        head = _head_noun([u for u in before if u is not mod])
        if head is None:
            continue
        word = _plural(head) if low[t.i] == "ones" else head
        if other:
            mod = None
        if mod is not None:
            mod.label, mod.end, mod.root, mod.fresh = f"{mod.label} {word}", t.i + 1, t.i, True
        else:
            out.append(Unit("obj", t.i, t.i + 1, t.i, word, fresh=True))
    out.sort(key=lambda u: u.start)
    return out


def _head_noun(units: list[Unit]) -> str | None:
    """The common noun, singular, that ends the last object label of ``units``."""
    for u in reversed(units):
        if u.kind != "obj":
            continue
        words = u.label.split(" ")
        if not words[-1].isalpha() or not words[-1].islower():
            return None  # a name: "one" does not repeat it
        tail = [words.pop()]
        while words and len(tail) < 3 and words[-1].islower() and words[-1].isalpha():
            tail.insert(0, words.pop())  # "bus stop", "office block"
        tail[-1] = _singular(tail[-1])
        return " ".join(tail)
    return None


def _singular(word: str) -> str:
    if word.endswith("ies") and len(word) > 4:
        return word[:-3] + "y"
    if word.endswith(("ches", "shes", "xes", "sses")):
        return word[:-2]
    if word.endswith("s") and not word.endswith(("ss", "us", "is")):
        return word[:-1]
    return word


def _plural(word: str) -> str:
    if word.endswith(("s", "x", "ch", "sh")):
        return word + "es"
    if word.endswith("y") and word[-2:-1] not in "aeiou":
        return word[:-1] + "ies"
    return word + "s"


def _unit_from_span(doc, run: list[int]) -> Unit | None:
    toks = [doc[i] for i in run]
    start, end = run[0], run[-1] + 1
    root = max(toks, key=lambda t: (t.head.i not in run or t.head.i == t.i, t.i))
    lows = [t.lower_ for t in toks]
    # Observer pronouns and references carried by a chunk.
    if len(toks) == 1 and lows[0] in OBSERVER_PRONOUNS and (
            toks[0].pos_ == "PRON" or lows[0] in OBJECT_ME):
        return Unit("obs", start, end, start)
    if len(toks) == 1 and lows[0] in REF_WORDS and toks[0].pos_ in ("PRON", "DET"):
        return Unit("ref", start, end, start, label=lows[0])
    if root.lower_ in OBSERVER_NOUNS and any(w in OBSERVER_POSS for w in lows):
        return Unit("obs", start, end, root.i)
    label = brand_kind(phrase_label(toks))
    if not label or generic_label(label):
        return None
    if settlement_idiom(doc, start, lows, label):
        return None
    if negated(doc, start) or access_phrase(doc, start) or state_phrase(doc, start, label):
        return None
    fresh = any(w == "another" for w in lows) or another_part(doc, start)
    return Unit("obj", start, end, root.i, label, fresh=fresh)
