"""Seeded description tiers, their ground truth, and the lexicon's isolation."""

from __future__ import annotations

import ast
import json
import math
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pytest

from gotpr.errors import EmptyAreaError
from gotpr.scene.geometry import EARTH_RADIUS_M, direction, haversine_m, offset_latlon
from gotpr.store.schema import DESCRIPTIONS
from gotpr.text.describe import (
    TIERS,
    DescribeError,
    generate_descriptions,
    lexicon,
    row_seed,
)
from gotpr.text.describe import generator as gen
from gotpr.text.describe._phrases import article, cap

REPO = Path(__file__).resolve().parent.parent
LAT0, LON0 = 49.0093, 8.4040  # Karlsruhe

# Tag, name: a spread of map vocabulary, named streets and shops among them.
KINDS = [
    ("amenity", "parking", None),
    ("amenity", "cafe", "Café Central"),
    ("amenity", "pharmacy", None),
    ("building", "apartments", None),
    ("highway", "bus_stop", None),
    ("amenity", "fast_food", "Burger Barn"),
    ("amenity", "place_of_worship", "St. Stephan"),
    ("building", "house", None),
    ("landuse", "residential", None),
    ("highway", "footway", None),
    ("highway", "residential", "Kaiserstraße"),
    ("highway", "secondary", "Queen Street West"),
    ("shop", "bakery", None),
    ("amenity", "bank", "Sparkasse"),
    ("building", "yes", None),
    ("landuse", "grass", None),
    ("natural", "tree", None),
    ("amenity", "bench", None),
    ("shop", "supermarket", "Lidl"),
    ("amenity", "school", None),
    ("leisure", "park", "Schlossgarten"),
    ("amenity", "parking", None),
]


def _label(key, value, name):
    if name:
        return name
    return (key if value in ("yes", "") else value).replace("_", " ")


def make_features(n=90, size_m=320.0, seed=3):
    """Hand-placed point features over a square, some right at grid points."""
    rng = np.random.default_rng(seed)
    rows = []
    pts = list(rng.uniform(0, size_m, size=(n, 2)))
    # A feature within a few metres of some grid points, so "next to me" can occur.
    pts += [np.array([x + 3.0, y - 2.0]) for x in (60, 160, 260) for y in (60, 160, 260)]
    for i, (e, nth) in enumerate(pts):
        key, value, name = KINDS[i % len(KINDS)]
        lat, lon = offset_latlon(LAT0, LON0, float(e), float(nth))
        rows.append(
            dict(osm_type="node", osm_id=1000 + i, name=name, tag_key=key, tag_value=value,
                 label=_label(key, value, name), lat=lat, lon=lon)
        )
    return pd.DataFrame(rows)


def make_view(features: pd.DataFrame):
    """``view(lat, lon, radius)``: features within radius, metres east/north of the point."""
    f_lat = features["lat"].to_numpy()
    f_lon = features["lon"].to_numpy()
    cols = {
        c: features[c].to_numpy()
        for c in ("osm_type", "osm_id", "label", "name", "tag_key", "tag_value")
    }

    def view(lat, lon, radius_m):
        east = np.radians(f_lon - lon) * EARTH_RADIUS_M * math.cos(math.radians(lat))
        north = np.radians(f_lat - lat) * EARTH_RADIUS_M
        dist = np.hypot(east, north)
        keep = np.flatnonzero(dist <= radius_m)
        keep = keep[np.lexsort((cols["osm_id"][keep], dist[keep]))]
        return pd.DataFrame(
            {
                "node_id": np.arange(len(keep), dtype=np.int32),
                **{c: v[keep] for c, v in cols.items()},
                "east_m": east[keep].astype(np.float32),
                "north_m": north[keep].astype(np.float32),
                "dist_m": dist[keep].astype(np.float32),
                "bearing": (np.degrees(np.arctan2(east[keep], north[keep])) % 360).astype(
                    np.float32
                ),
            }
        )

    return view


@pytest.fixture(scope="module")
def city():
    """A small hand-made city: cells on a 50 m grid, their 50 m scenes, and a view."""
    feats = make_features()
    view = make_view(feats)
    cells, nodes = [], []
    for gx in range(40, 300, 50):
        for gy in range(40, 300, 50):
            lat, lon = offset_latlon(LAT0, LON0, gx, gy)
            scene = view(lat, lon, 50.0)
            if len(scene) < 6:
                continue
            cid = len(cells)
            cells.append(dict(city="toy", cell_id=cid, lat=lat, lon=lon, n_nodes=len(scene),
                              split="test" if cid % 2 else "train"))
            nodes.append(scene.assign(city="toy", cell_id=cid))
    return pd.DataFrame(cells), pd.concat(nodes, ignore_index=True), view


