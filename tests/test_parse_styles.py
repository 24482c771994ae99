"""The parser on writing styles the earlier probes did not cover (parser11): dictation
(no punctuation, numbers as words), units and approximations, non-native English, chatty
asides, dashes and colons before a name, relative clauses, questions, lists with "plus",
"&" and "+", and German or Catalan words mixed in (real spaCy model).

Each case states the reading a careful person gives (see ``check`` in
tests/test_parse_probes.py): ``objects`` that are nodes, ``rel`` edges to the speaker,
``dist`` metres from the speaker, ``absent`` labels that are no node. Cases the parser
still misreads are marked ``xfail`` with why (docs/results.md, issue 21, parser11)."""

from __future__ import annotations

import pytest
from test_parse_probes import _near, check

from gotpr.text.parse import NameVocabulary, load_nlp, parse_description


@pytest.fixture(scope="module")
def nlp():
    return load_nlp()


@pytest.fixture(scope="module")
def names():
    from gotpr.retrieval.vocabulary import english_words

    return NameVocabulary(
        ["Pfarrkirche St. Veit", "Steiner Tor", "Obere Landstraße", "Kauppatori", "Esplanadi",
         "Stockmann", "Avinguda Meritxell", "Sant Esteve", "Städtle",
         "Kunstmuseum Liechtenstein", "Markgräfliches Opernhaus", "Maximilianstraße",
         "Hofgarten", "Apotheke zum Löwen", "St Mary's", "Rathaus", "Billa", "Spar",
         "Aleksanterinkatu"],
        common=["bus stop", "tram stop", "cafe", "bank", "church", "bakery", "pharmacy",
                "station", "street", "road", "pub", "school", "restaurant", "supermarket",
                "car park", "park", "kiosk", "post office", "hotel", "town hall", "square",
                "bridge", "river", "fountain", "bench", "museum", "shop", "gate", "castle"],
        english=english_words())


def _xf(why: str):
    return pytest.mark.xfail(reason=why, strict=True)


#: Read so (the thing placed by the direction), the one dev row of the form (an-m06) moved
#: from 3 m to 49 m: the locator's "near" plus the distance found it, the direction from
#: a large building's centre did not; left as "near" with the distance.
NEAR_THEN_FAR = "the direction after 'Near X,' is left unread (see the comment above)"

