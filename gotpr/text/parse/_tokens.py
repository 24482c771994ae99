"""The tokens the rewrite before spaCy works on, and the word sets its passes share.

Private to :mod:`gotpr.text.parse.normalise`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from gotpr.text.parse.words import HEDGES, NEAR_BY_FIRST, SIDE_WORDS, UNITS

#: Words right before a compass word that make it a direction ("20 m n", "to the n").
DIRECTION_CUES = (UNITS | {"the", "my", "its", "to", "towards", "just", "bit", "further",
                           "farther", "due", "directly", "slightly", "straight", "more",
                           "little", "right", "north", "south", "east", "west"})

_DETERMINERS = {"a", "an", "the", "some", "another", "other", "few", "couple", "good"}
#: Words that continue a clause after a direction word; any other word there starts a
#: new object ("30 m north a bakery" -> "30 m north, a bakery").
CONTINUES = (set(SIDE_WORDS) | set(NEAR_BY_FIRST) | HEDGES | UNITS | {
    "of", "from", "and", "or", "but", "then", "too", "also", "as", "is", "are", "was",
    "were", "be", "there", "here", "it", "its", "me", "us", "you", "him", "her", "them",
    "across", "past", "towards", "toward", "to", "with", "without", "through", "into",
    "onto", "up", "down", "away", "off", "back", "along", "side", "please", "thanks",
    "again", "though", "if", "when", "where", "while", "so", "because", "since",
    "which", "that", "who", "whose", "way", "ish", "-", "nor", "than", "such",
    "facing", "looking", "heading", "going", "walking", "standing",
    "sitting", "waiting", "i", "im", "i'm", "can", "see", "could", "would", "should",
    "will", "might", "must", "do", "does", "did", "am", "has", "have", "had", "not", "no",
    "north", "south", "east", "west", "northeast", "northwest", "southeast", "southwest",
}) - _DETERMINERS

#: Tokens after a compass letter that end its phrase ("cafe w, bank e", "park s ~20 m").
BREAKS = {"", ",", ".", ";", "!", "?", ")", "(", "and", "or", "/", "+", "&", "-", "about",
          "like", "just", "right", "rite", "but", "then", "too", "also", "abt", "approx",
          "nr", "near", "next", "opposite", "opp", "across", "behind", "past", "by", "on",
          "at", "in", "with", "w", "further", "farther", "maybe", "i", "im", "there"}

_WORD_RE = re.compile(r"\d+(?:st|nd|rd|th)\b|\d+(?:[.,]\d+)?"
                      r"|(?i:st|nr|opp|approx|dr)\.(?=\s|$)"
                      r"|(?:Av|Ave|Rd|Cres|Cr|Blvd|Pl|Sq|Ln|Hwy|Pde|Tce|Ct|Str|Pkwy)\.(?=[\s,;)]|$)"
                      r"|(?<![\w.])[NESW]\.(?=[\s,;)]|$)|(?i:c/)|[^\W\d_]+(?:['\u2019][^\W\d_]+)*|\S")


@dataclass
class Tok:
    text: str
    space: str  # whitespace before the token
    name: bool = False  # written as one of the city's names
    retag: bool = False  # a name typed without capitals: the parser must be told
    whole: bool = False  # a whole name of the city, not one word of one
    noun: bool = False  # a kind word of the city that spaCy may read as a verb


def tokens(text: str) -> list[Tok]:
    toks, end = [], 0
    for m in _WORD_RE.finditer(text):
        toks.append(Tok(m.group(), text[end:m.start()]))
        end = m.end()
    return toks
