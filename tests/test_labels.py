"""Label vectors from the packaged sentence model, and lexical name matching."""

from __future__ import annotations

import os

import numpy as np
import pyarrow.parquet as pq
import pytest

from gotpr.labels import lexical as LX
from gotpr.labels import lexicon as X
from gotpr.labels import normalize as N
from gotpr.labels import sentence_model as S
from gotpr.labels import vectors as V
from gotpr.labels.lexical import LEXICAL_GATE, lexical_similarity
from gotpr.labels.normalize import normalize_label
from gotpr.labels.similarity import Similarity, bracket_aliases
from gotpr.labels.vectors import LabelVectors

NAME_VARIANTS = [
    ("Karl-Wilhelm-Straße", "Karl Wilhelm Strasse"),
    ("St. Mary's", "Saint Mary"),
    ("the Sparkasse branch", "Sparkasse"),
    ("Café Müller", "cafe mueller"),
    ("Hauptstr.", "Hauptstraße"),
    ("Sparkasse", "Sparkasse Karlsruhe"),
    ("McDonald's", "McDonalds"),
]
UNRELATED_NAME = "Volksbank Rheinstetten"


@pytest.fixture(scope="module")
def counting_encoder():
    """The pipeline's encoder of the real model, counting the texts it is given."""
    from gotpr.labels.minilm import load_minilm

    model = load_minilm()
    calls: list[list[str]] = []

    def encode(texts):
        calls.append(list(texts))
        return model.encode(texts)

    encode.calls = calls
    return encode


@pytest.fixture(scope="module")
def vecs(counting_encoder) -> LabelVectors:
    return LabelVectors(None, encoder=counting_encoder)


@pytest.mark.slow  # loads sentence-transformers and torch
def test_model_loads_from_package_offline():
    path = S.model_path()
    assert (path / "model.safetensors").is_file()
    model = S.load_sentence_model()  # the sentence-transformers reference
    assert os.environ["HF_HUB_OFFLINE"] == "1"
    assert model.encode(['x']).shape[1] == V.DIM


def test_default_encoder_is_the_numpy_model(monkeypatch):
    texts = [N.normalize_label("bus stop"), N.normalize_label("Café Müller")]
    want = S.load_sentence_model().encode(texts, normalize_embeddings=True)

    def refuse():
        raise AssertionError("the pipeline must not encode through sentence-transformers")

    monkeypatch.setattr(S, "load_sentence_model", refuse)
    vectors = LabelVectors()
    got = vectors.vectors(["bus stop", "Café Müller"])
    assert vectors.n_encoded == 2 and np.abs(got - want).max() < 1e-5


@pytest.mark.parametrize(
    ("label", "expected"),
    [
        ("Karl-Wilhelm-Straße", "karl wilhelm street"),
        ("Karl Wilhelm Strasse", "karl wilhelm street"),
        ("St. Mary's", "saint mary"),
        ("Saint Mary", "saint mary"),
        ("Main St.", "main street"),
        ("the Sparkasse branch", "sparkasse"),
        ("Hauptstr.", "haupt street"),
        ("  ÉCOLE  Élémentaire ", "ecole elementaire"),
        ("fast_food", "fast food"),
        ("Queen St W", "queen street west"),
        ("Queen\u2019s Park Cres. E.", "queen park crescent east"),
        ("Curtin Pl", "curtin place"),
        ("Königstraße", "konig street"),
        ("Dr. Who", "dr who"),  # a leading "Dr" is no drive
        ("a bar to the w", "bar to the w"),  # a lone compass letter is no street's
        ("the", "the"),
        ("", ""),
    ],
)
def test_normalize_label(label, expected):
    assert normalize_label(label) == expected


def test_vectors_shape_dtype_norm(vecs):
    out = vecs.vectors(["pharmacy", "church", "pharmacy"])
    assert out.shape == (3, V.DIM)
    assert out.dtype == np.float32
    np.testing.assert_allclose(np.linalg.norm(out, axis=1), 1.0, atol=1e-5)
    np.testing.assert_array_equal(out[0], out[2])
    assert vecs.vectors([]).shape == (0, V.DIM)


@pytest.mark.parametrize(
    ("query", "near", "far"),
    [("car park", "parking", "church"), ("coffee shop", "cafe", "school")],
)
def test_semantic_neighbours(vecs, query, near, far):
    sim = vecs.semantic_similarity([query], [near, far])[0]
    assert sim[0] > sim[1] + 0.1
    combined = Similarity(vecs)([query], [near, far])[0]
    assert combined[0] > combined[1]


@pytest.mark.parametrize(("a", "b"), NAME_VARIANTS)
def test_name_variants_match(vecs, a, b):
    sim = Similarity(vecs)([a], [b, UNRELATED_NAME])[0]
    assert sim[0] >= LEXICAL_GATE
    assert sim[0] > sim[1] + 0.3


