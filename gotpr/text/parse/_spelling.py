"""How typed words are spelt: the shorthand the rewrite expands and names folded for lookup.

Private to :mod:`gotpr.text.parse.normalise`: the word tables both the rewrite passes
(:mod:`gotpr.text.parse._rewrite`) and the city's name vocabulary
(:mod:`gotpr.text.parse._vocabulary`) read, and :func:`fold`, the accent-, case- and
punctuation-folded form names are compared in.
"""

from __future__ import annotations

import functools
import re
import unicodedata

from gotpr.text.parse.words import COMPASS_16

#: Shorthand and phone spellings with one reading whatever the context, lower case.
#: Capitalised forms ("Opp the church") are expanded too, keeping the capital; the
#: abbreviations of street words ("St", "Rd", "Ave", "Sq") are expanded only in lower
#: case: capitalised, they are part of a name ("Collins St") the matcher already reads.
SHORTHAND: dict[str, str] = {
    # relation words
    "nr": "near", "nr.": "near", "opp": "opposite", "opp.": "opposite", "oppo": "opposite",
    "opps": "opposite", "oposite": "opposite", "opposit": "opposite", "opposte": "opposite",
    "oppsite": "opposite", "oppisite": "opposite", "oppposite": "opposite",
    "btwn": "between", "betw": "between", "betwn": "between",
    "btween": "between", "bween": "between", "betwen": "between", "inbetween": "in between",
    "rite": "right", "accross": "across", "acros": "across", "accros": "across",
    "acress": "across", "infront": "in front", "infornt": "in front",
    "frnt": "front", "behnd": "behind", "bhind": "behind", "behid": "behind",
    "besid": "beside", "outsde": "outside", "outsid": "outside", "ouside": "outside",
    "nxt": "next", "nearyb": "nearby", "aroud": "around", "arnd": "around",
    "nex": "next", "behing": "behind", "behnid": "behind", "bihind": "behind",
    "rigth": "right", "rihgt": "right", "rght": "right", "oposit": "opposite",
    "thru": "through", "twds": "towards", "twrds": "towards",
    # compass words misspelt
    "nrth": "north", "noth": "north", "nroth": "north", "norht": "north", "nort": "north",
    "sout": "south", "souht": "south", "soth": "south", "suoth": "south",
    "esat": "east", "wset": "west", "wesst": "west",
    "nrtheast": "northeast", "nrthwest": "northwest", "sthwest": "southwest",
    "sthest": "southeast", "sthheast": "southeast",
    # distances
    "abt": "about", "approx": "about", "approx.": "about", "aprox": "about",
    "appx": "about", "apprx": "about", "aprx": "about",
    "mtr": "m", "mtrs": "m", "mts": "m", "mtres": "metres", "metrs": "metres",
    "meteres": "metres", "yds": "yards", "yd": "yards",
    # kinds and places
    "bldg": "building", "bldng": "building", "bldgs": "buildings", "govt": "government",
    "gov't": "government", "gvt": "government", "sq": "square", "pk": "park",
    "ctr": "centre", "cntr": "centre", "ave": "avenue", "av": "avenue", "rd": "road",
    "rds": "roads", "blvd": "boulevard", "bvd": "boulevard", "ln": "lane", "hwy": "highway",
    "sts": "streets", "xing": "crossing", "jct": "junction", "jnct": "junction",
    "junc": "junction", "intersxn": "intersection", "intrsctn": "intersection",
    "intersctn": "intersection", "intersec": "intersection", "intsec": "intersection",
    "isect": "intersection", "cnr": "corner", "crnr": "corner", "rndabt": "roundabout",
    "rndbt": "roundabout", "roundabt": "roundabout", "rdbt": "roundabout",
    "stn": "station", "uni": "university", "hosp": "hospital", "pkg": "parking",
    "supmkt": "supermarket", "supermkt": "supermarket", "mkt": "market",
    "apt": "apartment", "apts": "apartments", "blk": "block", "blks": "blocks",
    "ped": "pedestrian", "xroads": "crossroads",
    # the speaker
    "im": "I'm", "i": "I", "i'm": "I'm", "ive": "I've", "i've": "I've", "theres": "there's",
    "thers": "there's", "u": "you", "ur": "your", "pls": "please", "plz": "please",
    "thx": "thanks", "atm": "ATM", "atms": "ATMs", "bw": "between",
    # the speaker's verbs typed short or with a letter missing
    "wating": "waiting", "waitng": "waiting", "waitin": "waiting", "standin": "standing",
    "standng": "standing", "stading": "standing", "sittin": "sitting", "sitng": "sitting",
    "walkin": "walking", "walkng": "walking",
    # function words with two letters swapped
    "teh": "the", "hte": "the", "ther": "there", "adn": "and", "jus": "just", "jst": "just",
    "diag": "diagonally", "diagonaly": "diagonally", "diagnally": "diagonally",
}
#: Expanded in lower case only (capitalised they are names or name parts).
LOWER_ONLY = {"sq", "pk", "ave", "av", "rd", "rds", "blvd", "ln", "sts", "ctr", "uni",
              "im", "i", "u", "ur", "ped", "apt", "stn", "nort", "ther"}

