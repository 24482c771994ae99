"""The parser on short probe descriptions, typed in a hurry and written with care: the
objects, relations to the speaker and distances each must give (real spaCy model).

Each case lists what the parse must hold (``objects``: labels that are nodes; ``rel``:
``(label, relation)`` edges to the observer, a diagonal given as its two axes; ``dist``:
metres per label) and what it must not (``absent``: labels that are no node)."""

from __future__ import annotations

import pytest

from gotpr.scene.graph import OBSERVER_LABEL
from gotpr.text.parse import NameVocabulary, load_nlp, parse_description


@pytest.fixture(scope="module")
def nlp():
    return load_nlp()


@pytest.fixture(scope="module")
def names():
    from gotpr.retrieval.vocabulary import english_words

    return NameVocabulary(
        ["Hakaniemen torikatu", "Hakaniemi", "Mitterweg", "Robinson Park",
         "Avinguda de Tarragona", "Carrer Esteve Dolsa Pujol", "Hauptstrasse",
         "Bahnhofstrasse", "Lidl", "Kingsway", "St. Mary's Church"],
        common=["bus stop", "restaurant", "car park", "pharmacy", "street", "church",
                "bridge", "parking", "school", "supermarket", "building", "house", "cafe",
                "bank", "bakery", "post office", "station", "hotel", "playground",
                "fountain", "bench", "traffic lights", "crossing", "tram stop",
                "petrol station", "park", "road", "river", "kiosk", "library", "museum",
                "hospital", "pub", "shop"],
        english=english_words())


def _axes(relation: str) -> tuple[str, ...]:
    for ns in ("north", "south"):
        for ew in ("east", "west"):
            if relation == ns + ew:
                return ns, ew
    return (relation,)


def check(graph, objects=(), rel=(), dist=None, absent=(), not_rel=()):
    labels = [lab.casefold() for lab in graph.labels]
    for lab in objects:
        assert lab.casefold() in labels, (lab, graph.labels)
    for lab in absent:
        assert lab.casefold() not in labels, (lab, graph.labels)
    edges = {(graph.labels[s].casefold(), r) for s, d, r in graph.edges if d == graph.observer}
    edges |= {(graph.labels[d].casefold(), r) for s, d, r in graph.edges
              if s == graph.observer and r == "near"}
    for lab, relation in rel:
        for axis in _axes(relation):
            assert (lab.casefold(), axis) in edges, (lab, axis, sorted(edges))
    for lab, relation in not_rel:
        assert (lab.casefold(), relation) not in edges, (lab, relation, sorted(edges))
    for lab, metres in (dist or {}).items():
        node = labels.index(lab.casefold())
        assert graph.distances.get(node) == pytest.approx(metres), (lab, graph.distances)


# --- from the fresh set's diagnosis ------------------------------------------------------

COLON_AND_ACCESS = [
    ("The nearest things are 50 m or more to the south-east: Hakaniemen torikatu, closed "
     "to cars, with the Hakaniemi bus stop and its shelter, a tree, and a low one-storey "
     "building to the south.",
     dict(objects=["Hakaniemen torikatu", "Hakaniemi bus stop", "tree"], absent=["cars"],
          rel=[("Hakaniemen torikatu", "southeast"), ("Hakaniemi bus stop", "southeast"),
               ("tree", "southeast"), ("low one-storey building", "south")],
          not_rel=[("low one-storey building", "east")],
          dist={"Hakaniemi bus stop": 50.0, "tree": 50.0})),
    ("To the north: a bakery, a bank and a school.",
     dict(rel=[("bakery", "north"), ("bank", "north"), ("school", "north")])),
    ("the road is closed for traffic, a cafe north of me",
     dict(objects=["road", "cafe"], absent=["traffic"], rel=[("cafe", "north")])),
]


FRONTED = [
    ("The B3 dual carriageway is 25-35 m north of me, and beyond it to the north-west, "
     "about 55 m off, is Robinson Park.",
     dict(rel=[("B3 dual carriageway", "north"), ("Robinson Park", "northwest")],
          not_rel=[("B3 dual carriageway", "west")],
          dist={"B3 dual carriageway": 35.0, "Robinson Park": 55.0})),
    ("South of me, a bakery.", dict(rel=[("bakery", "south")])),
    ("behind me to the south, a bank to the east",
     dict(rel=[("bank", "east")], not_rel=[("bank", "south")])),
]


WORDS = [
    ("houses area, side st rite w of me n a one way st sw",
     dict(objects=["one-way street"], absent=["way street"],
          rel=[("one-way street", "southwest")])),
    ("on c/ esteve dolsa pujol, av de tarragona (cg-1) ~45m n, woods s abt 45m",
     dict(absent=["cg-1"], rel=[("Avinguda de Tarragona", "north")],
          dist={"Avinguda de Tarragona": 45.0, "woods": 45.0})),
    ("A row of trees and a cycle path are a few metres to the south-east, there are woods "
     "on both sides",
     dict(objects=["row of trees", "woods"], absent=["row", "trees", "sides"],
          rel=[("row of trees", "southeast"), ("woods", "near")])),
    ("The main road is 20-25 m west with bus stops on both sides and a supermarket across "
     "it about 30 m west",
     dict(absent=["sides"], rel=[("main road", "west"), ("supermarket", "west")],
          dist={"main road": 25.0, "supermarket": 30.0})),
]


STAND_INS = [
    ("Between big buildings: one just north of me, an eight-storey one to the north-west "
     "and a ten-storey office block about 50 m north-east.",
     dict(objects=["building", "eight-storey building"], absent=["eight-storey"],
          rel=[("building", "north"), ("eight-storey building", "northwest")])),
    ("Small streets all around: one about 20 m south-south-west, others about 40 m north, "
     "east and south.",
     dict(objects=["street", "streets"], absent=["others"],
          rel=[("street", "south"), ("streets", "north"), ("streets", "east")],
          dist={"street": 20.0})),
    ("Two hairdressers, one south and one east",
     dict(rel=[("hairdresser", "south"), ("hairdresser", "east")])),
    ("no one is here, a cafe is one of the shops north of me",
     dict(absent=["one", "shop"])),
    ("some 3 or 4 m north, a bench", dict(rel=[("bench", "north")], dist={"bench": 4.0})),
]


# --- typed in a hurry on a phone ------------------------------------------------------

HURRIED = [
    ("im outside the chruch, pharmcy opp",
     dict(objects=["church", "pharmacy"], absent=["pharmacy opposite"],
          rel=[("church", "near"), ("pharmacy", "near")])),
    ("resturant abt 30m n, parkin behind me",
     dict(rel=[("restaurant", "north"), ("parking", "near")], dist={"restaurant": 30.0})),
    ("walking thru the park, playground 50mtrs s",
     dict(rel=[("park", "near"), ("playground", "south")], not_rel=[("park", "south")],
          dist={"playground": 50.0})),
    ("kitty-corner from the post office, atm right outside",
     dict(objects=["post office", "ATM"], absent=["kitty-corner"],
          rel=[("post office", "near"), ("ATM", "near")])),
    ("right outside a kiosk, tram stop behind me",
     dict(objects=["tram stop"], absent=["tram"], rel=[("kiosk", "near"),
                                                         ("tram stop", "near")])),
    ("on my left a supermarket, on my right a school",
     dict(rel=[("supermarket", "near"), ("school", "near")])),
    ("cafe on my right, church on my left, park ahead",
     dict(rel=[("cafe", "near"), ("church", "near"), ("park", "near")])),
    ("nr the bridge, river n, pub ~15 m sw",
     dict(rel=[("bridge", "near"), ("river", "north"), ("pub", "southwest")],
          dist={"pub": 15.0})),
    ("by the rd, petrol station 100m e",
     dict(rel=[("road", "near"), ("petrol station", "east")], dist={"petrol station": 100.0})),
    ("on hauptstrasse, lidl abt 40m w",
     dict(objects=["Hauptstrasse", "Lidl supermarket"],
          rel=[("Hauptstrasse", "near"), ("Lidl supermarket", "west")],
          dist={"Lidl supermarket": 40.0})),
    ("at the corner of hauptstrasse and bahnhofstrasse, bank ne",
     dict(rel=[("Hauptstrasse", "near"), ("Bahnhofstrasse", "near"), ("bank", "northeast")])),
    ("church 30 e, school 50 n",
     dict(rel=[("church", "east"), ("school", "north")],
          dist={"church": 30.0, "school": 50.0})),
    ("cafe approx 20 mtrs to the north west",
     dict(rel=[("cafe", "northwest")], dist={"cafe": 20.0})),
    ("across from a pharmacy, bus stop 2 the south",
     dict(rel=[("pharmacy", "near"), ("bus stop", "south")])),
    ("outside the libary nxt to a bike rack",
     dict(objects=["library", "bike rack"], rel=[("library", "near"), ("bike rack", "near")])),
    ("at the traffic lights, crossing right in front of me",
     dict(objects=["crossing"], rel=[("traffic lights", "near"), ("crossing", "near")])),
    ("behind the museum, car park ~60m ne",
     dict(rel=[("museum", "near"), ("car park", "northeast")], dist={"car park": 60.0})),
    ("the supermarket is 2 blocks n, school 1 block e",
     dict(rel=[("supermarket", "north"), ("school", "east")],
          dist={"supermarket": 200.0, "school": 100.0})),
    ("hotel abt 3 mins walk w", dict(rel=[("hotel", "west")], dist={"hotel": 240.0})),
    ("nr the hospital, parking lot ~30m sw, pharmacy accross the rd",
     dict(rel=[("hospital", "near"), ("parking lot", "southwest"), ("pharmacy", "near")],
          dist={"parking lot": 30.0})),
    ("there r shops all around, bank ne abt 20m",
     dict(objects=["shops"], absent=["r shops"], rel=[("shops", "near"),
                                                        ("bank", "northeast")],
          dist={"bank": 20.0})),
    ("shop on the corner, pub next door", dict(rel=[("shop", "near"), ("pub", "near")])),
    ("under the power lines, a track ~14m s",
     dict(rel=[("power lines", "near"), ("track", "south")],
          not_rel=[("power lines", "south")], dist={"track": 14.0})),
    ("a road under construction is north of me, a bench under a tree",
     dict(objects=["road", "bench", "tree"], absent=["construction"],
          rel=[("road", "north")])),
    ("A through road runs about 30 m north-west",
     dict(rel=[("road", "northwest")], not_rel=[("road", "near")])),
    ("cafe n, bakery n of the cafe, bank e of the bakery",
     dict(rel=[("cafe", "north")], not_rel=[("bakery", "north"), ("bank", "east")])),
    ("bw the bank and the pub, bus stop 20m n",
     dict(rel=[("bank", "near"), ("pub", "near"), ("bus stop", "north")],
          not_rel=[("pub", "north")], dist={"bus stop": 20.0})),
    ("parrking lot behind me, resturantt ~40 m e",
     dict(objects=["parking lot", "restaurant"], rel=[("parking lot", "near"),
                                                      ("restaurant", "east")])),
    ("just passed the petrol station, bridge ahead",
     dict(rel=[("petrol station", "near"), ("bridge", "near")])),
    ("st marys church ~50m ne, lidl across the st",
     dict(objects=["St. Mary's Church", "Lidl supermarket"],
          rel=[("St. Mary's Church", "northeast"), ("Lidl supermarket", "near")])),
    ("ped crossing right outside, traffic lights ~10m w",
     dict(rel=[("pedestrian crossing", "near"), ("traffic lights", "west")])),
    ("im in a car park behind the supermarket, its to my south",
     dict(rel=[("car park", "near"), ("supermarket", "south")])),
    ("church ~30 n of me", dict(rel=[("church", "north")], dist={"church": 30.0})),
    ("2 bus stops, 1 n 1 s", dict(rel=[("bus stops", "north"), ("bus stops", "south")],
                                  dist={})),
    ("theres a big roundabout just n of me with a petrol stn on it",
     dict(rel=[("roundabout", "north")], dist={"roundabout": 12.0})),
    ("pharmacy 20ish m e", dict(objects=["pharmacy"], rel=[("pharmacy", "east")],
                                dist={"pharmacy": 20.0})),
    ("bus stop 10-15 m sw", dict(rel=[("bus stop", "southwest")], dist={"bus stop": 15.0})),
    ("church is like 2 blocks e", dict(rel=[("church", "east")], dist={"church": 200.0})),
    ("im at the cnr of main st and 2nd ave",
     dict(objects=["main street", "2nd avenue"], rel=[("main street", "near"),
                                                      ("2nd avenue", "near")])),
    ("nxt 2 the bank, cafe opp", dict(rel=[("bank", "near"), ("cafe", "near")])),
    ("in frnt of the museum, fountain s",
     dict(rel=[("museum", "near"), ("fountain", "south")])),
    ("behind me theres a park", dict(rel=[("park", "near")])),
    ("a big church just n, small park behind it",
     dict(rel=[("church", "north")], not_rel=[("park", "near")], dist={"church": 12.0})),
]

