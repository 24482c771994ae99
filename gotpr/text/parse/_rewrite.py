"""The word passes of the rewrite before spaCy (shorthand, compass letters, lists), in order.

Private to :mod:`gotpr.text.parse.normalise`: :func:`rewrite` splits a description into
tokens, writes the city's names as the map does and runs each pass in turn, these and
those of :mod:`gotpr.text.parse._clauses`; the passes are described in
:mod:`gotpr.text.parse.normalise`.
"""

from __future__ import annotations

import re

from gotpr.text.parse._apposed import apposed
from gotpr.text.parse._brands import BRAND_WORDS, brand_names
from gotpr.text.parse._clauses import (
    around_me,
    bare_ends,
    fill_another,
    restore_breaks,
    unwrap_asides,
)
from gotpr.text.parse._fillers import unfilled
from gotpr.text.parse._regional import regional_words
from gotpr.text.parse._spelling import (
    COMPASS,
    COMPASS_PAIRS,
    FUNCTION_WORDS,
    LOWER_ONLY,
    SHORTHAND,
    name_words,
)
from gotpr.text.parse._tokens import BREAKS, CONTINUES, DIRECTION_CUES, Tok, tokens
from gotpr.text.parse._vocabulary import NameVocabulary
from gotpr.text.parse.words import DIRECTION_WORDS, GENERIC_NOUNS, UNITS

#: Words after a compass letter that keep it a direction.
_AFTER_DIRECTION = {"of", "from", "side", "end", "part", "edge", "corner", "direction"}

#: Words that end a name said after "called" ("a cafe called Bean There on my right").
_NAME_STOPS = ("(?:on|in|at|near|nr|by|opp|opposite|across|next|beside|behind|outside|to|"
               "and|with|which|that|is|are|was|just|right|about|abt|around|north|south|east|"
               "west|from|of|i|im|i'm|where)")
#: Kinds of way said before "called": the way is its name ("the lane called Im Besch",
#: "a street called George St"), as the map writes the way.
_WAY_KINDS = {"street", "road", "lane", "avenue", "way", "st", "rd", "path", "square",
              "place", "alley", "strasse", "straße"}
#: A word of a name after "called" ("Bean There", "The Local"), and "and"/"&" between
#: two capitalised ones ("the Crown and Anchor").
_NAME_WORD = r"[\w'&.-]+"
_CALLED = re.compile(
    r"(?i)\b(a|an|the)\s+((?:(?!(?:is|was|are)\b)[\w-]+\s+)?(?!(?:is|was|are)\b)[\w-]+)"
    r"\s+(?:(?:is|was)\s+)?(?:called|named)\s+(?!(?:after|for)\b)(?:the\s+)?"
    r"(" + _NAME_WORD + r"(?:\s+(?!" + _NAME_STOPS + r"\b)" + _NAME_WORD
    + r"|\s+(?:and|&)\s+(?-i:[A-Z])" + _NAME_WORD + r"){0,3}?)"
    r"(?!\s+(?:and|&)\s+(?-i:[A-Z]))"
    r"(?=\s*(?:$|[,;:!?()]|\.(?:\s|$)|\s(?:" + _NAME_STOPS + r")\b))")


#: "there's a cafe, i think it's called X": the name of the thing said just before, when
#: it opens its phrase (not a ground: "a bar next to the bank, its called ...").
_ITS_CALLED = re.compile(
    r"(?i)((?:^|[,.;:!?]\s*|\bthere\s*'?s\s+|\bthere\s+(?:is|are)\s+|\bi\s*'?m\s+"
    r"(?:at|in|by|outside)\s+)(?:a|an|the)\s+(?:(?!(?:is|was|are)\b)[\w-]+\s+)?(?!(?:is|was|are)\b)[\w-]+)"
    r"(?:\s*[,.;-]?\s*(?:(?:i\s+think|i\s+believe|i\s+guess|maybe|probably)\s+)?"
    r"(?:it'?s|it\s+is)\s+|\s*,\s*)(?=(?:called|named)\s+(?!(?:after|for)\b))")
#: "there's a pub on the corner. it's called The Crown": the name of the thing "there's"
#: (or "I'm at") opened, said in the next sentence after the phrase that placed it.
_CALLED_NEXT = re.compile(
    r"(?i)(\bthere\s*'?s\s+|\bthere\s+is\s+|\bi\s*'?m\s+(?:at|in|by|outside)\s+)"
    r"((?:a|an)\s+[\w-]+)"
    r"(\s+(?:on|at|in|near|by|next\s+to|opposite|across|behind|outside|down|up)\s+"
    r"[^.,;!?]*?)\s*[.,;]\s*(?:(?:i\s+think|i\s+believe|i\s+guess|maybe|probably)\s+)?"
    r"(?:it'?s|it\s+is)\s+(called|named)\s+(?!(?:after|for)\b)"
    r"((?:the\s+)?" + _NAME_WORD + r"(?:\s+" + _NAME_WORD + r"){0,3}?)"
    r"(?=\s*(?:$|[,;:!?]|\.(?:\s|$)))")
#: "i think it's called X" with nothing before it to name: X is what is there.
_BARE_CALLED = re.compile(r"(?i)\b(it'?s|it\s+is)\s+(?:called|named)\s+(?!(?:after|for)\b)")


def _its_called(text: str) -> str:
    """"a cafe, i think its called Blue Door" as "a cafe called Blue Door", and a name
    said so with no object before it ("its called Blue Door") as the name alone."""
    text = _CALLED_NEXT.sub(r"\1\2 \4 \5\3", text)
    return _BARE_CALLED.sub(r"\1 ", _ITS_CALLED.sub(r"\1 ", text))


