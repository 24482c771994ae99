"""Tests for gotpr.text.parse and gotpr.text.parse_quality with the real spaCy model."""

from __future__ import annotations

import json
import math
import pathlib

import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gotpr import settings as gotpr_settings
from gotpr.errors import TextInputError
from gotpr.scene.graph import OBSERVER_LABEL, SceneGraph, text_graphs_from_tables
from gotpr.store.schema import TEXT_EDGES, TEXT_NODES
from gotpr.text.parse import ParseResult, graphs_to_tables, load_nlp, parse_description, parse_many
from gotpr.text.parse_quality import COLUMNS, match_labels, normalise, parse_quality

OBS = OBSERVER_LABEL


@pytest.fixture(scope="module")
def nlp():
    return load_nlp()


def triples(result: ParseResult) -> set[tuple[str, str, str]]:
    g = result.graph
    return {(g.labels[s], g.labels[d], r) for s, d, r in g.edges}


def parse(text, nlp):
    result = parse_description(text, nlp)
    g = result.graph
    # Every graph the parser builds must be well formed.
    assert len(set(label.casefold() for label in g.labels)) == len(g.labels)
    for s, d, r in g.edges:
        assert 0 <= s < g.n_nodes and 0 <= d < g.n_nodes and s != d
        assert r in ("north", "south", "east", "west", "near")
    return result


# --- sentence shapes -------------------------------------------------------

CASES = [
    (
        "The parking is north of the school.",
        ["parking", "school"],
        {("parking", "school", "north")},
    ),
    (
        "North of the school is a parking.",
        ["school", "parking"],
        {("parking", "school", "north")},
    ),
    (
        "There is a cafe to the east of the bank.",
        ["cafe", "bank"],
        {("cafe", "bank", "east")},
    ),
    (
        "A bakery lies west of the church, and a pharmacy is south of it.",
        ["bakery", "church", "pharmacy"],
        {("bakery", "church", "west"), ("pharmacy", "church", "south")},
    ),
    (
        "To my north there is a car park.",
        [OBS, "car park"],
        {("car park", OBS, "north")},
    ),
    ("East of me is a church.", [OBS, "church"], {("church", OBS, "east")}),
    ("I'm standing next to a bus stop.", [OBS, "bus stop"], {(OBS, "bus stop", "near")}),
    (
        "I am outside a pharmacy; there's a car park to my north and a church east of it.",
        [OBS, "pharmacy", "car park", "church"],
        {
            (OBS, "pharmacy", "near"),
            ("car park", OBS, "north"),
            ("church", "car park", "east"),
        },
    ),
    # "there are X" with no place phrase: what is there is where the speaker is
    ("There are a school, a park and a cafe.", ["school", "park", "cafe", OBS],
     {(OBS, "school", "near"), (OBS, "park", "near"), (OBS, "cafe", "near")}),
    (
        "A supermarket and a bank are south of the tram stop.",
        ["supermarket", "bank", "tram stop"],
        {("supermarket", "tram stop", "south"), ("bank", "tram stop", "south")},
    ),
    ("I am north of the church.", [OBS, "church"], {(OBS, "church", "north")}),
    (
        "The cafe is north of the bank and south of the school.",
        ["cafe", "bank", "school"],
        {("cafe", "bank", "north"), ("cafe", "school", "south")},
    ),
    (
        "To the north of the school are a cafe and a bakery.",
        ["school", "cafe", "bakery"],
        {("cafe", "school", "north"), ("bakery", "school", "north")},
    ),
    (
        "There's a church with a car park to its north.",
        ["church", "car park"],
        {("car park", "church", "north")},
    ),
    (
        "The bank is on the north side of the square.",
        ["bank", "square"],
        {("bank", "square", "north")},
    ),
    (
        "The cafe is between the bank and the school.",
        ["cafe", "bank", "school"],
        {("cafe", "bank", "near"), ("cafe", "school", "near")},
    ),
    (
        "A church, which is north of the bank, is next to a pharmacy.",
        ["church", "bank", "pharmacy"],
        {("church", "bank", "north"), ("church", "pharmacy", "near")},
    ),
    (
        "To the school's north is a playground.",
        ["school", "playground"],
        {("playground", "school", "north")},
    ),
    (
        "Opposite the church there is a bakery.",
        ["church", "bakery"],
        {("bakery", "church", "near")},
    ),
]