# --- written with care -------------------------------------------------------------------

CAREFUL = [
    ("The nearest landmark is St. Mary's Church, roughly 50 m to the south-west; beyond it, "
     "perhaps 100 m away, is the river.",
     dict(rel=[("St. Mary's Church", "southwest")], dist={"St. Mary's Church": 50.0})),
    ("There is a bakery directly north of me, a pharmacy to the east, and a bus stop - with "
     "a shelter - some 20 m south.",
     dict(rel=[("bakery", "north"), ("pharmacy", "east"), ("bus stop", "south")],
          dist={"bus stop": 20.0})),
    ("I'm on Kingsway, between the post office (to the west) and a bank (to the east).",
     dict(rel=[("Kingsway", "near"), ("post office", "west"), ("bank", "east")],
          not_rel=[("bank", "west")])),
    ("To my left is a school, to my right a hospital, and straight ahead a car park.",
     dict(rel=[("school", "near"), ("hospital", "near"), ("car park", "near")])),
    ("Opposite me, on the other side of the river, there is a museum; behind me is a hotel.",
     dict(rel=[("hotel", "near")])),
    ("Between the two school buildings, one right west of me and the other about 40 m east.",
     dict(rel=[("school building", "east")])),
    ("I am standing at the entrance of a small park; to my north there is a playground.",
     dict(rel=[("playground", "north")])),
    ("Roughly 25 metres to my south-east there's a playground, and just beyond it a school.",
     dict(rel=[("playground", "southeast")], not_rel=[("school", "south")],
          dist={"playground": 25.0})),
    ("Across the street from the hospital is a pharmacy.", dict(objects=["pharmacy"])),
    ("There's a kiosk about twenty metres to the north.",
     dict(rel=[("kiosk", "north")], dist={"kiosk": 20.0})),
    ("I'm on Fifth Street, a bank north of me.",
     dict(objects=["Fifth Street"], rel=[("Fifth Street", "near"), ("bank", "north")])),
    ("The second house on the left is mine.", dict(objects=["house"], absent=["second house"])),
    ("I can see a church to the north and a school to the south.",
     dict(rel=[("church", "north"), ("school", "south")])),
    ("On a farm track right under the power line.",
     dict(rel=[("farm track", "near"), ("power line", "near")])),
]


@pytest.mark.parametrize(("text", "want"), HURRIED + CAREFUL)
def test_probe(nlp, names, text, want):
    check(parse_description(text, nlp, names=names).graph, **want)


def test_two_of_a_kind_each_placed(nlp):
    g = parse_description("Two cafes are nearby: one about 15 m north, the other roughly "
                          "30 m west.", nlp).graph
    cafes = [k for k, lab in enumerate(g.labels) if lab == "cafe"]
    assert len(cafes) == 2
    assert {(g.distances[k], r) for s, d, r in g.edges for k in cafes if s == k} == {
        (15.0, "north"), (30.0, "west")}


def test_beyond_it_places_the_next_object(nlp):
    g = parse_description("Roughly 25 metres to my south-east there's a playground, and just "
                          "beyond it a school.", nlp).graph
    lab = g.labels
    assert (lab.index("school"), lab.index("playground"), "near") in g.edges


def test_a_count_is_no_distance(nlp):
    assert not parse_description("2 bus stops, 1 n 1 s", nlp).graph.distances


def test_side_is_no_degree(nlp):
    g = parse_description("cafe on my right, church on my left", nlp).graph
    assert not g.distances


@pytest.mark.parametrize(("text", "want"), COLON_AND_ACCESS + FRONTED + WORDS + STAND_INS)
def test_colon_list_and_access(nlp, names, text, want):
    check(parse_description(text, nlp, names=names).graph, **want)


def test_another_stretch_is_a_new_object(nlp, names):
    g = parse_description("Standing on Mitterweg, houses around me. Another stretch of "
                          "Mitterweg is some 50 m to the south-west.", nlp, names=names).graph
    ways = [k for k, lab in enumerate(g.labels) if lab == "Mitterweg"]
    assert len(ways) == 2
    near, other = ways
    assert (g.observer, near, "near") in g.edges and near not in g.distances
    assert (other, g.observer, "south") in g.edges and g.distances[other] == 50.0


def test_it_is_no_plural(nlp, names):
    g = parse_description("The main road is 20 m west with bus stops on both sides and a "
                          "supermarket across it", nlp, names=names).graph
    lab = g.labels
    near = {(lab[s], lab[d]) for s, d, r in g.edges if r == "near"}
    assert ("supermarket", "main road") in near and ("supermarket", "bus stops") not in near


def test_observer_label_is_the_speaker(nlp):
    g = parse_description("To the north: a bakery.", nlp).graph
    assert g.labels[g.observer] == OBSERVER_LABEL


# --- new users in the target styles (parser5) ------------------------------------------


@pytest.fixture(scope="module")
def street_names():
    from gotpr.retrieval.vocabulary import english_words

    return NameVocabulary(
        ["Avinguda Meritxell", "Queen's Park Crescent East", "King Street West",
         "Spadina Avenue", "Dundas Street West", "Yonge Street", "Bay Street",
         "George Street", "Town Hall", "Kaiserstraße", "Europaplatz", "Queen's Park",
         "King's Road", "Queen Street", "Pitt Street", "Kings Cross"],
        common=["bus stop", "tram stop", "streetcar stop", "cafe", "bank", "church",
                "pharmacy", "bakery", "station", "street", "road", "park", "kiosk",
                "convenience store", "fast food", "supermarket"],
        english=english_words())


STREET_WORDS = [
    # a street word cut short, with its period, opening or closing a name
    ("I'm on Av. Meritxell, a bank to the north",
     dict(objects=["Avinguda Meritxell"], absent=["Av", "Meritxell"],
          rel=[("Avinguda Meritxell", "near"), ("bank", "north")])),
    ("Ave. Meritxell is north of me", dict(rel=[("Avinguda Meritxell", "north")])),
    ("I'm on Queen's Park Cres. E., a church north of me",
     dict(objects=["Queen's Park Crescent East"], absent=["E.", "Queen's Park Crescent"],
          rel=[("Queen's Park Crescent East", "near"), ("church", "north")],
          not_rel=[("Queen's Park Crescent East", "east")])),
    ("I'm on Queen's Park Cres. E. A church is north of me.",
     dict(rel=[("Queen's Park Crescent East", "near"), ("church", "north")])),
    ("I'm on Spadina Ave. near King St. W., a streetcar stop right outside",
     dict(objects=["Spadina Avenue", "King Street West"],
          rel=[("King Street West", "near"), ("streetcar stop", "near")],
          not_rel=[("King Street West", "west")])),
    # names the map does not hold: one label, the period no full stop
    ("I'm on Bathurst St. W., a streetcar stop right outside",
     dict(objects=["Bathurst St W"], absent=["W."], rel=[("Bathurst St W", "near")])),
    ("I'm on Pine Cres., a bank north of me. It is quiet.",
     dict(objects=["Pine Cres"], rel=[("Pine Cres", "near"), ("bank", "north")])),
    # a compass word closing a street's name is no direction
    ("I'm on Dundas Street West, a bank north of me",
     dict(objects=["Dundas Street West"], rel=[("Dundas Street West", "near")],
          not_rel=[("Dundas Street West", "west")])),
    ("I'm at King Street East and Yonge Street, a bank north of me",
     dict(objects=["King Street East"], rel=[("King Street East", "near"),
                                             ("Yonge Street", "near"), ("bank", "north")],
          not_rel=[("King Street East", "east"), ("Yonge Street", "north")])),
    ("I'm on St. Mary's Street. East of me is a bank.",
     dict(rel=[("St. Mary's Street", "near"), ("bank", "east")])),
]


