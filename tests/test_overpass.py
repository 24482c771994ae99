"""Overpass fetch through osmnx against a fake Overpass server: results, cache, retries, faults."""

from __future__ import annotations

import json
import socket

import osmnx as ox
import pytest
from fake_overpass import FakeOverpass, OsmStore
from osmnx import _http as ox_http

from gotpr.errors import EmptyAreaError, OverpassError
from gotpr.osm.extract import FEATURE_COLUMNS, read_extract
from gotpr.osm.overpass import fetch_overpass

EXTRACT = "karlsruhe-kitti-0005.osm.bz2"
BBOX = (49.010, 8.420, 49.016, 8.428)  # south, west, north, east, inside the extract
FAST = {"max_retries": 2, "backoff_s": 0.01, "timeout_s": 5}


@pytest.fixture(scope="module")
def store(shared_osm):
    return OsmStore(shared_osm(EXTRACT))


@pytest.fixture()
def fake(store):
    # a fresh server per test: its fault queue and request counts start empty
    server = FakeOverpass(store, hang_s=1.5).start()
    yield server
    server.stop()


@pytest.fixture()
def cache(tmp_path):
    return tmp_path / "overpass-cache"


def _cache_files(cache):
    return sorted(p.name for p in cache.iterdir()) if cache.exists() else []


def test_success_matches_the_extract(fake, cache, shared_osm):
    live = fetch_overpass(BBOX, cache, endpoint=fake.url, **FAST)
    local = read_extract(shared_osm(EXTRACT), bbox=BBOX)
    assert tuple(live.columns) == FEATURE_COLUMNS
    assert live.crs.to_epsg() == 4326
    assert str(live["osm_id"].dtype) == "int64"
    assert live.dtypes.equals(local.dtypes)
    live_ids = set(zip(live["osm_type"], live["osm_id"], strict=True))
    local_ids = set(zip(local["osm_type"], local["osm_id"], strict=True))
    assert len(live_ids & local_ids) >= 0.95 * len(live_ids | local_ids)
    merged = live.merge(local, on=["osm_type", "osm_id"], suffixes=("_live", "_local"))
    assert (merged["tags_live"] == merged["tags_local"]).mean() > 0.95
    assert (merged["name_live"].fillna("") == merged["name_local"].fillna("")).mean() > 0.95
    same_kind = merged["geometry_live"].geom_type == merged["geometry_local"].geom_type
    assert same_kind.mean() > 0.95
    # the tags JSON holds OSM tags only, not osmnx's bookkeeping columns
    assert not any({"element", "id", "nodes"} & json.loads(t).keys() for t in live["tags"])
    assert fake.requests == 1
    assert fake.status_requests == 0  # osmnx's /status polling is off


def test_429_then_success_is_cached(fake, cache):
    fake.push(429)
    first = fetch_overpass(BBOX, cache, endpoint=fake.url, **FAST)
    assert fake.requests == 2
    files = _cache_files(cache)
    assert len(files) == 1 and files[0].endswith(".json")
    again = fetch_overpass(BBOX, cache, endpoint=fake.url, **FAST)
    assert fake.requests == 2  # answered from the cache
    assert again.equals(first)


def test_cache_key_ignores_client_timeout(fake, cache):
    fetch_overpass(BBOX, cache, endpoint=fake.url, **FAST)
    fetch_overpass(BBOX, cache, endpoint=fake.url, max_retries=0, backoff_s=0, timeout_s=7)
    assert fake.requests == 1


def test_504_repeatedly_fails_after_max_retries(fake, cache):
    fake.push(504, 504, 504, 504)
    with pytest.raises(OverpassError) as info:
        fetch_overpass(BBOX, cache, endpoint=fake.url, **FAST)
    assert fake.requests == FAST["max_retries"] + 1
    assert "504" in str(info.value) and fake.url in str(info.value)
    assert _cache_files(cache) == []


def test_timeout_is_retried(fake, cache):
    fake.push("timeout")
    frame = fetch_overpass(
        BBOX, cache, endpoint=fake.url, max_retries=2, backoff_s=0.01, timeout_s=0.5
    )
    assert len(frame) > 0
    assert fake.requests == 2