def _called(text: str) -> tuple[str, list[tuple[int, int]]]:
    """"a cafe called the daily grind", "a bar called The Local": the name said with its
    kind, as a map label reads ("a daily grind cafe", "a Local bar"), and the character
    spans of the name's words, which are a name whatever the tagger makes of them ("Bean
    There", "Local"). A way said so is its name alone ("the lane called Im Besch" -> "Im
    Besch"); a way's name typed in lower case is left as typed unless it ends in a way's
    word ("a street called mill st"). "named after", and a name given to a corner or a
    side ("a bar on the corner called the Local"), are left as typed."""
    low = text.lower()
    if "called" not in low and "named" not in low:
        return text, []
    text = _its_called(text)
    out, spans, end = [], [], 0
    for m in _CALLED.finditer(text):
        det, kind, name = m.group(1), m.group(2), m.group(3)
        last = kind.lower().split()[-1]
        if last in GENERIC_NOUNS:
            continue  # "a bar on the corner called the Local": the bar's name
        stop = m.end()
        if last in _WAY_KINDS:
            words = name.split(" ")
            cut = max((k for k, w in enumerate(words) if w.lower() in _WAY_KINDS), default=-1)
            if not name[:1].isupper():
                if cut <= 0:
                    continue  # "a road called mill": left as typed
                # "a street called mill st runs north": the name ends at its way word
                name = " ".join(words[:cut + 1])
                stop = m.start(3) + len(name)
                name = " ".join(w[:1].upper() + w[1:] for w in name.split(" "))
            head, tail = "", ""
        else:
            head, tail = f"{det} ", f" {kind}"
        out.append(text[end:m.start()] + head)
        pos = sum(len(x) for x in out)
        spans.append((pos, pos + len(name)))
        out.append(name + tail)
        end = stop
    out.append(text[end:])
    return "".join(out), spans

#: Pre-token rewrites: forms the word splitter would cut apart, and glued units.
_PRE = (
    (re.compile(r"(?i)\bw/o\b"), "without"),
    (re.compile(r"(?i)\bb/w\b"), "between"),
    (re.compile(r"(?i)\bw/\s*(?=[a-z])"), "with "),
    (re.compile(r"(?<=\s)@(?=\s)"), "at"),
    (re.compile(r"(?i)\bwhere\s+am\s+i\b\s*\?*\s*"), "Where am I? "),
    (re.compile(r"~\s*(?=\d)"), "about "),
    # "Kaiserstr. Ecke Waldstr.": the corner of the two
    (re.compile(r"\b([A-ZÄÖÜ][\wß.-]*)\s+[Ee]cke\s+(?=[A-ZÄÖÜ])"), r"corner of \1 and "),
    # "at Queen & Spadina, NE corner": that corner of the crossing
    (re.compile(r"(?i)\bat\s+(?!(?:the|a|an|my)\b)([\w'.]+(?:\s+[\w'.]+){0,2})\s+(?:&|and)\s+"
                r"(?!(?:the|a|an|my)\b)([\w'.]+(?:\s+[\w'.]+){0,2})\s*,?\s+"
                r"(north|south|n|s)[- ]?(east|west|e|w)[- ]?(?:corner|cnr)\b"),
     r"at the \3\4 corner of \1 and \2"),
    # German for the corner or the crossing of two streets: "Ecke Kaiserstraße/Waldstraße"
    (re.compile(r"(?i)\becke\s+(?=[A-ZÄÖÜ])"), "corner of "),
    (re.compile(r"(?i)\bkreuzung\s+(?=[A-ZÄÖÜ])"), "intersection of "),
    # "waiting for the tram at the stop": at the tram stop; "waiting for a bus outside the
    # library": the vehicle waited for is no place
    (re.compile(r"(?i)\b(wait(?:ing|in)?)\s+for\s+(?:the|a|my)\s+(tram|bus|streetcar|train)"
                r"\s+(at|by|near|nr)\s+(?:the|a)\s+stop\b"), r"\1 \3 the \2 stop"),
    (re.compile(r"(?i)\b(wait(?:ing|in)?)\s+for\s+(?:the|a|my)\s+(?:tram|bus|streetcar|train|"
                r"taxi|cab|uber|lift|ride|ferry|friend|mate|mum|mom|dad)(?=\s+(?:at|by|near|nr|"
                r"outside|opposite|opp|in|on|across|behind|beside|next)\b)"), r"\1"),
    # "just got off the tram at the stop": at the tram stop; "got off the bus outside the
    # library": the vehicle left is no place
    (re.compile(r"(?i)\b(?:just\s+)?(?:got|get|getting|hopped|jumped|stepped)\s+off\s+"
                r"(?:the|a|my)\s+(tram|bus|streetcar|train)\s+(at|by|near|nr)\s+(?:the|a)\s+"
                r"stop\b"),
     r"\2 the \1 stop"),
    (re.compile(r"(?i)\b(?:got|get|getting|hopped|jumped|stepped)\s+off\s+(?:the|a|my)\s+"
                r"(?:tram|bus|streetcar|train|ferry)(?=\s+(?:at|by|near|nr|outside|opposite|opp"
                r"|in|on|across|behind|beside|next)\b)\s*"), ""),
    # "church on one side and a pub on the other": the other side, no second pub
    (re.compile(r"(?i)\b(on|to)\s+the\s+other\b(?!\s*[\w'-])"), r"\1 the other side"),
    # "at the lights", "nr the lights": the traffic lights of a crossing (not "the lights
    # of the stadium")
    (re.compile(r"(?i)\b(at|near|nr|by|past|before|after|from|opposite|opp|to|towards|across"
                r"|behind|beside|outside|under|till|until)\s+the\s+lights\b(?!\s+of\b)"),
     r"\1 the traffic lights"),
    # "where Marianumstrasse meets Landstrasse": the corner of the two (else the second
    # street is the verb's object, tied to nothing)
    (re.compile(r"(?i)\b(?:(near|by|close\s+to|just\s+off)\s+)?where\s+(?!(?:i|we|you|it|they|he|she)\b)([\w'.&-]+(?:\s+[\w'.&-]+){0,3}?)"
                r"\s+(?:meets|crosses|joins|intersects|hits|runs\s+into|comes\s+into)"
                r"\s+(?:with\s+)?(?!(?:the|a|an|my)\s+(?:river|railway|tracks?|creek|stream|canal)\b)"
                r"(?=\S)"),
     lambda m: f"{m.group(1) or 'at'} the corner of {m.group(2)} and "),
    # "sth-east", "nth west": south-east, north-west ("sth" alone may be "something")
    (re.compile(r"(?i)\b(nth|sth)(\s*-\s*|\s+)(east|west)\b"),
     lambda m: ("north" if m.group(1).lower() == "nth" else "south") + "-" + m.group(3)),
    # relation words typed as another word: "next too me", "besides the church", "30 m
    # form here", "nearby the station"
    (re.compile(r"(?i)\b(next|close)\s+too\b"), r"\1 to"),
    (re.compile(r"(?i)\b(beside)s(?=\s+(?:the|a|an|me|my|it|us|this|our)\b)"), r"\1"),
    (re.compile(r"(?i)\bform(?=\s+(?:here|me|the|a|an|my|where|it|us)\b)"), "from"),
    (re.compile(r"(?i)\b(near)by(?=\s+(?:the|a|an|my|some)\b)"), r"\1"),
    # "a pharmacy round the corner": around it ("round" read as an adjective joins the
    # pharmacy and the corner into one thing)
    (re.compile(r"(?i)(?<![\w'-])(?<!a\s)round(?=\s+the\s+(?:corner|bend|back|side)\b)"),
     "around"),
    # "2 doors down", "a few doors up": that far from the speaker
    (re.compile(r"(?i)\b(doors?)\s+(?:down|up|along)\b"), r"\1 away"),
    # "No. 25", "no 25", "#25", "number 25": a house number, no object ("No") of its own;
    # the bare number is read as nothing
    (re.compile(r"(?i)(?<![\w#])(?:no\.?\s*|#\s*|number\s+)(?=\d{1,4}[a-z]?\b"
                r"(?!\s*(?:m|km|ft|mins?|minutes?|metres?|meters?|yards?|blocks?|steps)\b))"),
     ""),
    # "a row of flagpoles": the flagpoles ("row of trees" is a thing of its own on maps)
    (re.compile(r"(?i)\b(?:(a|the)\s+)?row\s+of\s+(?!trees?\b)(?=[a-z])"),
     lambda m: "" if m.group(1) is None else ("some " if m.group(1).lower() == "a" else "the ")),
    # "kitty-corner from the bank": diagonally across the street from it
    (re.compile(r"(?i)\b(?:kitty|catty|cater)[- ]?corner(?:ed)?(?=\s+(?:from|to|of)\b)\s+\w+"),
     "diagonally across from"),
    (re.compile(r"(?i)\b(?:kitty|catty|cater)[- ]?corner(?:ed)?\b"),
     "diagonally across the street"),
    # "the tracks run east-west", "a street going north to south": which way a line
    # runs, no place; read as a direction it put the line east of the speaker
    (re.compile(r"(?i)\b(?:from\s+)?(?:north\s*(?:-|/|to)\s*south|south\s*(?:-|/|to)\s*north"
                r"|east\s*(?:-|/|to)\s*west|west\s*(?:-|/|to)\s*east)\b\s*"), ""),
    # "50m-ish", "50 metres-ish": about 50 m; "west-ish": west
    (re.compile(r"(?i)\b(\d+(?:[.,]\d+)?)\s*(m|km|metres?|meters?)\s*-?\s*ish\b"),
     r"about \1 \2"),
    (re.compile(r"(?i)\b((?:north|south)?(?:east|west)|north|south)\s*-\s*ish\b"), r"\1"),
    # "20ish m", "20-ish": about 20
    (re.compile(r"(?i)\b(\d+)\s*-?ish\b"), r"about \1"),
    # "a one way st": a one-way street ("one" is no count of ways)
    (re.compile(r"(?i)\bone\s+way(?=\s+(?:st|street|rd|road|lane|ln|system|traffic|"
                r"streets|roads)\b)"), "one-way"),
    # "20m", "20mtrs", "1.5km", "20-30m": number and unit apart
    (re.compile(r"(?i)\b(\d+(?:[.,]\d+)?(?:\s*-\s*\d+(?:[.,]\d+)?)?)"
                r"(m|km|ft|yds?|mtrs?|mts|metres?|meters?|mins?)\b"), r"\1 \2"),
)