def test_lexical_signal_is_selective():
    lex = lexical_similarity(
        ["Karl-Wilhelm-Straße", "St. Mary's", "bar", "street"],
        ["Kaiserstraße", "St. Paul's", "barber", "Karl-Wilhelm-Straße"],
    )
    assert np.all(np.diag(lex) < LEXICAL_GATE)
    assert lexical_similarity([], ["x"]).shape == (0, 1)
    assert lexical_similarity([""], ["x"])[0, 0] == 0.0


def test_cache_embeds_only_new_labels(tmp_path, counting_encoder):
    path = tmp_path / "vec" / "labels.parquet"
    first = LabelVectors(path, encoder=counting_encoder)
    a = first.vectors(["pharmacy", "bakery", "Bäckerei Schmidt"])
    assert first.n_encoded == 3
    again = first.vectors(["bakery", "pharmacy"])
    assert first.n_encoded == 3
    np.testing.assert_array_equal(again, a[[1, 0]])
    first.vectors(["pharmacy", "tram stop"])
    assert first.n_encoded == 4
    # A spelling variant with the same normalised text reuses its vector.
    first.vectors(["the Pharmacy"])
    assert first.n_encoded == 4

    reloaded = LabelVectors(path, encoder=counting_encoder)
    assert len(reloaded) == 5
    back = reloaded.vectors(["bakery", "pharmacy", "Bäckerei Schmidt"])
    np.testing.assert_array_equal(back, a[[1, 0, 2]])
    assert reloaded.n_encoded == 0

    table = pq.read_table(path)
    assert table.column_names == ["label", "text", "vector"]
    assert table.num_rows == 5
    assert not [p for p in path.parent.iterdir() if p.name != path.name]


def test_merge_from_takes_another_caches_vectors(tmp_path, counting_encoder):
    city = LabelVectors(tmp_path / "city.parquet", encoder=counting_encoder)
    want = city.vectors(["pharmacy", "tram stop"])
    train = LabelVectors(tmp_path / "train.parquet", encoder=counting_encoder)
    train.vectors(["pharmacy"])
    assert train.merge_from(tmp_path / "city.parquet") == 1  # only the label it lacked
    got = train.vectors(["tram stop", "pharmacy"])
    np.testing.assert_array_equal(got[0], want[1])  # the very vector of the other cache
    np.testing.assert_allclose(got[1], want[0], atol=1e-5)  # its own, embedded alone
    assert train.n_encoded == 1  # the merged label was not embedded again


def test_cache_write_is_atomic(tmp_path, monkeypatch, counting_encoder):
    path = tmp_path / "labels.parquet"
    LabelVectors(path, encoder=counting_encoder).vectors(["pharmacy"])
    before = path.read_bytes()

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(os, "replace", broken_replace)
    with pytest.raises(OSError, match="disk full"):
        LabelVectors(path, encoder=counting_encoder).vectors(["church"])
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["labels.parquet"]


def test_corrupt_cache_is_rebuilt(tmp_path, counting_encoder):
    path = tmp_path / "labels.parquet"
    path.write_bytes(b"not parquet")
    with pytest.warns(UserWarning, match="unreadable"):
        vecs = LabelVectors(path, encoder=counting_encoder)
    vecs.vectors(["pharmacy"])
    assert len(LabelVectors(path, encoder=counting_encoder)) == 1


def test_caches_of_two_writers_merge(tmp_path, counting_encoder):
    path = tmp_path / "labels.parquet"
    one = LabelVectors(path, encoder=counting_encoder)
    two = LabelVectors(path, encoder=counting_encoder)
    one.vectors(["pharmacy"])
    two.vectors(["church"])
    assert set(V.read_cache(path)) == {"pharmacy", "church"}