STREET_WORDS += [
    # the corner said after the two streets it joins
    ("kings rd and queen st cnr, servo across the rd",
     dict(objects=["King's Road", "Queen Street", "servo"],
          absent=["King's Road and Queen Street corner"],
          rel=[("King's Road", "near"), ("Queen Street", "near"), ("servo", "near")])),
    ("im at yonge and dundas intersection, a bank ne",
     dict(rel=[("Yonge", "near"), ("Dundas", "near"), ("bank", "northeast")])),
    ("at the Bay Street and Yonge Street corner",
     dict(rel=[("Bay Street", "near"), ("Yonge Street", "near")])),
    # a corner with no "of", "&" between the streets of a corner
    ("cnr george & pitt, maccas opp",
     dict(absent=["corner george"], rel=[("george", "near"), ("pitt", "near"),
                                         ("McDonald's fast food", "near")])),
    ("at the lights at the cnr of king & yonge",
     dict(absent=["king & Yonge"], rel=[("king", "near"), ("Yonge", "near")])),
    # a name's short form with its period is no full stop
    ("I'm at the tram stop, Kaiserstr. is right behind me",
     dict(rel=[("tram stop", "near"), ("Kaiserstraße", "near")])),
    # possessives typed without an apostrophe, streets typed in lower case
    ("im on kings road near queens park",
     dict(objects=["King's Road", "Queen's Park"], rel=[("King's Road", "near"),
                                                         ("Queen's Park", "near")])),
    ("on queen st, bank opp", dict(rel=[("Queen Street", "near"), ("bank", "near")])),
    # the target cities' way of saying where
    ("I'm at the corner of Bay and Dundas",
     dict(rel=[("Bay", "near"), ("Dundas", "near")])),
    ("I'm standing opposite the tram stop on Kaiserstraße, a bakery to my left",
     dict(rel=[("tram stop", "near"), ("Kaiserstraße", "near"), ("bakery", "near")])),
    ("I'm at the bus shelter on George St, Town Hall is a block north",
     dict(rel=[("bus shelter", "near"), ("George Street", "near"), ("Town Hall", "north")],
          dist={"Town Hall": 100.0})),
    ("Two blocks south of Bay St on Yonge, outside a Tim Hortons",
     dict(rel=[("Tim Hortons cafe", "near")], dist={"Bay Street": 200.0})),
]


@pytest.mark.parametrize(("text", "want"), STREET_WORDS)
def test_target_style(nlp, street_names, text, want):
    check(parse_description(text, nlp, names=street_names).graph, **want)


SAID_BEFORE = [
    # "the X" after "a <...> X" is the same object
    ("a bus stop right outside. the stop has a bench next to it",
     dict(objects=["bus stop", "bench"], absent=["stop"])),
    ("I'm in front of St. Mary's Church, the church is to my north",
     dict(absent=["church"], rel=[("St. Mary's Church", "north")])),
    ("On a footpath along the Krems river, the river is about 30 m south of me.",
     dict(objects=["Krems river"], absent=["river"], rel=[("Krems river", "south")],
          dist={"Krems river": 30.0})),
    # a car park's "park" is a park; "the second car park" is another
    ("I'm in a car park, the park is to the north",
     dict(objects=["car park", "park"], rel=[("park", "north")])),
    ("I'm in the Fener car park, and the second car park is further south.",
     dict(objects=["Fener car park", "car park"], rel=[("car park", "south")])),
]


@pytest.mark.parametrize(("text", "want"), SAID_BEFORE)
def test_said_before(nlp, names, text, want):
    check(parse_description(text, nlp, names=names).graph, **want)


def test_the_stop_is_the_bus_stop(nlp):
    g = parse_description("there's a bus stop to my north and a kiosk next to the stop",
                          nlp).graph
    lab = g.labels
    assert lab.count("bus stop") == 1 and "stop" not in lab
    assert (lab.index("kiosk"), lab.index("bus stop"), "near") in g.edges


BRANDS_AND_WAYS = [
    # a chain's name, as the map spells it, and the kind of place it is
    ("there's a 7-11 across the street",
     dict(objects=["7-Eleven convenience store"], rel=[("7-Eleven convenience store", "near")])),
    ("walking down kings cross rd, 7-11 on my left",
     dict(objects=["7-Eleven convenience store"], absent=["convenience store"],
          rel=[("7-Eleven convenience store", "near"), ("Kings Cross road", "near")])),
    ("a 7-Eleven north of me, McDonald's to the east, Tim Hortons on the corner",
     dict(rel=[("7-Eleven convenience store", "north"), ("McDonald's fast food", "east"),
               ("Tim Hortons cafe", "near")], absent=["McDonald"])),
    ("burger king ~30m s, mcdonalds ne",
     dict(rel=[("Burger King fast food", "south"), ("McDonald's fast food", "northeast")],
          dist={"Burger King fast food": 30.0})),
    ("grabbing a coffee at timmies, the streetcar stop is right outside",
     dict(objects=["Tim Hortons cafe"], rel=[("streetcar stop", "near")])),
    ("the Edeka supermarket a bit further to the east",
     dict(objects=["Edeka supermarket"], absent=["Edeka supermarket supermarket"])),
    ("I'm on Coles Street, a bank north of me", dict(objects=["Coles Street"])),
    ("there's a No Frills north of me", dict(rel=[("No Frills supermarket", "north")])),
    ("I'm at the Second Cup on Bay St", dict(objects=["Second Cup cafe"], absent=["Cup"])),
    # a chain named by an everyday phrase counts with capitals only
    ("I had a second cup at the cafe, a bank north of me",
     dict(objects=["cafe"], absent=["Second Cup cafe"])),
    ("a no frills bar north of me", dict(absent=["No Frills supermarket"])),
    ("the second house is north of me, the Third Man pub to the east",
     dict(objects=["house", "Third Man pub"], rel=[("Third Man pub", "east")])),
    # "nr" between two names, "out front"
    ("im on george st nr town hall stn, maccas across the rd",
     dict(objects=["George Street", "Town Hall station", "McDonald's fast food"],
          absent=["George Street nr Town Hall station"],
          rel=[("George Street", "near"), ("Town Hall station", "near"),
               ("McDonald's fast food", "near")])),
    ("im at the station, tram stops out front", dict(rel=[("tram stops", "near")])),
]


@pytest.mark.parametrize(("text", "want"), BRANDS_AND_WAYS)
def test_brands_and_ways(nlp, street_names, text, want):
    check(parse_description(text, nlp, names=street_names).graph, **want)


AWAY = [
    # a distance with no direction is the object's distance from the speaker
    ("a pharmacy about 50 m away", dict(objects=["pharmacy"], dist={"pharmacy": 50.0},
                                        not_rel=[("pharmacy", "near")])),
    ("the station is about 200 m from here", dict(dist={"station": 200.0})),
    ("I'm about 100 m from Central Station", dict(dist={"Central Station": 100.0})),
    ("I'm 200 metres from the station.", dict(dist={"station": 200.0})),
    ("There's a 7-Eleven on the corner and a McDonald's about 50 m down the road",
     dict(dist={"McDonald's fast food": 50.0})),
    # opening the text: said from where the speaker stands
    ("5 min walk from the station", dict(dist={"station": 400.0})),
    ("a block away from the river", dict(dist={"river": 100.0})),
    # close enough to be near as well
    ("there's a bench ~10m", dict(rel=[("bench", "near")], dist={"bench": 10.0})),
    ("bench ~10m, cafe n", dict(rel=[("bench", "near"), ("cafe", "north")],
                                dist={"bench": 10.0})),
    # a direction after it keeps the distance its own
    ("a cafe about 30 m away to the north", dict(rel=[("cafe", "north")],
                                                 dist={"cafe": 30.0})),
    # what no graph holds, and what is no distance from anyone
    ("the cafe is 50 m from the bank", dict(objects=["cafe", "bank"], dist={})),
    ("the road is about 10 m wide, a cafe north of me",
     dict(objects=["road"], not_rel=[("road", "near")])),
]


@pytest.mark.parametrize(("text", "want"), AWAY)
def test_distance_without_direction(nlp, names, text, want):
    g = parse_description(text, nlp, names=names).graph
    check(g, **want)
    if want.get("dist") == {}:
        assert not g.distances


def test_a_far_distance_is_no_near(nlp):
    g = parse_description("a pharmacy about 50 m away", nlp).graph
    assert g.observer is not None and not g.edges


def test_a_corner_in_a_direction_has_both_streets(nlp, street_names):
    g = parse_description("I'm on the northeast corner of Yonge Street and Dundas Street "
                          "West, a bank across the street", nlp, names=street_names).graph
    lab = g.labels
    for street in ("Yonge Street", "Dundas Street West"):
        for axis in ("north", "east"):
            assert (g.observer, lab.index(street), axis) in g.edges, (street, axis, g.edges)
    assert [(f.kind, lab[f.figure], sorted(lab[x] for x in f.grounds)) for f in g.fine
            if f.kind == "corner"] == [("corner", OBSERVER_LABEL,
                                        ["Dundas Street West", "Yonge Street"])]


def test_a_corner_of_one_thing_is_a_side(nlp):
    g = parse_description("The bank is on the north corner of the square", nlp).graph
    assert not g.fine and (g.labels.index("bank"), g.labels.index("square"), "north") in g.edges


def test_a_plural_before_a_colon_places_the_list(nlp):
    check(parse_description("There are shops about 30 m north of me: a cafe, a bakery and a "
                            "pharmacy.", nlp).graph,
          rel=[("cafe", "north"), ("bakery", "north"), ("pharmacy", "north")],
          dist={"cafe": 30.0, "pharmacy": 30.0})
    # a single thing before the colon places only itself
    check(parse_description("The bus stop is to the north: it has a shelter.", nlp).graph,
          rel=[("bus stop", "north")], not_rel=[("shelter", "north")])


LINES_AND_HERE = [
    # which way a line runs is no place
    ("I'm at the Haltestelle Marktplatz, the tram tracks run east-west in front of me",
     dict(objects=["tram tracks"], absent=["east-west"], rel=[("tram tracks", "near")],
          not_rel=[("tram tracks", "east"), ("tram tracks", "west")])),
    ("the river flows from east to west past me",
     dict(rel=[("river", "near")], not_rel=[("river", "east"), ("river", "west")])),
    ("a street running north-south is to my east", dict(rel=[("street", "east")],
                                                        not_rel=[("street", "south")])),
    # "right there" is by the speaker
    ("on the corner of Bloor and Spadina, the TTC entrance is right there",
     dict(rel=[("TTC entrance", "near")])),
]


@pytest.mark.parametrize(("text", "want"), LINES_AND_HERE)
def test_lines_and_here(nlp, text, want):
    check(parse_description(text, nlp).graph, **want)