STYLES = [
    # voice dictation: no punctuation, numbers as words
    ("im standing about fifty metres south of the church theres a bakery next to me",
     dict(me=[("church", "south")], rel=[("bakery", "near")], dist={"church": 50.0})),
    ("the bus stop is a couple hundred meters north of me",
     dict(rel=[("bus stop", "north")], dist={"bus stop": 200.0})),
    ("its a five minutes walk to the station", dict(dist={"station": 400.0})),
    ("theres a pharmacy maybe twenty meters to my left and the church is behind me",
     dict(rel=[("pharmacy", "near"), ("church", "near")], dist={"pharmacy": 20.0})),
    ("the river is about a hundred metres east",
     dict(rel=[("river", "east")], dist={"river": 100.0})),
    ("the town hall is two hundred metres north",
     dict(rel=[("town hall", "north")], dist={"town hall": 200.0})),
    ("a bakery about ten meters away from me",
     dict(rel=[("bakery", "near")], dist={"bakery": 10.0})),
    ("fifty metres north theres a church", dict(rel=[("church", "north")],
                                                dist={"church": 50.0})),
    ("theres a bakery twenty metres to the south and a bank thirty metres east",
     dict(rel=[("bakery", "south"), ("bank", "east")], dist={"bakery": 20.0, "bank": 30.0})),
    ("about a hundred and fifty metres west is the river",
     dict(rel=[("river", "west")], dist={"river": 150.0})),
    ("the bus stop is half a kilometre north",
     dict(rel=[("bus stop", "north")], dist={"bus stop": 500.0})),
    ("im near the steiner tor the gate its like thirty metres west of me",
     dict(objects=["Steiner Tor gate"], absent=["gate", "Steiner Tor"],
          rel=[("Steiner Tor gate", "west")], dist={"Steiner Tor gate": 30.0})),
    # units and approximations
    ("cafe ~50m n", dict(rel=[("cafe", "north")], dist={"cafe": 50.0})),
    ("bus stop <100 m south", dict(rel=[("bus stop", "south")], dist={"bus stop": 100.0})),
    ("the church is 50-100m east of me", dict(rel=[("church", "east")],
                                              dist={"church": 100.0})),
    ("the park is about 30 yards west", dict(rel=[("park", "west")], dist={"park": 27.0})),
    ("the museum is 150 ft north of me", dict(rel=[("museum", "north")],
                                              dist={"museum": 45.0})),
    ("station two blocks north", dict(rel=[("station", "north")], dist={"station": 200.0})),
    ("5 min walk to the station", dict(objects=["station"], dist={"station": 400.0})),
    ("its about 5 min walk to the station from here", dict(dist={"station": 400.0})),
    ("the bank is approx. 40 m to the south", dict(rel=[("bank", "south")],
                                                   dist={"bank": 40.0})),
    ("pharmacy ca. 20m east", dict(objects=["pharmacy"], absent=["pharmacy ca"],
                                   rel=[("pharmacy", "east")], dist={"pharmacy": 20.0})),
    ("the school is c. 60 m south", dict(absent=["c."], rel=[("school", "south")],
                                         dist={"school": 60.0})),
    ("the park is appr. 100 m west", dict(absent=["appr"], rel=[("park", "west")],
                                          dist={"park": 100.0})),
    ("cafe c 30m north", dict(objects=["cafe"], rel=[("cafe", "north")],
                              dist={"cafe": 30.0})),
    ("kiosk 10-15m w", dict(rel=[("kiosk", "west")], dist={"kiosk": 15.0})),
    ("the church is at 50 m from me", dict(dist={"church": 50.0})),
    ("the station is at 100 meters from me", dict(dist={"station": 100.0})),
    # non-native English
    ("I am stand near of the church", dict(rel=[("church", "near")])),
    ("there is one cafe at my left", dict(rel=[("cafe", "near")], absent=["one"])),
    ("I am in front of the museum, at my right side is a bank",
     dict(rel=[("museum", "near"), ("bank", "near")])),
    ("the bakery is in my north", dict(rel=[("bakery", "north")])),
    ("there is a big church in the direction north from me", dict(rel=[("church", "north")])),
    ("i am between of the bank and the post office",
     dict(rel=[("bank", "near"), ("post office", "near")])),
    # chatty and emphatic
    ("the cafe is so close", dict(rel=[("cafe", "near")])),
    ("the cafe is close", dict(rel=[("cafe", "near")])),
    ("omg the church is sooo close", dict(rel=[("church", "near")], absent=["omg"])),
    ("the church is so so close", dict(rel=[("church", "near")])),
    ("omg right next to the church", dict(rel=[("church", "near")], absent=["omg"])),
    ("the bakery is literally right there", dict(rel=[("bakery", "near")])),
    ("the bank is like super close to me", dict(rel=[("bank", "near")])),
    ("ok so the church is north of me", dict(rel=[("church", "north")])),
    ("hmm i think the park is to the east", dict(rel=[("park", "east")], absent=["hmm"])),
    ("ugh the bus stop is far, like 300 m east",
     dict(rel=[("bus stop", "east")], dist={"bus stop": 300.0})),
    ("wow the castle is huge and its north of me", dict(rel=[("castle", "north")])),
    ("theres a cafe on my left hand side", dict(rel=[("cafe", "near")],
                                                absent=["hand side"])),
    ("a pharmacy is on my right-hand side", dict(rel=[("pharmacy", "near")],
                                                 absent=["hand side"])),
    ("there is a bus stop at the distance of 50 meters", dict(dist={"bus stop": 50.0})),
    ("the park is a stones throw away", dict(rel=[("park", "near")], absent=["stones"])),
    ("the bakery is a stone's throw from the church", dict(absent=["stone", "throw"])),
    # a side, a colon or a dash, then what lies there
    ("the church: north, about 80 m", dict(rel=[("church", "north")],
                                           dist={"church": 80.0})),
    ("cafe (about 30m north)", dict(rel=[("cafe", "north")], dist={"cafe": 30.0})),
    ("to my left: a bank and a cafe", dict(rel=[("bank", "near"), ("cafe", "near")])),
    ("behind me: the church", dict(rel=[("church", "near")])),
    ("to my right: a cafe", dict(rel=[("cafe", "near")])),
    ("north - a bakery", dict(rel=[("bakery", "north")])),
    ("on my right - a pharmacy", dict(rel=[("pharmacy", "near")])),
    # a kind, then its name after a dash, a colon or a comma: one thing
    ("a church - St Mary's - is north of me",
     dict(objects=["St Mary's church"], absent=["church", "St Mary's"],
          rel=[("St Mary's church", "north")])),
    ("a church, St Mary's, is north of me",
     dict(objects=["St Mary's church"], absent=["church"],
          rel=[("St Mary's church", "north")])),
    ("the supermarket - Billa - is opposite",
     dict(objects=["Billa supermarket"], absent=["supermarket", "Billa"],
          rel=[("Billa supermarket", "near")])),
    ("supermarket: Billa, 30 m south",
     dict(objects=["Billa supermarket"], absent=["supermarket"],
          rel=[("Billa supermarket", "south")], dist={"Billa supermarket": 30.0})),
    ("the big square – Kauppatori – is east of me",
     dict(objects=["Kauppatori square"], absent=["square"],
          rel=[("Kauppatori square", "east")])),
    ("the museum: Kunstmuseum Liechtenstein, north of me",
     dict(absent=["museum"], rel=[("Kunstmuseum Liechtenstein museum", "north")])),
    # which thing a distance after a comma belongs to
    ("Near the church, 50 m west of me is a bakery",
     dict(rel=[("bakery", "west")], dist={"bakery": 50.0})),
    ("the cafe near the station, 30 m east of me",
     dict(rel=[("cafe", "east")], dist={"cafe": 30.0}, not_rel=[("station", "east")])),
    pytest.param("Near the Hofgarten, 50 m west of me",
                 dict(rel=[("Hofgarten", "west")], dist={"Hofgarten": 50.0}),
                 marks=_xf(NEAR_THEN_FAR)),
    pytest.param("next to the bank, about 20 m north of me",
                 dict(rel=[("bank", "north")], dist={"bank": 20.0}),
                 marks=_xf(NEAR_THEN_FAR)),
    # relative clauses
    ("the bakery that is across from the bus stop is north of me",
     dict(rel=[("bakery", "north")], not_rel=[("bus stop", "north")])),
    ("the church which is next to the school is 100 m south",
     dict(rel=[("church", "south")], dist={"church": 100.0}, not_rel=[("school", "south")])),
    ("im at the bakery which is opposite the bank",
     dict(rel=[("bakery", "near")], not_rel=[("bank", "near")])),
    ("the shop which sells bread is next to me",
     dict(rel=[("shop", "near")], absent=["bread"])),
    ("the shop that sells shoes is north", dict(rel=[("shop", "north")], absent=["shoes"])),
    ("the building that has a red roof is east",
     dict(rel=[("building", "east")], absent=["red roof"])),
    ("the bakery that I like is north", dict(rel=[("bakery", "north")])),
    ("i think that the bank is north", dict(rel=[("bank", "north")])),
    ("the street that runs along the river is north of me",
     dict(objects=["river"], rel=[("street", "north")])),
    ("the restaurant where we ate is east of me", dict(rel=[("restaurant", "east")])),
    # questions
    ("is that the town hall? im just south of it", dict(me=[("town hall", "south")])),
    ("is this the Rathaus? its right in front of me", dict(rel=[("Rathaus", "near")])),
    ("where is the station? i see a church north of me", dict(rel=[("church", "north")])),
    # lists with "plus", "&" and "+"
    ("a bakery plus a cafe north of me", dict(rel=[("bakery", "north"), ("cafe", "north")])),
    ("bank & pharmacy to the south", dict(rel=[("bank", "south"), ("pharmacy", "south")])),
    ("cafe + bakery + bank all north",
     dict(rel=[("cafe", "north"), ("bakery", "north"), ("bank", "north")])),
    ("a school, a church plus a park to the east",
     dict(rel=[("school", "east"), ("church", "east"), ("park", "east")])),
    # German and Catalan words mixed in
    ("die Kirche is north of me", dict(rel=[("Kirche", "north")], absent=["die Kirche"])),
    ("im at the platz, the kirche is east", dict(rel=[("platz", "near"), ("kirche", "east")])),
    ("im at the plaça, the església is north", dict(rel=[("església", "north")])),
    ("the bank ist north", dict(rel=[("bank", "north")])),
    ("the cafe is gegenüber", dict(rel=[("cafe", "near")], absent=["gegenüber"])),
    ("the bakery is neben me", dict(rel=[("bakery", "near")], absent=["neben"])),
    ("the kiosk is links", dict(rel=[("kiosk", "near")], absent=["links"])),
    ("the church is rechts von mir", dict(rel=[("church", "near")],
                                          absent=["rechts von mir"])),
    ("the station is nördlich", dict(rel=[("station", "north")], absent=["nördlich"])),
    ("the bank is westlich von mir", dict(rel=[("bank", "west")])),
]


