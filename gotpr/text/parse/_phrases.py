"""Runs of tokens that may name an object: noun chunks cut, trimmed, glued and joined.

Private to :mod:`gotpr.text.parse.units`: the chunker's runs are split at commas and
slashes, cut at sentence breaks, extended over glued hyphens and a closing "'s", and
joined where the chunker split one name; :func:`nominal` finds the nouns it missed.
"""

from __future__ import annotations

from gotpr.text.parse._brands import BRAND_WORDS
from gotpr.text.parse._labels import NUMBERED_WAYS
from gotpr.text.parse.names import name_prefix_end
from gotpr.text.parse.words import (
    CLAUSE_VERBS,
    COMPOUND_HEADS,
    NOMINAL_DEPS,
    ORDINAL_RE,
    ORDINALS,
    POSTURE_VERBS,
    SENTENCE_PUNCT,
)


def comma_items(doc, parts: list[list[int]], run: list[int]) -> list[list[int]]:
    """The other runs of a chunk cut by distances and directions that a comma parts
    from the kept one: the verbless items of a hurried list ("main road about 15 m east,
    bus stop north") are one chunk to the parser, and each item is an object."""
    out = []
    for part in parts:
        if part is run or not any(doc[i].pos_ in ("NOUN", "PROPN") for i in part):
            continue
        lo, hi = (part[-1], run[0]) if part[-1] < run[0] else (run[-1], part[0])
        if any(doc[k].text in (",", ";") for k in range(lo, hi + 1)):
            out.append([i for i in part if doc[i].text not in (",", ";")])
    return [p for p in out if p]


def split_at_commas(doc, run: list[int]) -> list[list[int]]:
    """A chunk the parser ran across a comma is two objects: "by the river, busy main
    road" names the river and the road (typists leave out the words between)."""
    if not any(doc[i].text == "," for i in run):
        return [run]
    parts, part = [], []
    for i in run:
        if doc[i].text == ",":
            parts.append(part)
            part = []
        else:
            part.append(i)
    parts.append(part)
    # a part of function words only ("the ,") is no object
    return [p for p in parts if any(doc[i].is_alpha and doc[i].pos_ not in _NOT_CONTENT
                                    for i in p)] or [run]


_NOT_CONTENT = {"DET", "ADP", "CCONJ", "SCONJ", "PRON", "PART", "AUX", "PUNCT"}


def nominal(doc, t, consumed: list[bool] | None = None) -> bool:
    """Whether a token outside every noun chunk still names an object."""
    if t.pos_ in ("NOUN", "PROPN"):
        return True
    nxt = doc[t.i + 1] if t.i + 1 < len(doc) else None
    # Fragments: "Playground about 30 m to the northwest", ", parking about 30 m north":
    # a clause-opening word followed by a distance or a relation is the object.
    if t.pos_ in ("VERB", "ADJ") and consumed is not None and (
            t.i == 0 or doc[t.i - 1].text in (",", ".", ";", ":", "and")) and (
            nxt is not None and _then_consumed(doc, nxt.i, consumed)) \
            and t.lower_ not in CLAUSE_VERBS:
        return True
    # Map labels that are adjectives or participles in English: "the
    # residential is south of ...", "the convenience", "the parking".
    if t.pos_ in ("ADJ", "VERB") and t.i > 0 and doc[t.i - 1].lower_ in ("the", "a", "an"):
        return nxt is None or nxt.pos_ not in ("NOUN", "PROPN", "ADJ", "NUM")
    # Heads of street-furniture compounds that the small model reads as verbs in
    # lower-case text: "the tram stop is north of", "the car park is east of me".
    if (t.lower_ in COMPOUND_HEADS or t.lower_[-1:] == "s" and t.lower_[:-1] in COMPOUND_HEADS
            ) and t.i > 0 and doc[t.i - 1].pos_ in ("NOUN", "PROPN"):
        return True
    # A noun mis-tagged as a verb still fills a noun's slot: "a bike rack".
    if t.pos_ == "VERB" and t.dep_ in NOMINAL_DEPS and t.i > 0 and doc[t.i - 1].pos_ == "NOUN":
        return True
    # "the trash can lies", "the bus stop lies": a modal or a plain verb is
    # never followed by a finite verb, so this word ends a compound noun.
    if t.tag_ in ("MD", "VB", "VBP") and t.i > 0 and doc[t.i - 1].pos_ == "NOUN":
        if nxt is not None and nxt.tag_ in ("VBZ", "VBD"):
            return True
        # "I can see the bus stop to the east" read as "see [the bus] [stop]":
        # a singular noun with a bare verb under "see"/"have" is a compound.
        return t.tag_ == "VB" and t.dep_ == "ccomp" and doc[t.i - 1].tag_ == "NN"
    return False


