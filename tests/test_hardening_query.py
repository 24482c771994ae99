"""Issue 8: the query path (``Locator``, ``gotpr locate``) never writes the warehouse."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import pytest

from gotpr.cities import get_city
from gotpr.osm.sources import city_bbox, load_features
from gotpr.report.mappage import write_map
from gotpr.report.svgmap import city_drawing
from gotpr.retrieval.build_index import build_cell_index
from gotpr.retrieval.locate import Locator
from gotpr.scene.cells import build_scene_tables
from gotpr.store import warehouse
from pipelines import cli

UNSEEN = "zorbleflax"  # a word no map or description of KITTI holds
CITY = "kitti_corner"


def tree_hash(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def built(tmp_path_factory, shared_osm):
    """A corner of the KITTI patch built with the library calls the assets make (fewer
    labels to embed than the whole patch: this file is about writes, not recall)."""
    base = tmp_path_factory.mktemp("query")
    cities = base / "cities.toml"
    cities.write_text(f"""
[cities.{CITY}]
source = "{shared_osm('karlsruhe-kitti-0005.osm.bz2')}"
bbox = [49.0105, 8.4215, 49.0155, 8.4275]
spacing_m = 50
""", encoding="utf-8")
    root = base / "wh"
    city = get_city(CITY, cities)
    features = load_features(city, root)
    cells, nodes, edges, _ = build_scene_tables(city, features, city_bbox(city))
    for name, frame in (("osm_features", features), ("cells", cells), ("scene_nodes", nodes),
                        ("scene_edges", edges)):
        warehouse.write_table(name, CITY, frame, root)
    build_cell_index(CITY, root)
    return root, cities


@pytest.fixture(scope="module")
def locator(built):
    root, cities = built
    return Locator.open(CITY, root=root, cities_file=str(cities))


def test_locate_with_unseen_labels_writes_nothing(built, locator):
    root, _ = built
    before = tree_hash(root)
    vectors = locator.retriever.sim.vectors
    assert vectors.read_only and UNSEEN not in vectors._by_label
    answer = locator.locate(f"I'm next to a {UNSEEN}, a church is east of me", top_k=3)
    assert len(answer.results) == 3
    assert UNSEEN in " ".join(answer.query_graph.labels)
    assert any(UNSEEN in lab for lab in vectors._by_label)  # embedded, in memory only
    assert tree_hash(root) == before


def test_map_is_written_atomically_beside_nothing(built, locator, tmp_path):
    root, _ = built
    answer = locator.locate("a tram stop north of me", top_k=2)
    before = tree_hash(root)
    drawing = city_drawing(locator)  # the locator's generation
    out = write_map(answer, tmp_path / "top.html", city_map=drawing)
    out2 = write_map(answer, tmp_path / "top.html", city_map=drawing)  # over an existing map
    assert out == out2 and "<html" in out.read_text().lower()
    assert 'class="building"' in out.read_text()  # drawn from the warehouse's features
    assert [p.name for p in tmp_path.iterdir()] == ["top.html"]
    assert tree_hash(root) == before


def test_cli_locate_reads_only_and_errors_are_one_line(built, monkeypatch, capsys, tmp_path):
    root, cities = built
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(root))
    before = tree_hash(root)
    assert cli.main(["locate", CITY, f"a {UNSEEN} beside a bank", "--json", "--top-k", "2",
                     "--cities-file", str(cities)]) == 0
    answer = json.loads(capsys.readouterr().out)
    assert len(answer["results"]) == 2
    rc = cli.main(["locate", CITY, "a cafe", "--map", str(tmp_path / "no" / "m.html"),
                   "--cities-file", str(cities)])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1
    assert err.startswith("gotpr: error: No such file or directory") and "m.html" in err
    assert tree_hash(root) == before