@pytest.mark.parametrize(("text", "labels", "edges"), CASES, ids=[c[0][:40] for c in CASES])
def test_sentence_shapes(nlp, text, labels, edges):
    result = parse(text, nlp)
    assert result.reason is None
    assert result.graph.labels == labels
    assert triples(result) == edges


def test_observer_node_is_marked(nlp):
    g = parse("East of me is a church.", nlp).graph
    assert g.observer is not None and g.labels[g.observer] == OBS
    assert g.object_labels() == ["church"]
    assert parse("The parking is north of the school.", nlp).graph.observer is None


# --- directions ------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "relation"),
    [
        ("The cafe is just west of the bank.", "west"),
        ("The cafe is on the eastern side of the bank.", "east"),
        ("The cafe is next to the bank.", "near"),
        ("The cafe is beside the bank.", "near"),
        ("The cafe is across from the bank.", "near"),
        ("The cafe is near the bank.", "near"),
        ("The cafe is opposite the bank.", "near"),
        ("The cafe is by the bank.", "near"),
        ("The cafe is adjacent to the bank.", "near"),
        ("The cafe is in front of the bank.", "near"),
        ("The cafe is to the left of the bank.", "near"),
    ],
)
def test_relation_words(nlp, text, relation):
    assert triples(parse(text, nlp)) == {("cafe", "bank", relation)}


@pytest.mark.parametrize("side", ["left", "right"])
def test_left_right_is_near_the_observer(nlp, side):
    result = parse(f"There's a bank on my {side}.", nlp)
    assert triples(result) == {("bank", OBS, "near")}


@pytest.mark.parametrize(
    ("text", "axes"),
    [
        ("The cafe is northeast of the bank.", {"north", "east"}),
        ("The cafe is north-east of the bank.", {"north", "east"}),
        ("The cafe is north east of the bank.", {"north", "east"}),
        ("The cafe is to the south-west of the bank.", {"south", "west"}),
        ("The cafe is southeast of the bank.", {"south", "east"}),
        ("The cafe is NE of the bank.", {"north", "east"}),
    ],
)
def test_diagonals_keep_both_axes(nlp, text, axes):
    assert triples(parse(text, nlp)) == {("cafe", "bank", a) for a in axes}


def test_relation_without_ground_is_from_the_speaker(nlp):
    # A description for a robot is said from where the speaker stands, "I" or not.
    assert triples(parse("I can see a cafe to the north.", nlp)) == {("cafe", OBS, "north")}
    assert triples(parse("There is a cafe to the north.", nlp)) == {("cafe", OBS, "north")}
    assert triples(parse("Bus stop just northeast, a bakery to the west.", nlp)) == {
        ("bus stop", OBS, "north"), ("bus stop", OBS, "east"), ("bakery", OBS, "west")}


# --- shapes of hand-written descriptions (from the dev set's tune half) -------