@pytest.fixture(scope="module")
def frame(city):
    cells, nodes, view = city
    return generate_descriptions("toy", cells, nodes, view, k=3, seed=11)


def _by_tier(frame, tier):
    return frame[frame["tier"] == tier]


def test_schema_columns_types_and_ids(city, frame):
    cells, _, _ = city
    assert list(frame.columns) == DESCRIPTIONS.names
    pa.Table.from_pandas(frame, schema=DESCRIPTIONS, preserve_index=False)  # types fit
    assert set(frame["tier"]) == set(TIERS)
    assert len(frame) == len(cells) * len(TIERS) * 3
    assert frame["query_id"].is_unique
    for row in frame.itertuples():
        assert row.query_id == f"{row.cell_id}-{row.tier}-{row.query_id.rsplit('-', 1)[1]}"
        assert row.seed == row_seed(11, "toy", row.cell_id, row.tier, int(row.query_id[-1]))
        assert row.text and row.text[0].isupper() and row.text.endswith(".")
        nodes = json.loads(row.truth_nodes)
        edges = json.loads(row.truth_edges)
        assert nodes and all({"id", "label", "surface"} <= set(n) for n in nodes)
        ids = {n["id"] for n in nodes} | {-1}
        assert all(e["src"] in ids and e["dst"] in ids for e in edges)
        assert all(e["relation"] in ("north", "south", "east", "west", "near") for e in edges)
    split = dict(zip(cells.cell_id, cells.split, strict=True))
    assert (frame["split"] == frame["cell_id"].map(split)).all()


def test_same_seed_same_frame_other_seed_other_texts(city, frame):
    cells, nodes, view = city
    again = generate_descriptions("toy", cells, nodes, view, k=3, seed=11)
    pd.testing.assert_frame_equal(frame, again)
    other = generate_descriptions("toy", cells, nodes, view, k=3, seed=12)
    assert (other["text"] != frame["text"]).mean() > 0.5
    assert (other["seed"] != frame["seed"]).all()


def test_one_cell_rows_equal_the_full_run(city, frame):
    cells, nodes, view = city
    one = cells[cells["cell_id"].astype(int) == 3]
    rows = generate_descriptions("toy", one, nodes, view, k=3, seed=11).to_dict("records")
    expected = frame[frame["cell_id"] == 3].to_dict("records")
    assert rows == expected


def test_paper_tier_uses_map_labels_and_true_relations(city, frame):
    cells, nodes, _ = city
    for row in _by_tier(frame, "paper").itertuples():
        cell = cells.set_index("cell_id").loc[row.cell_id]
        assert (row.lat, row.lon) == (cell.lat, cell.lon)  # query point = cell point
        scene = nodes[nodes.cell_id == row.cell_id].set_index("node_id")
        truth = json.loads(row.truth_nodes)
        assert len(truth) == min(6, len(scene))
        for n in truth:
            assert n["label"] == scene.loc[n["id"], "label"] == n["surface"]
            assert n["label"] in row.text
        edges = json.loads(row.truth_edges)
        for e in edges:
            a, b = scene.loc[e["src"]], scene.loc[e["dst"]]
            assert e["relation"] == direction(a.east_m - b.east_m, a.north_m - b.north_m)
            assert math.hypot(a.east_m - b.east_m, a.north_m - b.north_m) < 50.0
            assert e["correct"] is True
            verb = "are" if a.label == "apartments" else "is"
            assert f"he {a.label} {verb} {e['relation']} of the {b.label}" in row.text
        # A spanning set: every node in an edge or in a "There is" sentence, no cycles.
        linked = {e["src"] for e in edges} | {e["dst"] for e in edges}
        assert len(edges) <= len(truth) - 1
        for n in truth:
            assert n["id"] in linked or f"There is {n['label']}" in row.text or (
                f"There are {n['label']}" in row.text
            ) or re.search(rf"There is an? {re.escape(n['label'])}\.", row.text)