def test_term_lexicon_rows_are_the_computed_ones(tmp_path, monkeypatch):
    """Rows stored at build time equal what the first query would compute, to the bit."""
    terms = ["Cafe Sacher", "cafe", "bus stop", "St. Mary's church", "Sparkasse",
             "Sparkasse Karlsruhe", "bus stop", "Kaiserstrasse", "bakery", ""]
    norm = [N.normalize_label(t) for t in terms]
    path = tmp_path / X.TERM_LEXICAL_FILE
    path.write_bytes(X.TermLexicon.build(norm, chunk=3).to_bytes())
    lexicon = X.TermLexicon.load(path)
    assert lexicon.terms == norm
    for t in dict.fromkeys(norm):
        assert np.array_equal(lexicon.row(t), LX.lexical_similarity_normalized([t], norm)[0]), t
    assert lexicon.row("pharmacy") is None
    assert X.TermLexicon.load(tmp_path / "missing.npz") is None
    (tmp_path / "junk.npz").write_bytes(b"junk")
    assert X.TermLexicon.load(tmp_path / "junk.npz") is None
    vecs = V.LabelVectors(encoder=lambda texts: np.eye(len(texts), V.DIM, dtype=np.float32))
    with_rows = Similarity(vecs, terms)
    assert with_rows.use_lexicon(lexicon) and with_rows.lexicon is lexicon
    plain = Similarity(vecs, terms)
    query = ["the cafe", "Sparkasse", "a pharmacy", "bus stop"]
    assert np.array_equal(with_rows(query, terms), plain(query, terms))
    other = Similarity(vecs, terms[:-1])  # written for other terms: not used
    assert not other.use_lexicon(lexicon) and other.lexicon is None
    assert not plain.use_lexicon(None)
    monkeypatch.setattr(X.TermLexicon, "MAX_ROWS", 2)
    frequency = [1, 5, 9, 1, 2, 1, 9, 1, 1, 1]
    capped = X.TermLexicon.build(norm, frequency)
    assert capped.row("bus stop") is not None and capped.row("cafe") is not None
    assert capped.row("bakery") is None
    assert np.array_equal(capped.row("cafe"), lexicon.row("cafe"))


def test_a_name_is_matched_by_its_spelling_only(vecs):
    # Helsinki's map: "Pastor" and "Deliberi" are restaurants' names, "Kamppi Chapel" a
    # chapel's; "church" means the kind, and a name says nothing about what the place is.
    terms = ["church", "chapel", "Pastor", "Deliberi", "Kamppi Chapel", "restaurant"]
    is_name = [False, False, True, True, True, False]
    plain = Similarity(vecs, terms)
    assert plain(["church"], terms)[0][2] > 0.6  # the cosine alone: church ~ Pastor
    sim = Similarity(vecs, terms)
    sim.names_by_name(is_name)
    church, pastor, chapel = sim(["church", "Pastor", "the kamppi chapel"], terms)
    assert church[2] == church[3] == 0.0  # no semantic credit from a name
    # kinds as before (to float rounding: one text against three is another BLAS call)
    assert church[0] == 1.0 and church[1] == pytest.approx(plain(["church"], terms)[0][1], abs=1e-5)
    assert pastor[2] == 1.0 and chapel[4] >= LEXICAL_GATE  # a name by its spelling
    with pytest.raises(ValueError, match="is_name has"):
        sim.names_by_name([True])


def test_a_name_in_brackets_is_a_name_of_its_own(vecs):
    # Andorra's map: the water centre is "... del Madriu (CIAM)"; people say "the CIAM"
    terms = ["Centre d'Interpretació de l'Aigua i del Madriu (CIAM)", "Ciamar", "museum",
             "Parkhaus (B)"]
    sim = Similarity(vecs, terms)
    sim.names_by_name([True, True, False, True])
    ciam, centre, b = sim(["CIAM", "Centre d'Interpretació de l'Aigua i del Madriu", "B"],
                          terms)
    assert ciam[0] == 1.0 and ciam[1] < LEXICAL_GATE  # the part in brackets, spelt alone
    assert centre[0] >= 0.95  # and the name without it
    assert b[3] < LEXICAL_GATE  # one letter in brackets says too little
    assert bracket_aliases("Parkhaus (B)") == ["parkhaus"]
    assert bracket_aliases("Kamppi Chapel") == []


def test_a_term_is_a_name_only_where_no_object_calls_it_its_kind():
    import pandas as pd

    from gotpr.scene.citygraphs import CityGraphs

    cells = pd.DataFrame({"cell_id": [0], "lat": [60.0], "lon": [24.0], "split": ["train"]})
    nodes = pd.DataFrame({
        "cell_id": [0, 0, 0], "node_id": [0, 1, 2], "osm_type": ["node"] * 3,
        "osm_id": [1, 2, 3], "label": ["Deliberi", "Parking", "parking"],
        "name": ["Deliberi", "Parking", None], "east_m": [0.0, 5.0, 9.0],
        "north_m": [0.0, 5.0, 9.0]})
    edges = pd.DataFrame({"cell_id": [], "src": [], "dst": [], "relation": []})
    terms = pd.DataFrame({"osm_type": ["node"] * 4, "osm_id": [1, 1, 2, 3],
                          "term": ["Deliberi", "restaurant", "Parking", "parking"],
                          "kind": ["name", "class", "name", "class"]})
    city = CityGraphs.from_tables("t", cells, nodes, edges, terms)
    flags = dict(zip(city.terms, city.term_is_name.tolist(), strict=True))
    # "Parking" names one car park and is another's kind word: it stays a kind word
    assert flags == {"Deliberi": True, "Parking": False, "restaurant": False}