@pytest.mark.parametrize(
    ("text", "edges"),
    [
        # a locative opening a fragment places the speaker
        ("On the Marktplatz by the Schloss: the castle is just southwest of me.",
         {(OBS, "Marktplatz", "near"), (OBS, "Schloss", "near"), ("castle", OBS, "south"),
          ("castle", OBS, "west")}),
        ("Just south of Zollstrasse among the houses.",
         {(OBS, "Zollstrasse", "south"), (OBS, "houses", "near")}),
        # a locative after a relation continues its figure; list items keep their own
        ("The Italian restaurant Halil is just south of me on Pfarrplatz, the "
         "Piaristenkirche is north and the St. Veit parish church is south.",
         {("Italian restaurant Halil", OBS, "south"),
          ("Italian restaurant Halil", "Pfarrplatz", "near"),
          ("Piaristenkirche", OBS, "north"), ("St. Veit parish church", OBS, "south")}),
        # distances are neither objects nor parts of labels
        ("In the park, right next to a restaurant pavilion about 15 m east of me.",
         {(OBS, "park", "near"), (OBS, "restaurant pavilion", "near"),
          ("restaurant pavilion", OBS, "east")}),
        ("Hotel Linde about 20 m southwest, and the Volksbank a bit further southeast.",
         {("Hotel Linde", OBS, "south"), ("Hotel Linde", OBS, "west"),
          ("Volksbank", OBS, "south"), ("Volksbank", OBS, "east")}),
        # "with" and quantities join the figure list
        ("There's a Toyota garage with a petrol pump northeast of me.",
         {("Toyota garage", OBS, "north"), ("Toyota garage", OBS, "east"),
          ("petrol pump", OBS, "north"), ("petrol pump", OBS, "east")}),
        ("Same building has a dentist and a couple of embassies just east of me.",
         {("dentist", OBS, "east"), ("embassies", OBS, "east")}),
        # a verb is not part of the label
        ("The Treppelweg cycle path runs a bit southeast of me.",
         {("Treppelweg cycle path", OBS, "south"), ("Treppelweg cycle path", OBS, "east")}),
        # "behind me to the south" is one object, the next list item has its own; the
        # side ("behind me") says no more than the direction beside it: no near edge
        ("The pub is behind me to the south, a bank to the east.",
         {("pub", OBS, "south"), ("bank", OBS, "east")}),
        ("There is a cafe to my north and to the east there is a church.",
         {("cafe", OBS, "north"), ("church", OBS, "east")}),
        # the last of a ground's list with a phrase of its own starts a new item, with
        # what "and" joins to it
        ("There's a sports pitch across the river and woods up behind me to the south.",
         {("sports pitch", "river", "near"), ("woods", OBS, "south")}),
        ("At the bike racks by the station, tracks and platforms right southeast of me.",
         {(OBS, "bike racks", "near"), (OBS, "station", "near"), ("tracks", OBS, "south"),
          ("tracks", OBS, "east"), ("platforms", OBS, "south"), ("platforms", OBS, "east")}),
    ],
)
def test_human_shapes(nlp, text, edges):
    assert triples(parse(text, nlp)) == edges


# --- object phrases ----------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "labels"),
    [
        ("The roadside parking lot is next to St. Mary's church.",
         ["roadside parking lot", "St. Mary's church"]),
        # a chain's name alone gets its kind of place
        ("Karl-Wilhelm-Straße is south of Tim Hortons.",
         ["Karl-Wilhelm-Straße", "Tim Hortons cafe"]),
        ("The Westpac branch is northeast of the second house.", ["Westpac branch", "house"]),
        ("House 2 is west of the 3rd bus stop.", ["house", "bus stop"]),
        ("McDonald's is near the 7-Eleven.",
         ["McDonald's fast food", "7-Eleven convenience store"]),
        ("North Sydney station is next to the East Street bakery.",
         ["North Sydney station", "East Street bakery"]),
        ("A big old church is north of a nice little cafe.", ["church", "cafe"]),
        ("The place of worship lies east of the residential.", ["place of worship", "residential"]),
        ("The trash can lies north of the bus stop.", ["trash can", "bus stop"]),
        ("The bus stop lies west of the bike parking.", ["bus stop", "bike parking"]),
        ("I can see the bike rack to the west.", [OBS, "bike rack"]),
        ("There's a baker's north of me. The baker's is near a place to eat.",
         ["baker's", OBS, "place to eat"]),
        ("Marks & Spencer is north of the Church of St. Mary.",
         ["Marks & Spencer", "Church of St. Mary"]),
    ],
)
def test_object_labels(nlp, text, labels):
    assert parse(text, nlp).graph.labels == labels


