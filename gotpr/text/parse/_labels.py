"""Labels of object phrases, and the phrases that name nothing there to be seen.

Private to :mod:`gotpr.text.parse.units`: :func:`phrase_label` writes the label of an
object phrase from its tokens (names keep their case, descriptive words and numbers go);
:func:`generic_label`, :func:`negated`, :func:`access_phrase`, :func:`state_phrase`
and :func:`settlement_idiom` tell the phrases that are no object on the map ("on both sides",
"no shop nearby", "closed to cars", "under construction", "out of town");
:func:`another_part` the ones that are another part of a thing already named.
"""

from __future__ import annotations

from gotpr.text.parse.clean import SPACE_RE
from gotpr.text.parse.names import name_prefix_end
from gotpr.text.parse.words import (
    DESCRIPTIVE_ADJ,
    FIRST_PERSON,
    GENERIC_NOUNS,
    ORDINAL_RE,
    ORDINALS,
    REF_POSS,
)


def generic_label(label: str) -> bool:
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


def negated(doc, start: int) -> bool:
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
NUMBERED_WAYS = {"street", "avenue", "road", "st", "ave", "rd", "lane", "boulevard",
                 "drive", "place", "way"}


#: Nouns of a part of a thing: "another stretch of Mitterweg", "the other end of the park".
_PART_NOUNS = {"stretch", "part", "section", "bit", "length", "end", "branch", "arm", "leg"}


def another_part(doc, start: int) -> bool:
    """Whether the object phrase at ``start`` follows "another stretch of" ("the other
    part of"): the writer stands on or by one part of the thing (a street, a river), and
    this is another part of it elsewhere, a new object with the same label."""
    if start < 3 or doc[start - 1].lower_ != "of" or doc[start - 2].lower_ not in _PART_NOUNS:
        return False
    k = start - 3
    while k >= 0 and doc[k].pos_ == "ADJ" and doc[k].lower_ != "other":
        k -= 1  # "another short stretch of"
    return k >= 0 and doc[k].lower_ in ("another", "other")


def state_phrase(doc, start: int, label: str) -> bool:
    """Whether the phrase is the state of the thing before it: "a road under
    construction", "a bridge under repair"."""
    return start > 0 and doc[start - 1].lower_ == "under" and label.casefold() in (
        "construction", "repair", "repairs", "renovation", "maintenance")


#: Words that say who may pass: "closed to cars", "open to traffic", "only for buses".
_ACCESS_WORDS = {"closed", "open", "shut", "only", "reserved", "banned", "allowed"}


def access_phrase(doc, start: int) -> bool:
    """Whether the object phrase opening at ``start`` says who may use a way ("a street
    closed to cars", "open to buses only"): the cars are not there to be seen."""
    return (start >= 2 and doc[start - 1].lower_ in ("to", "for")
            and doc[start - 2].lower_ in _ACCESS_WORDS)


def settlement_idiom(doc, start: int, lows: list[str], label: str) -> bool:
    return (label.casefold() in _SETTLEMENTS and lows[0] == label.casefold()
            and start > 0 and doc[start - 1].lower_ in _SETTLEMENT_PREPS)


def phrase_label(toks) -> str:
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
            pass  # "trash can" (see _phrases.nominal)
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
        numbered = ordinal and nxt is not None and nxt.lower_ in NUMBERED_WAYS
        # "the Second Cup": an ordinal inside a name
        named = ordinal and t.pos_ == "PROPN" and t.text[:1].isupper() and not t.is_sent_start
        if (t.like_num or t.pos_ == "NUM") and not glued_hyphen and not numbered \
                and not named and t.tag_ != "NNP":
            continue  # "house 2" -> "house", but "7-Eleven" and "B 85" stay whole
        if ordinal and not numbered and not named:
            continue  # "the second house" is a house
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