def test_a_label_naming_a_vehicle_never_matches_a_kind_for_another(vecs):
    from gotpr.labels.similarity import other_vehicles, vehicles

    assert vehicles("bike rack") == {"bicycle"} and vehicles("car park") == {"car"}
    assert vehicles("parking") == frozenset()
    terms = ["bicycle parking", "car park", "tram stop", "bus stop", "parking garage"]
    text = ["car park", "bus stop", "parking", "bike and car parking"]
    own = Similarity(vecs, terms)(text, terms)
    other = Similarity(vecs)(text, terms)  # no city labels: the same rule
    np.testing.assert_allclose(own, other, atol=1e-5)
    assert own[0, 0] == 0.0 and own[1, 2] == 0.0  # car park / bicycle, bus / tram stop
    assert own[0, 1] == 1.0 and own[1, 3] == 1.0
    # no vehicle named, or one of them the same: left to the model and the spelling
    assert own[2, 0] > 0.5 and own[0, 4] > 0.5
    assert own[3, 0] > 0.5 and own[3, 1] > 0.5
    mask = other_vehicles(["car park"], ["bike rack", "car wash", "parking"])
    assert mask.tolist() == [[True, False, False]]


def test_a_street_is_found_by_its_own_words(vecs):
    # Names of the Toronto and Sydney patches: "on Bay", "corner of Bay and Wellesley",
    # "on george" name streets whose type word (and compass tail) the text leaves out.
    terms = ["Bay Street", "The Bay Club", "1001 Bay", "Wellesley Street West",
             "George Street", "St George", "Park Street", "park", "Carrer del Cortals",
             "church"]
    is_name = [True, True, True, True, True, True, True, False, True, False]
    names = [i for i, flag in enumerate(is_name) if flag]
    from gotpr.retrieval.vocabulary import english_words

    plain = Similarity(vecs, terms)
    plain.forgive_names(names, english_words())
    bay = plain(["bay"], terms)[0]
    assert bay[0] < LEXICAL_GATE < bay[1]  # before: "bay" was the Bay Club, not Bay Street
    sim = Similarity(vecs, terms)
    sim.forgive_names(names, english_words())
    sim.street_cores(names)
    sim.names_by_name(is_name)
    rows = sim(["bay", "Wellesley St", "george", "goerge", "George Pl", "cortals", "park",
                "Bay Street"], terms)
    bay, wellesley, george, goerge, george_pl, cortals, park, exact = rows
    assert bay.argmax() == 0 and bay[0] == pytest.approx(0.95)
    assert wellesley.argmax() == 3 and wellesley[3] == pytest.approx(0.95)
    assert george.argmax() == 4 and george[4] > george[5]  # the street, not St George
    assert goerge.argmax() == 4 and goerge[4] >= 0.9  # a typo of a street's English word
    assert george_pl.argmax() == 4 and george_pl[4] == pytest.approx(0.9)  # another type
    assert cortals.argmax() == 8  # a leading type word and its particle
    assert park[7] == 1.0 and park[6] < 0.95  # a kind word stays the kind
    assert exact[0] == 1.0  # the full name still wins over its shortened forms


def _street_similarity(vecs, terms, is_name):
    """A :class:`Similarity` over ``terms`` set up as a city's (names by spelling, street
    cores, streets kept apart from the kind "street")."""
    from gotpr.retrieval.vocabulary import english_words

    names = [i for i, flag in enumerate(is_name) if flag]
    sim = Similarity(vecs, terms)
    sim.forgive_names(names, english_words())
    sim.street_cores(names)
    sim.names_by_name(is_name)
    sim.streets_apart(is_name)
    return sim


#: Street names of the Krems and Andorra dev maps (and of the target smoke's: "King's
#: Road"), and kinds.
KREMS_STREETS = ["Göglstraße", "Herzogstraße", "Obere Landstraße", "Untere Landstraße",
                 "Rabengasse", "Spitalgasse", "Kirchengasse", "Mühlbachgasse",
                 "Mühlbachstraße", "Dr. Josef Maria Eder Gasse", "Avinguda del Fener",
                 "Carrer Sant Salvador", "Carrer Callueta",
                 "King's Road", "Queen's Park", "St Georges Terrace"]
KREMS_KINDS = ["street", "lane", "main road", "park", "police station"]


