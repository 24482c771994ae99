"""English spatial language the parser reads: direction and proximity phrases, pronouns,
fillers, units and the word classes that are never map objects.

These describe English, not OSM vocabulary, so they generalise to text written by people.
"""

from __future__ import annotations

import re

#: Direction words and the relation they give; intercardinals take the
#: first axis (see module docstring).
DIRECTION_WORDS: dict[str, str] = {}


for _axis in ("north", "south", "east", "west"):
    for _form in ("", "ern", "ward", "wards", "erly"):
        DIRECTION_WORDS[_axis + _form] = _axis


for _ns in ("north", "south"):
    for _ew in ("east", "west"):
        for _form in ("", "ern", "ward", "wards", "erly"):
            DIRECTION_WORDS[_ns + _ew + _form] = _ns + _ew


del _axis, _form, _ns, _ew


#: Intercardinal relations are kept as both of their axes ("northeast" gives a north
#: and an east edge), so that the map side, which stores one dominant axis per pair,
#: matches either; the matcher reads the pair back as one diagonal.
DIAGONAL_AXES = {ns + ew: (ns, ew) for ns in ("north", "south") for ew in ("east", "west")}


#: The 16-point compass's in-between points, spelt out ("nne" is "north-northeast").
#: The parser reads each as its doubled letter's cardinal (NNE and NNW are north):
#: there is no finer bearing in the relations, and the map side keeps one dominant
#: axis per pair, which for a bearing 22.5 degrees off a cardinal is that cardinal.
COMPASS_16 = {"nne": "north-northeast", "ene": "east-northeast", "ese": "east-southeast",
              "sse": "south-southeast", "ssw": "south-southwest", "wsw": "west-southwest",
              "wnw": "west-northwest", "nnw": "north-northwest"}


#: Upper-case compass abbreviations, accepted only before "of"/"from" or after
#: "to the" ("to the NE").
DIRECTION_ABBREV = {"N": "north", "S": "south", "E": "east", "W": "west",
                     "NE": "northeast", "NW": "northwest", "SE": "southeast",
                     "SW": "southwest",
                     **{k.upper(): {"n": "north", "s": "south", "e": "east",
                                    "w": "west"}[k[0]] for k in COMPASS_16}}


#: Nouns that may follow a direction word inside the relation phrase
#: ("on the north side of", "at the northern end of").
SIDE_WORDS = {"side", "end", "part", "edge", "half", "corner", "direction", "bit"}


#: Prepositions that may open a direction phrase ("to the north of").
DIRECTION_PREPS = {"to", "towards", "toward", "on", "in", "at", "just", "further", "farther"}


OBSERVER_POSS = {"my", "our"}


REF_POSS = {"its", "their"}


#: Undirected proximity phrases. ``POSS`` stands for a possessive
#: determiner that is itself the ground ("to my left"). Phrases marked
#: bare take no ground after them ("across the street", "nearby").
_NEAR_PHRASES: tuple[tuple[str, ...], ...] = tuple(
    tuple(p.split())
    for p in (
        "next to", "right next to", "close to", "near to", "adjacent to", "next door to",
        "in front of", "across from", "across the street from", "across the road from",
        "on the other side of", "on the opposite side of", "opposite to", "opposite of",
        "opposite", "beside", "by", "near", "outside of", "outside", "behind", "at",
        "at the corner of", "on the corner of", "around the corner from",
        "round the corner from", "alongside", "along", "between", "in between", "among",
        "amongst", "surrounded by", "facing", "in", "inside of", "inside", "within", "on",
        "around", "beyond", "past", "not far from", "a short walk from", "adjoining",
        "bordering", "up from", "down from", "further up from", "further down from",
        "farther up from", "farther down from", "along from", "further along from",
        "further on from", "to the left of", "to the right of", "on the left of",
        "on the right of", "on the left side of", "on the right side of", "left of",
        "right of", "to POSS left", "to POSS right", "on POSS left", "on POSS right",
        "on POSS left side", "on POSS right side", "in front of POSS",
        # bare phrases
        "on the left", "on the right", "to the left", "to the right", "nearby",
        "near by", "close by", "next door", "across the street", "across the road",
        "around the corner", "straight ahead", "ahead", "in front", "right in front",
        # a way or a line the speaker is on or under
        "through", "under", "underneath", "beneath", "ahead of",
        # at the front ("tram stops out front"), by the speaker ("the entrance is right there")
        "out front", "out the front", "right there", "right here",
        # round the back ("a car park out the back of the pub", "bins out the back")
        "out the back of", "out back of", "out the front of", "round the back of",
        "around the back of", "out the back", "out back",
    )
)  # and every phrase of FINE_KIND (added to the index below)


