"""Cities configuration: shipped cities, user files and every malformed field."""

import pytest

from gotpr import settings
from gotpr.cities import (
    DEFAULT_CITY,
    get_city,
    load_cities,
    read_cities_file,
    training_cities,
)
from gotpr.errors import CityConfigError, UnknownCityError


def write(tmp_path, text, name="cities.toml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_shipped_cities_have_the_papers_boxes_and_counts():
    cities = load_cities()
    assert cities["karlsruhe"].bbox == (48.94, 8.28, 49.09, 8.54)
    assert cities["sydney"].bbox == (-33.92, 150.92, -33.77, 151.17)
    assert cities["toronto"].bbox == (43.67, -79.55, 43.77, -79.30)
    assert [cities[c].n_cells for c in ("karlsruhe", "sydney", "toronto")] == [1000, 486, 479]
    assert all(cities[c].is_live for c in ("karlsruhe", "sydney", "toronto"))
    default = cities[DEFAULT_CITY]
    assert not default.is_live and default.source.endswith("Helsinki.osm.pbf")
    assert (default.radius_m, default.min_nodes, default.edge_m) == (50.0, 6, 50.0)


def test_user_file_adds_and_overrides(tmp_path, shared_osm):
    extract = shared_osm("krems.osm.gz")
    path = write(tmp_path, f"""
[cities.krems]
source = "{extract}"
spacing_m = 75
radius_m = 40

[cities.toronto]
bbox = [43.6599, -79.4018, 43.6667, -79.3856]
source = "overpass"
spacing_m = 50
""")
    cities = load_cities(path)
    assert cities["krems"].spacing_m == 75 and cities["krems"].radius_m == 40
    assert cities["krems"].bbox is None
    assert cities["toronto"].spacing_m == 50 and cities["toronto"].n_cells is None
    assert "karlsruhe" in cities


def test_relative_extract_path_resolves_from_the_file(tmp_path):
    path = write(tmp_path, '[cities.x]\nsource = "data/x.osm.pbf"\nspacing_m = 50\n')
    assert read_cities_file(path)["x"].source == str(tmp_path / "data" / "x.osm.pbf")


def test_env_var_names_the_user_file(tmp_path, monkeypatch):
    path = write(tmp_path, '[cities.extra]\nsource = "a.osm"\nspacing_m = 50\n')
    monkeypatch.setenv("GOTPR_CITIES", str(path))
    assert "extra" in load_cities()


def test_unknown_city_lists_the_known_ones():
    with pytest.raises(UnknownCityError, match="unknown city 'atlantis'.*karlsruhe"):
        get_city("atlantis")


@pytest.mark.parametrize(("typed", "meant"), [("sydny", "sydney"), ("Helsinki", "helsinki"),
                                              ("TORONTO", "toronto"), ("karlsrue", "karlsruhe")])
def test_a_mistyped_city_is_named_with_the_one_meant(typed, meant):
    with pytest.raises(UnknownCityError) as caught:
        get_city(typed)
    message = str(caught.value)
    assert f"unknown city {typed!r} (did you mean {meant!r}?)" in message
    assert "\n" not in message


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('[cities.a]\nspacing_m = 50\n', "missing field 'source'"),
        ('[cities.a]\nsource = "overpass"\nspacing_m = 50\n', "needs a 'bbox'"),
        ('[cities.a]\nsource = "a.osm"\n', "exactly one of 'spacing_m' or 'n_cells'"),
        ('[cities.a]\nsource = "a.osm"\nspacing_m = 50\nn_cells = 9\n', "exactly one"),
        ('[cities.a]\nsource = "a.osm"\nspacing_m = "fifty"\n', "'spacing_m' must be a number"),
        ('[cities.a]\nsource = "a.osm"\nspacing_m = -5\n', "'spacing_m' must be > 0"),
        ('[cities.a]\nsource = "a.osm"\nn_cells = 2.5\n', "whole number"),
        ('[cities.a]\nsource = "a.csv"\nspacing_m = 50\n', "neither 'overpass' nor an extract"),
        ('[cities.a]\nsource = "a.osm"\nspacing_m = 50\ncolour = 1\n', "unknown field"),
        ('[cities.a]\nsource = "a.osm"\nspacing_m = 50\nbbox = [1, 2, 3]\n', "south, west"),
        ('[cities.a]\nsource = "a.osm"\nspacing_m = 50\nbbox = [49.1, 8.2, 48.9, 8.5]\n',
         r"south \(49.1\) must be less than north \(48.9\)"),
        ('[cities.a]\nsource = "a.osm"\nspacing_m = 50\nbbox = [1, 9, 2, 8]\n', "west"),
        ('[cities.a]\nsource = "a.osm"\nspacing_m = 50\nbbox = [1, 2, 95, 8]\n', "latitudes"),
        ('[cities.Big]\nsource = "a.osm"\nspacing_m = 50\n', "lower-case"),
        ('[places.a]\nsource = "a.osm"\n', r"\[cities.NAME\]"),
        ('[cities.a\nsource = ', "not valid TOML"),
        ('[cities.a]\nsource = "a.osm"\nspacing_m = 50\nrole = "test"\n', "'role' must be one"),
        ('[cities.sydney-west]\nsource = "a.osm"\nspacing_m = 50\nrole = "both"\n',
         "target city; it must never be trained on"),
        ('[cities.a]\nsource = "a.osm"\nspacing_m = 50\nk_neighbors = -3\n',
         "'k_neighbors' must be >= 0, got -3"),
        ('[cities.a]\nsource = "a.osm"\nspacing_m = 50\nradius_m = 1e12\n',
         "'radius_m' must be at most 10000"),
    ],
)
def test_malformed_cities_file(tmp_path, body, message):
    with pytest.raises(CityConfigError, match=message):
        read_cities_file(write(tmp_path, body))


def test_missing_cities_file(tmp_path):
    with pytest.raises(CityConfigError, match="cities file not found"):
        load_cities(tmp_path / "nope.toml")


def test_roles_say_which_cities_are_trained_on(tmp_path):
    cities = load_cities()
    assert {c.name for c in training_cities(cities)} == {
        "andorra", "bayreuth-north", "helsinki", "krems", "liechtenstein"}
    assert all(cities[t].role == "eval" for t in ("karlsruhe", "sydney", "toronto"))
    assert cities["helsinki"].query_split == "test" and cities["sydney"].query_split is None
    # shared: sources are files of $GOTPR_SHARED, resolved on this machine
    assert cities["krems"].source == str(settings.shared_dir() / "osm" / "krems.osm.gz")
    user = read_cities_file(write(tmp_path, '[cities.a]\nsource = "a.osm"\nspacing_m = 50\n'))
    assert user["a"].role == "eval" and not user["a"].is_training