def _then_consumed(doc, i: int, consumed: list[bool]) -> bool:
    """Whether token ``i``, after degree words ("right", "just"), is a relation's or a
    distance's: "crossing right in front of me"."""
    while i < len(doc) - 1 and not consumed[i] and doc[i].lower_ in ("right", "just",
                                                                      "directly"):
        i += 1
    return consumed[i]


def trim_run(doc, run: list[int], consumed: list[bool]) -> list[int]:
    """Cut a candidate run at sentence punctuation and a trailing "lies"."""
    for pos, i in enumerate(run):
        # A chunk never crosses a sentence; when one does, the sentence
        # splitter missed a boundary ("... of the bin. 7-Eleven is ...").
        if doc[i].text in SENTENCE_PUNCT and pos > 0:
            run = run[:pos]
            break
    if run and doc[run[0]].text in SENTENCE_PUNCT:
        run = run[1:]
    if len(run) > 1 and doc[run[-1]].lower_ in POSTURE_VERBS:
        nxt = run[-1] + 1
        if nxt >= len(doc) or consumed[nxt] or doc[nxt].pos_ in ("ADV", "ADP"):
            run = run[:-1]
    return run


def split_at_slash(doc, run: list[int]) -> list[list[int]]:
    """"Bay / King", "annankatu / yrjonkatu": two names either side of a slash are two
    objects (an intersection, said the short way); "foot/bike path" stays one."""
    out, start = [], 0
    for pos in range(1, len(run) - 1):
        i = run[pos]
        if doc[i].text == "/" and doc[i - 1].pos_ == "PROPN" and doc[i + 1].pos_ == "PROPN":
            out.append(run[start:pos])
            start = pos + 1
    out.append(run[start:])
    return [r for r in out if r]


def split_brand_pairs(doc, run: list[int]) -> list[list[int]]:
    """"LCBO and Shoppers Drug Mart", "High Street and Mill Road": two chains, or a street
    and another name, either side of "and" or "&" are two objects, though the chunker
    reads two proper nouns so joined as one name ("Marks and Spencer" stays one)."""
    texts = [doc[i].text for i in run]
    for pos in range(1, len(run) - 1):
        if texts[pos] not in ("and", "&") or not texts[pos + 1][:1].isupper():
            continue
        after = any(tuple(texts[pos + 1:pos + 1 + len(w)]) == w
                    for w in BRAND_WORDS.get(texts[pos + 1], ()))
        before = any(tuple(texts[max(0, pos - len(w)):pos]) == w
                     for ws in BRAND_WORDS.values() for w in ws)
        street = texts[pos - 1] in _STREET_ENDS and pos >= 2 and texts[pos - 2][:1].isupper()
        if after and before or street:
            return [run[:pos], *split_brand_pairs(doc, run[pos + 1:])]
    return [run]


#: Capitalised street words that close a street's name.
_STREET_ENDS = {"Street", "Road", "Avenue", "Lane", "Crescent", "Boulevard", "Drive",
                "Parade", "Terrace", "Highway", "Parkway", "St", "Rd", "Ave"}


def glue(doc, run: list[int], consumed: list[bool]) -> list[int]:
    """Extend a run over hyphens written without spaces and a closing "'s".

    The chunker sometimes splits "Karl-Wilhelm-Straße" into three chunks,
    and leaves out the "'s" of a standalone "McDonald's" or "baker's".
    """
    start, end = run[0], run[-1] + 1
    n = len(doc)
    for back in (1, 2, 3):
        if start - back >= 0 and not consumed[start - back] and \
                start <= name_prefix_end(doc, start - back) < end:
            start -= back  # "Am Steinacker", "An den Rotmainauen"
            break
    if start >= 1 and not consumed[start - 1] and doc[start].lower_ in NUMBERED_WAYS and (
            doc[start - 1].lower_ in ORDINALS or ORDINAL_RE.match(doc[start - 1].lower_)):
        start -= 1  # "2nd avenue": the chunker left the ordinal out
    while start >= 2 and doc[start - 1].text == "-" and not doc[start - 1].whitespace_ and (
        not doc[start - 2].whitespace_
        and not consumed[start - 2]
        and doc[start - 2].text[:1].isalnum()
    ):
        start -= 2
    while end + 1 < n and doc[end].text == "-" and not doc[end - 1].whitespace_ and (
        not doc[end].whitespace_ and not consumed[end + 1] and doc[end + 1].text[:1].isalnum()
    ):
        end += 2
    if end < n and not consumed[end] and doc[end].tag_ in ("NN", "NNS") \
            and doc[end].dep_ in ("aux", "auxpass") and doc[end - 1].pos_ in ("NOUN", "PROPN"):
        end += 1  # "Standing at the tram stop on ...": "stop" parsed as the verb's
    if (
        end + 1 < n
        and doc[end - 1].lower_ in ("place", "somewhere", "spot")
        and doc[end].lower_ == "to"
        and doc[end + 1].tag_ == "VB"
    ):
        end += 2  # "a place to eat", "somewhere to park"
    if end < n and doc[end].tag_ == "POS" and not doc[end - 1].whitespace_ and not consumed[end]:
        after = doc[end + 1] if end + 1 < n else None
        # Keep the "'s" only when it closes the phrase: "a baker's is ...";
        # before a noun it marks a possessor ("the school's car park").
        if after is None or (
            _explicit_of(doc, end + 1, consumed) and _owns_shop(doc[end - 1])
            if consumed[end + 1]
            else after.pos_ not in ("NOUN", "PROPN", "ADJ", "NUM")
        ):
            end += 1
    return list(range(start, end))