#: Phrases of the finer relation kinds (:data:`gotpr.scene.geometry.FINE_RELATIONS`) and
#: whether their ground is the line crossed: in "across the street from the bakery" the
#: bakery is on the other side, in "across Schaanerstrasse" the street is what lies
#: between. Each is also a proximity phrase (indexed with ``_NEAR_PHRASES``); every other
#: phrase is a plain ``near``.
FINE_KIND: dict[tuple[str, ...], tuple[str, bool]] = {
    tuple(p.split()): (kind, crossed)
    for kind, crossed, phrases in (
        ("across", False, ("across from", "across the street from", "across the road from",
                           "across the water from", "across the river from", "opposite to",
                           "opposite of", "opposite", "across the street", "across the road",
                           "on the other side of the street from",
                           "on the other side of the road from")),
        ("across", True, ("across", "on the other side of", "on the opposite side of",
                          "on the far side of")),
        ("corner", False, ("at the corner of", "on the corner of", "corner of", "corner with",
                           "at the corner with", "on the corner with", "near the corner of",
                           "by the corner of", "at the junction of", "junction of",
                           "near the junction of", "at the intersection of",
                           "intersection of", "near the intersection of",
                           "at the crossroads of", "crossroads of")),
        ("between", False, ("between", "in between")),
    )
    for p in phrases
}


BARE_NEAR = {
    ("on", "the", "left"), ("on", "the", "right"), ("to", "the", "left"),
    ("to", "the", "right"), ("nearby",), ("near", "by"), ("close", "by"),
    ("next", "door"), ("across", "the", "street"), ("across", "the", "road"),
    ("around", "the", "corner"), ("straight", "ahead"), ("ahead",), ("in", "front"),
    ("right", "in", "front"), ("out", "front"), ("out", "the", "front"), ("right", "there"),
    ("right", "here"), ("out", "the", "back"), ("out", "back"),
}


# Indexed by first word (never POSS), longest first, so "at the corner of"
# wins over "at".
NEAR_BY_FIRST: dict[str, list[tuple[str, ...]]] = {}


for _phrase in sorted(dict.fromkeys(_NEAR_PHRASES + tuple(FINE_KIND)), key=len, reverse=True):
    NEAR_BY_FIRST.setdefault(_phrase[0], []).append(_phrase)


del _phrase


#: Verbs after which "at" is about looking, not location ("looking at").
LOOK_VERBS = {"look", "looking", "looked", "stare", "staring", "glance", "glancing", "point",
               "pointing", "see", "seeing"}


FIRST_PERSON = {"i", "me", "my", "mine", "myself", "we", "us", "our", "ours", "ourselves"}


OBSERVER_PRONOUNS = {"i", "me", "myself", "we", "us", "ourselves"}


#: Object pronouns that mean the speaker whatever the tagger says: in fragments
#: ("Music shop just southeast of me, ...") the small model tags "me" as a noun.
OBJECT_ME = {"me", "myself"}


#: Nouns that, owned by the observer, mean the observer ("north of my position").
OBSERVER_NOUNS = {"position", "location", "spot", "place", "standpoint", "side"}


REF_WORDS = {"it", "its", "itself", "that", "this", "which", "them", "they", "these", "those"}


