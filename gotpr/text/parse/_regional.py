"""Regional words for places and transit that the map calls otherwise, before spaCy.

Private to :mod:`gotpr.text.parse._rewrite`. People name a stop by who runs it ("the ttc
stop", "a KVV stop", "the HSL stop"): the operator says no kind the map has, and the
word left in the label draws it away from the map's "bus stop" and "tram stop", so the
operator goes and the stop stays ("the stop"). German rail said the German way is the
kind the map names in English ("the u-bahn" is a subway station, "an s-bahn station" a
train station), and Canadian "dep" (dépanneur) is a convenience store. Words only
rewritten where they say that thing: an operator before a transit word, "dep" after a
determiner.
"""

from __future__ import annotations

import re

#: Transit operators people say before "stop", "station", "bus", ... (lower case; "GO"
#: and "DB" count in capitals only: they are English words too).
OPERATORS = ("ttc", "stm", "oc transpo", "translink", "tfl", "mta", "cta", "mbta", "wmata",
             "septa", "bart", "muni", "trimet", "ratp", "stib", "gvb", "ret", "htm",
             "kvv", "avg", "vag", "bvg", "mvg", "mvv", "hvv", "kvb", "vgn", "vvs", "rmv",
             "vrr", "rnv", "dvb", "lvb", "ssb", "üstra", "uestra", "bogestra", "vbb",
             "öbb", "oebb", "sbb", "vbz", "bvb", "wiener linien", "hsl", "ruter",
             "tfnsw", "metlink", "ptv", "adelaide metro")
_TRANSIT = (r"(?:bus\s+stop|tram\s+stop|streetcar\s+stop|stop|station|stn|bus|tram|streetcar"
            r"|train|subway|platform|shelter|interchange|terminal|depot|line)")

_OPERATOR = re.compile(
    r"(?<![\w'-])(?:(?i:" + "|".join(re.escape(o).replace(r"\ ", r"\s+") for o in OPERATORS)
    + r")|GO|DB)\s+(?=(?i:" + _TRANSIT + r")\b)")

#: "the GO station" (GO Transit's commuter rail): a train station.
_GO = re.compile(r"(?<![\w'-])GO\s+(?:(?i:train)\s+)?(?i:station|stn)\b")

#: "the u-bahn", "U-Bahn station", "ubahn stn", "U-Bahnhof": a subway station; the same
#: with "s-": a train station.
_BAHN = re.compile(
    r"(?i)(?<![\w-])\b(a|an|the)?(\s*)([us])\s*-?\s*bahn(?:hof|\s*-?\s*(?:station|stn|stop"
    r"|haltestelle))?\b")

#: German for a stop and a tram, said in English text ("the haltestelle", "a
#: strassenbahn stop", "the bushaltestelle"): the map's "stop", "tram stop", "bus stop".
_GERMAN_TRANSIT = (
    (re.compile(r"(?i)\b(?:strassenbahn|straßenbahn|strab)[- ]?haltestelle\b"), "tram stop"),
    (re.compile(r"(?i)\bbus[- ]?haltestelle\b"), "bus stop"),
    (re.compile(r"(?i)\bhaltestelle\b"), "stop"),
    (re.compile(r"(?i)\b(?:strassenbahn|straßenbahn)\b"), "tram"),
)
#: "a bottlo", "the bottleo" (Australian): a bottle-o, as the map's words write it.
_BOTTLO = re.compile(r"(?i)\bbottl(?:o|eo|e-o)\b(?!-)")

#: "an offy", "the offie" (British): an off-licence.
_OFFY = re.compile(r"(?i)\b(a|an|the|my|local|nearest)(\s+)(?:offy|offie|offo)\b")

#: "the dep", "a corner dep", "depanneur", "dépanneur": a convenience store.
_DEP = re.compile(r"(?i)\b(the|a|my|this|that|local|corner|nearest|closest|at|from|to|by)"
                  r"(\s+)(?:dep|depanneur|dépanneur)\b(?!-|\.\w)|\b(?:depanneur|dépanneur)\b")


def _bahn(m: re.Match) -> str:
    kind = "subway station" if m.group(3).lower() == "u" else "train station"
    det = m.group(1)
    if det is None:
        return kind
    if det.lower() == "an":
        det = det[0] if det[0].isupper() else "a"  # "an s-bahn station": "a train station"
    return f"{det}{m.group(2)}{kind}"


def _dep(m: re.Match) -> str:
    if m.group(1) is None:
        return "convenience store"
    return f"{m.group(1)}{m.group(2)}convenience store"


#: The first words of the operators, to look for them only where one is typed.
_OPERATOR_FIRST = frozenset(o.split()[0] for o in OPERATORS) | {"go", "db"}
_WORD = re.compile(r"[^\W\d_]+")


def regional_words(text: str) -> str:
    """``text`` with transit operators before a transit word dropped ("the ttc stop" ->
    "the stop"), German rail said in English ("the u-bahn" -> "the subway station") and
    "dep" a convenience store. Each pattern runs only where a word of it is typed (most
    texts have none)."""
    if not text:
        return text
    low = text.lower()
    if not _OPERATOR_FIRST.isdisjoint(_WORD.findall(low)):
        text = _GO.sub("train station", text)
        text = _OPERATOR.sub("", text)
    if "bahn" in low or "halte" in low or "strab" in low:
        for pattern, kind in _GERMAN_TRANSIT:
            text = pattern.sub(kind, text)
        text = _BAHN.sub(_bahn, text)
    if "bottl" in low:
        text = _BOTTLO.sub("bottle-o", text)
    if "off" in low:
        text = _OFFY.sub(lambda m: f"{_an(m.group(1))}{m.group(2)}off-licence", text)
    if "dep" in low or "dépanneur" in low:
        text = _DEP.sub(_dep, text)
    return text


def _an(det: str) -> str:
    return ("an" if det[:1].islower() else "An") if det.lower() == "a" else det