def test_timeouts_exhaust_retries(fake, cache):
    fake.push("timeout", "timeout")
    with pytest.raises(OverpassError, match="timed out"):
        fetch_overpass(BBOX, cache, endpoint=fake.url, max_retries=1, backoff_s=0.01, timeout_s=0.5)
    assert fake.requests == 2
    assert _cache_files(cache) == []


def test_remark_is_an_error_and_never_cached(fake, cache):
    fake.push("remark")
    with pytest.raises(OverpassError, match="remark") as info:
        fetch_overpass(BBOX, cache, endpoint=fake.url, **FAST)
    assert "Query timed out" in str(info.value)
    assert fake.requests == 1  # the same query would fail the same way: not retried
    assert _cache_files(cache) == []
    # a later healthy call asks the server again and then caches
    frame = fetch_overpass(BBOX, cache, endpoint=fake.url, **FAST)
    assert len(frame) > 0 and fake.requests == 2
    assert len(_cache_files(cache)) == 1


def test_non_json_answer_is_an_error(fake, cache):
    fake.push("garbage")
    with pytest.raises(OverpassError):
        fetch_overpass(BBOX, cache, endpoint=fake.url, **FAST)
    assert _cache_files(cache) == []


def test_unreadable_cache_file_is_replaced(fake, cache):
    fetch_overpass(BBOX, cache, endpoint=fake.url, **FAST)
    (entry,) = cache.glob("*.json")
    entry.write_text('{"elements": [', encoding="utf-8")  # as if a writer died mid-file
    frame = fetch_overpass(BBOX, cache, endpoint=fake.url, **FAST)
    assert len(frame) > 0 and fake.requests == 2
    json.loads(entry.read_text(encoding="utf-8"))


def test_empty_area(fake, cache):
    with pytest.raises(EmptyAreaError):
        fetch_overpass((10.0, 10.0, 10.01, 10.01), cache, endpoint=fake.url, **FAST)


def test_connection_refused_is_offline_error(cache):
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    endpoint = f"http://127.0.0.1:{port}/api"
    with pytest.raises(OverpassError) as info:
        fetch_overpass(BBOX, cache, endpoint=endpoint, max_retries=1, backoff_s=0.01, timeout_s=2)
    message = str(info.value)
    assert "unreachable" in message and "offline" in message and endpoint in message
    assert _cache_files(cache) == []


def test_osmnx_settings_are_restored(fake, cache):
    names = (
        "use_cache",
        "cache_folder",
        "overpass_url",
        "overpass_rate_limit",
        "overpass_settings",
        "requests_timeout",
        "requests_kwargs",
        "doh_url_template",
    )
    before = {name: getattr(ox.settings, name) for name in names}
    getaddrinfo, save = socket.getaddrinfo, ox_http._save_to_cache
    fake.push(504)
    fetch_overpass(BBOX, cache, endpoint=fake.url, **FAST)
    fake.push("remark")
    with pytest.raises(OverpassError):
        fetch_overpass((49.0, 8.4, 49.001, 8.401), cache, endpoint=fake.url, **FAST)
    assert {name: getattr(ox.settings, name) for name in names} == before
    assert socket.getaddrinfo is getaddrinfo and ox_http._save_to_cache is save


def test_malformed_bbox(cache):
    with pytest.raises(OverpassError, match="bbox"):
        fetch_overpass((49.1, 8.4, 49.0, 8.5), cache, endpoint="http://127.0.0.1:9/api")


def test_unnamed_power_lines_come_from_overpass_as_from_the_extract(shared_osm, cache):
    # Krems' 110 kV line: unnamed line ways and pylons, which carry no other queried key
    extract = shared_osm("krems.osm.gz")
    bbox = (48.4070, 15.6505, 48.4085, 15.6525)
    server = FakeOverpass(OsmStore(extract)).start()
    try:
        live = fetch_overpass(bbox, cache, endpoint=server.url, **FAST)
    finally:
        server.stop()
    local = read_extract(extract, bbox=bbox)

    def power(frame):
        return {(t, i) for t, i, tags, n in zip(frame["osm_type"], frame["osm_id"],
                                                 frame["tags"], frame["name"], strict=True)
                if json.loads(tags).get("power") in ("line", "tower") and n is None}

    assert power(live) == power(local)
    assert {t for t, _ in power(live)} == {"node", "way"}