def test_the_speaker_has_no_distance(nlp):
    g = parse_description("I'm right here by the fountain. Between the two school buildings, "
                          "one right west of me and the other about 40 m east.", nlp).graph
    assert g.observer not in g.distances and 40.0 in g.distances.values()


# --- the parser's leftovers, and new users in the target styles (parser6) ---------------


@pytest.fixture(scope="module")
def city_names():
    from gotpr.retrieval.vocabulary import english_words

    return NameVocabulary(
        ["Am Baern", "Itzgrund", "Kaiserstraße", "Waldstraße", "Europaplatz", "King Street West",
         "Bay Street", "Yonge Street", "Queen Street", "Spadina Avenue", "Dundas Street West",
         "Union Station", "Front Street West", "Town Hall", "George Street", "Pitt Street",
         "Intersport"],
        common=["bus stop", "tram stop", "streetcar stop", "cafe", "bank", "church", "bakery",
                "pharmacy", "station", "street", "road", "main road", "petrol station",
                "house", "convenience store", "fast food", "supermarket", "power line"],
        english=english_words())


def _edge(graph, a: str, relation: str, b: str) -> bool:
    lab = [x.casefold() for x in graph.labels]
    return (lab.index(a.casefold()), lab.index(b.casefold()), relation) in set(graph.edges)


LEFTOVERS = [
    # 1. "the street" after a street named without a street word is that street
    ("I'm on Am Baern, the street is quiet, a bakery north of me",
     dict(objects=["Am Baern"], absent=["street"], rel=[("Am Baern", "near"),
                                                       ("bakery", "north")])),
    ("Just off Am Baern, the street is a bit southwest of me",
     dict(absent=["street"], rel=[("Am Baern", "southwest")])),
    ("On Itzgrund, the road is right northeast of me, a house to the northwest",
     dict(absent=["road"], rel=[("Itzgrund", "northeast"), ("house", "northwest")])),
    ("I'm on George St, the road is busy", dict(absent=["road"])),
    # ... but not where no street was named
    ("Next to a car park on the west side of the street.", dict(objects=["street"])),
    # 2. a road's number is its name, typed with a space or without
    ("I'm on the B 85, a petrol station to the north",
     dict(objects=["B 85"], absent=["B"], rel=[("B 85", "near"), ("petrol station", "north")])),
    ("The KU 18 road is about 40 m northwest.",
     dict(objects=["KU 18 road"], rel=[("KU 18 road", "northwest")],
          dist={"KU 18 road": 40.0})),
    ("standing on Hwy 2 near a cafe", dict(rel=[("Highway 2", "near"), ("cafe", "near")])),
    ("the A 5 is east of me", dict(rel=[("A 5", "east")])),
    ("I'm on the A5, a bank east of me", dict(rel=[("A5", "near"), ("bank", "east")])),
    # ... and a count or a measure after a capital letter is none
    ("A 5 min walk from the station", dict(objects=["station"], absent=["A 5"])),
    ("I 5 m from a bank", dict(rel=[("bank", "near")], dist={"bank": 5.0})),
    # 5. a main road said with its number is a main road
    ("The CG-1 main road runs along it 30 m south-east",
     dict(objects=["CG-1 main road"], absent=["road"], dist={"CG-1 main road": 30.0})),
    ("I'm on the CG-1 main road, a bank to the north",
     dict(rel=[("CG-1 main road", "near"), ("bank", "north")])),
    # 3. a house number is no object
    ("I'm outside No. 25 King St W, a bank to the north",
     dict(objects=["King Street West"], absent=["No"],
          rel=[("King Street West", "near"), ("bank", "north")])),
    ("I'm at no 25 Queen St, cafe opp",
     dict(absent=["no"], rel=[("Queen Street", "near"), ("cafe", "near")])),
    ("outside #25 George St, a bus stop north",
     dict(rel=[("George Street", "near"), ("bus stop", "north")])),
    ("standing in front of number 12 Pitt St", dict(rel=[("Pitt Street", "near")])),
    ("there's no 25 m gap here, a bank north", dict(rel=[("bank", "north")])),
]


@pytest.mark.parametrize(("text", "want"), LEFTOVERS)
def test_leftovers(nlp, city_names, text, want):
    check(parse_description(text, nlp, names=city_names).graph, **want)


@pytest.mark.parametrize(("text", "edge", "not_edge"), [
    # 4. "it" after "an object on a street" is the object
    ("a bus stop on Pitt St; a 7-Eleven is next to it",
     ("7-Eleven convenience store", "near", "bus stop"),
     ("7-Eleven convenience store", "near", "Pitt Street")),
    ("I'm at the bus stop on George St. It's next to a pharmacy.",
     ("bus stop", "near", "pharmacy"), ("George Street", "near", "pharmacy")),
    ("a cafe on the corner of George St and King St W, I'm right outside it",
     ("observer", "near", "cafe"), ("observer", "near", "King Street West")),
    # ... but "across it" is the street
    ("I'm at a bakery on Kaiserstraße, a bank is across it",
     ("bank", "near", "Kaiserstraße"), ("bank", "near", "bakery")),
])
def test_it_is_the_object_not_its_street(nlp, city_names, text, edge, not_edge):
    g = parse_description(text, nlp, names=city_names).graph
    assert _edge(g, *edge), g.edges
    assert not _edge(g, *not_edge), g.edges


TARGET_STYLE = [
    # Karlsruhe: German corner words between two streets
    ("Ecke Kaiserstraße/Waldstraße, a bakery to the north",
     dict(objects=["Kaiserstraße", "Waldstraße"], absent=["Ecke Kaiserstraße"],
          rel=[("Kaiserstraße", "near"), ("Waldstraße", "near"), ("bakery", "north")])),
    ("Kaiserstr. Ecke Waldstr., a bakery behind me",
     dict(rel=[("Kaiserstraße", "near"), ("Waldstraße", "near"), ("bakery", "near")])),
    ("waiting at the tram stop at the Kreuzung Kaiserstraße und Waldstraße",
     dict(absent=["Kaiserstraße und Waldstraße"],
          rel=[("tram stop", "near"), ("Kaiserstraße", "near"), ("Waldstraße", "near")])),
    ("Standing at the tram stop on Kaiserstraße, the Europaplatz is about 100 m to the west.",
     dict(objects=["tram stop"], absent=["tram"], rel=[("tram stop", "near"),
                                                       ("Europaplatz", "west")],
          dist={"Europaplatz": 100.0})),
    ("on kaiserstr, tram stop abt 20m w, bakery opp",
     dict(rel=[("Kaiserstraße", "near"), ("tram stop", "west"), ("bakery", "near")],
          dist={"tram stop": 20.0})),
    # Toronto: a crossing with "&", the corner said after it
    ("at Queen & Spadina, a bank north",
     dict(absent=["Queen & Spadina"], rel=[("Queen", "near"), ("Spadina", "near"),
                                           ("bank", "north")])),
    ("at Queen & Spadina, NE corner", dict(absent=["NE corner", "Queen & Spadina"])),
    ("im at queen and spadina ne cnr, bank across", dict(rel=[("bank", "near")])),
    ("at King St W & Bay St, south-west corner, a bank behind me", dict(rel=[("bank", "near")])),
    ("nw cnr king/bay, bank branch behind me", dict(rel=[("bank branch", "near")])),
    ("2 blocks north of Union Station", dict(dist={"Union Station": 200.0})),
    ("Outside Union Station on Front St, a streetcar stop right in front of me.",
     dict(objects=["Union Station"], absent=["Outside Union Station"],
          rel=[("Union Station", "near"), ("streetcar stop", "near")])),
    ("Outside Intersport, it is just north of me",
     dict(objects=["Intersport"], rel=[("Intersport", "north")])),
    ("im on yonge st, theres a timmies 2 doors down",
     dict(rel=[("Yonge Street", "near"), ("Tim Hortons cafe", "near")],
          dist={"Tim Hortons cafe": 16.0})),
    ("I'm on Yonge, just north of Dundas, a Tim Hortons next to me",
     dict(rel=[("Yonge", "near"), ("Tim Hortons cafe", "near")])),
    ("on the north side of Queen St, between Spadina and Bathurst",
     dict(rel=[("Spadina", "near"), ("Bathurst", "near")])),
    # Sydney: chains by their nicknames, "opp", a street said by its first word
    ("standing outside Woolies on George",
     dict(rel=[("Woolworths supermarket", "near"), ("George", "near")])),
    ("outside the servo on Pitt, Maccas across the rd",
     dict(rel=[("servo", "near"), ("Pitt", "near"), ("McDonald's fast food", "near")])),
    ("I'm on the west side of George St, about 50 m south of Town Hall.",
     dict(dist={"Town Hall": 50.0})),
    ("on George St, b/w Market St and King St",
     dict(rel=[("George Street", "near"), ("Market St", "near"), ("King St", "near")])),
    # a compass letter typed after a street's name is its side, where the map has no such
    # name as well as where it has one
    ("on queen st w, a bank north",
     dict(objects=["Queen Street W"], rel=[("Queen Street W", "near"), ("bank", "north")],
          not_rel=[("Queen Street", "west")])),
    ("on dundas st w near spadina",
     dict(rel=[("Dundas Street West", "near"), ("Spadina", "near")])),
    # ... but not after a common street word
    ("the cafe is on the main st, w of me", dict(rel=[("cafe", "west")])),
]


@pytest.mark.parametrize(("text", "want"), TARGET_STYLE)
def test_target_style_leftovers(nlp, city_names, text, want):
    check(parse_description(text, nlp, names=city_names).graph, **want)


@pytest.mark.parametrize(("text", "edges"), [
    # the speaker placed from the streets of a corner, or from a ground named after
    ("at Queen & Spadina, NE corner",
     [("observer", "north", "Queen"), ("observer", "east", "Spadina")]),
    ("im at queen and spadina ne cnr, bank across",
     [("observer", "north", "queen"), ("observer", "east", "Spadina")]),
    ("at King St W & Bay St, south-west corner, a bank behind me",
     [("observer", "south", "King Street West"), ("observer", "west", "Bay Street")]),
    ("nw cnr king/bay, bank branch behind me",
     [("observer", "north", "king"), ("observer", "west", "bay")]),
    ("2 blocks north of Union Station", [("observer", "north", "Union Station")]),
    ("I'm on Yonge, just north of Dundas, a Tim Hortons next to me",
     [("observer", "north", "Dundas")]),
    ("on the north side of Queen St, between Spadina and Bathurst",
     [("observer", "north", "Queen Street")]),
    ("I'm on the west side of George St, about 50 m south of Town Hall.",
     [("observer", "west", "George Street"), ("observer", "south", "Town Hall")]),
])
def test_the_speaker_placed_from_streets(nlp, city_names, text, edges):
    g = parse_description(text, nlp, names=city_names).graph
    for edge in edges:
        assert _edge(g, *edge), (edge, g.labels, g.edges)