@pytest.mark.parametrize(("text", "want"), STYLES)
def test_new_writing_styles(nlp, names, text, want):
    g = parse_description(text, nlp, names=names).graph
    # ``me``: the speaker's own place said of a thing ("I'm 50 m south of the church")
    mine = {(g.labels[d].casefold(), r) for s, d, r in g.edges if s == g.observer}
    for lab, relation in want.pop("me", ()):
        assert (lab.casefold(), relation) in mine, (lab, relation, sorted(mine))
    check(g, **want)


@pytest.mark.parametrize(("text", "a", "b"), [
    ("Near the church, 50 m west of me is a bakery", "bakery", "church"),
    ("the bakery is a stone's throw from the church", "bakery", "church"),
    ("the bakery that is across from the bus stop is north of me", "bakery", "bus stop"),
    ("the church which is next to the school is 100 m south", "church", "school"),
    ("the Bäckerei is next to the Apotheke", "Bäckerei", "Apotheke"),
    ("im at the cafe that is opposite the bank", "cafe", "bank"),
    ("the street that runs along the river is north of me", "street", "river"),
])
def test_what_a_clause_ties_together(nlp, names, text, a, b):
    g = parse_description(text, nlp, names=names).graph
    assert _near(g, a, b), (g.labels, g.edges)