def test_street_names_sharing_a_type_word_are_told_apart(vecs):
    # "Göglstraße" and "Herzogstraße" shared "straße" (0.86 lexically), "Obere" and
    # "Untere Landstraße" "landstraße", "Rosengasse" and "Rabengasse" all but two letters
    terms = KREMS_STREETS + KREMS_KINDS
    is_name = [True] * len(KREMS_STREETS) + [False] * len(KREMS_KINDS)
    sim = _street_similarity(vecs, terms, is_name)
    col = {t: i for i, t in enumerate(terms)}
    text = ["Göglstraße", "Obere Landstraße", "Rosengasse", "Mühlbachstraße", "Bay Street"]
    gogl, obere, rosen, muhlbach, bay = sim(text, terms)
    assert gogl[col["Göglstraße"]] == 1.0 and gogl[col["Herzogstraße"]] < LEXICAL_GATE
    assert obere[col["Obere Landstraße"]] == 1.0
    assert obere[col["Untere Landstraße"]] < LEXICAL_GATE
    assert rosen[col["Rabengasse"]] < LEXICAL_GATE
    # the map has Mühlbachstraße itself: Mühlbachgasse is another street
    assert muhlbach[col["Mühlbachstraße"]] == 1.0
    assert muhlbach[col["Mühlbachgasse"]] < LEXICAL_GATE
    assert max(bay[col[s]] for s in KREMS_STREETS) < LEXICAL_GATE
    # a type word alone is the kind, whichever language: "carrer" is a street
    for word in ("carrer", "street", "gasse"):
        row = sim([word], terms)[0]
        assert row[: len(KREMS_STREETS)].max() < LEXICAL_GATE, word
    assert sim(["carrer"], terms)[0][col["street"]] == pytest.approx(1.0)
    # lexically alone, as the map labels' own lexicon rows have it, they were alike
    assert lexical_similarity(["Göglstraße"], ["Herzogstraße"])[0, 0] >= LEXICAL_GATE


def test_a_street_said_in_other_words_is_still_that_street(vecs):
    terms = KREMS_STREETS + KREMS_KINDS
    is_name = [True] * len(KREMS_STREETS) + [False] * len(KREMS_KINDS)
    sim = _street_similarity(vecs, terms, is_name)
    col = {t: i for i, t in enumerate(terms)}
    said = {
        "Kirchgasse": "Kirchengasse",            # a typo of the core
        "Goglstrasse": "Göglstraße",              # spelt without accents
        "Spitalstraße": "Spitalgasse",            # another type word
        "Eder Gasse": "Dr. Josef Maria Eder Gasse",  # by the surname
        "Meritxell Avenue": None,                # no such street: nothing
        "Fener Avenue": "Avinguda del Fener",    # the type word in English
        "kings road": "King's Road",              # without the apostrophe
        "queens park": "Queen's Park",
        "st georges terrace": "St Georges Terrace",
        "St George's Terrace": "St Georges Terrace",
        "street sant salvador": "Carrer Sant Salvador",  # the leading type in English
    }
    rows = sim(list(said), terms)
    for (text, street), row in zip(said.items(), rows, strict=True):
        names = row[: len(KREMS_STREETS)]
        if street is None:
            assert names.max() < LEXICAL_GATE, text
            continue
        assert names.argmax() == col[street] and names.max() >= 0.9, (text, names.max())
        assert np.sort(names)[-2] < LEXICAL_GATE, text


def test_a_street_name_the_map_lacks_counts_less_as_a_street(vecs):
    terms = KREMS_STREETS + KREMS_KINDS
    is_name = [True] * len(KREMS_STREETS) + [False] * len(KREMS_KINDS)
    sim = _street_similarity(vecs, terms, is_name)
    plain = Similarity(vecs, terms)
    street = terms.index("street")
    # "Kaiserstraße": no street of Krems is called so; a kind said with a word before
    # it ("side street", "anothr st") stays a kind
    for text in ("Kaiserstraße", "Bay Street", "Wellesley St W"):
        got, alone = sim([text], terms)[0, street], plain([text], terms)[0, street]
        assert got == pytest.approx(Similarity.UNCONFIRMED_NAME_FACTOR * alone), text
    for text in ("side street", "anothr st", "a street", "quite st", "residntial st",
                 "main rd", "another road"):
        assert sim([text], terms)[0, street] == pytest.approx(plain([text], terms)[0, street])
    # written in lowercase, a street named by a word no descriptor counts the same as
    # the capitalised one ("kaiser st", "smith rd": hurried text)
    for text, kind in (("kaiser st", "street"), ("smith rd", "street")):
        col = terms.index(kind)
        got, alone = sim([text], terms)[0, col], plain([text], terms)[0, col]
        assert got == pytest.approx(Similarity.UNCONFIRMED_NAME_FACTOR * alone), text


