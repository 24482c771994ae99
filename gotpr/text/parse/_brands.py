"""Chain brands people name a place by, as the map spells them, with the kind of place.

Private to the parser. "a 7-11 on my left", "maccas across the rd", "the Tim Hortons on
the corner": the writer names the chain, and a chain's name says what kind of place it
is. The map writes the brand one way ("7-Eleven", "McDonald's") in its name and brand
tags: :func:`brand_names` writes nicknames and forms typed without capitals that way
before spaCy (a name with capitals is left as typed; the matcher forgives its spelling),
and :func:`brand_kind` gives an object said by the chain's name alone the kind after the
name ("Tim Hortons cafe"), so that the name matches the map's branch and the kind the
branch the map holds without its name. Only chains with one kind of place everywhere are
listed; "Subway" (a railway too) and "Metro" (a station) are not.
"""

from __future__ import annotations

import re

from gotpr.text.parse._tokens import tokens

#: "shoppers" alone is people shopping, but after a word that places something
#: ("outside shoppers", "btwn the lcbo and shoppers") the chain Shoppers Drug Mart.
_SHOPPERS = re.compile(
    r"(?i)\b(at|outside|near|nr|opposite|opp|behind|beside|by|past|from|between|btwn|to"
    r"|the|across|next|front|inside|into)(\s+)shoppers(?![\w'-])"
    r"(?!\s+(?:are|were|is|walk|walking|everywhere|crowd|crowding|rush|rushing|queue|"
    r"queuing|queueing|and|with|carrying|going|coming)\b)"
    # "... and shoppers" only where the phrase ends there ("tourists and shoppers about")
    r"|\b(and|&)(\s+)shoppers(?=\s*(?:$|[,.;!?)]|\s(?:on|at|near|nr|opposite|opp|across|by)\b))")

#: (the forms people type, as a pattern; the map's spelling; the kind of place). Chains
#: whose name is an everyday phrase ("a second cup", "no frills") count with capitals only.
_BRANDS = (
    (r"7\s*[-/]?\s*(?:11|eleven)|seven\s*-?\s*eleven", "7-Eleven", "convenience store"),
    (r"circle\s+k", "Circle K", "convenience store"),
    (r"mc\s?donald(?:'?s)?|mac\s?donald'?s|maccas|macca'?s|mickey\s+d'?s", "McDonald's",
     "fast food"),
    (r"kfc", "KFC", "fast food"),
    (r"burger\s+king", "Burger King", "fast food"),
    (r"hungry\s+jack'?s", "Hungry Jack's", "fast food"),
    (r"(?-i:Wendy'?s)", "Wendy's", "fast food"),
    (r"tim\s+horton'?s|timmies|timmy'?s|timmie'?s", "Tim Hortons", "cafe"),
    # "the Tim's on Yonge", "grabbing a coffee at tims": Tim Hortons, unless a place of
    # someone called Tim is said ("Tim's Bar", "tims place")
    (r"tim'?s(?!\s+(?:bar|pub|place|house|home|flat|apartment|shop|store|restaurant|grill"
     r"|diner|garage|office|car|kitchen|tavern|inn|hotel|deli|bakery|cafe|barber)\b)",
     "Tim Hortons", "cafe"),
    (r"starbucks", "Starbucks", "cafe"),
    (r"(?-i:Second\s+Cup)", "Second Cup", "cafe"),
    (r"gloria\s+jean'?s", "Gloria Jean's", "cafe"),
    (r"shoppers\s+drug\s+mart", "Shoppers Drug Mart", "pharmacy"),
    (r"lcbo", "LCBO", "liquor store"),
    (r"bws", "BWS", "liquor store"),
    (r"dan\s+murphy'?s", "Dan Murphy's", "liquor store"),
    (r"rexall", "Rexall", "pharmacy"),
    (r"woolworths|woolies", "Woolworths", "supermarket"),
    (r"coles", "Coles", "supermarket"),
    (r"aldi", "Aldi", "supermarket"),
    (r"lidl", "Lidl", "supermarket"),
    (r"loblaws", "Loblaws", "supermarket"),
    (r"iga", "IGA", "supermarket"),
    (r"sobeys", "Sobeys", "supermarket"),
    (r"freshco", "FreshCo", "supermarket"),
    (r"(?-i:Food\s+Basics)", "Food Basics", "supermarket"),
    (r"(?-i:Pizza\s+Pizza)", "Pizza Pizza", "fast food"),
    (r"(?-i:(?:The\s+)?Beer\s+Store)", "The Beer Store", "liquor store"),
    (r"(?-i:No\s+Frills)", "No Frills", "supermarket"),
    (r"rewe", "Rewe", "supermarket"),
    (r"edeka", "Edeka", "supermarket"),
    (r"kaufland", "Kaufland", "supermarket"),
)

#: Nicknames: written as the map spells the chain whatever their capitals.
_NICKNAMES = {"maccas", "macca's", "timmies", "timmy's", "timmie's", "woolies", "tim's",
              "tims", "lcbo", "bws", "iga"}

_ANY = "|".join(f"(?:{typed})" for typed, _, _ in _BRANDS)
#: Every brand in one pattern, for one pass over the text; each brand's own to name it.
_TYPED_ANY = re.compile(rf"(?i)(?<![\w'-])(?:{_ANY})(?![\w-])(?!(?-i:\s+[A-Z]))")
_TYPED = tuple((re.compile(rf"(?i)(?:{typed})"), brand) for typed, brand, _ in _BRANDS)
_WHOLE_ANY = re.compile(rf"(?i)(?:{_ANY})")
_WHOLE = tuple((re.compile(rf"(?i)(?:{typed})"), kind) for typed, _, kind in _BRANDS)

#: The map's spellings of the chains as the words the rewrite splits them into, by
#: their first word, longest first.
BRAND_WORDS: dict[str, list[tuple[str, ...]]] = {}
for _words in sorted({tuple(t.text for t in tokens(b)) for _, b, _ in _BRANDS}, key=len,
                     reverse=True):
    BRAND_WORDS.setdefault(_words[0], []).append(_words)
del _words


def brand_names(text: str) -> str:
    """``text`` with the chains it names by a nickname, a number or without capitals
    spelt as the map spells them ("maccas opp" -> "McDonald's opp", "7-11" ->
    "7-Eleven")."""
    def spell(m):
        typed = m.group()
        if any(c.isupper() for c in typed) and typed.lower() not in _NICKNAMES:
            return typed
        return next(brand for pattern, brand in _TYPED if pattern.fullmatch(typed))

    text = _SHOPPERS.sub(lambda m: (m.group(1) or m.group(3)) + (m.group(2) or m.group(4))
                         + "Shoppers Drug Mart", text)
    return _TYPED_ANY.sub(spell, text)


def brand_kind(label: str) -> str:
    """``label`` with the kind of place after it when it is a chain's name alone
    ("Tim Hortons" -> "Tim Hortons cafe", "MacDonalds" -> "MacDonalds fast food")."""
    if _WHOLE_ANY.fullmatch(label):
        for pattern, kind in _WHOLE:
            if pattern.fullmatch(label):
                return f"{label} {kind}"
    return label