#: Trades whose shop is said with a possessive "'s" ("the baker's", "a chemist's").
_TRADES = {"baker", "butcher", "chemist", "newsagent", "greengrocer", "grocer", "florist",
           "jeweller", "jeweler", "barber", "fishmonger", "ironmonger", "optician",
           "tobacconist", "stationer", "confectioner", "hairdresser", "doctor", "dentist",
           "vet", "cobbler", "tailor", "bookmaker", "bookie"}


def _owns_shop(t) -> bool:
    """Whether "'s" after token ``t`` before a relation names a shop ("a baker's north of
    me", "McDonald's opposite") rather than saying "is" ("the cafe's on the other side
    of the street")."""
    return t.lower_ in _TRADES or t.text[:1].isupper()


def _explicit_of(doc, i: int, consumed: list[bool]) -> bool:
    """Whether the relation phrase starting at ``i`` names its ground with "of".

    In "a baker's north of me" the "'s" belongs to the name; in "the
    school's north" it makes the school the ground.
    """
    while i < len(doc) and consumed[i]:
        if doc[i].lower_ in ("of", "from"):
            return True
        i += 1
    return False


def merge_overlaps(runs: list[list[int]]) -> list[list[int]]:
    out: list[list[int]] = []
    for run in sorted(runs, key=lambda r: r[0]):
        # Overlapping runs, or touching ones (a noun chunk and the loose
        # "can" of "trash can"), are one phrase.
        if out and run[0] <= out[-1][-1] + 1:
            out[-1] = list(range(out[-1][0], max(out[-1][-1], run[-1]) + 1))
        else:
            out.append(run)
    return out


def merge_names(doc, runs: list[list[int]], consumed: list[bool]) -> list[list[int]]:
    """Join chunks that the chunker split inside one name.

    "Marks & Spencer", "Church of St. Mary", "University of Toronto": two
    chunks joined by "&", or by a free "of" between capitalised words, are
    one name; so is "place of worship". A relation's "of" ("north of") is
    consumed and never joins.
    """
    out: list[list[int]] = []
    for run in runs:
        if out:
            prev = out[-1]
            gap = list(range(prev[-1] + 1, run[0]))
            if len(gap) == 1 and not consumed[gap[0]] and _joins_name(doc, prev, gap[0], run):
                out[-1] = [*prev, gap[0], *run]
                continue
        out.append(run)
    return out


def _joins_name(doc, left: list[int], mid: int, right: list[int]) -> bool:
    word = doc[mid].lower_
    last = doc[left[-1]]
    if word == "of" and last.lower_ == "place":
        return True
    if word == "of" and last.lower_ == "row" and doc[right[0]].lower_ in ("trees", "tree"):
        return True  # "a row of trees": maps hold tree rows
    words = [doc[i] for i in right if doc[i].pos_ != "DET"]
    if not words or not all(t.text[:1].isupper() for t in words):
        return False
    if word == "&":
        return True
    if doc[mid].tag_ == "POS":
        return last.pos_ == "PROPN"  # "St. Mary" + "'s" + "Church"
    return word == "of" and last.text[:1].isupper() and not last.is_sent_start


def contiguous_runs(idx: list[int]) -> list[list[int]]:
    runs: list[list[int]] = []
    for i in idx:
        if runs and runs[-1][-1] == i - 1:
            runs[-1].append(i)
        else:
            runs.append([i])
    return runs