def test_a_kind_said_as_its_building_is_that_kind(vecs):
    # Krems: the river police's building is mapped "police" / "police station" /
    # "building" beside its name, and the Danube is a "river"
    terms = ["Strompolizei und Schiffahrtsaufsicht", "police", "police station", "building",
             "river", "riverbank", "church"]
    sim = Similarity(vecs, terms)
    sim.names_by_name([True] + [False] * 6)
    river_police, building = sim(["river police building", "building"], terms)
    assert river_police.argmax() == 1 and river_police[1] > river_police[3]
    assert river_police[4] < 0.7  # the river police is no river
    assert building.argmax() == 3  # a building alone is a building


#: Names and kinds of the Liechtenstein, Helsinki and Krems dev maps (Vaduz's stream
#: Giessen beside the streets named after it, the hospital beside the bus stop Spital).
NAMED_KIND_NAMES = ["Giessen", "Giessenstrasse", "Giessenweg", "Landhaus am Giessen",
                    "Kaisaniemi Park", "Kaisaniemi", "Scandic Kaisaniemi", "Krems", "Krems KH",
                    "ÖRK Krems", "Bahnhof Krems", "Liechtensteinisches Landesspital", "Spital",
                    "Schloss Neudrossenfeld", "Schloßplatz", "Apotheke am Schlossberg"]
NAMED_KIND_KINDS = ["stream", "street", "river", "park", "car park", "hospital", "bus stop",
                    "castle", "church", "station"]


def _named_kind_similarity(vecs):
    terms = NAMED_KIND_NAMES + NAMED_KIND_KINDS
    is_name = [True] * len(NAMED_KIND_NAMES) + [False] * len(NAMED_KIND_KINDS)
    return terms, _street_similarity(vecs, terms, is_name)


def test_a_name_said_with_its_kind_is_that_name(vecs):
    terms, sim = _named_kind_similarity(vecs)
    col = {t: i for i, t in enumerate(terms)}
    stream, park, river, car_park, station = sim(
        ["giessen stream", "Kaisaniemi park", "Krems river", "car park", "krems station"],
        terms)
    # "stream" against "strasse" made the street the nearer name (0.92 to 0.88)
    assert stream.argmax() == col["Giessen"]
    assert stream[col["Giessenstrasse"]] < stream[col["Giessen"]]
    assert stream[col["stream"]] > LEXICAL_GATE  # the kind still counts
    assert park[col["Kaisaniemi Park"]] == 1.0  # a name holding the kind word
    # the town's name, a word of many names, is no name said with its kind: "krems
    # station" is a station, and none of the names holding "krems" is lifted
    assert station.argmax() == col["station"] and station[col["Krems"]] < 1.0
    assert river[col["Krems"]] < 1.0
    assert river[col["Krems KH"]] < LEXICAL_GATE and river[col["ÖRK Krems"]] < LEXICAL_GATE
    assert car_park.argmax() == col["car park"]  # a kind of the city is no name and kind
    plain = Similarity(vecs, terms)
    assert plain(["giessen stream"], terms)[0].argmax() == col["Giessenstrasse"]


def test_a_name_word_names_no_other_name_by_a_substring(vecs):
    terms, sim = _named_kind_similarity(vecs)
    col = {t: i for i, t in enumerate(terms)}
    plain = Similarity(vecs, terms)
    landesspital, spital, hospital = sim(["Landesspital", "Spital", "hospital"], terms)
    before = plain(["Landesspital", "hospital"], terms)
    assert before[0, col["Spital"]] > LEXICAL_GATE  # the bus stop inside the hospital's word
    assert before[1, col["Spital"]] > 0.9  # and inside the kind word
    assert landesspital[col["Spital"]] < LEXICAL_GATE
    assert hospital[col["Spital"]] < 0.9 and hospital.argmax() == col["hospital"]
    assert spital[col["Spital"]] == 1.0  # the name itself still is itself
    assert sim(["Giessen"], terms)[0, col["Giessen"]] == 1.0


def test_a_name_s_telling_word_names_it(vecs):
    # li-003 (Vaduz): "Near the Landesspital" is the hospital Liechtensteinisches
    # Landesspital; spelt against the whole long name the word stays under the gate
    terms, sim = _named_kind_similarity(vecs)
    col = {t: i for i, t in enumerate(terms)}
    plain = Similarity(vecs, terms)
    assert plain(["Landesspital"], terms)[0, col["Liechtensteinisches Landesspital"]] \
        < LEXICAL_GATE
    landesspital, giessen, hospital, neudrossenfeld = sim(
        ["Landesspital", "Giessen", "hospital", "Neudrossenfeld"], terms)
    assert landesspital.argmax() == col["Liechtensteinisches Landesspital"]
    assert landesspital[col["Liechtensteinisches Landesspital"]] >= 0.9
    assert landesspital[col["Spital"]] < LEXICAL_GATE  # still no name inside its word
    assert neudrossenfeld[col["Schloss Neudrossenfeld"]] >= 0.9
    # a word that is a map name itself names that one: the stream, not the hotel by it
    assert giessen[col["Giessen"]] == 1.0
    assert giessen[col["Landhaus am Giessen"]] < 0.9
    # a kind word is no name's telling part
    assert hospital.argmax() == col["hospital"]