@pytest.mark.parametrize(
    ("text", "labels", "edge"),
    [
        ("On the edge of a small group of houses, a lane to my east.",
         ["houses", "lane", OBS], ("lane", OBS, "east")),
        ("At the edge of the park.", ["park", OBS], (OBS, "park", "near")),
        ("A patch of grass north of me.", ["grass", OBS], ("grass", OBS, "north")),
        ("There is a pair of benches to my east.", ["benches", OBS], ("benches", OBS, "east")),
    ],
)
def test_part_or_bunch_of_a_thing_is_the_thing(nlp, text, labels, edge):
    """"the edge of", "a group of", "a patch of": the map holds the thing after "of",
    never an edge or a group (as an object of its own it matched some rare label)."""
    result = parse_description(text, nlp)
    assert result.graph.labels == labels
    assert edge in triples(result)


def test_settlement_as_a_whole_is_no_object(nlp):
    """"out of town", "through the village" name the place as a whole; the map point
    carrying a town's name lies where its mapper put it, often far from the speaker."""
    result = parse_description("Right by the main road out of town, it's just southeast "
                               "of me.", nlp)
    assert result.graph.labels == ["main road", OBS]
    assert {("main road", OBS, "south"), ("main road", OBS, "east")} <= triples(result)
    # with an article it is a thing of the scene, and "town hall" is another thing
    assert "village" in parse_description("I'm on the edge of the village.", nlp).graph.labels
    assert "town hall" in parse_description("The town hall is north of me.", nlp).graph.labels


def test_repeated_mentions_are_one_node(nlp):
    result = parse("The school is west of the park. The School has a car park north of it.", nlp)
    assert result.graph.labels == ["school", "park", "car park"]
    assert triples(result) == {("school", "park", "west"), ("car park", "school", "north")}


def test_another_makes_a_new_node(nlp):
    result = parse_description("A bank is west of me. There's another bank to my east.", nlp)
    g = result.graph
    assert g.labels == ["bank", OBS, "bank"]
    assert set(g.edges) == {(0, 1, "west"), (2, 1, "east")}


def test_pronouns_are_not_objects(nlp):
    result = parse("I think it is here, we can see it.", nlp)
    assert result.reason == "no recognisable object"
    assert result.graph.labels == []


# --- bad input ---------------------------------------------------------------


@pytest.mark.parametrize("text", ["", "   ", "\n\t "])
def test_empty_text_raises(nlp, text):
    with pytest.raises(TextInputError, match="empty description"):
        parse_description(text, nlp)


def test_oversized_text_raises_naming_the_limit(nlp):
    text = "The cafe is north of the bank. " * 100
    assert len(text) > gotpr_settings.MAX_TEXT_CHARS
    with pytest.raises(TextInputError, match=str(gotpr_settings.MAX_TEXT_CHARS)):
        parse_description(text, nlp)


def test_non_string_raises(nlp):
    with pytest.raises(TextInputError, match="string"):
        parse_description(None, nlp)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("text", "reason"),
    [
        ("hello there, how are you?", "no recognisable object"),
        ("!!! ??? ...", "no recognisable object"),
        ("Die Apotheke ist nördlich der Kirche und neben dem Bahnhof.",
         "text does not look like English"),
        ("薬局は教会の北にあります", "text does not look like English"),
        ("<div><br/></div>", "no text left after removing markup"),
    ],
)
def test_unusable_text_gives_empty_graph_with_reason(nlp, text, reason):
    result = parse_description(text, nlp)
    assert result.graph.labels == [] and result.graph.edges == []
    assert result.reason == reason


def test_markup_is_stripped(nlp):
    text = "<p>The <b>cafe</b> is north&nbsp;of the bank.</p><script>var x = 'church';</script>"
    result = parse(text, nlp)
    assert result.graph.labels == ["cafe", "bank"]
    assert triples(result) == {("cafe", "bank", "north")}