#: Words after which "that"/"which"/"where" or "it's" open what is said, not a clause
#: describing the thing before them.
_SAYING = frozenset({"think", "know", "see", "say", "said", "guess", "believe", "sure", "so",
                     "hope", "mean", "notice", "seems", "saw", "thought", "reckon", "what",
                     "whats", "s", "is", "was", "and", "but", "because", "cause", "coz", "if",
                     "where", "when", "as", "or"})


#: Relation words after which "where" opens a place of its own ("near where ...").
_RELATING = frozenset({"near", "by", "at", "from", "to", "of", "on", "in", "off", "just",
                       "right", "past", "opposite", "behind", "beside", "towards", "until",
                       "till", "around", "between", "here", "there", "see", "is"})


#: What a relative clause's parts are made of, shared by the clause rules of
#: :data:`_STYLED`: an optional subject, then a first word that is no verb of being,
#: lying or placing and no pronoun, article or relation word (the clause then says where
#: the thing is, which the parser reads itself) ...
_CLAUSE_BODY = (r"(?:(?:we|i|you|they|people|kids|the\s+[a-z]+)\s+)?"
                r"(?!(?:is|are|was|were|'s|stands?|sits?|lies?|runs?|goes|go|leads?|crosses|"
                r"passes|borders?|faces?|overlooks?|looks?|can|could|will|would|be|i|we|"
                r"you|it|they|there|here|next|near|opposite|across|behind|on|in|at|by|the|a|an|"
                r"my|this|that|these|those|his|her|their|our|your|some|to|if|when|so")
#: ... and up to three more words that are no verb of being and no relation word.
_CLAUSE_TAIL = r"(?:\s+(?!(?:is|are|'s|of|to|from|near|next|by|on|at|in|with|opposite|across|behind"