def test_a_name_s_telling_word_names_it_in_a_built_city(krems_dev_built):
    # the Krems test city's two cafés, said by their family names alone
    from gotpr.labels.lexical import lexical_similarity
    from gotpr.retrieval.retriever import Retriever

    city = Retriever.open("krems_dev", krems_dev_built[0], need_model=False)
    terms = city.city.terms
    raimitz, hagmann = "Café Konditorei Raimitz", "Cafe Konditorei Hagmann"
    assert raimitz in terms and hagmann in terms
    spelt = lexical_similarity(["Raimitz", "Hagmann"], [raimitz, hagmann])
    assert spelt[0, 0] < LEXICAL_GATE and spelt[1, 1] < LEXICAL_GATE  # alone, under the gate
    rows = city.sim(["Raimitz", "Hagmann", "Konditorei"], terms)
    assert terms[int(rows[0].argmax())] == raimitz and rows[0].max() >= 0.9
    assert terms[int(rows[1].argmax())] == hagmann and rows[1].max() >= 0.9
    assert rows[0, terms.index(hagmann)] < LEXICAL_GATE  # the other café is not it
    # a word both names hold tells neither apart from the other
    assert abs(rows[2, terms.index(raimitz)] - rows[2, terms.index(hagmann)]) < 0.05


#: Names of the dev maps (Liechtenstein, Krems, Andorra, Helsinki, Bayreuth) that say
#: their kind in their own language, beside names that are named after a kind only.
KIND_WORD_NAMES = ["Evangelische Kirche", "Bahnhof Krems", "Schwimmbad Mühleholz",
                   "Riu Gran Valira", "Schloss Vaduz", "Rathaus Vaduz",
                   "Helsingin tuomiokirkko", "Iglesia de Sant Pere Màrtir",
                   "Pfarrkirche St. Veit", "Bahnhofstraße", "Schloss Apotheke",
                   "Am alten Bahnhof", "Schloss-Stieg", "Salaattiasema", "Kirchgasse"]
KIND_WORD_KINDS = ["building", "bus stop", "pharmacy", "street", "footway", "stream"]


def test_the_kind_a_name_says_in_its_language():
    from gotpr.labels.kindwords import name_kind

    said = {n: name_kind(normalize_label(n)) for n in KIND_WORD_NAMES}
    assert said == {
        "Evangelische Kirche": "church", "Bahnhof Krems": "station",
        "Schwimmbad Mühleholz": "swimming pool", "Riu Gran Valira": "river",
        "Schloss Vaduz": "castle", "Rathaus Vaduz": "town hall",
        "Helsingin tuomiokirkko": "cathedral", "Iglesia de Sant Pere Màrtir": "church",
        "Pfarrkirche St. Veit": "church",  # the "st" of a saint is no street
        "Bahnhofstraße": None, "Kirchgasse": None,  # streets named after a kind
        "Schloss Apotheke": "pharmacy",  # German says the kind last
        "Am alten Bahnhof": None, "Schloss-Stieg": None, "Salaattiasema": None,
    }
    # a name saying an English kind of the city says no other
    assert name_kind("wildschloss trail") is None
    assert name_kind("kaisaniemenpuisto city bike station", frozenset({"station"})) is None


def test_a_name_that_says_its_kind_is_credited_as_that_kind(vecs):
    terms = KIND_WORD_NAMES + KIND_WORD_KINDS
    is_name = [True] * len(KIND_WORD_NAMES) + [False] * len(KIND_WORD_KINDS)
    col = {t: i for i, t in enumerate(terms)}
    sim = _street_similarity(vecs, terms, is_name)
    texts = ["the church", "the station", "swimming pool", "river", "the castle",
             "town hall", "cathedral"]
    rows = sim(texts, terms)
    plain = Similarity(vecs, terms)
    plain.NAME_KIND_FACTOR = 0.0  # the same set-up without the kind words in names
    plain.street_cores([i for i, f in enumerate(is_name) if f])
    plain.names_by_name(is_name)
    plain.streets_apart(is_name)
    before = plain(texts, terms)
    own = {"the church": "Evangelische Kirche", "the station": "Bahnhof Krems",
           "swimming pool": "Schwimmbad Mühleholz", "river": "Riu Gran Valira",
           "the castle": "Schloss Vaduz", "town hall": "Rathaus Vaduz",
           "cathedral": "Helsingin tuomiokirkko"}
    factor = Similarity.NAME_KIND_FACTOR
    for i, text in enumerate(texts):
        j = col[own[text]]
        assert before[i, j] < LEXICAL_GATE  # a name was matched by its spelling only
        assert factor * 0.9 <= rows[i, j] <= factor + 1e-6, text  # less than a tag
    church = rows[0]
    assert church[col["Iglesia de Sant Pere Màrtir"]] >= factor * 0.9
    assert church[col["Pfarrkirche St. Veit"]] >= factor * 0.9
    assert church[col["Kirchgasse"]] == pytest.approx(before[0, col["Kirchgasse"]])
    for name in ("Bahnhofstraße", "Am alten Bahnhof", "Salaattiasema"):  # not lifted
        assert rows[1, col[name]] == pytest.approx(before[1, col[name]]), name
    apotheke = col["Schloss Apotheke"]  # a pharmacy, no castle
    assert rows[4, apotheke] < factor * 0.5  # "the castle" against "pharmacy"
    assert sim(["pharmacy"], terms)[0, apotheke] > plain(["pharmacy"], terms)[0, apotheke]
    # the name said itself is still the name
    assert sim(["Bahnhof Krems"], terms)[0].argmax() == col["Bahnhof Krems"]