def test_paper_sentence_shape():
    objs = [
        gen.SceneObject(0, "parking", None, "amenity", "parking", 0.0, 30.0),
        gen.SceneObject(1, "school", None, "amenity", "school", 0.0, 0.0),
    ]
    desc = gen.template_description(objs, 50.0, np.random.default_rng(0))
    assert desc.text in (
        "The parking is north of the school.",
        "The school is south of the parking.",
    )


def test_jittered_points_within_10_m_and_truth_from_the_view(city, frame):
    cells, _, view = city
    rows = _by_tier(frame, "jittered")
    cell = cells.set_index("cell_id").loc[rows["cell_id"]]
    d = haversine_m(cell["lat"].to_numpy(), cell["lon"].to_numpy(), rows["lat"], rows["lon"])
    assert d.max() <= 10.0 + 1e-6 and d.min() > 0.0
    assert d.mean() > 4.0  # uniform in a disc: mean 6.7 m
    for row in rows.itertuples():
        scene = view(row.lat, row.lon, 25.0)
        if len(scene) < 2:
            continue  # fell back to a wider radius
        scene = scene.set_index("node_id")
        truth = json.loads(row.truth_nodes)
        assert len(truth) == min(6, len(scene))
        for n in truth:
            assert scene.loc[n["id"], "osm_id"] == n["osm_id"] and n["label"] in row.text
        for e in json.loads(row.truth_edges):
            a, b = scene.loc[e["src"]], scene.loc[e["dst"]]
            assert e["relation"] == direction(a.east_m - b.east_m, a.north_m - b.north_m)
            assert math.hypot(a.east_m - b.east_m, a.north_m - b.north_m) < 25.0


def test_sparse_view_falls_back_to_a_wider_radius():
    feats = make_features(n=0).iloc[:0]
    far = [(30.0, 0.0), (0.0, -35.0), (-32.0, 5.0)]
    rows = []
    for i, (e, n) in enumerate(far):
        lat, lon = offset_latlon(LAT0, LON0, e, n)
        rows.append(dict(osm_type="node", osm_id=i, name=None, tag_key="amenity",
                         tag_value="bench", label="bench", lat=lat, lon=lon))
    view = make_view(pd.concat([feats, pd.DataFrame(rows)], ignore_index=True))
    cells = pd.DataFrame([dict(city="s", cell_id=0, lat=LAT0, lon=LON0, n_nodes=3, split="test")])
    nodes = view(LAT0, LON0, 50).assign(city="s", cell_id=0)
    out = generate_descriptions("s", cells, nodes, view, k=2, tiers=("jittered",))
    assert len(out) == 2 and all(len(json.loads(t)) >= 2 for t in out["truth_nodes"])


def _visible_count(view, lat, lon):
    for radius in (25.0, 40.0, 60.0):
        n = len(view(lat, lon, radius))
        if n >= 2:
            return n
    return n


def test_paraphrased_drops_objects_and_uses_everyday_words(city, frame):
    _, _, view = city
    rows = _by_tier(frame, "paraphrased")
    changed = 0
    for row in rows.itertuples():
        truth = json.loads(row.truth_nodes)
        shown = min(6, _visible_count(view, row.lat, row.lon))
        if shown >= 3:
            assert shown - len(truth) in (1, 2)
        scene = view(row.lat, row.lon, 60.0).set_index("osm_id")
        for n in truth:
            assert n["surface"] in row.text
            f = scene.loc[n["osm_id"]]
            forms = lexicon.everyday_words(f.tag_key, f.tag_value, f.label)
            name_forms = lexicon.street_name_variants(f["name"]) if f["name"] else ()
            assert n["surface"] in forms or n["surface"] in name_forms
            changed += n["surface"] != n["label"]
    assert changed > len(rows)  # more than one reworded object per text on average
    text = " ".join(rows["text"])
    assert re.search(r"car park|parking lot|parking area|parking place", text)