def test_parse_many_matches_single_and_never_raises(nlp):
    texts = [
        "The parking is north of the school.",
        "",
        "x" * (gotpr_settings.MAX_TEXT_CHARS + 1),
        "East of me is a church.",
        None,
    ]
    results = parse_many(texts, nlp, batch_size=2)
    assert len(results) == 5
    assert triples(results[0]) == triples(parse_description(texts[0], nlp))
    assert results[1].reason == "empty description" and results[1].graph.labels == []
    assert "limit" in results[2].reason
    assert triples(results[3]) == {("church", OBS, "east")}
    assert "string" in results[4].reason


# --- property tests ------------------------------------------------------------

WORDS = [
    "the", "a", "north", "south", "east", "west", "of", "to", "my", "me", "I", "it", "is",
    "and", ",", ".", ";", "next", "near", "opposite", "left", "right", "cafe", "bank",
    "school", "car", "park", "St.", "Mary's", "Karl-Wilhelm-Straße", "there", "'s", "2",
    "second", "northeast", "-", "between", "behind", "its", "which", "<b>", "</b>", "&amp;",
]


def _check_graph(text, nlp):
    try:
        result = parse_description(text, nlp)
    except TextInputError:
        return
    g = result.graph
    for s, d, r in g.edges:
        assert 0 <= s < g.n_nodes and 0 <= d < g.n_nodes and s != d
        assert r in ("north", "south", "east", "west", "near")
    assert (result.reason is None) == bool(g.object_labels())
    assert g.observer is None or g.labels[g.observer] == OBS


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.text(max_size=300))
def test_random_text_never_crashes(text):
    _check_graph(text, load_nlp())


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(st.sampled_from(WORDS), max_size=40))
def test_word_soup_never_crashes(words):
    _check_graph(" ".join(words), load_nlp())


# --- tables ------------------------------------------------------------------


def test_graphs_to_tables(nlp):
    results = parse_many(["East of me is a church.", "", "The cafe is near the bank.",
                          "A bakery about 30 m north of me."], nlp)
    nodes, edges = graphs_to_tables("krems", ["q0", "q1", "q2", "q3"], results)
    assert list(nodes.columns) == TEXT_NODES.names
    assert list(edges.columns) == TEXT_EDGES.names
    # the stated distance travels with the node; unstated ones are null
    assert nodes["dist_m"].tolist()[-2:] == [30.0, pytest.approx(float("nan"), nan_ok=True)]
    assert nodes["dist_m"].iloc[:4].isna().all()
    assert text_graphs_from_tables(nodes, edges)["q3"].distances == {0: 30.0}
    nodes = nodes[nodes["query_id"] != "q3"].drop(columns="dist_m")
    edges = edges[edges["query_id"] != "q3"]
    assert nodes.to_dict("records") == [
        {"city": "krems", "query_id": "q0", "node_id": 0, "label": OBS, "is_observer": True},
        {"city": "krems", "query_id": "q0", "node_id": 1, "label": "church",
         "is_observer": False},
        {"city": "krems", "query_id": "q2", "node_id": 0, "label": "cafe", "is_observer": False},
        {"city": "krems", "query_id": "q2", "node_id": 1, "label": "bank", "is_observer": False},
    ]
    assert edges.to_dict("records") == [
        {"city": "krems", "query_id": "q0", "src": 1, "dst": 0, "relation": "east"},
        {"city": "krems", "query_id": "q2", "src": 0, "dst": 1, "relation": "near"},
    ]
    assert nodes["node_id"].dtype == "int32" and edges["src"].dtype == "int32"
    empty_nodes, empty_edges = graphs_to_tables("krems", [], [])
    assert list(empty_nodes.columns) == TEXT_NODES.names and len(empty_edges) == 0