def test_a_distance_before_another_ground_is_not_the_street_s(nlp, city_names):
    g = parse_description("I'm on the west side of George St, about 50 m south of Town Hall.",
                          nlp, names=city_names).graph
    assert g.labels.index("George Street") not in g.distances
    g = parse_description("In the blocks by Bay Street, about 30 m south of me, and a bank "
                          "to the north.", nlp, names=city_names).graph
    assert g.distances.get(g.labels.index("Bay Street")) == pytest.approx(30.0)


@pytest.mark.parametrize(("text", "near", "edge"), [
    # a description opening with bare names before a place phrase: where the speaker is
    ("Bay St & King St W, by the bank tower, under the PATH sign",
     ["Bay Street", "King Street West", "bank tower"], None),
    ("Kaiserstraße, near the Europaplatz tram stop, bakery behind me",
     ["Kaiserstraße", "Europaplatz tram stop", "bakery"], None),
    ("Kaiserstraße, 20 m north of the church", ["Kaiserstraße"],
     ("observer", "north", "church")),
    # a phrase from the speaker places the opening thing
    ("Bus station, just south of me.", [], ("bus station", "south", "observer")),
])
def test_an_opening_name_is_where_the_speaker_is(nlp, city_names, text, near, edge):
    g = parse_description(text, nlp, names=city_names).graph
    for lab in near:
        assert _edge(g, "observer", "near", lab) or _edge(g, lab, "near", "observer"), \
            (lab, g.labels, g.edges)
    if edge is not None:
        assert _edge(g, *edge), (edge, g.labels, g.edges)


# --- the parser's leftovers, and newcomers' English in general (parser7) ----------------


@pytest.fixture(scope="module")
def plain_names():
    from gotpr.retrieval.vocabulary import english_words

    return NameVocabulary(
        ["Yonge Street", "Front Street West", "Union Station", "Church Street", "High Street",
         "Mill Road", "Queen Street", "George Street"],
        common=["bus stop", "cafe", "bank", "church", "bakery", "pharmacy", "station",
                "street", "road", "pub", "school", "traffic lights", "petrol station", "servo",
                "liquor store", "bottle-o", "convenience store", "fast food", "supermarket"],
        english=english_words())


PARSER7 = [
    # "Tim's" is Tim Hortons, a cafe, unless a place of someone called Tim is said
    ("across from the Tim's on Yonge",
     dict(objects=["Tim Hortons cafe", "Yonge"], absent=["Tim"],
          rel=[("Tim Hortons cafe", "near")])),
    ("im at the tims on yonge", dict(rel=[("Tim Hortons cafe", "near"), ("Yonge", "near")])),
    ("Tim's Bar is north of me", dict(objects=["Tim's Bar"], rel=[("Tim's Bar", "north")])),
    ("meet me at tims place near the station", dict(absent=["Tim Hortons cafe"])),
    # chains said the short way, each with its kind
    ("i'm outside the lcbo", dict(rel=[("LCBO liquor store", "near")])),
    ("bws opp, servo nr", dict(rel=[("BWS liquor store", "near"), ("servo", "near")])),
    ("across the road from dan murphys", dict(rel=[("Dan Murphy's liquor store", "near")])),
    ("i'm outside shoppers on queen st",
     dict(rel=[("Shoppers Drug Mart pharmacy", "near"), ("Queen Street", "near")])),
    ("btwn the lcbo and shoppers",
     dict(objects=["LCBO liquor store", "Shoppers Drug Mart pharmacy"],
          rel=[("LCBO liquor store", "near"), ("Shoppers Drug Mart pharmacy", "near")])),
    # ... and "shoppers" as people stays people
    ("the street is full of shoppers", dict(absent=["Shoppers Drug Mart pharmacy"])),
    ("tourists and shoppers everywhere near the station",
     dict(absent=["Shoppers Drug Mart pharmacy"])),
    # a street named by common words, typed in lower case, with its type or after "on"
    ("on front near union station",
     dict(objects=["Front Street"], rel=[("Front Street", "near"), ("Union Station", "near")])),
    ("im on front, a bank opp", dict(rel=[("Front Street", "near"), ("bank", "near")])),
    ("on front st w, bank opp",
     dict(objects=["Front Street West"], rel=[("Front Street West", "near")],
          not_rel=[("Front Street West", "west")])),
    ("im on church st near the bakery",
     dict(objects=["Church Street"], rel=[("Church Street", "near"), ("bakery", "near")])),
    ("on mill near the pub", dict(rel=[("Mill Road", "near"), ("pub", "near")])),
    # ... not "in front", "on front of" (a typo of it) nor "on front steps"
    ("in front of the bank", dict(absent=["Front Street"], rel=[("bank", "near")])),
    ("on front of the bank", dict(absent=["Front Street"], rel=[("bank", "near")])),
    ("sitting on front steps of the church", dict(absent=["Front Street"])),
    # two streets at a corner joined by "and" are two objects
    ("at the cnr of high st and mill rd",
     dict(objects=["High Street", "Mill Road"], absent=["High Street and Mill Road"],
          rel=[("High Street", "near"), ("Mill Road", "near")])),
    ("i'm nr the lights at the cnr of high st and church st",
     dict(objects=["traffic lights", "High Street", "Church Street"],
          rel=[("traffic lights", "near"), ("High Street", "near"),
               ("Church Street", "near")])),
    # "at the lights": the traffic lights of a crossing
    ("stuck at the lights near the servo",
     dict(objects=["traffic lights"], absent=["stuck", "lights"],
          rel=[("traffic lights", "near"), ("servo", "near")])),
    ("the lights of the stadium are north of me", dict(absent=["traffic lights"])),
    # the speaker's state is no object
    ("lost near the station", dict(absent=["lost"], rel=[("station", "near")])),
    # the vehicle waited for is no place; "on the other" is the other side
    ("waiting for the tram at the stop near the arcade",
     dict(objects=["tram stop"], absent=["tram", "stop"], rel=[("tram stop", "near")])),
    ("waiting for a bus outside the library",
     dict(absent=["bus"], rel=[("library", "near")])),
    ("i'm on the corner, church on one side and a pub on the other",
     dict(rel=[("church", "near"), ("pub", "near")])),
    # a place's name said after "called": one object, the name with its kind
    ("im near a cafe called the daily grind",
     dict(objects=["daily grind cafe"], absent=["cafe"], rel=[("daily grind cafe", "near")])),
    ("a restaurant called Luigi's across the street",
     dict(absent=["Luigi"], rel=[("Luigi's restaurant", "near")])),
    ("a small pub called the Red Lion, north of me", dict(rel=[("Red Lion pub", "north")])),
    # shorthand: "diag opp", "jus", "50m-ish", "west-ish"
    ("maccas diag opp, bus stop nr",
     dict(objects=["McDonald's fast food"], absent=["McDonald's diag"],
          rel=[("McDonald's fast food", "near")])),
    ("jus outside the cafe", dict(absent=["jus"], rel=[("cafe", "near")])),
    ("cafe 50m-ish east", dict(absent=["ish"], rel=[("cafe", "east")], dist={"cafe": 50.0})),
    ("a bank 40 metres west-ish", dict(absent=["ish"], rel=[("bank", "west")])),
    # function words typed with two letters swapped
    ("teh cafe is on teh corner", dict(objects=["cafe"], absent=["teh cafe"])),
    ("a cafe, a bank adn a pub", dict(objects=["cafe", "bank", "pub"], absent=["bank adn pub"])),
]

NUMBERS = [
    # numbers spelt out, of more than one word
    ("the chemist is two hundred metres south",
     dict(rel=[("chemist", "south")], dist={"chemist": 200.0})),
    ("bank two hundred and fifty metres to the north",
     dict(rel=[("bank", "north")], dist={"bank": 250.0})),
    ("a cafe twenty-five metres east", dict(rel=[("cafe", "east")], dist={"cafe": 25.0})),
    ("a church a couple hundred metres away", dict(dist={"church": 200.0})),
    # ... while a range and a single number word read as before
    ("about 20 - 30 m east a bench", dict(dist={"bench": 30.0})),
    ("a bench some twenty metres north", dict(dist={"bench": 20.0})),
    ("the pub is one hundred metres west of me", dict(dist={"pub": 100.0})),
    # a distance that opens the clause, said of the object after it, from the speaker
    ("100m away there's a church", dict(objects=["church"], dist={"church": 100.0})),
    ("about 100 m away is a church", dict(dist={"church": 100.0})),
    ("a church about 100 m away", dict(dist={"church": 100.0})),
    ("a church around 100 metres from where i am", dict(dist={"church": 100.0})),
    # "a kilometre" (the parse failed on it), "a couple of blocks"
    ("roughly a kilometre east of the church", dict(dist={"church": 1000.0})),
    ("im a couple of blocks from union station", dict(dist={"Union Station": 300.0})),
    # "'s" before a relation says "is" after a kind word, and names a trade's shop
    ("the cafe's on the other side of the street",
     dict(objects=["cafe"], absent=["cafe's"])),
    ("the pub's across the road from me", dict(absent=["pub's"], rel=[("pub", "near")])),
    ("a baker's north of me", dict(rel=[("baker's", "north")])),
]


@pytest.mark.parametrize(("text", "want"), PARSER7 + NUMBERS)
def test_newcomers_english(nlp, plain_names, text, want):
    check(parse_description(text, nlp, names=plain_names).graph, **want)


def test_a_street_of_common_words_is_written_as_the_map_does(nlp, plain_names):
    # read as the name (capitals and all), so the matcher looks for the street, not a
    # church and a street
    g = parse_description("im on church st near the bakery", nlp, names=plain_names).graph
    assert "Church Street" in g.labels, g.labels
    g = parse_description("standing on front st near the station", nlp,
                          names=plain_names).graph
    assert "Front Street" in g.labels, g.labels