#: Rules for writing styles no other rule reads, each run only where one of its trigger
#: words (lower case) occurs in the text, so text without them costs a substring test.
_STYLED = (
    # "ca. 20m", "c. 60 m", "appr. 100 m", "circa 50 m": about that far ("c" and "ca" only
    # right before a number)
    (("ca", "c.", "c ", "appr", "circa"),
     re.compile(r"(?i)(?<![\w.'-])(?:ca|c|appr|circa)(?:\.\s*|\s+)(?=\d)"), "about "),
    # "the cafe is so close", "the church is sooo close": close by ("close" with no "to")
    (("clo",), re.compile(r"(?i)\b(is|are|'s|its|it's)\s+((?:(?:so+|very|really|super|quite|pretty|"
                r"like|real|rly|v)\s+)*)clo+se\b(?!\s*(?:to|by|-|\w))"), r"\1 \2close by"),
    # "the shop which sells bread is next to me", "the restaurant where we ate is east":
    # a relative clause with a verb of its own says what the thing is for, not where it
    # is; read as a place it made an object ("bread") of what the verb is about
    (("which", "that", "who", "where"), re.compile(r"(?i)\b(?:which|that|who|where)\s+"
                + _CLAUSE_BODY + r")\b)[a-z]+" + _CLAUSE_TAIL
                + r")\b)[a-z]+){0,3}\s+(?=(?:is|are)\s)"), ""),
    # "whats that building north of me?", "what is this tower": the thing asked about is
    # a thing there ("that" read as a pronoun makes "building" a verb)
    (("what",), re.compile(r"(?i)\b(?:what'?s|what\s+is|what\s+are)\s+(?:that|this|those|these)"
                r"(?=\s+[a-z])"), "what is the"),
    # "a park where the kids play east of me", "a cafe that we like north of me": the
    # clause says what the place is for and ends at where the place lies, with no "is";
    # read as a place it made an object ("kids") of its inside and gave it the direction
    (("where", "which", "that"), re.compile(r"(?i)\b(\w+)\s+(?:which|that|where)\s+"
                + _CLAUSE_BODY + r")\b)[a-z]+" + _CLAUSE_TAIL
                + r"|north|south|east|west)\b)[a-z]+){0,3}\s+"
                r"(?=(?:just\s+|right\s+|due\s+)?(?:north|south|east|west)(?:-?(?:east|west))?"
                r"\s+(?:of|from)\s+(?:me|us|here)\b)"),
     lambda m: m.group() if m.group(1).lower() in _SAYING else m.group(1) + " "),
    # "the building north of me? looks like a museum": the building is the museum (the
    # kind said after a thing with no kind of its own)
    (("like",), re.compile(r"(?i)\b(the|a)\s+(?:(big|tall|old|large|small|little|white|red|"
                r"grey|gray|modern|huge)\s+)?(?:building|place|thing|structure)\b"
                r"([^?.!;]{0,40}?)\s*[?.,!;]*\s+(?:(?:it|that|which)\s+)?"
                r"(?:looks|seems)\s+(?:like|to\s+be)\s+(?:a|an)\s+([a-z]+(?:\s+[a-z]+)?)"
                r"(?=\s*(?:[?.,!;]|$))"),
     lambda m: f"{m.group(1)} {m.group(2) + ' ' if m.group(2) else ''}{m.group(4)}{m.group(3)}"),
    # "im at the park where the kids play, the Hofgarten is north": the same clause ended
    # by a comma (not after a relation word: "near where the road bends, ...")
    (("where", "which", "that"), re.compile(r"(?i)\b(\w+)\s+(?:which|that|where)\s+"
                + _CLAUSE_BODY + r"|meets|bends?|turns?|ends?|starts?|begins?|splits?|forks?|"
                r"curves?|narrows?|widens?|joins?|intersects?)\b)[a-z]+" + _CLAUSE_TAIL
                + r"|north|south|east|west)\b)[a-z]+){0,3}(?=\s*,)"),
     lambda m: m.group() if m.group(1).lower() in _SAYING | _RELATING else m.group(1)),
    # "im near the steiner tor the gate its like thirty metres west": dictation with no
    # stop before "it's"; it opens a clause of its own that says how far or which way
    (("its", "it's", "it is"), re.compile(r"(?i)\b([^\W\d_]+)\s+(?=(?:its|it's|it\s+is)\s+"
                r"(?:(?:like|about|maybe|around|roughly|approx|approximately|just|only|"
                r"probably|perhaps)\s+)*(?:\d|a\s+(?:hundred|couple|few)\b|(?:one|two|three|"
                r"four|five|six|seven|eight|nine|ten|fifteen|twenty|thirty|forty|fifty|sixty|"
                r"seventy|eighty|ninety|hundred|half|north|south|east|west)\b))"),
     lambda m: m.group() if m.group(1).lower() in _SAYING else m.group(1) + ", "),
    # "on my left hand side", "to the right-hand side": the side ("hand side" is no thing)
    (("hand",), re.compile(r"(?i)\b(left|right)[- ]?hand(?:[- ]side)?\b"), r"\1"),
    # "the church: north, about 80 m": the thing, then where it lies
    ((":",), re.compile(r"(?i)(?<=[^\W\d_])\s*:\s*(?=(?:north|south|east|west|northeast|northwest|"
                r"southeast|southwest|north-east|north-west|south-east|south-west)\b)"), " "),
    # "a bus stop at a distance of 50 meters": that far
    (("distance",),
     re.compile(r"(?i)\b(?:at\s+)?(?:a|the)\s+distance\s+of\s+(?=(?:about\s+|around\s+)?\d)"),
     ""),
    # "a stone's throw away", "a stones throw from the church": close by, near it
    (("stone",), re.compile(r"(?i)\b(?:just\s+)?a\s+stone'?s'?\s+throw\s+(?:away\b|off\b|from\b)?"),
     lambda m: "near " if m.group().lower().rstrip().endswith("from") else "close by "),
    # "to my left: a bank", "behind me: the church": the side, then what lies there
    ((":",), re.compile(r"(?i)\b((?:to|on|at)\s+(?:my|the)\s+(?:left|right)(?:\s+side)?|behind\s+me"
                r"|in\s+front\s+of\s+me|(?:right\s+)?(?:next\s+to|opposite|across\s+from)\s+me)"
                r"\s*:"), r"\1,"),
    # German relation words mixed into English: "the cafe is gegenüber", "neben me",
    # "links/rechts (von mir)", "nördlich (von mir)"
    (("gegen",), re.compile(r"(?i)\bgegen(?:ü|ue|u)ber(?:\s+von)?\b"), "opposite"),
    (("neben",), re.compile(r"(?i)\bneben\s+mir\b"), "next to me"),
    (("neben",), re.compile(r"(?i)\bneben(?=\s+(?:me|mir|the|a|an|dem|der|den|my)\b)"), "next to"),
    (("links", "rechts"),
     re.compile(r"(?i)\b(is|are|'s)\s+(links|rechts)(?:\s+von\s+(?:mir|me))?\b"),
     lambda m: f"{m.group(1)} on my {'left' if m.group(2).lower() == 'links' else 'right'}"),
    (("lich",),
     re.compile(r"(?i)\b(n(?:ö|oe|o)rd|s(?:ü|ue|u)d|(?:ö|oe|o)st|west)lich(?:\s+von\s+(?:mir|me))?"
                r"(?=[\s,.;!?]|$)"),
     lambda m: {"n": "north", "s": "south", "w": "west"}.get(m.group(1)[0].lower(), "east")
     + (" of me" if " " in m.group() else "")),
)