#: Chunk heads that are never map objects.
GENERIC_NOUNS = {
    "side", "left", "right", "front", "back", "middle", "way", "distance", "direction",
    "bit", "lot", "lots", "couple", "number", "kind", "sort", "type", "thing", "things",
    "something", "anything", "everything", "nothing", "someone", "anyone", "one", "ones",
    "place", "spot", "location", "position", "area", "view", "end", "top", "bottom",
    "corner", "moment", "time", "minute", "minutes", "second", "seconds", "hour", "hours",
    "day", "night", "morning", "evening", "afternoon", "today", "metre", "metres", "meter",
    "meters", "m", "km", "yard", "yards", "feet", "foot", "block",
    "blocks", "walk", "opinion", "experience", "north", "south", "east", "west", "here",
    "there", "people", "person", "guy", "man", "woman", "friend", "robot", "help",
    "please", "thanks", "address", "name", "description", "scene", "picture", "photo",
    "neighbourhood", "neighborhood", "surroundings", "vicinity", "sight",
    # the part or the bunch of a thing, not the thing: "the edge of the woods", "a small
    # group of houses", "a patch of grass" (the thing is the noun after "of")
    "edge", "group", "cluster", "bunch", "handful", "pair", "patch", "stretch", "strip",
}


#: Adjectives that describe rather than identify; a map label never has them.
DESCRIPTIVE_ADJ = {
    "big", "bigger", "biggest", "small", "smaller", "smallest", "large", "larger", "little",
    "huge", "tiny", "old", "older", "new", "newer", "nice", "beautiful", "pretty", "lovely",
    "tall", "short", "busy", "quiet", "local", "nearby", "famous", "great", "cute", "ugly",
    "modern", "same", "other", "another", "next", "last", "few", "several", "many", "some",
    "favourite", "favorite", "usual", "only", "certain", "various", "such",
    "different", "whole", "entire", "closest", "nearest", "near", "far", "obvious",
}


ORDINALS = {
    "first", "second", "third", "fourth", "fifth", "sixth", "seventh", "eighth", "ninth",
    "tenth", "eleventh", "twelfth",
}


ORDINAL_RE = re.compile(r"^\d+(st|nd|rd|th)$", re.IGNORECASE)


#: Tokens joining members of a list ("a school, a park and a cafe").
CONNECTORS = {"and", ",", "or", "&", "plus", "as", "well", "also", "both", "either"}


#: Before a relation, "with" joins too: "a garage with a petrol pump northeast of me"
#: puts both there.
BACKWARD_JOINERS = CONNECTORS | {"with", "-"}


#: Quantity words between list members ("a dentist and a couple of embassies").
LIST_FILLERS = {"a", "an", "the", "couple", "of", "few", "some", "two", "three", "several",
                 "pair", "lots", "lot", "its", "their", "then"}


#: Common function words of languages the English model would mangle; used
#: only to flag text that is not English.
FOREIGN_FUNCTION_WORDS = {
    "der", "die", "das", "und", "ist", "nicht", "ein", "eine", "neben", "nördlich",
    "südlich", "östlich", "westlich", "le", "la", "les", "et", "est", "une", "du", "des",
    "à", "el", "los", "las", "y", "es", "una", "del", "il", "di", "che", "è", "och", "är",
    "het", "een", "niet", "van", "naar", "bij", "je", "suis", "ich", "bin", "estoy",
    "sono", "nel", "della",
}


#: Capitalised prepositions that open German street and place names ("Am Steinacker",
#: "An den Rotmainauen", "In der Egerta", "Zur Post"): part of the name, not a relation.
NAME_PREPS = {"Am", "Im", "An", "In", "Auf", "Zum", "Zur", "Unter", "Hinter", "Vor", "Beim",
               "Bei", "Ober", "Obere", "Untere", "Auf'm"}


#: Also English words: they open a name only before a German article ("In der Egerta").
ENGLISH_TOO = {"In", "An", "Bei", "Vor", "Ober"}


NAME_ARTICLES = {"der", "den", "dem", "die", "das", "alten", "alte", "oberen", "unteren",
                  "langen", "hohen", "neuen", "grossen", "großen", "kleinen"}


