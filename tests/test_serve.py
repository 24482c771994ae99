"""``gotpr serve``: a real uvicorn process on loopback answering for a built city."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.parse
import urllib.request

import conftest
import pytest

from gotpr import settings
from gotpr.retrieval.locate import Locator
from gotpr.retrieval.paths import checkpoint_path
from gotpr.serve import MAX_TOP_K

TEST_CITIES = str(conftest.TEST_CITIES)  # the test cities file tests/conftest.py writes

pytestmark = pytest.mark.skipif(not checkpoint_path().exists(),
                                reason="the committed embedder checkpoint is missing")

CITY = "kitti"
TEXTS = [
    "a church north of me, a bank east of it",
    "I'm standing next to a tram stop; there is a cafe to my east and a pharmacy behind me",
    "zorbleflax to my left",  # a label no map holds: embedded on first use
]


@pytest.fixture(scope="module")
def built(tmp_path_factory, shared_osm):
    """KITTI built through the Dagster pipeline (warehouse, text, retrieval) in a tmp dir."""
    shared_osm("karlsruhe-kitti-0005.osm.bz2")
    base = tmp_path_factory.mktemp("serve")
    root = base / "wh"
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("GOTPR_WAREHOUSE", str(root))
        mp.setenv("DAGSTER_HOME", str(base / "dagster_home"))
        (base / "dagster_home").mkdir()
        from pipelines.build import build_city

        build_city(CITY, cities_file=str(TEST_CITIES), select="warehouse,text,retrieval")
    return root


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _get(url: str) -> tuple[int, str, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=60) as resp:
            return resp.status, resp.headers.get("content-type", ""), resp.read()
    except urllib.error.HTTPError as exc:
        return exc.code, exc.headers.get("content-type", ""), exc.read()


@pytest.fixture(scope="module")
def server(built, tmp_path_factory):
    """``gotpr serve --city kitti`` in its own session, stopped by its pid."""
    port = _free_port()
    env = dict(os.environ, GOTPR_WAREHOUSE=str(built), GOTPR_CITIES=str(TEST_CITIES),
               HF_HUB_OFFLINE="1")
    log = tmp_path_factory.mktemp("serve_log") / "serve.log"
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            [sys.executable, "-m", "pipelines.cli", "serve", "--city", CITY, "--port", str(port)],
            env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 180
        while True:
            if proc.poll() is not None:
                pytest.fail(f"gotpr serve exited {proc.returncode}: {log.read_text()[-2000:]}")
            try:
                status, _, body = _get(base + "/health")
                if status == 200:
                    break
            except OSError:
                pass
            if time.monotonic() > deadline:
                pytest.fail(f"gotpr serve did not answer: {log.read_text()[-2000:]}")
            time.sleep(0.3)
        assert json.loads(body) == {"status": "ok", "cities": [CITY]}
        yield base, proc
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.kill(proc.pid, signal.SIGKILL)
                proc.wait(timeout=30)


@pytest.fixture(scope="module")
def locator(built):
    return Locator.open(CITY, root=built, cities_file=str(TEST_CITIES))


def _locate_url(base: str, **params) -> str:
    return f"{base}/locate?{urllib.parse.urlencode(params)}"


def _without_timings(doc: dict) -> dict:
    return {k: v for k, v in doc.items() if k != "timings_ms"}


@pytest.mark.parametrize("method", ["hybrid", "bm25", "match"])
def test_locate_json_equals_the_locators_answer(server, locator, method):
    base, _ = server
    for text in TEXTS:
        status, ctype, body = _get(_locate_url(base, city=CITY, q=text, k=4, method=method))
        assert status == 200 and ctype.startswith("application/json")
        served = json.loads(body)
        direct = json.loads(json.dumps(locator.locate(text, top_k=4, method=method).to_json()))
        assert _without_timings(served) == _without_timings(direct)
        assert set(served["timings_ms"]) == set(direct["timings_ms"])
        assert served["timings_ms"]["total"] > 0
        assert [r["rank"] for r in served["results"]] == [1, 2, 3, 4]


def test_default_k_and_method(server, locator):
    base, _ = server
    status, _, body = _get(f"{base}/locate?city={CITY}&q=a+church+north+of+me")
    served = json.loads(body)
    assert status == 200 and served["method"] == "hybrid" and len(served["results"]) == 5
    direct = locator.locate("a church north of me").to_json()
    assert [r["cell_id"] for r in served["results"]] == [r["cell_id"] for r in direct["results"]]


def test_html_page_and_city_list(server):
    base, _ = server
    status, ctype, body = _get(base + "/")
    page = body.decode("utf-8")
    assert status == 200 and ctype.startswith("text/html")
    assert "<textarea" in page and f"<option>{CITY}</option>" in page
    assert 'fetch("locate?"' in page and "<svg" in page
    assert "http://" not in page.replace('"http://www.w3.org/2000/svg"', "")  # no CDN
    assert "https://" not in page
    status, _, body = _get(base + "/cities")
    cities = json.loads(body)
    assert status == 200 and list(cities) == [CITY]
    assert cities[CITY]["n_cells"] == len(cities[CITY]["cells"]) > 10
    lat, lon = cities[CITY]["cells"][0]
    assert 48.9 < lat < 49.1 and 8.3 < lon < 8.5


def test_folium_map_page(server):
    base, _ = server
    status, ctype, body = _get(f"{base}/map?city={CITY}&q=a+church+north+of+me&k=3")
    assert status == 200 and ctype.startswith("text/html")
    assert b"L.circle" in body and body.count(b"L.marker") == 3


BAD = [
    ({"q": "a church"}, 400, "missing parameter 'city'"),
    ({"city": "", "q": "a church"}, 400, "missing parameter 'city'"),
    ({"city": "atlantis", "q": "a church"}, 404, "city 'atlantis' is not loaded"),
    ({"city": CITY}, 400, "missing parameter 'q'"),
    ({"city": CITY, "q": ""}, 400, "empty description"),
    ({"city": CITY, "q": "   \n "}, 400, "empty description"),
    ({"city": CITY, "q": "a" * 100_000}, 413, "100000 characters, over the limit"),
    ({"city": CITY, "q": "é" * 100_000}, 413, "100000 characters, over the limit"),
    ({"city": CITY, "q": "a" * (settings.MAX_TEXT_CHARS + 1)}, 413, "over the limit"),
    ({"city": CITY, "q": "a church", "k": "0"}, 400, "k must be between 1 and"),
    ({"city": CITY, "q": "a church", "k": "-3"}, 400, "k must be between 1 and"),
    ({"city": CITY, "q": "a church", "k": str(MAX_TOP_K + 1)}, 400, "k must be between 1 and"),
    ({"city": CITY, "q": "a church", "k": "five"}, 400, "k must be an integer"),
    ({"city": CITY, "q": "a church", "method": "psychic"}, 400, "unknown method 'psychic'"),
]


@pytest.mark.parametrize(("params", "status", "message"), BAD)
def test_bad_requests_get_a_one_line_json_error(server, params, status, message):
    base, _ = server
    got, ctype, body = _get(f"{base}/locate?{urllib.parse.urlencode(params)}")
    assert got == status and ctype.startswith("application/json")
    error = json.loads(body)["error"]
    assert "\n" not in error and len(error) < 300
    assert message in error


def test_markup_only_is_answered_with_a_note(server):
    base, _ = server
    status, _, body = _get(_locate_url(base, city=CITY, q="<b></b>", k=2))
    served = json.loads(body)
    assert status == 200 and served["query_graph"]["nodes"] == []
    assert any("no object recognised" in note for note in served["notes"])


def test_unknown_endpoint_and_server_still_answers(server):
    base, proc = server
    status, ctype, body = _get(base + "/nowhere")
    assert status == 404 and json.loads(body)["error"] == "no such endpoint: /nowhere"
    status, _, _ = _get(_locate_url(base, city=CITY, q="a church north of me", k=1))
    assert status == 200 and proc.poll() is None


def test_sigterm_stops_the_server_cleanly(built, tmp_path):
    """A second server, stopped by SIGTERM to its pid: exit 0, port released."""
    port = _free_port()
    env = dict(os.environ, GOTPR_WAREHOUSE=str(built), GOTPR_CITIES=str(TEST_CITIES),
               HF_HUB_OFFLINE="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "pipelines.cli", "serve", "--city", CITY, "--port", str(port)],
        env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + 180
        while time.monotonic() < deadline and proc.poll() is None:
            try:
                if _get(f"http://127.0.0.1:{port}/health")[0] == 200:
                    break
            except OSError:
                time.sleep(0.3)
        assert proc.poll() is None
        os.kill(proc.pid, signal.SIGTERM)
        assert proc.wait(timeout=30) == 0
        with pytest.raises(OSError):
            _get(f"http://127.0.0.1:{port}/health")
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)


def test_serve_refuses_an_unbuilt_city(tmp_path):
    env = dict(os.environ, GOTPR_WAREHOUSE=str(tmp_path / "empty"),
               GOTPR_CITIES=str(TEST_CITIES), HF_HUB_OFFLINE="1")
    done = subprocess.run([sys.executable, "-m", "pipelines.cli", "serve", "--city", CITY,
                           "--port", str(_free_port())], env=env, capture_output=True,
                          text=True, timeout=120, start_new_session=True)
    assert done.returncode == 2
    assert "is not built yet" in done.stderr and done.stderr.count("\n") == 1