@pytest.mark.parametrize(("text", "kind"), [
    ("im in the carpark behind the supermarket", "car park"),
    ("waiting at the busstop opp the church", "bus stop"),
    ("at the tramstop near the bridge", "tram stop"),
    ("a postoffice nearby", "post office"),
])
def test_a_kind_typed_as_one_word_is_the_city_s(nlp, names, text, kind):
    # "carpark": the city's "car park", which the matcher's words then find
    g = parse_description(text, nlp, names=names).graph
    assert kind in g.labels, g.labels
    assert kind.replace(" ", "") not in [lab.casefold() for lab in g.labels]



# --- the parser's leftovers, and how people really type (parser8) -----------------------


@pytest.fixture(scope="module")
def typed_names():
    from gotpr.retrieval.vocabulary import english_words

    return NameVocabulary(
        ["Im Besch", "Im Rösle", "Kaiserstraße", "Queen Street", "George Street", "Pitt Street",
         "Union Station", "High Street", "Yonge Street", "Bloor Street West", "Spadina Avenue"],
        common=["bus stop", "tram stop", "streetcar stop", "stop", "cafe", "bank", "church",
                "bakery", "pharmacy", "station", "train station", "street", "road", "pub",
                "bar", "school", "library", "restaurant", "supermarket", "car park",
                "parking", "playground", "park", "kiosk", "post office", "servo", "bottle-o",
                "chemist", "milk bar", "takeaway", "parkade", "convenience store", "hotel",
                "taxi rank", "petrol station", "fast food", "lane"],
        english=english_words())


PARSER8 = [
    # a name after "called"/"named" made of ordinary words is one named object of its kind
    ("a cafe named Bean There is across the road",
     dict(objects=["Bean There cafe"], absent=["Bean cafe", "cafe"],
          rel=[("Bean There cafe", "near")])),
    ("a bar called The Local north of me",
     dict(objects=["Local bar"], absent=["bar"], rel=[("Local bar", "north")])),
    ("the pub called the Crown and Anchor is opposite",
     dict(objects=["Crown and Anchor pub"], absent=["Anchor", "Crown pub"],
          rel=[("Crown and Anchor pub", "near")])),
    ("im outside a shop called Best Buy near the station",
     dict(objects=["Best Buy shop", "station"], rel=[("Best Buy shop", "near")])),
    ("the restaurant is called Nando's and its next to a bank",
     dict(objects=["Nando's restaurant"], absent=["restaurant is"])),
    ("a pub named after the queen near the station",
     dict(objects=["pub", "station"], absent=["after the queen pub"])),
    ("a bar on the corner called the Local Taphouse",
     dict(absent=["Local Taphouse corner"], rel=[("bar", "near")])),
    ("a cafe called Joe's and a bank north of me",
     dict(objects=["Joe's cafe", "bank"], rel=[("Joe's cafe", "north"), ("bank", "north")])),
    # ... and a way said so is its name
    ("the lane called Im Besch is east of me",
     dict(objects=["Im Besch"], absent=["lane", "Besch"], rel=[("Im Besch", "east")])),
    ("im on a street called George St near the bank",
     dict(objects=["George Street"], rel=[("George Street", "near"), ("bank", "near")])),
    # a name spaCy would split as a contraction ("Im" as "I'm")
    ("im on Im Besch near the bus stop",
     dict(objects=["Im Besch"], absent=["Besch"],
          rel=[("Im Besch", "near"), ("bus stop", "near")])),
    ("Near the Im Besch bus stops, a bakery to the north",
     dict(objects=["Im Besch bus stops"], absent=["Besch bus stops"],
          rel=[("bakery", "north")])),
    ("im rosle, a bank ~25m se",
     dict(objects=["Im Rösle"], absent=["Rösle"], rel=[("bank", "southeast")])),
    ("Im at the station", dict(objects=["station"], rel=[("station", "near")])),
    # a position along the speaker's street
    ("at the end of the street there's a church",
     dict(rel=[("street", "near")], objects=["church"])),
    ("there is a church at the end of the street", dict(rel=[("street", "near")])),
    ("a servo about 50m down the road",
     dict(rel=[("road", "near")], dist={"servo": 50.0})),
    ("down the road theres a pub", dict(rel=[("road", "near")], objects=["pub"])),
    ("im halfway down the street from the church", dict(rel=[("street", "near")])),
    ("at the end of Kaiserstraße there's a church", dict(not_rel=[("Kaiserstraße", "near")])),
    # regional words for shops, and transit stops by their operator
    ("at the dep on the corner of queen and spadina",
     dict(objects=["convenience store"], absent=["dep"], rel=[("convenience store", "near")])),
    ("im at a corner dep, a bank opp",
     dict(absent=["dep", "corner dep"], rel=[("bank", "near")])),
    ("waiting at the ttc stop near the bank",
     dict(objects=["stop"], absent=["ttc stop"], rel=[("stop", "near"), ("bank", "near")])),
    ("the TTC streetcar stop is right outside",
     dict(objects=["streetcar stop"], rel=[("streetcar stop", "near")])),
    ("a vag stop is 50 m west",
     dict(objects=["stop"], absent=["vag stop"], rel=[("stop", "west")], dist={"stop": 50.0})),
    ("at a KVV stop opposite the church", dict(absent=["KVV stop"], rel=[("stop", "near")])),
    ("im near the u-bahn",
     dict(objects=["subway station"], absent=["you-bahn", "u-bahn"],
          rel=[("subway station", "near")])),
    ("an s-bahn station is east of me",
     dict(objects=["train station"], absent=["s-bahn station"],
          rel=[("train station", "east")])),
    ("the GO station is north", dict(objects=["train station"], rel=[("train station", "north")])),
    ("a u-turn near the church", dict(objects=["u-turn"], absent=["you-turn"])),
    ("im outside the lcbo, parkade behind me",
     dict(rel=[("LCBO liquor store", "near"), ("parkade", "near")])),
    ("im across from the bottle-o on george st",
     dict(rel=[("bottle-o", "near"), ("George Street", "near")])),
    ("the chemist is next to the milk bar", dict(objects=["chemist", "milk bar"])),
    ("a takeaway w/ a red sign opp", dict(rel=[("takeaway", "near")])),
    # run-on, typos, shorthand
    ("theres a pharamcy round the corner",
     dict(objects=["pharmacy"], absent=["pharmacy round corner"], rel=[("pharmacy", "near")])),
    ("the library is round the corner from me", dict(rel=[("library", "near")])),
    ("kitty-corner from the bank theres a pub", dict(objects=["bank", "pub"])),
    ("wating at the bustop near the libary",
     dict(objects=["bus stop", "library"], absent=["wating", "bustop"],
          rel=[("bus stop", "near"), ("library", "near")])),
    ("standin outside the pharamcy", dict(absent=["standin"], rel=[("pharmacy", "near")])),
    ("theres a resturant opp me and a bank nr",
     dict(rel=[("restaurant", "near"), ("bank", "near")])),
    ("im outside the pharamcy on queen st",
     dict(rel=[("pharmacy", "near"), ("Queen Street", "near")])),
    ("pharamcy opp, bus stop like 30m n",
     dict(rel=[("pharmacy", "near"), ("bus stop", "north")], dist={"bus stop": 30.0})),
    ("im standing nr a resturant w/ outdoor seating", dict(rel=[("restaurant", "near")])),
    ("theres a playgrond behind the scool", dict(objects=["playground", "school"])),
    ("im on the cnr of george st and pitt st",
     dict(rel=[("George Street", "near"), ("Pitt Street", "near")])),
    ("a bakery 20 m sth of me", dict(rel=[("bakery", "south")], dist={"bakery": 20.0})),
    ("theres a church abt 50 m to the ne",
     dict(rel=[("church", "northeast")], dist={"church": 50.0})),
    # distances as people say them
    ("the cafe is a block away to the north",
     dict(rel=[("cafe", "north")], dist={"cafe": 100.0})),
    ("im two minutes walk from union station", dict(dist={"Union Station": 160.0})),
    ("the school is a block north of me",
     dict(rel=[("school", "north")], dist={"school": 100.0})),
    ("a milk bar on the corner like 20m away",
     dict(rel=[("milk bar", "near")], dist={"milk bar": 20.0})),
    ("the takeaway is 2 doors down from the bakery", dict(objects=["takeaway", "bakery"])),
    ("the takeaway is 20 m from the bakery", dict(objects=["takeaway", "bakery"])),
    # directions and places people use
    ("nr the servo theres a car park", dict(objects=["servo", "car park"])),
    ("behind me theres a big carpark",
     dict(objects=["car park"], absent=["carpark"], rel=[("car park", "near")])),
    ("im in the car park behind the supermarket, a playground to the east",
     dict(rel=[("car park", "near"), ("playground", "east")])),
    ("theres a bus shelter rite outside the libary", dict(objects=["bus shelter", "library"])),
    ("a petrol station on the corner, a kfc next to it",
     dict(objects=["petrol station", "KFC fast food"])),
    ("outside the hotel, theres a taxi rank", dict(objects=["hotel", "taxi rank"])),
    ("im opp the post office nr the bank",
     dict(rel=[("post office", "near"), ("bank", "near")])),
    ("im across the road from a big supermarket", dict(rel=[("supermarket", "near")])),
    ("bins out the back, a bank across the road",
     dict(rel=[("bins", "near"), ("bank", "near")])),
    ("the car park is out back", dict(rel=[("car park", "near")])),
    ("school 100 m sth-east",
     dict(absent=["sth"], rel=[("school", "southeast")], dist={"school": 100.0})),
    ("a cafe nth west of me", dict(rel=[("cafe", "northwest")])),
    ("a pub abt fifty metres up the road", dict(rel=[("road", "near")], dist={"pub": 50.0})),
    ("cafe approx 15m to my left", dict(rel=[("cafe", "near")], dist={"cafe": 15.0})),
    ("im about 2 blocks south of union station", dict(dist={"Union Station": 200.0})),
    # run-on sentences: a new one opened by "the", a clause inside a noun phrase
    ("im in a park near a church the church is north of me",
     dict(objects=["church"], absent=["church church"], rel=[("church", "north")])),
    ("theres a park the playground is 20 m east",
     dict(rel=[("playground", "east")], dist={"playground": 20.0})),
    ("near the station the bus stop is just north",
     dict(absent=["station bus stop"], rel=[("station", "near"), ("bus stop", "north")])),
    ("the cafe im at is next to a bank", dict(rel=[("cafe", "near")])),
    ("i know the church is north of me", dict(rel=[("church", "north")])),
    # all capitals, a full stop with no space after it, a spaced dash between items
    ("IM AT THE BUS STOP NEAR THE CHURCH",
     dict(objects=["bus stop", "church"], rel=[("bus stop", "near"), ("church", "near")])),
    ("at the bus stop.church behind me.bakery to the left",
     dict(objects=["bus stop", "church", "bakery"], absent=["bus stop.church"],
          rel=[("church", "near"), ("bakery", "near")])),
    ("bus stop - church behind - bakery on left",
     dict(rel=[("bus stop", "near"), ("church", "near"), ("bakery", "near")])),
    ("a cafe north - east of me", dict(rel=[("cafe", "northeast")])),
    ("theres a big roundabout to the north w a fountain in the middle",
     dict(rel=[("roundabout", "north")], not_rel=[("roundabout", "west")])),
    # the vehicle left is no place; a clause inside a noun phrase keeps its sentence
    ("just got off the tram at the stop outside the bakery",
     dict(objects=["tram stop"], absent=["tram", "stop"],
          rel=[("tram stop", "near"), ("bakery", "near")])),
    ("got off the bus outside the library", dict(absent=["bus"], rel=[("library", "near")])),
    ("the church i can see is to the north", dict(rel=[("church", "north")])),
    ("theres a cafe im facing", dict(rel=[("cafe", "near")])),
    # a list ending the sentence is the ground whole
    ("i'm next to a bin and a lamp post", dict(rel=[("bin", "near"), ("lamp post", "near")])),
    ("I'm next to a bench and a tree.", dict(rel=[("bench", "near"), ("tree", "near")])),
    ("im near the church and the school",
     dict(rel=[("church", "near"), ("school", "near")])),
    # relation words typed wrong
    ("a cafe nex to the bank", dict(absent=["cafe nex"], objects=["cafe", "bank"])),
    ("the bank is besides the church", dict(objects=["bank", "church"])),
    ("theres a school behing me", dict(rel=[("school", "near")])),
    ("a bench next too me", dict(rel=[("bench", "near")])),
    ("the pharmacy is rigth next to me",
     dict(absent=["rigth"], rel=[("pharmacy", "near")], dist={"pharmacy": 10.0})),
    ("im nearby the station", dict(rel=[("station", "near")])),
    ("the bus stop is 30m form here", dict(absent=["form"], dist={"bus stop": 30.0})),
    # British "stood"/"sat", "the far side of", "at X and Y" for a crossing
    ("stood outside the pub waiting", dict(absent=["stood"], rel=[("pub", "near")])),
    ("im sat outside the cafe", dict(rel=[("cafe", "near")])),
    ("on the far side of the road theres a park", dict(objects=["road", "park"])),
    ("at yonge and bloor near the post office",
     dict(rel=[("Yonge", "near"), ("Bloor", "near"), ("post office", "near")])),
    ("im at Yonge & Spadina, bank on the corner",
     dict(rel=[("Yonge", "near"), ("Spadina", "near"), ("bank", "near")])),
    ("at yonge n bloor", dict(rel=[("Yonge", "near"), ("Bloor", "near")])),
]


