"""Parse free-form English place descriptions into text scene graphs.

A description such as "I'm outside a pharmacy; there's a car park to my
north and a church east of it." becomes a :class:`~gotpr.scene.graph.SceneGraph`
whose nodes are the objects mentioned (plus an observer node for first-person
phrasing) and whose edges are the spatial relations between them, in the
shared convention "src is <relation> of dst".

How it works
------------
spaCy supplies tokens, part-of-speech tags, sentence boundaries and noun
chunks. Object phrases come from the noun chunks. Relations do *not* come
from the dependency tree: the small English model attaches direction words
in many inconsistent ways ("north" as ``attr``, ``advmod``, ``acomp``,
``nsubj``...), so relation phrases are matched on the token sequence and
their two arguments are picked by position within the clause:

* the *ground* (the reference object) is the phrase right after the
  relation phrase ("north of **the school**"), or a possessive inside it
  ("to **my** north", "to **its** north");
* the *figure* (the object being located) is the nearest object before the
  relation phrase in the same clause ("**the parking** is north of ..."),
  else the first object after the ground ("North of the school is **a
  parking**"), else the figure of the previous relation in the clause
  ("the cafe is north of the bank and south of the school").

Objects joined by "and"/commas share a role ("A supermarket and a bank are
south of the tram stop"). "it", "its", "that", "which", "them" refer to the
most recent object mentioned before them that is not the other side of the
same relation.

Modules
-------
``api`` (entry points, doc -> graph), ``clean`` (input checks, markup, not-English
heuristic), ``words`` (the word lists), ``relations`` (relation phrases), ``distances``
(distances and degree words), ``units`` (object phrases, observer, pronouns, labels),
``names`` (German name-opening prepositions), ``link`` (figure and ground of each
relation), ``builder`` (nodes and edges of one text). Only the names re-exported here
are public; the modules' own names are the package's internals.

Documented decisions
--------------------
* Labels: determiners, possessive pronouns, numbers, ordinals and a short
  list of purely descriptive adjectives ("big", "old", "nice") are dropped;
  compounds and other modifiers are kept ("roadside parking lot", "public
  toilets"). Proper nouns keep their surface case ("St. Mary's church",
  "Karl-Wilhelm-Straße"); every other word is lower-cased. Matching
  downstream is case-insensitive, so case is cosmetic.
* Repeated mentions of the same label (case-insensitive) are one node, so
  "the first house" and "the second house" collapse to one "house" node;
  the self-edge that would create is dropped. Only "another X" starts a new
  node with a label already seen; later mentions of X refer to the newest.
* The small model's common tagging slips are repaired where the grammar
  leaves no doubt: "the trash can lies" / "the bus stop lies" (a modal or
  bare verb before a finite verb is a noun), "a baker's lies" ("lies" is
  the verb), "the residential is" (a determiner and an adjective with no
  noun), hyphenated names split over chunks ("Karl-Wilhelm-Straße"), and
  names with "&", "of" or "'s" inside ("Marks & Spencer", "Church of
  St. Mary", "place of worship").
* Intercardinal directions ("northeast", "north-east", "north east", "NE")
  give two edges, one per axis: the map stores one dominant axis per pair of
  nodes, which may be either, and :mod:`gotpr.retrieval.match` reads the pair back as
  one diagonal direction.
* "left", "right", "behind", "in front of", "opposite", "next to", "near",
  "outside", "at", "on", "in" and similar give the undirected ``near``:
  without a known heading, left/right carry no compass direction. A side of the
  speaker ("behind me", "to my left", "in front") said with a compass direction for
  the same pair ("train tracks behind me to the southeast") gives no ``near``: the
  direction says all the side does, and read as near it pulled the speaker onto the
  thing. A direction right after "me" ("the street is right next to me to the
  northeast, houses all around") places what "next to me" placed.
* "where A meets B" (crosses, joins, intersects, runs into) is read as "the corner of
  A and B".
* "across the street from", "opposite", "across <line>", "on the corner of", "corner
  of", "at the corner with" and "between" give ``near`` edges too, and beside them a
  finer relation in ``SceneGraph.fine`` (:class:`gotpr.scene.graph.FineRelation`:
  across, corner or between, with all its grounds, and the line crossed when the
  text names it) for the position refinement. A corner or a between takes two
  grounds joined by "and" ("between the church and the school"), or one plural one
  ("between the houses"). A direction right after a crossed line is the figure's
  ("the hospital is across the river to the north").
* A relation without an explicit ground ("there is a cafe to the north")
  is read from the observer when the text has first-person phrasing, and
  dropped otherwise. "here" after a relation word ("north of here") is the
  observer. Second person ("you") is not the observer.
* The observer node (label :data:`gotpr.scene.graph.OBSERVER_LABEL`) exists when
  the text contains I, me, my, mine, myself, we, us, our, ours or
  ourselves, or "here" as a ground.
* Bad input: :func:`parse_description` raises :class:`TextInputError` for a
  non-string, an empty/whitespace text, or one longer than
  :data:`gotpr.settings.MAX_TEXT_CHARS`. :func:`parse_many` never raises for
  these: it returns an empty graph whose ``reason`` names the problem, so
  one bad row does not stop a batch. HTML/XML markup is stripped before
  parsing. Text with no recognisable object or that does not look like
  English gives an empty graph with a reason (an observer alone is not a
  graph worth matching, so it is dropped too).
"""

from gotpr.scene.graph import graphs_to_tables
from gotpr.text.parse.api import ParseResult, load_nlp, parse_description, parse_many
from gotpr.text.parse.normalise import NameVocabulary, normalise_text

__all__ = ["NameVocabulary", "ParseResult", "graphs_to_tables", "load_nlp", "normalise_text",
           "parse_description", "parse_many"]