def _styled(text: str) -> str:
    """``text`` with each :data:`_STYLED` rule applied whose trigger words it holds."""
    low = text.lower()
    for triggers, pattern, repl in _STYLED:
        if any(t in low for t in triggers):
            text = pattern.sub(repl, text)
    return text


_LOWER = re.compile(r"[^\W\d_A-Z\u00c0-\u00de]")
_UPPER = re.compile(r"[A-Z\u00c0-\u00de]")
#: A full stop typed with no space before the next word ("at the bus stop.church behind
#: me"): both sides whole words of two letters or more, lower case after it (not inside
#: brackets or code: "(document.domain)").
_GLUED_STOP = re.compile(r"(?:(?<=\s)|^)([^\W\d_]{2,})\.([a-z]{2,})(?=[\s,;:!?]|$)")
#: A dash between spaces joining words ("bus stop - church behind - bakery on left"): a
#: list's comma, unless both sides are directions ("north - east").
_SPACED_DASH = re.compile(r"([^\W\d_]+)\s+[-\u2013\u2014]\s+(?=([^\W\d_]+))")


def _typed_layout(text: str) -> str:
    """Text typed all in capitals in lower case (the city's names are found again by the
    vocabulary), a glued full stop spaced, and a spaced dash between words a comma."""
    upper = len(_UPPER.findall(text))
    if upper >= 12 and len(_LOWER.findall(text)) * 10 <= upper:
        text = text.lower()  # a few small letters at most ("IM NEAR THE McDonald's")
    if "." in text:
        text = _GLUED_STOP.sub(r"\1. \2", text)
    if " -" not in text and " \u2013" not in text and " \u2014" not in text:
        return text

    def dash(m: re.Match) -> str:
        a, b = m.group(1).lower(), m.group(2).lower()
        if a in DIRECTION_WORDS and b in DIRECTION_WORDS:
            return m.group()
        return m.group(1) + ", "

    return _SPACED_DASH.sub(dash, text)


def rewrite(text: str, names: NameVocabulary | None) -> list[Tok]:
    """The tokens of ``text`` after every pass, names written as the map does and the
    city's kind words marked for tagging as nouns."""
    english = names.english if names is not None else frozenset()
    work = brand_names(regional_words(_typed_layout(unfilled(text, english))))
    for pattern, repl in _PRE:
        work = pattern.sub(repl, work)
    work = _styled(work)
    work, called = _called(work)
    toks = tokens(work)
    if called:
        _mark_called(toks, called)
    _mark_brands(toks)
    if names is not None and len(names):
        _mark_names(toks, names)
    if names is not None and names.kind_words:
        toks = apposed(toks, names.kind_words)
    toks = _join_lists(_expand(_street_periods(toks)), names)
    toks = _corner_of(_corner_after(_at_crossing(toks)))
    _street_pairs(toks)
    toks = restore_breaks(unwrap_asides(fill_another(around_me(bare_ends(toks)))))
    if names is not None:
        _mark_plural_kinds(toks, names.plural_kinds)
        _mark_odd_kinds(toks, names.odd_kinds)
    return toks


def _mark_called(toks: list[Tok], spans: list[tuple[int, int]]) -> None:
    """Mark the words of a name said after "called" as a name, for tagging as proper
    nouns: "There" of "Bean There" is no adverb, "Local" of "The Local" no adjective."""
    pos = 0
    for t in toks:
        pos += len(t.space)
        if any(a <= pos < b for a, b in spans) and t.text[:1].isalnum():
            t.name = t.retag = True
        pos += len(t.text)


def _mark_brands(toks: list[Tok]) -> None:
    """Mark the words of the chains' names for tagging as proper nouns: spaCy reads the
    "Eleven" of "7-Eleven" as a number, which no label keeps."""
    texts = [t.text for t in toks]
    for i, first in enumerate(texts):
        for words in BRAND_WORDS.get(first, ()):
            if tuple(texts[i:i + len(words)]) == words:
                for t in toks[i:i + len(words)]:
                    t.retag = True
                break