def test_any_label_list_credits_the_kind_a_name_says(vecs):
    """A label list that is not the city's own (a cell's map graph, a caller's list)
    credits a name that says its kind as the city's own labels do: the own labels' rules
    only ever lower a score against the plain form."""
    terms = KIND_WORD_NAMES + KIND_WORD_KINDS
    is_name = [True] * len(KIND_WORD_NAMES) + [False] * len(KIND_WORD_KINDS)
    texts = ["the church", "town hall", "the castle", "pharmacy", "bus stop"]
    own = _street_similarity(vecs, terms, is_name)
    plain = Similarity(vecs)
    listed = plain(texts, terms)
    assert np.allclose(Similarity(vecs, terms)(texts, terms), listed, atol=1e-6, rtol=0)
    assert (own(texts, terms) <= listed + 1e-6).all()
    col = {t: i for i, t in enumerate(terms)}
    factor = Similarity.NAME_KIND_FACTOR
    for text, name in (("the church", "Evangelische Kirche"), ("town hall", "Rathaus Vaduz"),
                       ("the castle", "Schloss Vaduz"), ("pharmacy", "Schloss Apotheke")):
        i = texts.index(text)
        assert factor * 0.9 <= listed[i, col[name]] <= factor + 1e-6, text
    # a name that says no kind is not lifted: "bus stop" is not "Bahnhof Krems"'s kind
    plain.NAME_KIND_FACTOR = 0.0
    off = plain(texts, terms)
    for name in ("Bahnhofstraße", "Am alten Bahnhof", "Salaattiasema", "Kirchgasse"):
        assert np.allclose(listed[:, col[name]], off[:, col[name]]), name


#: Kinds of the dev maps whose one word holds a shorter kind word, beside the shorter
#: kinds themselves and a name holding a word ("Kreissparkasse").
INNER_WORD_KINDS = ["playground", "substation", "greenhouse", "station", "house", "grass"]
INNER_WORD_NAMES = ["Kreissparkasse"]


@pytest.mark.slow  # loads sentence-transformers and torch
def test_a_word_inside_a_kinds_compound_is_no_spelling_of_it(vecs):
    terms = INNER_WORD_NAMES + INNER_WORD_KINDS
    is_name = [True] * len(INNER_WORD_NAMES) + [False] * len(INNER_WORD_KINDS)
    col = {t: i for i, t in enumerate(terms)}
    plain = _street_similarity(vecs, terms, is_name)
    plain.KINDS_BY_INNER_WORD = False  # the rule before labelgen
    sim = _street_similarity(vecs, terms, is_name)
    sim.KINDS_BY_INNER_WORD = True
    words = ["ground", "grounds", "station", "house", "houses", "sparkasse"]
    before = dict(zip(words, plain(words, terms), strict=True))
    after = dict(zip(words, sim(words, terms), strict=True))
    # by the substring alone, "ground" was as like "playground" as a real match
    assert before["ground"][col["playground"]] >= 0.9
    assert before["station"][col["substation"]] > LEXICAL_GATE
    for word, kind in [("ground", "playground"), ("grounds", "playground"),
                       ("station", "substation"), ("house", "greenhouse")]:
        assert after[word][col[kind]] < LEXICAL_GATE, (word, kind)
    assert after["station"][col["station"]] == 1.0  # the kind's own word still is itself
    assert after["houses"][col["house"]] > 0.9  # a plural is a spelling, not a compound
    # a name keeps its substring match, and the plain matcher is unchanged elsewhere
    assert after["sparkasse"][col["Kreissparkasse"]] > LEXICAL_GATE
    assert after["station"][col["house"]] == before["station"][col["house"]]
