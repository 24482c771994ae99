"""Text typed in a hurry, rewritten into the English the parser reads, before spaCy.

People who need to be found type on a phone: "where am i? outside a chemist nr the
corner of 2 sts, bus stop w/ shelter like 20m n, a restuarant opp me across the rd".
:func:`normalise_text` expands shorthand ("nr" -> "near", "w/" -> "with", "bldg" ->
"building"), splits numbers from their units ("20m" -> "20 m"), reads "~30 m" and
"like 20m" as "about", compass letters after a distance or before "of" as directions
("20 m n" -> "20 m north"), relation words as people type them ("rite next to",
"accross", "infront", "behind of", "2 the north"), and restores the clause breaks the
parser links within ("... of me bus stop ..." -> "... of me, bus stop ...").

Names are never rewritten unless recognised: with a :class:`NameVocabulary` of the
city's own names, a word or run of words that is one of them (spelling folded, or one
near-miss spelling of a long name word) is written as the map writes it, capitals
included, so spaCy reads it as a name whatever the typist's casing; every other word the
rules do not name is left exactly as typed. "st" is "saint" before a name and "street"
after one, decided by position. Text written with care comes through unchanged: every
rule needs a shorthand, a missing space or a missing break to act on.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from gotpr.text.parse._rewrite import rewrite
from gotpr.text.parse._spelling import fold
from gotpr.text.parse._vocabulary import NameVocabulary

__all__ = ["NameVocabulary", "Normalised", "fold", "normalise", "normalise_text"]


@dataclass
class Normalised:
    """:func:`normalise` output: the text and where the city's names lie in it."""

    text: str
    #: ``(start, end)`` character spans in ``text`` of the names found that were typed
    #: without capitals (spaCy's tags are not to be trusted there).
    names: list[tuple[int, int]]
    #: ``(start, end)`` spans of the city's plural kind words opening a phrase ("houses
    #: all around", "tram tracks nw"), which spaCy's tagger often reads as verbs.
    kinds: list[tuple[int, int]] = field(default_factory=list)
    #: ``(start, end)`` spans of every name found (any casing): spaCy must not cut a word
    #: of one apart ("Im Besch" is no "I'm Besch").
    whole: list[tuple[int, int]] = field(default_factory=list)


def normalise_text(text: str, names: NameVocabulary | None = None) -> str:
    """``text`` with shorthand expanded, units spaced, breaks restored and names cased.

    Parameters
    ----------
    text
        A cleaned description (markup stripped, whitespace collapsed).
    names
        The city's names; without them no word is read as a name.

    Returns
    -------
    str
        The rewritten text; equal to ``text`` when no rule applies.
    """
    return normalise(text, names).text


def normalise(text: str, names: NameVocabulary | None = None) -> Normalised:
    """:func:`normalise_text`, with the character spans of the names it recognised."""
    toks = rewrite(text, names)
    out, spans, kinds, whole, pos = [], [], [], [], 0
    for t in toks:
        out.append(t.space + t.text)
        pos += len(t.space)
        if t.retag:
            spans.append((pos, pos + len(t.text)))
        if t.noun:
            kinds.append((pos, pos + len(t.text)))
        if t.name:
            whole.append((pos, pos + len(t.text)))
        pos += len(t.text)
    joined = "".join(out)
    lead = len(joined) - len(joined.lstrip())
    return Normalised(joined.strip(), [(a - lead, b - lead) for a, b in spans],
                      [(a - lead, b - lead) for a, b in kinds],
                      [(a - lead, b - lead) for a, b in whole])
