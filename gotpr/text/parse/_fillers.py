"""Words typed in a hurry that carry no place: stretched letters ("sooo close"), fillers
and hedges before the thing said ("theres like a park", "there's sort of a square"),
chat ("lol", "haha"), "thing" after the thing's kind ("the kiosk thing"), and "its"
for "it's" before a relation ("its north of me").

Private to :mod:`gotpr.text.parse._rewrite`, which runs :func:`unfilled` before its
other passes. A stretched word is written as the English word it stretches (letters run
three times or more, shortened to one at the word's end and two inside it, else to
two or to one, whichever is first an English word); a word with a
capital is never touched (a name may run letters). A filler is dropped only between
"there's"/"I'm"/"it's" and the article or number opening the thing, so "like 20 m" (a
rough distance) and "a park like this" keep theirs.
"""

from __future__ import annotations

import re

from gotpr.text.parse._spelling import FUNCTION_WORDS

#: A lower-case word with a letter run three times or more.
_STRETCHED = re.compile(r"(?<![\w'])([a-z]*?([a-z])\2{2,}[a-z]*)(?![\w'])")
_RUN = re.compile(r"([a-z])\1{2,}")

#: "there's like a park", "im kind of at the corner": a filler after the opening words,
#: before an article, a number or a preposition.
_FILLER = re.compile(
    r"(?i)\b(there\s*'?s|there\s+(?:is|are)|i\s*'?m|it\s*'?s|it\s+is)\s+"
    r"(?:like|kinda|sorta|kind\s+of|sort\s+of|maybe|probably|i\s+think|i\s+guess)\s*,?\s+"
    r"(?=(?:a|an|the|some|two|three|\d|at|in|on|near|next|by|outside|opposite|behind)\b)")


#: Laughter and chat typed around a description ("im by the church lol"), never a place.
_CHAT = re.compile(r"(?i)(?<![\w'-])(?:lol|lmao|rofl|ha(?:ha)+h?|he(?:he)+|omg|xd|tbh|smh)"
                   r"(?![\w'-])[!.]*")
_CHAT_HINT = re.compile(r"lol|lmao|rofl|haha|hehe|omg|xd|tbh|smh")
#: "the kiosk thing", "a bus stop thingy": the thing is the word before.
_THING = re.compile(r"(?<![\w'-])([a-z][\w-]*)\s+thing(?:y|ie)?(?=\s|[,.;:!?]|$)")
#: Words before "thing" that make it the noun ("the thing next to the bank").
_THING_KEEPS = {"the", "a", "an", "one", "some", "any", "every", "that", "this", "first",
                "only", "other", "same", "big", "little", "small", "tall", "weird", "main"}
#: "its north of me", "its next to the bank": "it's" typed without its apostrophe, read
#: so before a relation, a distance or a direction (before a noun it is "its entrance").
_ITS = re.compile(
    r"(?<![\w'-])([Ii])ts(?=\s+(?:north|south|east|west|northeast|northwest|southeast|"
    r"southwest|next|opposite|opp|behind|across|near|nr|just|about|abt|right|directly|"
    r"straight|\d+\s*m\b|like|on\s+the|at\s+the|in\s+front|to\s+the|around|beside|"
    r"outside|between|close|far|up|down|over|past|after|before|a\s+bit|kinda|sort\s+of|"
    r"kind\s+of)\b)")


#: Words before "its" that make it the possessive ("a car park to its north").
_ITS_OWNED = {"to", "on", "at", "of", "from", "by", "in", "with", "into", "onto", "towards",
              "toward", "along", "across", "past", "behind", "near", "off", "round", "around"}
_LAST_WORD = re.compile(r"([\w'-]+)\W*$")


def _its(text: str) -> str:
    def one(m: re.Match) -> str:
        before = _LAST_WORD.search(text, 0, m.start())
        if before is not None and before.group(1).lower() in _ITS_OWNED:
            return m.group()
        return m.group(1) + "t's"

    return _ITS.sub(one, text)


def _thing(m: re.Match) -> str:
    return m.group() if m.group(1) in _THING_KEEPS or m.group(1) in FUNCTION_WORDS \
        else m.group(1)


def _unstretched(word: str, english: frozenset[str]) -> str:
    # a run ending the word is one letter first ("sooo" -> "so"), inside it two
    # ("goood" -> "good"), then the other
    first = _RUN.sub(lambda m: m.group(1) * (1 if m.end() == len(word) else 2), word)
    if not english:
        return first
    for w in (first, _RUN.sub(r"\1\1", word), _RUN.sub(r"\1", word)):
        if w in english or w in FUNCTION_WORDS:
            return w
    return word


def unfilled(text: str, english: frozenset[str] = frozenset()) -> str:
    """``text`` with stretched words written plainly and fillers before a thing dropped.

    Parameters
    ----------
    text
        The description as typed (cleaned).
    english
        Lower-case English words; a stretched word becomes one of them or stays.

    Returns
    -------
    str
        The text; equal to ``text`` when no word is stretched and no filler is typed.
    """
    if _RUN.search(text):
        text = _STRETCHED.sub(lambda m: _unstretched(m.group(1), english), text)
    low = text.lower()
    if _CHAT_HINT.search(low):
        text = _CHAT.sub("", text)
    if "thing" in low:
        text = _THING.sub(_thing, text)
    if "its" in low:
        text = _its(text)
    return _FILLER.sub(r"\1 ", text).strip()