def _mark_names(toks: list[Tok], names: NameVocabulary) -> None:
    """Write the city's names found in ``toks`` as the map does (longest run first)."""
    folded = []
    for t in toks:
        words = name_words(t.text) if t.text[:1].isalnum() else []
        folded.append(words[0][1] if len(words) == 1 else "")
    fixes = names.correct([f for f in folded if f])
    kinds = names.correct_kinds([f for f in folded if f and f not in fixes])
    folded = [fixes.get(f, f) for f in folded]
    i = 0
    while i < len(toks):
        done = False
        for n in range(min(names.max_words, len(toks) - i), 0, -1):
            span = folded[i:i + n]
            if not all(span) or (n == 1 and (span[0] in names.common or len(span[0]) < 3)):
                continue
            surface = names.lookup(span)
            if surface is None:
                continue
            typed = "".join(t.text for t in toks[i:i + n])
            stop = (toks[i + n - 1].text.endswith(".") and not surface.endswith(".")
                    and (i + n == len(toks) or toks[i + n].text[:1].isupper()))
            toks[i] = Tok(surface, toks[i].space, name=True, whole=True,
                          retag=typed.islower() or any(t.retag for t in toks[i:i + n]))
            del toks[i + 1:i + n]
            del folded[i + 1:i + n]
            if stop:
                # "... Cres. E. A church": the name's last period also ended a sentence
                toks.insert(i + 1, Tok(".", ""))
                folded.insert(i + 1, "")
            elif _cut_short(typed, toks, i + 1):
                # "Kaiserstr. is right behind me": the period of a short form
                del toks[i + 1]
                del folded[i + 1]
            done = True
            break
        if not done and folded[i] in names.words:
            # One word of a longer name ("makasiinikatu" of "Pohjoinen Makasiinikatu").
            toks[i] = Tok(names.words[folded[i]], toks[i].space, name=True,
                          retag=toks[i].text.islower())
        elif not done and _street_said_by_first(toks, i, folded[i], names):
            toks[i] = Tok(names.street_first[folded[i]], toks[i].space, name=True,
                          retag=True)  # "on front, near union stn": Front Street
        elif not done and folded[i] in names.glued and toks[i].text.isalpha() \
                and not toks[i].text[1:2].isupper():
            toks[i] = Tok(_cased(names.glued[folded[i]], toks[i].text), toks[i].space)
        elif not done and folded[i] in kinds and toks[i].text.islower():
            toks[i] = Tok(kinds[folded[i]], toks[i].space)  # "brigde" -> "bridge"
        i += 1


#: Words before a street said by its first word alone ("on front").
_ON_STREET = {"on", "along", "off", "onto"}
#: Words after it that leave it a street's name: a break, a relation or a compass word
#: ("on front near the station", "on front, bank opp"; not "on front lawn", "on front of").
_AFTER_STREET = {"", ",", ".", ";", ":", "!", "?", "-", ")", "near", "nr", "by", "at", "and",
                 "&", "opposite", "opp", "across", "outside", "between", "btwn", "next",
                 "close", "towards", "toward", "to", "from", "past", "just", "right",
                 "heading", "facing", "with", "w/", "in", "cnr", "corner",
                 "beside", "behind", "east", "west", "north", "south", "e", "w",
                 "n", "s"}


def _street_said_by_first(toks: list[Tok], i: int, folded: str, names: NameVocabulary) -> bool:
    """Whether token ``i``, typed in lower case, is the first word of a street of the
    city that is also a common word, said alone after "on" ("on front near union stn")."""
    if folded not in names.street_first or not toks[i].text.islower() or i == 0:
        return False
    nxt = toks[i + 1].text.lower() if i + 1 < len(toks) else ""
    return toks[i - 1].text.lower() in _ON_STREET and nxt in _AFTER_STREET


#: Short forms of street words a name may end in ("Kaiserstr.", "Bay St.").
_SHORT_ENDS = ("str", "st", "rd", "av", "ave", "pl", "sq", "cres", "blvd", "ln", "dr")


def _cut_short(typed: str, toks: list[Tok], j: int) -> bool:
    """Whether the token at ``j`` is the period of a name typed with a short form at its
    end, and no full stop: nothing capitalised follows it."""
    if j >= len(toks) or toks[j].text != "." or toks[j].space \
            or not typed.lower().endswith(_SHORT_ENDS):
        return False
    nxt = toks[j + 1].text if j + 1 < len(toks) else ""
    return bool(nxt) and not nxt[:1].isupper()


#: Street type words, written out or cut short, that close a name ("Queen St. W.").
_STREET_TYPES = {"street", "avenue", "road", "crescent", "boulevard", "drive", "lane",
                 "place", "parade", "terrace", "court", "highway", "parkway", "square",
                 "st", "av", "ave", "rd", "cres", "cr", "blvd", "pl", "sq", "ln", "hwy", "pde",
                 "tce", "ct", "str", "pkwy", "dr"}
#: Of those cut short, the ones that open a name with their period and keep it there
#: ("St. Mary's", "Dr. Vilanova": spaCy reads them as one token).
_OPEN_WITH_PERIOD = {"st.", "dr."}


def _street_periods(toks: list[Tok]) -> list[Tok]:
    """The period of a capitalised street word cut short ("Av. Meritxell", "Bay Cres.,
    a bank", "Queen's Park Cres. E.") and of a compass letter after one, read as no
    full stop: "Av. Meritxell" is one name and "Cres. E." no sentence of its own. Before
    a capitalised word a trailing one may end a sentence, and is kept as a stop."""
    out: list[Tok] = []
    n = len(toks)
    for i, t in enumerate(toks):
        low = t.text.lower()
        if t.name or not t.text.endswith(".") or not t.text[:1].isupper() or len(t.text) < 2:
            out.append(t)
            continue
        word = t.text[:-1]
        prev = out[-1] if out else None
        nxt = toks[i + 1] if i + 1 < n else None
        after_name = prev is not None and prev.text[:1].isupper() and prev.text[:1].isalpha()
        before_name = nxt is not None and nxt.text[:1].isupper() and nxt.text[:1].isalpha()
        compass_next = nxt is not None and nxt.text.rstrip(".") in ("N", "E", "S", "W")
        if len(word) == 1:
            # "Cres. E.": a compass letter closing a street's name
            if prev is None or prev.text.rstrip(".").lower() not in _STREET_TYPES:
                out.append(t)
                continue
        elif word.lower() not in _STREET_TYPES:
            out.append(t)
            continue
        elif not after_name:
            # a leading type word ("Av. Meritxell"); "St." and "Dr." open names as they are
            out.append(Tok(word, t.space) if before_name and low not in _OPEN_WITH_PERIOD
                       else t)
            continue
        elif low in _OPEN_WITH_PERIOD and not compass_next:
            out.append(t)  # "Yonge St." as spaCy reads it
            continue
        out.append(Tok(word, t.space))
        if before_name and not compass_next or nxt is None:
            out.append(Tok(".", ""))
    return out