def _near(graph, a: str, b: str) -> bool:
    lab = [x.casefold() for x in graph.labels]
    i, j = lab.index(a.casefold()), lab.index(b.casefold())
    return (i, j, "near") in set(graph.edges) or (j, i, "near") in set(graph.edges)


@pytest.mark.parametrize(("text", "want"), PARSER8)
def test_how_people_type(nlp, typed_names, text, want):
    check(parse_description(text, nlp, names=typed_names).graph, **want)


@pytest.mark.parametrize(("text", "a", "b"), [
    # what lies along the street, or close by another thing, is near it
    ("at the end of the street there's a church", "church", "street"),
    ("a servo about 50m down the road", "servo", "road"),
    ("down the road theres a pub", "pub", "road"),
    ("the takeaway is 2 doors down from the bakery", "takeaway", "bakery"),
    ("the takeaway is 20 m from the bakery", "takeaway", "bakery"),
    ("kitty-corner from the bank theres a pub", "pub", "bank"),
    ("nr the servo theres a car park", "car park", "servo"),
    ("the chemist is next to the milk bar", "chemist", "milk bar"),
    ("theres a playgrond behind the scool", "playground", "school"),
    ("theres a car park out the back of the pub", "car park", "pub"),
    ("round the back of the church is a car park", "car park", "church"),
    ("a pub abt fifty metres up the road", "pub", "road"),
    ("the cafe im at is next to a bank", "cafe", "bank"),
    ("on the far side of the road theres a park", "park", "road"),
    ("a cafe nex to the bank", "cafe", "bank"),
    ("the bank is besides the church", "bank", "church"),
    ("a park close too the station", "park", "station"),
])
def test_things_placed_by_each_other(nlp, typed_names, text, a, b):
    g = parse_description(text, nlp, names=typed_names).graph
    assert _near(g, a, b), (g.labels, g.edges)


def test_far_things_are_not_near_each_other(nlp, typed_names):
    g = parse_description("the cafe is 50 m from the bank", nlp, names=typed_names).graph
    assert not _near(g, "cafe", "bank"), g.edges


def test_a_contraction_like_word_opening_a_name_without_the_city_s_names(nlp):
    # "on Im Winkel": no English has "on I'm", so the word is the name's
    g = parse_description("I'm on Im Winkel, a bakery north of me", nlp).graph
    assert "Im Winkel" in g.labels, g.labels


@pytest.mark.parametrize(("text", "label"), [
    # chains and shops said the short way in Canada, Australia and Britain
    ("there's a 7/11 opp the station", "7-Eleven convenience store"),
    ("im outside the iga on george st", "IGA supermarket"),
    ("the IGA is across the road", "IGA supermarket"),
    ("theres a offy and a chippy opp me", "off-licence"),
    ("a Pizza Pizza on the corner", "Pizza Pizza fast food"),
    ("theres a bottlo next to the pub", "bottle-o"),
    # German transit words in English text
    ("im at the haltestelle near the church", "stop"),
    ("a strassenbahn stop opposite the church", "tram stop"),
    ("the Straßenbahnhaltestelle is north of me", "tram stop"),
])
def test_shops_said_the_short_way(nlp, typed_names, text, label):
    g = parse_description(text, nlp, names=typed_names).graph
    assert label in g.labels, g.labels
    node = g.labels.index(label)
    assert any(node in (s, d) for s, d, _ in g.edges), g.edges  # placed, not left alone


# --- parser9: apposition, pronouns, lists, slashes, "there's X" --------------------------

PARSER9 = [
    # the leftovers of parser8 and named5
    ("theres a cafe, i think its called Blue Door",
     dict(objects=["Blue Door cafe"], absent=["called Blue Door"])),
    ("i think its called Blue Door", dict(objects=["Blue Door"], absent=["called Blue Door"])),
    ("a street called mill st runs north",
     dict(objects=["Mill St"], absent=["street", "mill st runs"], rel=[("Mill St", "north")])),
    ("im in front of a bank, theres an atm", dict(rel=[("bank", "near"), ("ATM", "near")])),
    ("2 mins walk from the station, theres a park", dict(rel=[("park", "near")])),
    ("theres an atm", dict(rel=[("ATM", "near")])),
    ("car park behind the church, im in it",
     dict(rel=[("car park", "near")], not_rel=[("church", "near")])),
    ("near: church, school, park",
     dict(rel=[("church", "near"), ("school", "near"), ("park", "near")])),
    ("a school/church north of me",
     dict(objects=["school", "church"], absent=["school church"],
          rel=[("school", "north"), ("church", "north")])),
    ("next to me there's a bench and a bin", dict(rel=[("bench", "near"), ("bin", "near")])),
    # a name and its kind said apart by commas are one thing
    ("im outside Billa, the supermarket, a bank across the road",
     dict(objects=["Billa supermarket"], absent=["Billa", "supermarket"],
          rel=[("Billa supermarket", "near"), ("bank", "near")])),
    ("St. Mary's, the church, is north of me",
     dict(objects=["St. Mary's church"], absent=["church"],
          rel=[("St. Mary's church", "north")])),
    ("the bus stop is next to Hofer, the supermarket",
     dict(objects=["Hofer supermarket"], absent=["supermarket"])),
    ("im at Union Station, the train station, near the taxi rank",
     dict(objects=["Union Station train station"], absent=["train station"],
          rel=[("Union Station train station", "near"), ("taxi rank", "near")])),
    # ... but a list after a name is a list, and a clause a clause
    ("im near Hofer, the bakery, the bank and the school",
     dict(objects=["Hofer", "bakery", "bank", "school"])),
    ("at Hofer, the bakery is north of me",
     dict(objects=["Hofer", "bakery"], rel=[("bakery", "north")])),
    # a name said after the thing
    ("there's a kiosk, i think it's called Joe's", dict(objects=["Joe's kiosk"])),
    ("theres a pub, it's called The Anchor, next to me",
     dict(objects=["Anchor pub"], absent=["pub"], rel=[("Anchor pub", "near")])),
    ("i'm at a bakery, i think its called Anker", dict(rel=[("Anker bakery", "near")])),
    ("theres a hotel, its called the Grand", dict(objects=["Grand hotel"])),
    ("a bar next to the bank, its named the local", dict(absent=["local bank"])),
    ("the street is named after a king", dict(objects=["street"])),
    # "in it", "inside it": what the phrase was about, not what placed it
    ("the cafe behind the bank, im inside it",
     dict(rel=[("cafe", "near")], not_rel=[("bank", "near")])),
    ("a playground next to the school, im in it",
     dict(rel=[("playground", "near")], not_rel=[("school", "near")])),
    ("a park behind the library, im standing in it",
     dict(rel=[("park", "near")], not_rel=[("library", "near")])),
    # "there's X" with nothing else to place it, alone or in a list
    ("theres a bank and a cafe", dict(rel=[("bank", "near"), ("cafe", "near")])),
    ("there's a bakery, a pharmacy and a kiosk",
     dict(rel=[("bakery", "near"), ("pharmacy", "near"), ("kiosk", "near")])),
    ("im at the bus stop, theres a kiosk too",
     dict(rel=[("bus stop", "near"), ("kiosk", "near")])),
    ("there are two banks and a pub", dict(rel=[("banks", "near"), ("pub", "near")])),
    ("opposite the church, theres a cafe and a bank",
     dict(not_rel=[("cafe", "near"), ("bank", "near")])),
    # lists the parse leaves unjoined, a colon after a relation word
    ("in front of me there's a fountain and a kiosk",
     dict(rel=[("fountain", "near"), ("kiosk", "near")])),
    ("behind me there are a bank, a cafe and a pub",
     dict(rel=[("bank", "near"), ("cafe", "near"), ("pub", "near")])),
    ("near: a bank, a cafe and a pub",
     dict(rel=[("bank", "near"), ("cafe", "near"), ("pub", "near")])),
    ("next to: church and school", dict(rel=[("church", "near"), ("school", "near")])),
    # two kinds by a slash: one of them
    ("theres a cafe/bar opposite me", dict(rel=[("cafe", "near"), ("bar", "near")])),
    ("a bakery/cafe north of me", dict(rel=[("bakery", "north"), ("cafe", "north")])),
    ("the pub/restaurant on the corner is next to me",
     dict(absent=["pub restaurant"], rel=[("pub", "near"), ("restaurant", "near")])),
    ("im near the school/library", dict(rel=[("school", "near"), ("library", "near")])),
    ("a 7/11 near the station", dict(absent=["7 or 11"])),
    # a direction after a comma is left where it was
    ("next to the bank, north of me is a cafe",
     dict(rel=[("cafe", "north")], not_rel=[("bank", "north")])),
    ("on Kaiserstraße, east side", dict(not_rel=[("Kaiserstraße", "east")])),
    ("the cafe is near the church, 50 m west of me",
     dict(rel=[("cafe", "west")], not_rel=[("church", "west")])),
]