UNITS = {"m", "m.", "metres", "meters", "metre", "meter", "km", "kilometres", "kilometers",
          "yards", "yard", "ft", "feet", "foot", "steps", "paces", "blocks", "block",
          "minutes", "minute", "min", "mins", "doors", "miles", "mile", "kilometre",
          "kilometer", "kms"}


HEDGES = {"about", "around", "roughly", "approximately", "approx", "approx.", "maybe",
           "perhaps", "like", "some", "only", "just", "nearly", "almost", "over", "under",
           "less", "more", "than", "within", "barely", "or", "so", "a", "few", "couple",
           "of", "good", "the", "another", "further", "farther", "other"}


_DEGREE = ("a little bit", "a little", "a bit", "a tad", "a touch", "bit", "slightly",
           "each way", "either way", "or so", "that way", "over that way",
           "further along", "further up", "further down", "further on", "up ahead")


DEGREE_SEQ = sorted((tuple(p.split()) for p in _DEGREE), key=len, reverse=True)


UNIT_M = {"m": 1.0, "m.": 1.0, "metres": 1.0, "meters": 1.0, "metre": 1.0, "meter": 1.0,
           "km": 1000.0, "kilometres": 1000.0, "kilometers": 1000.0, "kilometre": 1000.0,
           "kilometer": 1000.0, "kms": 1000.0, "yards": 0.9,
           "yard": 0.9, "ft": 0.3, "feet": 0.3, "foot": 0.3, "steps": 0.75, "paces": 0.75,
           "blocks": 100.0, "block": 100.0, "minutes": 80.0, "minute": 80.0, "min": 80.0,
           "mins": 80.0, "doors": 8.0, "miles": 1609.0, "mile": 1609.0}


#: Fractions said before a unit ("a quarter mile", "half a mile", "three quarters of a mile").
FRACTIONS = {"half": 0.5, "quarter": 0.25, "quarters": 0.25, "third": 1.0 / 3.0,
             "thirds": 1.0 / 3.0}


NUMBER_WORDS = {"one": 1, "two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "seven": 7,
                 "eight": 8, "nine": 9, "ten": 10, "eleven": 11, "twelve": 12,
                 "thirteen": 13, "fourteen": 14, "fifteen": 15, "sixteen": 16,
                 "seventeen": 17, "eighteen": 18, "nineteen": 19, "twenty": 20, "thirty": 30,
                 "forty": 40, "fifty": 50, "sixty": 60, "seventy": 70, "eighty": 80,
                 "ninety": 90, "hundred": 100, "thousand": 1000, "few": 4, "couple": 3}


COMPOUND_HEADS = {"stop", "park", "crossing", "stand", "rack", "station", "lot"}


#: Verbs that open a clause about the speaker, never an object: "standing next to".
CLAUSE_VERBS = {"standing", "sitting", "waiting", "walking", "stand", "sit", "wait", "look",
                 "looking", "head", "heading", "turn", "go", "come", "meet", "find", "see",
                 "just", "right", "straight", "located", "situated", "parked", "stuck",
                 "stopped", "lost", "queuing", "queueing", "stood", "sat", "hanging"}


NOMINAL_DEPS = {"nsubj", "nsubjpass", "dobj", "pobj", "attr", "conj", "appos"}


#: Verbs the small model reads as plural nouns ("a baker's lies west of",
#: "the place of worship lies east of").
POSTURE_VERBS = {"lies", "stands", "sits", "runs", "goes", "leads", "branches", "starts",
                  "ends", "turns", "bends", "continues", "crosses", "passes", "heads",
                  "comes", "meets", "joins", "curves", "winds", "opens", "rises", "climbs",
                  "run", "go", "lead", "start", "begin", "begins", "stand", "lie", "end"}


SENTENCE_PUNCT = {".", "!", "?", ";", ":"}


#: Rough distances of degree words, checked in this order.
DEGREE_HINTS = {"further": 45.0, "farther": 45.0, "bit": 25.0, "little": 25.0,
                 "slightly": 25.0, "right": 10.0, "just": 12.0, "directly": 10.0,
                 "immediately": 10.0}