def _cased(word: str, like: str) -> str:
    return word[:1].upper() + word[1:] if like[:1].isupper() else word


#: Words before "st" after which it opens a saint's name ("on st marys").
_SAINT_PREV = {"", "the", "of", "at", "on", "by", "near", "to", "in", "past", "from", ".",
               ",", "opposite", "behind", "outside"}


def _expand(toks: list[Tok]) -> list[Tok]:
    out: list[Tok] = []
    n = len(toks)
    skip = set()
    for i, t in enumerate(toks):
        if i in skip:
            continue
        if t.name:
            out.append(t)
            continue
        low = t.text.lower()
        lower = t.text == low
        prev_tok = out[-1] if out else None
        prev = prev_tok.text.lower() if prev_tok is not None else ""
        nxt_tok = toks[i + 1] if i + 1 < n else None
        nxt = nxt_tok.text.lower() if nxt_tok is not None else ""
        word = None
        if low in ("st", "st.") and lower:
            # Saint before a name ("st marys"), street after one or alone ("main st").
            named_next = nxt_tok is not None and (nxt_tok.name or nxt_tok.text[:1].isupper())
            saint = named_next or (prev in _SAINT_PREV and nxt[:1].isalpha()
                                   and nxt not in FUNCTION_WORDS and nxt not in CONTINUES)
            word = "saint" if saint else "street"
        elif low == "c/" and lower:
            word = "street"  # "c/ sant salvador" where no such name is known
        elif low == "w" and lower and nxt in _WITH_NEXT:
            word = "with"  # "a roundabout to the north w a fountain": no "north west"
        elif len(low) == 1 and low in COMPASS and lower and nxt in ("", ",", ";", ".") \
                and prev_tok is not None and prev_tok.text[:1].isupper() \
                and prev.rsplit(" ", 1)[-1].rstrip(".") in _STREET_TYPES:
            word = t.text.upper()  # "on queen st w, ...": the street's side, as "Queen St W"
        elif low in COMPASS and (
                lower and (_is_direction(low, prev_tok, nxt, nxt_tok) or _listed_direction(out))
                or t.text.isupper() and (prev[:1].isdigit() or prev in UNITS)
                or t.text.isupper() and low in COMPASS_PAIRS and prev[:1].isalpha()
                and nxt in BREAKS):
            # Capitals after a distance ("20m NW") or, two letters or more, closing an
            # object's phrase ("cafe SE, bus stop SW"); before "of" the parser reads them.
            word = COMPASS[low]
        elif low == "w" and lower and nxt[:1].isalpha():
            word = "with"  # "bus stop w shelter"
        elif low == "n" and lower and nxt[:1].isalpha() and prev[:1].isalpha():
            word = "and"  # "park n ride", "tracks n platforms"
        elif low == "2" and nxt in _TO_NEXT and prev not in ("", "the", "of"):
            word = "to"  # "2 the north", "next 2 the bank"
        elif lower and prev_tok is not None and prev_tok.text[:1].isupper() \
                and nxt_tok is not None and nxt_tok.text[:1].isupper() and len(low) <= 2 \
                and low not in _NEVER_IN_NAME:
            word = t.text  # "Rossell i Calva", "Kremser Bank u Sparkassen": inside a name
        elif low == "like" and nxt[:1].isdigit():
            word = "about"  # "like 20 m"
        elif low == "behind" and nxt == "of":
            word = t.text  # "behind of me"
            skip.add(i + 1)
        elif low in ("next", "nxt", "close") and nxt == "2":
            out.append(Tok(_cased("next" if low == "nxt" else low, t.text), t.space))
            out.append(Tok("to", nxt_tok.space))
            skip.add(i + 1)
            continue
        elif nxt == "-" and nxt_tok is not None and not nxt_tok.space:
            pass  # "u-turn", "u-shaped": a letter of a word, no shorthand
        else:
            repl = SHORTHAND.get(low)
            if repl is not None and (lower or low not in LOWER_ONLY and not t.text.isupper()):
                word = repl if repl[:1].isupper() or lower else _cased(repl, t.text)
        out.append(Tok(word, t.space) if word is not None else t)
    return out


#: Words after a lone "w" that make it "with", whatever stands before it.
_WITH_NEXT = {"a", "an", "the", "some", "its", "their", "my", "lots", "loads", "two", "2"}

#: Short words that stay shorthand between two names ("George St nr Town Hall").
_NEVER_IN_NAME = {"nr", "bw"}

#: Words after a typed "2" that make it "to".
_TO_NEXT = {"the", "my", "me", "its", "your", "it", "left", "right", "a", "an"}


def _is_direction(low: str, prev: Tok | None, nxt: str, nxt_tok: Tok | None) -> bool:
    """Whether a compass word stands for a direction where it is: before "of", after a
    distance or "to the", or after an object and before the end of its phrase."""
    if nxt == "-" and nxt_tok is not None and not nxt_tok.space:
        return False  # "e-bike"
    if nxt in _AFTER_DIRECTION or low in COMPASS_PAIRS:
        return True
    p = prev.text.lower() if prev is not None else ""
    if p in DIRECTION_CUES or p[:1].isdigit():
        return True
    if prev is not None and prev.text == "(" and nxt in BREAKS:
        return True  # "2 houses (w + e)"
    if prev is None or not (prev.text[:1].isalpha() or prev.text == ")"):
        return False
    return nxt in BREAKS or nxt[:1].isdigit() or nxt in DIRECTION_WORDS


def _listed_direction(out: list[Tok]) -> bool:
    """A compass word after "north /", "sw +", "e &": one more in a list of directions."""
    return len(out) >= 2 and out[-1].text in ("/", "+", "&", ",") and \
        out[-2].text.lower() in DIRECTION_WORDS