def test_graphs_to_tables_rejects_misaligned_input():
    with pytest.raises(ValueError):
        graphs_to_tables("krems", ["q0"], [])


# --- parse quality -------------------------------------------------------------


def _row(tier, nodes, edges):
    return {"tier": tier, "truth_nodes": json.dumps(nodes), "truth_edges": json.dumps(edges)}


def test_parse_quality_hand_written_truth():
    descriptions = pd.DataFrame(
        [
            # Perfect parse, the edge written the other way round.
            _row(
                "paper",
                [{"id": 0, "label": "parking", "surface": "parking"},
                 {"id": 3, "label": "school", "surface": "the school"}],
                [{"src": 3, "dst": 0, "relation": "south"}],
            ),
            # One label by containment, one missed, one wrong edge, observer edge right.
            _row(
                "paraphrased",
                [{"id": 1, "label": "Westpac", "surface": "Westpac branch"},
                 {"id": 2, "label": "parking", "surface": "car park"},
                 {"id": 4, "label": "church", "surface": "church"}],
                [{"src": 1, "dst": -1, "relation": "north"},
                 {"src": 2, "dst": 1, "relation": "east"}],
            ),
            _row("paraphrased", [{"id": 0, "label": "cafe", "surface": "cafe"}], []),
        ]
    )
    results = [
        SceneGraph(labels=["parking", "school"], edges=[(0, 1, "north")]),
        SceneGraph(
            labels=[OBS, "branch", "Church", "tree"],
            edges=[(1, 0, "north"), (3, 1, "east"), (2, 1, "near")],
            observer=0,
        ),
        ParseResult(graph=SceneGraph(labels=[]), reason="no recognisable object"),
    ]
    table = parse_quality(descriptions, results)
    assert list(table.columns) == COLUMNS
    assert list(table["tier"]) == ["paper", "paraphrased"]
    paper = table.iloc[0]
    assert paper["n_descriptions"] == 1 and paper["empty_graphs"] == 0
    assert paper["label_precision"] == 1.0 and paper["label_recall"] == 1.0
    assert paper["relation_precision"] == 1.0 and paper["relation_recall"] == 1.0
    para = table.iloc[1]
    assert para["n_descriptions"] == 2 and para["empty_graphs"] == 1
    assert para["label_precision"] == pytest.approx(2 / 3)  # branch, Church of 3 objects
    assert para["label_recall"] == pytest.approx(2 / 4)  # of 4 truth nodes
    assert para["relation_precision"] == pytest.approx(1 / 3)
    assert para["relation_recall"] == pytest.approx(1 / 2)


def test_parse_quality_no_edges_is_nan():
    descriptions = pd.DataFrame([_row("paper", [{"id": 0, "label": "cafe", "surface": "cafe"}],
                                      [])])
    table = parse_quality(descriptions, [SceneGraph(labels=["cafe"])])
    assert math.isnan(table.iloc[0]["relation_precision"])
    assert math.isnan(table.iloc[0]["relation_recall"])


def test_label_matching_rules():
    assert normalise("The St. Mary's Church!") == "st mary s church"
    assert normalise("Karl-Wilhelm-Straße") == "karl wilhelm strasse"
    # exact beats containment, one-to-one
    assert match_labels(["bus stop", "stop"], ["stop", "bus stop"]) == {0: 1, 1: 0}
    assert match_labels(["park"], ["car park", "parking"]) == {0: 0}
    assert match_labels(["parking"], ["car park"]) == {}


def test_parser_does_not_read_the_generator_lexicon():
    source = pathlib.Path(__file__).resolve().parents[1] / "gotpr" / "text"
    files = [*sorted((source / "parse").glob("*.py")), source / "parse_quality.py"]
    assert len(files) > 2
    for path in files:
        text = path.read_text()
        assert "gotpr.text.describe" not in text and "from gotpr.text import describe" not in text


