"""Training regions are cities of the pipeline: the embedder retrains from their tables,
and the index and evaluation downstream use the checkpoint it produced."""

import dagster as dg
import pytest
import torch
from conftest import krems_region

from assets.checkpoint_io import CHECKPOINT
from assets.resources import ModelResource
from gotpr.errors import CityConfigError, NotBuiltError
from gotpr.model.checkpoint import load_checkpoint
from gotpr.model.training_data import TRAINING_TABLES, region_pairs
from gotpr.retrieval.paths import checkpoint_path
from gotpr.store import warehouse as store
from pipelines import definitions
from pipelines.build import train_model

pytestmark = pytest.mark.slow  # a city build and an embedder training run

CITY = "krems_train"


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """A tiny training city built (warehouse + text), then the embedder retrained on it."""
    root, cities, defs = krems_region(tmp_path_factory.mktemp("train"), CITY, role="both")
    built = definitions.materialize(defs, dg.AssetSelection.groups("city_warehouse", "text"),
                                    partition_key=CITY)
    assert built.success
    # the hand-written tune rows that lie in the training city stand in for the dev cities
    model = ModelResource(train=True, epochs=1, regions=[CITY], max_cells=40,
                          tune_cities=[CITY])
    result = definitions.materialize(defs, ["embedder"], resources={"model": model})
    return root, cities, defs, result


def test_pairs_come_from_the_city_tables(trained):
    root, *_ = trained
    tables = {t: store.read_table(t, CITY, root) for t in TRAINING_TABLES}
    pairs = region_pairs(CITY, tables, max_cells=40, log=lambda _: None)
    cells = tables["cells"].set_index("cell_id")["split"]
    assert pairs.train and pairs.n_cells == len(cells)
    for text, _, key in pairs.train + pairs.val:
        assert cells[int(key.split(":")[1])] in ("train", "val") and text.n_nodes > 0
    # one description per cell and tier by default, two with per_cell=2
    twice = region_pairs(CITY, tables, per_cell=2, max_cells=40, log=lambda _: None)
    assert len(twice.train) > len(pairs.train)
    with pytest.raises(NotBuiltError, match="not built: no text_edges"):
        region_pairs(CITY, {t: tables[t] for t in TRAINING_TABLES[:-1]})


def test_the_embedder_writes_its_checkpoint_into_the_warehouse(trained):
    root, _, _, result = trained
    assert result.success
    path = root / CHECKPOINT
    net, meta = load_checkpoint(path)
    assert meta["regions"] == [CITY] and meta["epochs"] == 1
    assert path.with_suffix(".md").read_text().startswith("# Model card")
    mat = result.asset_materializations_for_node("embedder")[0]
    assert mat.metadata["checkpoint"].value == str(path)
    assert "krems_train" in mat.metadata["model_card"].value
    # a retrained model is not the committed one
    committed, _ = load_checkpoint(checkpoint_path())
    assert not all(torch.equal(a, b) for a, b in
                   zip(net.state_dict().values(), committed.state_dict().values(), strict=True))


def test_training_records_its_curves_in_the_card_and_the_run(trained):
    root, _, _, result = trained
    path = root / CHECKPOINT
    _, meta = load_checkpoint(path)
    history = meta["history"]
    # epoch 0 is the model before training; every epoch has its tune recall
    assert [h["epoch"] for h in history] == [0, 1]
    assert history[1]["loss"] > 0 and "val_recall@1" in history[1]
    for h in history:
        for key in ("tune_named_R@10", "tune_name_free_R@10", "tune_R@1"):
            assert 0.0 <= h[key] <= 1.0
    png = path.with_suffix(".png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    card = path.with_suffix(".md").read_text()
    assert f"![training curves]({png.name})" in card
    assert "| 0 | - |" in card and "| 1 | " in card  # one table row per epoch
    mat = result.asset_materializations_for_node("embedder")[0]
    assert mat.metadata["training_curves"].value.startswith(
        "![training curves](data:image/png;base64,")
    assert [h["epoch"] for h in mat.metadata["history"].value] == [0, 1]
    assert mat.metadata["epochs_run"].value == 1


def test_the_index_uses_the_checkpoint_the_embedder_produced(trained):
    root, _, defs, _ = trained
    result = definitions.materialize(defs, ["label_vectors", "cell_index"], partition_key=CITY)
    assert result.success
    loaded = [e for e in result.all_events if e.event_type_value == "LOADED_INPUT"
              and e.step_key == "cell_index"]
    assert loaded, "cell_index loaded no embedder input"
    from gotpr.retrieval.index import read_meta
    from gotpr.retrieval.paths import index_dir
    from gotpr.retrieval.retriever import Retriever

    built_with = read_meta(index_dir(CITY, root))["built_with"]
    assert built_with["checkpoint"] == str((root / CHECKPOINT).resolve())
    # the query side embeds with the model the index was built with
    retriever = Retriever.open(CITY, root)
    trained_net, _ = load_checkpoint(root / CHECKPOINT)
    assert all(torch.equal(a, b) for a, b in zip(retriever.model.state_dict().values(),
                                                 trained_net.state_dict().values(), strict=True))


def test_training_needs_built_training_cities(warehouse, trained):
    _, cities, *_ = trained
    with pytest.raises(NotBuiltError, match=f"gotpr build {CITY} --select warehouse,text"):
        train_model(cities_file=str(cities), regions=[CITY], epochs=1)
    with pytest.raises(CityConfigError, match="not a training city"):
        train_model(cities_file=str(cities), regions=["sydney"], epochs=1)


def test_copy_checkpoint_takes_the_model_card_along(tmp_path):
    from gotpr.model.checkpoint import copy_checkpoint

    source = checkpoint_path()
    target = copy_checkpoint(source, tmp_path / "deep" / "copy.pt")
    assert target.read_bytes() == source.read_bytes()
    assert target.with_suffix(".md").read_text() == source.with_suffix(".md").read_text()
    png = tmp_path / "curves" / "a.png"
    png.parent.mkdir()
    png.write_bytes(b"\x89PNG picture")
    (tmp_path / "curves" / "a.pt").write_bytes(source.read_bytes())
    copied = copy_checkpoint(png.with_suffix(".pt"), tmp_path / "b.pt")
    assert copied.with_suffix(".png").read_bytes() == b"\x89PNG picture"
    assert copy_checkpoint(target, target) == target  # onto itself: nothing to do