def _corner_of(toks: list[Tok]) -> list[Tok]:
    """"cnr george & pitt": a corner said with no "of" before the two streets it joins
    ("corner X & Y", "corner X and Y"), and "&" or "/" after "corner of" read as "and"."""
    out = list(toks)
    i = 0
    while i < len(out):
        if out[i].text.lower() not in ("corner", "intersection", "junction"):
            i += 1
            continue
        j = i + 1
        if j < len(out) and out[j].text.lower() != "of" and j + 2 < len(out) \
                and out[j].text[:1].isalpha() and out[j + 1].text in ("&", "and", "/") \
                and out[j + 2].text[:1].isalpha() and out[j].text.lower() not in CONTINUES:
            out.insert(j, Tok("of", " "))
        if j < len(out) and out[j].text.lower() == "of":
            for k in range(j + 2, min(j + 5, len(out) - 1)):
                if out[k].text in ("&", "/"):
                    out[k] = Tok("and", " ")
                    if not out[k + 1].space:
                        nxt = out[k + 1]
                        out[k + 1] = Tok(nxt.text, " ", nxt.name, nxt.retag, nxt.whole)
                    break
        i += 1
    return out


def _corner_after(toks: list[Tok]) -> list[Tok]:
    """"kings rd and queen st cnr": the corner said after the two names it joins, as
    "the corner of King's Road and Queen Street"."""
    out = list(toks)
    for i in range(3, len(out)):
        t = out[i]
        if t.text.lower() not in ("corner", "intersection", "junction") \
                or not (out[i - 3].name and out[i - 1].name) \
                or out[i - 2].text.lower() not in ("and", "&", "/"):
            continue
        prev = out[i - 4].text.lower() if i >= 4 else ""
        if prev not in ("", ",", ".", ";", "at", "on", "the", "by", "near", "nr", "im",
                        "i'm", "from"):
            continue
        lead = [] if prev == "the" else [Tok("the", out[i - 3].space)]
        x = Tok(out[i - 3].text, " " if lead else out[i - 3].space, out[i - 3].name,
                out[i - 3].retag, True)
        return out[:i - 3] + lead + [Tok(t.text.lower(), " "), Tok("of", " "), x,
                                     Tok("and", " "), out[i - 1]] + out[i + 1:]
    return out


def _at_crossing(toks: list[Tok]) -> list[Tok]:
    """"at yonge and bloor", "at Queen & Spadina": at the corner of the two streets, each
    said by a word of a longer name of the city (a whole name, "Marks & Spencer", is one
    place), with a break, a relation word or nothing after."""
    for i in range(len(toks) - 3):
        at, a, conj, b = toks[i:i + 4]
        if at.text.lower() != "at" or conj.text.lower() not in ("and", "&") \
                or not (a.name and b.name) or a.whole or b.whole:
            continue
        nxt = toks[i + 4].text.lower() if i + 4 < len(toks) else ""
        if nxt not in _AFTER_STREET and nxt not in ("i", "i'm", "im"):
            continue
        return toks[:i + 1] + [Tok("the", " "), Tok("corner", " "), Tok("of", " ")] \
            + [Tok(a.text, " ", a.name, a.retag, a.whole)] + toks[i + 2:]
    return toks


def _join_lists(toks: list[Tok], names: NameVocabulary | None = None) -> list[Tok]:
    """"/", "+" and "&" between directions ("e / se", "sw + nw"), and "&" between two of
    the city's names, read as "and"; "/" between two of the city's kind words ("a
    school/church") as "or": one of the two, two objects for the matcher to try."""
    out = list(toks)
    kinds = names.kind_words if names is not None else frozenset()
    for i in range(1, len(out) - 1):
        t = out[i]
        if t.text not in ("/", "+", "&"):
            continue
        a, b = out[i - 1], out[i + 1]
        if t.text == "/" and not (a.name or b.name) and a.text.islower() \
                and b.text.islower() and a.text in kinds and b.text in kinds:
            out[i] = Tok("or", t.space or " ")
            if not b.space:
                out[i + 1] = Tok(b.text, " ", b.name)
            continue
        directions = a.text.lower() in DIRECTION_WORDS and b.text.lower() in DIRECTION_WORDS
        if directions or t.text == "+" or (t.text == "&" and a.name and b.name):
            out[i] = Tok("and", t.space or " ")
            if not b.space:
                out[i + 1] = Tok(b.text, " ", b.name)
    return out


#: Tokens that open a phrase: a plural kind word right after one names objects.
_PHRASE_STARTS = {"", ",", ".", ";", ":", "!", "?", "(", "and", "-", "&"}


def _mark_plural_kinds(toks: list[Tok], plurals: frozenset[str]) -> None:
    """Mark the city's plural kind words that open a phrase, alone or after another kind
    word ("houses all around", "tram tracks northwest"), for tagging as nouns."""
    for i, t in enumerate(toks):
        if t.name or t.text not in plurals:
            continue
        prev = toks[i - 1].text.lower() if i else ""
        before = toks[i - 2].text.lower() if i > 1 else ""
        if prev in _PHRASE_STARTS or (toks[i - 1].text.isalpha() and before in _PHRASE_STARTS
                                      and not toks[i - 1].name):
            t.noun = True


def _mark_odd_kinds(toks: list[Tok], odd: frozenset[str]) -> None:
    """Mark the city's kind words that are no English word, wherever they stand, for
    tagging as nouns ("a boat slipway about 45 m northeast")."""
    for t in toks:
        if not t.name and t.text.lower() in odd:
            t.noun = True


def _street_pairs(toks: list[Tok]) -> None:
    """"Queen & Spadina": two streets, one of them at least named by one word of a
    longer name of the city, are a crossing, not one name with "&" inside ("Marks &
    Spencer", a whole name, stays)."""
    for i in range(1, len(toks) - 1):
        a, amp, c = toks[i - 1], toks[i], toks[i + 1]
        if amp.text == "und" and (a.name or c.name):
            amp.text = "and"  # "Kaiserstraße und Waldstraße": German "and"
        elif amp.text == "&" and not (a.whole or c.whole) and (a.name or c.name) \
                and (a.name or a.text[:1].isupper()) and (c.name or c.text[:1].isupper()):
            amp.text = "and"