#: parser12: a clause describing a place that ends at the place's direction (no "is"), a
#: thing asked about in a question ("whats that building ...? looks like a museum"), and
#: dictation with no stop before "its" and a distance or direction.
CLAUSES_QUESTIONS_DICTATION = [
    # the clause says what the place is for; the direction after it is the place's
    ("there is a park where the kids play east of me",
     dict(rel=[("park", "east")], absent=["kids"])),
    ("a square where people sit south of me", dict(rel=[("square", "south")], absent=["people"])),
    ("the cafe where we had lunch north of me", dict(rel=[("cafe", "north")], absent=["lunch"])),
    ("theres a church which we visited west of me", dict(rel=[("church", "west")])),
    ("a bakery that we like just north of me", dict(rel=[("bakery", "north")])),
    ("the museum which i saw yesterday east of me",
     dict(rel=[("museum", "east")], absent=["yesterday"])),
    ("a fountain where the pigeons gather south of me near the Städtle",
     dict(rel=[("fountain", "south")], absent=["pigeons"])),
    ("the hotel where we stayed north of me and a bank south of me",
     dict(rel=[("hotel", "north"), ("bank", "south")])),
    ("a shop that sells bread due west of me", dict(rel=[("shop", "west")], absent=["bread"])),
    ("i think that the kids play north of me", dict(not_rel=[("think", "north")])),
    # the same clause ended by a comma
    ("im at the park where the kids play, the Hofgarten is north of me",
     dict(rel=[("park", "near"), ("Hofgarten", "north")], absent=["kids"])),
    ("a shop that sells bread, 20 m north", dict(rel=[("shop", "north")], absent=["bread"],
                                                 dist={"shop": 20.0})),
    ("the cafe where we had lunch, north of me",
     dict(rel=[("cafe", "north")], absent=["lunch"])),
    ("the street that runs along the river, a cafe north",
     dict(objects=["street", "river"], rel=[("cafe", "north")])),
    # a thing asked about is a thing there; "looks like a museum" names its kind
    ("whats that building north of me? looks like a museum",
     dict(rel=[("museum", "north")], absent=["building"])),
    ("what's that building east of me? it looks like a church",
     dict(rel=[("church", "east")], absent=["building"])),
    ("what is that tower south of me", dict(rel=[("tower", "south")])),
    ("whats that big building west of me? looks like a hotel",
     dict(rel=[("hotel", "west")], absent=["building"])),
    ("what is this place north of me? looks like a school",
     dict(rel=[("school", "north")], absent=["place"])),
    ("whats that building north of me?", dict(rel=[("building", "north")])),
    ("the big building east of me looks like a school",
     dict(rel=[("school", "east")], absent=["building"])),
    ("what's that church east of me? the Sant Esteve maybe",
     dict(objects=["Sant Esteve"], rel=[("church", "east")])),
    # dictation: "its" with no stop before it opens a clause saying how far or which way
    ("im by the kauppatori the square its about fifty metres south",
     dict(objects=["Kauppatori square"], absent=["square"],
          rel=[("Kauppatori square", "south")], dist={"Kauppatori square": 50.0})),
    ("theres a bakery its like twenty metres east of me",
     dict(rel=[("bakery", "east")], dist={"bakery": 20.0})),
    ("the church its maybe a hundred metres north",
     dict(rel=[("church", "north")], dist={"church": 100.0})),
    ("im on the Obere Landstraße its like ten metres north of me",
     dict(rel=[("Obere Landstraße", "north")], dist={"Obere Landstraße": 10.0})),
    ("the Markgräfliches Opernhaus its about eighty metres west",
     dict(rel=[("Markgräfliches Opernhaus", "west")],
          dist={"Markgräfliches Opernhaus": 80.0})),
    ("there is a pharmacy its south of me and a bank its north of me",
     dict(rel=[("pharmacy", "south"), ("bank", "north")], not_rel=[("pharmacy", "north")])),
    ("the fountain its right in front of me", dict(rel=[("fountain", "near")])),
    ("i think its north of me", dict(absent=["think"])),
]


@pytest.mark.parametrize(("text", "want"), CLAUSES_QUESTIONS_DICTATION)
def test_clauses_questions_and_dictation(nlp, names, text, want):
    check(parse_description(text, nlp, names=names).graph, **want)