@pytest.mark.parametrize(("text", "labels"), [
    ("On An den Rotmainauen between the houses.", ["An den Rotmainauen", "houses", OBS]),
    ("Am Steinacker is just south of me.", ["Am Steinacker", OBS]),
    ("In der Egerta is to the west.", ["In der Egerta", OBS]),
    ("In Muckenreuth between the houses.", ["Muckenreuth", "houses", OBS]),
    ("An old church to the north.", ["church", OBS]),
    # a name opened after a kind word inside the phrase keeps its preposition
    ("I'm on the footpath Am Schutzdamm.", [OBS, "footpath Am Schutzdamm"]),
    ("The street An den Rotmainauen is south of me.", ["street An den Rotmainauen", OBS]),
])
def test_german_name_prepositions(nlp, text, labels):
    assert parse(text, nlp).graph.labels == labels


@pytest.mark.parametrize(("text", "distances"), [
    ("A bakery about 30 m north of me.", {"bakery": 30.0}),
    ("Hotel Espel is just east, about 25 m.", {"Hotel Espel": 25.0}),
    ("A playground a few metres to the west.", {"playground": 4.0}),
    ("The bakery is just north of me, a church a bit further east.",
     {"bakery": 12.0, "church": 45.0}),
    ("Right next to me is a bench.", {"bench": 10.0}),
    ("A bus shelter further off to the southwest.", {"bus shelter": 45.0}),
    ("Another little street further down to the southeast.", {"street": 45.0}),
    ("A bank a few doors down to the south of me.", {"bank": 32.0}),
    ("The cafe is north of the bank.", {}),  # only distances from the speaker are kept
])
def test_stated_distances(nlp, text, distances):
    g = parse(text, nlp).graph
    assert {g.labels[i]: d for i, d in g.distances.items()} == distances