@pytest.mark.parametrize(("text", "want"), PARSER9)
def test_apposition_pronouns_lists_and_there_is(nlp, typed_names, text, want):
    check(parse_description(text, nlp, names=typed_names).graph, **want)


@pytest.mark.parametrize(("text", "a", "b"), [
    ("a bit further up from the bank is a cafe", "cafe", "bank"),
    ("the cafe is a bit further up from the bank", "cafe", "bank"),
    ("a bit further down from the church theres a pub", "pub", "church"),
    ("the pub is just up from the station", "pub", "station"),
    ("the kiosk is further along from the bank", "kiosk", "bank"),
    ("car park behind the church, im in it", "car park", "church"),
])
def test_further_up_from_is_near(nlp, typed_names, text, a, b):
    g = parse_description(text, nlp, names=typed_names).graph
    assert _near(g, a, b), (g.labels, g.edges)


def test_a_name_and_its_kind_apart_by_commas_are_one_object(nlp):
    names = NameVocabulary(["Centre d'Interpretació de l'Aigua i el Medi (CIAM)"],
                           common=["water interpretation centre", "bus stop"])
    g = parse_description("Near the CIAM, the water interpretation centre, about 50 m west "
                          "of me", nlp, names=names).graph
    check(g, objects=["CIAM water interpretation centre"],
          absent=["CIAM", "water interpretation centre"],
          rel=[("CIAM water interpretation centre", "near")],
          dist={"CIAM water interpretation centre": 50.0})


# --- parser10: appositions with "one", names said after, fillers, chat, German kinds ----

PARSER10 = [
    # the leftovers of parser9
    ("the pharmacy, the big one, is north of me",
     dict(objects=["pharmacy"], absent=["big one", "one"], rel=[("pharmacy", "north")])),
    ("theres a pub, the old one, north of me", dict(rel=[("pub", "north")], absent=["one"])),
    ("im next to the pharmacy, the big one", dict(rel=[("pharmacy", "near")])),
    ("Spar, the little supermarket, is next to me",
     dict(objects=["Spar supermarket"], absent=["supermarket"],
          rel=[("Spar supermarket", "near")])),
    ("Billa, the supermarket, is north of me",
     dict(objects=["Billa supermarket"], absent=["supermarket", "Billa"],
          rel=[("Billa supermarket", "north")])),
    ("Here, the bank, is north", dict(rel=[("bank", "north")], absent=["Here bank"])),
    ("there's a pub on the corner. it's called The Crown",
     dict(objects=["Crown pub"], absent=["pub", "Crown"], rel=[("Crown pub", "near")])),
    ("there's a pub on the corner, it's called The Crown",
     dict(objects=["Crown pub"], absent=["pub", "Crown"])),
    ("there's a bakery near the church. i think it's called Anker",
     dict(objects=["Anker bakery", "church"], absent=["Anker"])),
    ("there's a bar next to the bank. it's called The Local",
     dict(objects=["Local bar", "bank"], absent=["Local bank", "Local"])),
    ("theres a cafe, called Bean There",
     dict(objects=["Bean There cafe"], absent=["Bean", "cafe"])),
    ("theres a cafe, i think it's called Bean There, next to the bank",
     dict(objects=["Bean There cafe", "bank"], absent=["cafe"])),
    ("next to me there's a bench and a bin", dict(rel=[("bench", "near"), ("bin", "near")])),
    # hedges and fillers
    ("theres like a park", dict(rel=[("park", "near")], absent=["like"])),
    ("theres sort of a square", dict(rel=[("square", "near")])),
    ("there's kinda a bakery opposite me", dict(rel=[("bakery", "near")])),
    ("i guess the bank is north of me", dict(rel=[("bank", "north")])),
    ("the cafe is kind of north of me", dict(rel=[("cafe", "north")])),
    ("i think its called Blue Door", dict(objects=["Blue Door"], absent=["called Blue Door"])),
    # hurried writers: stretched letters, chat, "+", "&", "@", glued units, "opp.", "?"
    ("sooo close to the church", dict(rel=[("church", "near")], absent=["sooo", "soo"])),
    ("im soooo lost near the school", dict(rel=[("school", "near")], absent=["soo"])),
    ("theres a goood bakery north of me", dict(absent=["goood bakery"])),
    ("the bank is riiight next to me", dict(rel=[("bank", "near")], dist={"bank": 10.0})),
    ("im by the church lol", dict(rel=[("church", "near")], absent=["church lol"])),
    ("lol the bank is north of me", dict(rel=[("bank", "north")], absent=["lol"])),
    ("haha theres a cafe next to me", dict(rel=[("cafe", "near")], absent=["haha"])),
    ("im at the bus stop 😂 theres a bakery opposite",
     dict(rel=[("bus stop", "near"), ("bakery", "near")])),
    ("theres a cafe next to me :)", dict(rel=[("cafe", "near")])),
    ("a bank + a cafe next to me", dict(rel=[("bank", "near"), ("cafe", "near")])),
    ("theres a bench + bin next to me", dict(rel=[("bench", "near"), ("bin", "near")])),
    ("cafe & bakery north of me", dict(rel=[("cafe", "north"), ("bakery", "north")])),
    ("im @ the bus stop", dict(rel=[("bus stop", "near")])),
    ("the bank is 20mtrs north", dict(rel=[("bank", "north")], dist={"bank": 20.0})),
    ("cafe 50mtr south", dict(rel=[("cafe", "south")], dist={"cafe": 50.0})),
    ("the church is 2 mins walk north", dict(rel=[("church", "north")])),
    ("theres a cafe opp. me", dict(rel=[("cafe", "near")])),
    ("im outside the bakery!! theres a bank opposite",
     dict(rel=[("bakery", "near"), ("bank", "near")])),
    ("is that the cafe? its north of me",
     dict(rel=[("cafe", "north")], not_rel=[("cafe", "south")])),
    ("theres a cafe. its north of me", dict(rel=[("cafe", "north")])),
    ("its entrance is north of me", dict(rel=[("entrance", "north")])),
    ("the kiosk thing next to the bank", dict(objects=["kiosk"], absent=["kiosk thing"])),
    ("theres a bus stop thingy near me", dict(rel=[("bus stop", "near")])),
    ("the cafe is just ther", dict(objects=["cafe"], absent=["ther"])),
    ("im at the church n theres a school opposite",
     dict(rel=[("church", "near"), ("school", "near")])),
    ("the bank is abt 30m nth", dict(rel=[("bank", "north")], dist={"bank": 30.0})),
]


@pytest.mark.parametrize(("text", "want"), PARSER10)
def test_one_appositions_names_after_fillers_and_chat(nlp, typed_names, text, want):
    check(parse_description(text, nlp, names=typed_names).graph, **want)


@pytest.mark.parametrize(("text", "a", "b"), [
    ("theres a cafe, i think it's called Bean There, next to the bank",
     "Bean There cafe", "bank"),
    ("there's a bakery near the church. i think it's called Anker", "Anker bakery", "church"),
    ("the kiosk thing next to the bank", "kiosk", "bank"),
    ("opp. the church theres a pub", "pub", "church"),
])
def test_a_name_or_filler_keeps_what_placed_the_thing(nlp, typed_names, text, a, b):
    g = parse_description(text, nlp, names=typed_names).graph
    assert _near(g, a, b), (g.labels, g.edges)


@pytest.mark.parametrize(("text", "word", "kind"), [
    ("the apotheke is north of me", "apotheke", "pharmacy"),
    ("im at the bahnhof", "bahnhof", "station"),
    ("the kirche is across the road", "kirche", "church"),
    ("theres a bäckerei next to me", "bäckerei", None),
    ("a Stadtkirche north of me", "Stadtkirche", "church"),
])
def test_a_german_kind_word_reaches_matching_as_its_label(nlp, typed_names, text, word, kind):
    # the parse keeps the word as the object's label, placed; the map's kind words
    # (gotpr.labels.kindwords) then read the English kind it says
    from gotpr.labels.kindwords import name_kind
    from gotpr.labels.normalize import normalize_label

    g = parse_description(text, nlp, names=typed_names).graph
    labels = [lab.casefold() for lab in g.labels]
    assert word.casefold() in labels, g.labels
    node = labels.index(word.casefold())
    assert any(node in (s, d) for s, d, _ in g.edges), g.edges
    if kind is not None:
        assert name_kind(normalize_label(g.labels[node])) == kind


@pytest.mark.parametrize(("text", "kind"), [
    ("the pharmacy, the big one, is north of me", "pharmacy"),
    ("theres a pub, the old one, north of me", "pub"),
    ("im next to the pharmacy, the big one", "pharmacy"),
    ("im at the bank, the old one, a cafe north of me", "bank"),
])
def test_the_big_one_is_the_same_thing(nlp, typed_names, text, kind):
    g = parse_description(text, nlp, names=typed_names).graph
    assert [lab.casefold() for lab in g.labels].count(kind) == 1, g.labels


@pytest.mark.parametrize("text", [
    "There's a church with a car park to its north.",
    "the bank is on its east side",
])
def test_its_after_a_preposition_is_the_possessive(nlp, typed_names, text):
    from gotpr.text.parse.normalise import normalise_text

    assert "it's" not in normalise_text(text, typed_names)