def test_paraphrased_sample_has_observer_phrases_names_and_some_wrong_directions(city):
    cells, nodes, view = city
    big = generate_descriptions("toy", cells, nodes, view, k=12, tiers=("paraphrased",), seed=5)
    observer_texts = 0
    flips, directional, named, named_used = 0, 0, 0, 0
    feats = view(cells.lat.mean(), cells.lon.mean(), 1000.0).set_index("osm_id")
    for row in big.itertuples():
        edges = json.loads(row.truth_edges)
        if any(e["dst"] == -1 for e in edges):
            observer_texts += 1
            assert re.search(r"\b(my|me|I'm|I)\b", row.text)
        scene = view(row.lat, row.lon, 60.0).set_index("node_id")
        for e in edges:
            if e["relation"] == "near":
                assert e["dst"] == -1 and scene.loc[e["src"], "dist_m"] <= 10.0
                continue
            directional += 1
            if not e["correct"]:
                flips += 1
                continue
            a = scene.loc[e["src"]]
            if e["dst"] == -1:
                assert e["relation"] == direction(a.east_m, a.north_m)
            else:
                b = scene.loc[e["dst"]]
                assert e["relation"] == direction(a.east_m - b.east_m, a.north_m - b.north_m)
        for n in json.loads(row.truth_nodes):
            name = feats.loc[n["osm_id"], "name"]
            if name and feats.loc[n["osm_id"], "tag_value"]:
                named += 1
                named_used += n["surface"] in lexicon.street_name_variants(name)
    assert observer_texts / len(big) > 0.5
    joined = " ".join(big.text)
    assert re.search(r"to my (north|south|east|west)|(north|south|east|west) of me", joined)
    assert re.search(r"I'm (standing )?(right )?next to|I'm (standing )?on ", joined)
    assert 0.03 < flips / directional < 0.2
    assert 0.3 < named_used / named < 0.7


def test_lexicon_vocabulary():
    assert len(lexicon.VALUE_WORDS) + len(lexicon.KEY_VALUE_WORDS) >= 300
    expect = {
        ("amenity", "parking"): {"car park", "parking lot"},
        ("amenity", "cafe"): {"coffee shop"},
        ("amenity", "pharmacy"): {"chemist"},
        ("building", "apartments"): {"apartment block"},
        ("highway", "bus_stop"): {"bus stop"},
        ("amenity", "fast_food"): {"burger place", "takeaway"},
        ("amenity", "place_of_worship"): {"church"},
        ("building", "house"): {"house", "home"},
        ("landuse", "residential"): {"houses"},
        ("highway", "footway"): {"footpath", "walkway"},
        ("building", "yes"): {"building"},
    }
    for (key, value), words in expect.items():
        assert words <= set(lexicon.everyday_words(key, value)), (key, value)
    assert lexicon.everyday_words("highway", "residential")[0] == "street"
    assert lexicon.everyday_words("shop", "hats") == ("hats shop",)
    assert lexicon.everyday_words("name", "", "tree") == lexicon.VALUE_WORDS["tree"]
    assert lexicon.grammatical_number("houses") == "pl"
    assert lexicon.grammatical_number("grass") == "mass"
    assert {"Kaiserstrasse", "Kaiserstr.", "Kaiser Street"} <= set(
        lexicon.street_name_variants("Kaiserstraße")
    )
    assert "Queen St West" in lexicon.street_name_variants("Queen Street West")
    assert lexicon.street_name_variants("Lidl") == ("Lidl",)


def test_bad_arguments_are_named(city):
    cells, nodes, view = city
    with pytest.raises(DescribeError, match="unknown description tiers"):
        generate_descriptions("toy", cells, nodes, view, tiers=("poetry",))
    with pytest.raises(DescribeError, match="view function"):
        generate_descriptions("toy", cells, nodes, None)
    with pytest.raises(EmptyAreaError, match="atlantis"):
        generate_descriptions("atlantis", cells, nodes, view)
    with pytest.raises(DescribeError, match="k must be"):
        generate_descriptions("toy", cells, nodes, view, k=0)
    paper = generate_descriptions("toy", cells, nodes, None, tiers=("paper",), k=1)
    assert set(paper["tier"]) == {"paper"} and len(paper) == len(cells)


# ------------------------------------------------------------------ lexicon isolation