@pytest.mark.slow  # a fresh interpreter
def test_spacy_loads_without_importing_torch():
    """thinc would import torch (1.2 to 1.6 s) for interop the pipeline never uses; after
    loading, torch still imports normally for code that needs it."""
    import subprocess
    import sys

    code = ("import sys; from gotpr.text.parse import parse_description; "
            "g = parse_description('a cafe north of me').graph; "
            "print('torch' in sys.modules, g.object_labels()); "
            "import torch; print(float(torch.ones(2).sum()))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split("\n")
    assert out[0] == "False ['cafe']", out
    assert out[1] == "2.0"


# --- fixes from the target smoke -------------------------------------------

@pytest.mark.parametrize(("text", "expected"), [
    # a phrase on the subject ("by the river") before the verb leaves the subject the figure
    ("The cafe by the river is southeast of me, the bank is to the northeast.",
     {("cafe", "river", "near"), ("cafe", OBS, "south"), ("cafe", OBS, "east"),
      ("bank", OBS, "north"), ("bank", OBS, "east")}),
    ("The shop next to the church is about 30 m north of me.",
     {("shop", "church", "near"), ("shop", OBS, "north")}),
    ("The cafe north of the bank is east of me.",
     {("cafe", "bank", "north"), ("cafe", OBS, "east")}),
    ("The church on the hill is north of me and the school is to the east.",
     {("church", "hill", "near"), ("church", OBS, "north"), ("school", OBS, "east")}),
    ("The tram stop in front of the hotel is just west of me, a bakery is to the south.",
     {("tram stop", "hotel", "near"), ("tram stop", OBS, "west"), ("bakery", OBS, "south")}),
])
def test_subject_phrase_then_verb(nlp, text, expected):
    assert triples(parse(text, nlp)) == expected


def test_name_with_preposition_keeps_both_directions(nlp):
    got = triples(parse("Pancakes on the Rocks is about 50 m southeast of me, "
                        "Hickson Road is to the northeast", nlp))
    assert {("Hickson Road", OBS, "north"), ("Hickson Road", OBS, "east")} <= got
    assert not any(f == "Hickson Road" and r == "south" for f, _, r in got)
    assert {(r, g) for f, g, r in got if f != "Hickson Road" and g == OBS} == \
        {("south", OBS), ("east", OBS)}


@pytest.mark.parametrize(("text", "figure", "relation"), [
    ("There is a bar to the NNE.", "bar", "north"),
    ("a bar to the nne", "bar", "north"),
    ("A bar to the north-northeast.", "bar", "north"),
    ("A school ENE of me.", "school", "east"),
    ("A school about 40 m ese.", "school", "east"),
    ("The bakery is wnw of me.", "bakery", "west"),
    ("A bank to the SSW.", "bank", "south"),
    ("A bar to the NE.", "bar", "northeast"),
])
def test_sixteen_point_compass(nlp, text, figure, relation):
    """In-between points read as the cardinal of their doubled letter; the 8 points keep
    both axes."""
    axes = {"northeast": {"north", "east"}}.get(relation, {relation})
    assert triples(parse(text, nlp)) == {(figure, OBS, a) for a in axes}


def test_sixteen_point_inside_a_name_is_no_direction(nlp):
    assert triples(parse("I am at the SSE Arena.", nlp)) == {(OBS, "SSE Arena", "near")}


@pytest.mark.parametrize(("text", "distances"), [
    ("A bar about 0.1 miles north of me.", {"bar": pytest.approx(160.9)}),
    ("A quarter mile north of me is a park.", {"park": pytest.approx(402.25)}),
    ("A church half a mile south of me.", {"church": pytest.approx(804.5)}),
    ("The Half Moon pub is a mile north of me.", {"Half Moon pub": 1609.0}),
    ("A pub 0.2mi to the east.", {"pub": pytest.approx(321.8)}),
    ("A park 100 yards to the west.", {"park": 90.0}),
    ("A shop 300 ft east of me.", {"shop": 90.0}),
    ("A bank a block east of me.", {"bank": 100.0}),
])
def test_imperial_distances(nlp, text, distances):
    g = parse(text, nlp).graph
    assert {g.labels[i]: d for i, d in g.distances.items()} == distances


@pytest.mark.parametrize(("text", "label", "metres", "relation"), [
    ("A church at least 60 m north of me.", "church", 60.0, "north"),
    ("A school 80 m or more west of me.", "school", 80.0, "west"),
    ("A pub 60m or more to the east of me.", "pub", 60.0, "east"),
    ("A bar over 30 m south of me.", "bar", 30.0, "south"),
])
def test_a_lower_bound_is_the_distance(nlp, text, label, metres, relation):
    g = parse(text, nlp).graph
    assert {g.labels[i]: d for i, d in g.distances.items()} == {label: metres}
    named = [(g.labels[s], rel) for s, d, rel in g.edges if d == g.observer]
    assert named == [(label, relation)]
    assert "least" not in g.labels


@pytest.mark.parametrize(("text", "absent", "present"), [
    ("In the woods, no path right here, a track 45 m south-east of me.", "path", "track"),
    ("There's no shop nearby, a church 30 m north of me.", "shop", "church"),
    ("Not any houses here, a bench 10 m east of me.", "houses", "bench"),
    ("No trees, a road 20 m south of me.", "trees", "road"),
    ("There are no houses nearby but a church is 50 m east of me.", "houses", "church"),
])
def test_an_object_under_a_negation_is_no_object(nlp, text, absent, present):
    g = parse(text, nlp).graph
    assert absent not in g.labels
    assert present in g.labels
    assert all(absent not in lab for lab in g.labels)


@pytest.mark.parametrize(("text", "label"), [
    ("I am at No 14b, a bar 20 m north of me.", "bar"),  # and "No" is no object (probes)
    ("I live at no. 10 Main Street.", "Main Street"),
    ("A no parking sign 10 m ahead of me.", "parking sign"),
])
def test_house_numbers_and_signs_are_no_negation(nlp, text, label):
    assert label in parse(text, nlp).graph.labels