#: Compass letters typed for directions: read as such only where a direction fits
#: (before "of"/"from", after a distance or "to the"; "sth" may be "something").
COMPASS = {"n": "north", "s": "south", "e": "east", "w": "west", "ne": "northeast",
           "nw": "northwest", "se": "southeast", "sw": "southwest", "nth": "north",
           "sth": "south", "nthwest": "northwest", "nthe": "northeast", **COMPASS_16}
#: Compass forms unambiguous as standalone lower-case words ("ene" and "ese" are not).
COMPASS_PAIRS = {"ne", "nw", "se", "sw", "nne", "sse", "ssw", "wsw", "wnw", "nnw"}

#: Words that are never a name, whatever a city calls its places: English function
#: words and the parser's own spatial vocabulary.
FUNCTION_WORDS = frozenset({
    "a", "an", "the", "and", "or", "but", "of", "to", "in", "on", "at", "by", "for", "with",
    "from", "near", "next", "into", "onto", "is", "are", "was", "were", "be", "been", "am",
    "i", "me", "my", "we", "us", "our", "you", "your", "it", "its", "they", "them", "their",
    "this", "that", "these", "those", "there", "here", "where", "what", "which", "who",
    "some", "any", "all", "one", "two", "three", "few", "bit", "just", "very", "right",
    "left", "front", "back", "behind", "opposite", "across", "between", "beside", "outside",
    "inside", "along", "around", "past", "corner", "side", "end", "about", "like", "can",
    "see", "not", "no", "yes", "so", "then", "also", "too", "up", "down", "over", "under",
    "street", "road", "avenue", "square", "park", "lane", "way", "place", "building",
    "house", "houses", "shop", "church", "station", "stop", "bus", "tram", "car", "big",
    "small", "old", "new", "main", "little", "saint", "st", "north", "south", "east", "west",
})

_POSSESSIVE = re.compile(r"['\u2019]s\b")
_NAME_WORD = re.compile(r"[^\W_]+")
_NOT_ALNUM = re.compile(r"[^0-9a-z]+")

#: Words of :data:`FUNCTION_WORDS` that are kinds of things too ("houses", "streets").
KIND_FUNCTION_WORDS = {"street", "road", "avenue", "square", "park", "lane", "building",
                       "house", "houses", "shop", "church", "station", "stop", "bus", "tram",
                       "car", "corner", "place"}


def fold(text: str) -> str:
    """Accent-, case- and punctuation-folded form of a name, for comparing spellings."""
    return " ".join(w for _, w in name_words(text))


def name_words(text: str) -> list[tuple[str, str]]:
    """``(surface, folded)`` words of a name: "Carrer de l'Aigüeta" gives carrer, de, l,
    aigueta; a possessive "'s" is dropped ("St. Mary's" gives st, mary)."""
    text = _POSSESSIVE.sub("", unicodedata.normalize("NFKC", text))
    out = []
    for m in _NAME_WORD.finditer(text):
        folded = _fold_word(m.group())
        if folded:
            out.append((m.group(), folded))
    return out


_DOUBLED = re.compile(r"(.)\1+")


def undouble(word: str) -> str:
    """``word`` with each run of one letter made single ("parrking" -> "parking")."""
    return _DOUBLED.sub(r"\1", word)


@functools.lru_cache(maxsize=65536)
def _fold_word(word: str) -> str:
    if not word.isascii():
        from unidecode import unidecode

        word = unidecode(word)
    return _NOT_ALNUM.sub("", word.casefold())