_LEXICON = "gotpr.text.describe.lexicon"


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _lexicon_uses(path: Path, root: Path = REPO) -> list[str]:
    """Every way a source file could reach the lexicon: imports, attribute paths, strings."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    module = _module_name(path, root)
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    hits = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            hits += [a.name for a in node.names if a.name.startswith(_LEXICON)]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # resolve "from ..describe import lexicon" against the file's package
                anchor = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                base = ".".join([*anchor, *([base] if base else [])])
            for alias in node.names:
                full = f"{base}.{alias.name}" if base else alias.name
                if base.startswith(_LEXICON) or full.startswith(_LEXICON):
                    hits.append(full)
                elif base.endswith(("describe", "lexicon")) and alias.name == "lexicon":
                    hits.append(full)
        elif isinstance(node, ast.Attribute) and node.attr == "lexicon":
            if ast.unparse(node.value).endswith("describe"):
                hits.append(ast.unparse(node))
        elif isinstance(node, ast.Constant) and isinstance(node.value, str):
            if "describe.lexicon" in node.value or "describe/lexicon" in node.value:
                hits.append(node.value[:60])
    return hits


def _checked_files():
    for top in ("gotpr", "assets", "pipelines"):
        for path in sorted((REPO / top).rglob("*.py")):
            if (REPO / "gotpr" / "text" / "describe") not in path.parents:
                yield path


def test_nothing_outside_describe_imports_the_lexicon():
    files = list(_checked_files())
    assert len(files) > 5
    offenders = {str(p.relative_to(REPO)): h for p in files if (h := _lexicon_uses(p))}
    assert not offenders, f"the lexicon is private to gotpr.text.describe: {offenders}"


def test_isolation_check_catches_every_form(tmp_path):
    bad = {
        "gotpr/a.py": "import gotpr.text.describe.lexicon\n",
        "gotpr/b.py": "from gotpr.text.describe import lexicon\n",
        "gotpr/c.py": "from gotpr.text.describe.lexicon import VALUE_WORDS\n",
        "gotpr/text/parse/d.py": "from ..describe import lexicon\n",
        "gotpr/text/e.py": "from .describe.lexicon import everyday_words\n",
        "gotpr/f.py": "import gotpr.text.describe\nW = gotpr.text.describe.lexicon.VALUE_WORDS\n",
        "assets/g.py": "import importlib\nimportlib.import_module('gotpr.text.describe.lexicon')\n",
    }
    for rel, src in bad.items():
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(src)
        assert _lexicon_uses(path, tmp_path), rel
    fine = tmp_path / "gotpr" / "ok.py"
    fine.write_text("from gotpr.text.describe import generate_descriptions\n")
    assert not _lexicon_uses(fine, tmp_path)


def test_public_api_does_not_reexport_the_lexicon():
    import gotpr.text.describe as describe

    assert "lexicon" not in describe.__all__
    assert not set(describe.__all__) & {"VALUE_WORDS", "everyday_words", "KEY_VALUE_WORDS"}


# ------------------------------------------------------------------ real data


def test_tiers_on_a_real_extract(shared_osm):
    from gotpr.cities import City
    from gotpr.osm.extract import read_extract
    from gotpr.scene.cells import build_scene_tables

    path = shared_osm("karlsruhe-kitti-0005.osm.bz2")
    feats = read_extract(path)
    b = feats.total_bounds
    city = City(name="ka", source=str(path), spacing_m=100)
    cells, nodes, _, fs = build_scene_tables(city, feats, (b[1], b[0], b[3], b[2]))
    cells = cells.head(12)
    out = generate_descriptions("ka", cells, nodes, fs.view, k=2, seed=1)
    assert len(out) == len(cells) * 3 * 2
    for row in out[out.tier == "paper"].itertuples():
        scene = nodes[(nodes.cell_id == row.cell_id)].set_index("node_id")
        for e in json.loads(row.truth_edges):
            a, b2 = scene.loc[e["src"]], scene.loc[e["dst"]]
            assert e["relation"] == direction(a.east_m - b2.east_m, a.north_m - b2.north_m)
    para = out[out.tier == "paraphrased"]
    assert para["text"].str.len().min() > 10
    reworded = [n for t in para.truth_nodes for n in json.loads(t) if n["surface"] != n["label"]]
    assert len(reworded) >= len(para)


def test_names_with_their_own_article_and_abbreviations_read_cleanly():
    objs = [
        gen.SceneObject(0, "The Domain", "The Domain", "leisure", "park", 0.0, 30.0),
        gen.SceneObject(1, "traffic signals", None, "highway", "traffic_signals", 0.0, 0.0),
    ]
    text = gen.template_description(objs, 50.0, np.random.default_rng(1)).text
    assert text in (
        "The Domain is north of the traffic signals.",
        "The traffic signals are south of The Domain.",
    )
    assert cap("there's Kaiserstr..") == "There's Kaiserstr."


def test_articles_by_sound():
    words = ("university building", "apartment block", "ATM", "car park")
    assert [article(w) for w in words] == ["a", "an", "an", "a"]
