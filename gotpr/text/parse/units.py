"""Argument units: object phrases from noun chunks and loose nouns, the observer and
pronouns, and the labels of object phrases.
"""

from __future__ import annotations

from dataclasses import dataclass

from gotpr.text.parse.clean import SPACE_RE
from gotpr.text.parse.names import name_prefix_end
from gotpr.text.parse.words import (
    CLAUSE_VERBS,
    COMPOUND_HEADS,
    DESCRIPTIVE_ADJ,
    FIRST_PERSON,
    GENERIC_NOUNS,
    NOMINAL_DEPS,
    OBJECT_ME,
    OBSERVER_NOUNS,
    OBSERVER_POSS,
    OBSERVER_PRONOUNS,
    ORDINAL_RE,
    ORDINALS,
    POSTURE_VERBS,
    REF_POSS,
    REF_WORDS,
    SENTENCE_PUNCT,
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
        parts = _runs(idx)
        run = next((r for r in parts if chunk.root.i in r), parts[0])
        if consumed[chunk.root.i] and len(run) > 1 and doc[run[-1]].tag_ == "POS":
            run = run[:-1]  # "the school's north": the possessor is the unit
        runs.extend(_split_at_commas(doc, run))
        runs.extend(_comma_items(doc, parts, run))
    # Nouns the chunker missed (tagger slips, fragments).
    loose = [
        t.i
        for t in doc
        if not in_chunk[t.i] and not consumed[t.i] and _nominal(doc, t, consumed)
    ]
    runs.extend(_runs(loose))
    for k, run in enumerate(runs):
        runs[k] = _trim_run(doc, run, consumed)
    runs = [r for r in runs if r]
    runs = _merge_names(doc, _merge_overlaps([_glue(doc, r, consumed) for r in runs]), consumed)
    runs = [r for r in (_trim_run(doc, r, consumed) for r in runs) if r]
    runs = [part for r in runs for part in _split_at_slash(doc, r)]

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
    return _stand_ins(doc, low, units, covered, consumed)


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


def _comma_items(doc, parts: list[list[int]], run: list[int]) -> list[list[int]]:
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


def _split_at_commas(doc, run: list[int]) -> list[list[int]]:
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


def _nominal(doc, t, consumed: list[bool] | None = None) -> bool:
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


def _trim_run(doc, run: list[int], consumed: list[bool]) -> list[int]:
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


def _split_at_slash(doc, run: list[int]) -> list[list[int]]:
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


def _glue(doc, run: list[int], consumed: list[bool]) -> list[int]:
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
    if start >= 1 and not consumed[start - 1] and doc[start].lower_ in _NUMBERED_WAYS and (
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
            _explicit_of(doc, end + 1, consumed)
            if consumed[end + 1]
            else after.pos_ not in ("NOUN", "PROPN", "ADJ", "NUM")
        ):
            end += 1
    return list(range(start, end))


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


def _merge_overlaps(runs: list[list[int]]) -> list[list[int]]:
    out: list[list[int]] = []
    for run in sorted(runs, key=lambda r: r[0]):
        # Overlapping runs, or touching ones (a noun chunk and the loose
        # "can" of "trash can"), are one phrase.
        if out and run[0] <= out[-1][-1] + 1:
            out[-1] = list(range(out[-1][0], max(out[-1][-1], run[-1]) + 1))
        else:
            out.append(run)
    return out


def _merge_names(doc, runs: list[list[int]], consumed: list[bool]) -> list[list[int]]:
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


def _runs(idx: list[int]) -> list[list[int]]:
    runs: list[list[int]] = []
    for i in idx:
        if runs and runs[-1][-1] == i - 1:
            runs[-1].append(i)
        else:
            runs.append([i])
    return runs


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
    label = _label(toks)
    if not label or _generic(label):
        return None
    if _settlement_idiom(doc, start, lows, label):
        return None
    if _negated(doc, start) or _access(doc, start) or _state(doc, start, label):
        return None
    fresh = any(w == "another" for w in lows) or _another_part(doc, start)
    return Unit("obj", start, end, root.i, label, fresh=fresh)


def _generic(label: str) -> bool:
    """Whether a label is a generic noun or the plural of one ("on both sides")."""
    key = label.casefold()
    return key in GENERIC_NOUNS or key.endswith("s") and (
        key[:-1] in GENERIC_NOUNS or key.endswith("es") and key[:-2] in GENERIC_NOUNS)


#: Settlements named without an article after a preposition: "the main road out of
#: town", "into town", "the edge of the village" means the place as a whole, not the
#: map point that carries its name, which lies wherever its mapper put it.
_SETTLEMENTS = {"town", "city", "village", "hamlet"}
_SETTLEMENT_PREPS = {"of", "into", "towards", "toward", "through"}


#: Words after "no" that make a sign's name, not a negation ("no parking sign").
_SIGN_WORDS = {"parking", "entry", "smoking", "stopping", "waiting", "through", "entrance",
               "exit", "cycling", "dogs"}


def _negated(doc, start: int) -> bool:
    """Whether the object phrase opening at ``start`` is said not to be there: "no path
    right here", "there's no shop nearby", "not any houses". The writer names what is
    absent, which the map cannot confirm; a matcher crediting it rewards places that
    have it. "No 14b" and "no. 10" (house numbers) and sign names ("no parking sign")
    are no negations."""
    for k in (start, start - 1):
        if k < 0 or k + 1 >= len(doc):
            continue
        tok, nxt = doc[k], doc[k + 1]
        if (tok.lower_ == "no" and tok.dep_ == "det" and not nxt.like_num
                and not nxt.text[:1].isdigit() and nxt.lower_ not in _SIGN_WORDS
                and nxt.text not in (".", "#")):
            return True
        if tok.lower_ == "not" and nxt.lower_ in ("any", "a", "an", "one", "single"):
            return True
    return False


#: Street words an ordinal names ("2nd avenue", "Fifth Street").
_NUMBERED_WAYS = {"street", "avenue", "road", "st", "ave", "rd", "lane", "boulevard",
                  "drive", "place", "way"}


#: Nouns of a part of a thing: "another stretch of Mitterweg", "the other end of the park".
_PART_NOUNS = {"stretch", "part", "section", "bit", "length", "end", "branch", "arm", "leg"}


def _another_part(doc, start: int) -> bool:
    """Whether the object phrase at ``start`` follows "another stretch of" ("the other
    part of"): the writer stands on or by one part of the thing (a street, a river), and
    this is another part of it elsewhere, a new object with the same label."""
    if start < 3 or doc[start - 1].lower_ != "of" or doc[start - 2].lower_ not in _PART_NOUNS:
        return False
    k = start - 3
    while k >= 0 and doc[k].pos_ == "ADJ" and doc[k].lower_ != "other":
        k -= 1  # "another short stretch of"
    return k >= 0 and doc[k].lower_ in ("another", "other")


def _state(doc, start: int, label: str) -> bool:
    """Whether the phrase is the state of the thing before it: "a road under
    construction", "a bridge under repair"."""
    return start > 0 and doc[start - 1].lower_ == "under" and label.casefold() in (
        "construction", "repair", "repairs", "renovation", "maintenance")


#: Words that say who may pass: "closed to cars", "open to traffic", "only for buses".
_ACCESS_WORDS = {"closed", "open", "shut", "only", "reserved", "banned", "allowed"}


def _access(doc, start: int) -> bool:
    """Whether the object phrase opening at ``start`` says who may use a way ("a street
    closed to cars", "open to buses only"): the cars are not there to be seen."""
    return (start >= 2 and doc[start - 1].lower_ in ("to", "for")
            and doc[start - 2].lower_ in _ACCESS_WORDS)


def _settlement_idiom(doc, start: int, lows: list[str], label: str) -> bool:
    return (label.casefold() in _SETTLEMENTS and lows[0] == label.casefold()
            and start > 0 and doc[start - 1].lower_ in _SETTLEMENT_PREPS)


def _label(toks) -> str:
    """Object label from chunk tokens (see module docstring for the rules)."""
    keep = []
    name_until = name_prefix_end(toks[0].doc, toks[0].i) if toks else -1
    opening = set()  # tokens of a name-opening preposition ("Am", "An den")
    for pos, t in enumerate(toks):
        w = t.lower_
        if pos and t.i >= name_until:
            # a name opened inside the chunk: "the footpath Am Schutzdamm"
            name_until = name_prefix_end(t.doc, t.i)
        if t.i < name_until:
            keep.append(t)  # "Am", "An den": they open the name
            opening.add(t.i)
            continue
        nxt = toks[pos + 1] if pos + 1 < len(toks) else None
        glued_hyphen = nxt is not None and nxt.text == "-" and not t.whitespace_
        last = pos == len(toks) - 1
        if t.pos_ == "AUX" and last and t.lower_ == "can" and keep:
            pass  # "trash can" (see _nominal)
        elif t.tag_ == "TO" and keep and not last:
            pass  # "place to eat"
        elif t.pos_ in ("DET", "PRON", "ADV", "INTJ", "AUX", "SCONJ", "PART") and t.tag_ not in (
            "NNP",
            "NNPS",
            "POS",
        ):
            continue  # "also a park" -> "park"
        if t.pos_ in ("CCONJ", "ADP") and (not keep or last):
            # Inside a run only when names were joined: "Marks & Spencer",
            # "Church of St. Mary", "place of worship".
            continue
        if t.tag_ == "PRP$" or w in FIRST_PERSON or w in REF_POSS:
            continue
        prv = toks[pos - 1] if pos > 0 else None
        glued_hyphen = glued_hyphen or (
            prv is not None and prv.text == "-" and not prv.whitespace_
        )
        # "the second house" is a house, but "2nd Avenue" and "Fifth Street" are names
        ordinal = w in ORDINALS or ORDINAL_RE.match(w)
        numbered = ordinal and nxt is not None and nxt.lower_ in _NUMBERED_WAYS
        if (t.like_num or t.pos_ == "NUM") and not glued_hyphen and not numbered:
            continue  # "house 2" -> "house", but "7-Eleven" stays whole
        if ordinal and not numbered:
            continue
        if t.pos_ == "ADJ" and w in DESCRIPTIVE_ADJ:
            continue
        if w in DESCRIPTIVE_ADJ and t.pos_ != "PROPN" and t.dep_ != "compound":
            continue
        if t.is_punct and t.text not in ("-", "'", "&"):
            continue  # a lone "." is sentence punctuation; "St." is one token
        if t.tag_ == "POS" and not keep:
            continue
        keep.append(t)
    # Trim punctuation that ended up at the edges ("- Bakery", "Street -").
    while keep and (keep[0].is_punct or keep[0].tag_ == "POS"):
        keep.pop(0)
    while keep and keep[-1].is_punct and keep[-1].text != ".":
        keep.pop()
    if keep and keep[-1].text == "." and not _is_abbrev(keep):
        keep.pop()
    if not keep:
        return ""
    parts = []
    for pos, t in enumerate(keep):
        parts.append(t.text if _keeps_case(t) or t.i in opening else t.lower_)
        nxt = keep[pos + 1] if pos + 1 < len(keep) else None
        if nxt is not None and (t.whitespace_ or nxt.i != t.i + 1):
            parts.append(" ")
    label = "".join(parts).strip().strip("'\"")
    return SPACE_RE.sub(" ", label)


def _is_abbrev(keep) -> bool:
    # "St." inside "St. Mary's church" keeps its period; a final one does not.
    return len(keep) >= 2 and keep[-2].text[:1].isupper() and len(keep[-2].text) <= 3


def _keeps_case(t) -> bool:
    # Names keep their case. A capitalised word that is not a proper noun
    # keeps it too unless it opens a sentence, where capitals say nothing.
    if t.pos_ == "PROPN":
        return True
    return t.text[:1].isupper() and not t.is_sent_start
