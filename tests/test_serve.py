"""``gotpr serve``: a real uvicorn process on loopback answering for a built city."""

from __future__ import annotations

import html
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
import xml.etree.ElementTree as ET
from pathlib import Path

import conftest
import pytest

from gotpr import settings
from gotpr.locate.locator import Locator
from gotpr.retrieval.paths import checkpoint_path
from gotpr.serve import MAX_TOP_K
from gotpr.subprocs import stop_process

TEST_CITIES = str(conftest.TEST_CITIES)  # the test cities file tests/conftest.py writes

pytestmark = pytest.mark.skipif(not checkpoint_path().exists(),
                                reason="the committed embedder checkpoint is missing")

CITY = "kitti"
CHROMIUM = Path("/usr/bin/chromium")
TEXTS = [
    "a church north of me, a bank east of it",
    "I'm standing next to a tram stop; there is a cafe to my east and a pharmacy behind me",
    "zorbleflax to my left",  # a label no map holds: embedded on first use
]


@pytest.fixture(scope="module")
def built(kitti_built):
    """The session's KITTI warehouse (warehouse, text, retrieval; tests/conftest.py)."""
    return kitti_built.root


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
        stop_process(proc)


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


def test_offline_map_page(server):
    """``/map``: the answers' neighbourhood drawn from the warehouse; no script, no CDN."""
    base, _ = server
    status, ctype, body = _get(f"{base}/map?city={CITY}&q=a+church+north+of+me&k=3")
    page = body.decode("utf-8")
    assert status == 200 and ctype.startswith("text/html")
    with urllib.request.urlopen(f"{base}/map?city={CITY}&q=a+church", timeout=60) as resp:
        assert resp.headers["Content-Security-Policy"].startswith("default-src 'none'")
    assert page.count('class="uncertainty"') == 3 and 'class="building"' in page
    assert "<script" not in page and "https://" not in page
    assert "http://" not in page.replace('xmlns="http://www.w3.org/2000/svg"', "")


#: Issue 20 row 4: this description ran script in folium's /map; markup beside it.
XSS = ["a church and the X${alert(document.domain)}Y to my east",
       'a "><img src=x onerror=alert(1)> cafe north of me, a <script>alert(2)</script> bank']


@pytest.mark.parametrize("text", XSS)
def test_description_text_never_becomes_markup(server, text):
    """What a description says reaches /map and the page's SVG only as escaped text."""
    base, _ = server
    status, _, body = _get(f"{base}/map?{urllib.parse.urlencode({'city': CITY, 'q': text})}")
    page = body.decode("utf-8")
    assert status == 200 and "<script" not in page and "<img" not in page
    assert html.escape(text, quote=True) in page  # the description, shown as text
    status, _, body = _get(_locate_url(base, city=CITY, q=text, k=3, map="svg"))
    served = json.loads(body)
    svg = ET.fromstring(served["map_svg"])  # well-formed: the page's DOMParser takes it
    assert svg.tag == "{http://www.w3.org/2000/svg}svg"
    assert not [el for el in svg.iter() if el.tag.rsplit("}", 1)[-1] in ("script", "img",
                                                                         "foreignObject")]
    assert all(not key.startswith("on") for el in svg.iter() for key in el.attrib)
    circles = [el for el in svg.iter() if el.get("class") == "uncertainty"]
    assert len(circles) == len(served["results"]) == 3


def test_locate_map_parameter_is_checked(server):
    base, _ = server
    status, _, body = _get(_locate_url(base, city=CITY, q="a church", map="png"))
    assert status == 400 and json.loads(body)["error"] == "map must be 'svg' or left out"


def test_page_draws_the_map_in_headless_chromium(server, tmp_path):
    """The page draws the answers' SVG with its circles; the payload of issue 20 row 4
    runs nowhere (a dialog or a page error fails the test)."""
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} not found: install Debian's chromium package")
    sync_playwright = pytest.importorskip("playwright.sync_api").sync_playwright
    base, _ = server
    dialogs, errors = [], []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True)
        try:
            page = browser.new_page(viewport={"width": 1200, "height": 1000})
            page.on("dialog", lambda d: (dialogs.append(d.message), d.dismiss()))
            page.on("pageerror", lambda exc: errors.append(str(exc)))
            page.set_default_timeout(30_000)
            page.goto(base + "/")
            page.locator("#map circle").first.wait_for(state="attached")  # the cell overview
            for i, text in enumerate(XSS):
                page.fill("#q", text)
                page.fill("#k", "3")
                page.click("button")
                page.locator("#map.gotpr-map circle.uncertainty").nth(2).wait_for(
                    state="attached")
                assert page.locator("#map circle.uncertainty").count() == 3
                assert page.locator("#map g.building path").count() >= 1
                assert page.locator("#res tbody tr").count() == 3
                page.screenshot(path=str(tmp_path / f"page-{i}.png"))
                # the next query must replace the map, not keep this one
                page.evaluate("document.getElementById('map').classList.remove('gotpr-map')")
            page.goto(f"{base}/map?{urllib.parse.urlencode({'city': CITY, 'q': XSS[0]})}")
            page.locator("svg circle.uncertainty").first.wait_for(state="attached")
            assert page.get_by_text(XSS[0]).count() == 1
            page.screenshot(path=str(tmp_path / "map.png"), full_page=True)
        finally:
            browser.close()
    assert not dialogs, f"script from the description ran: {dialogs}"
    assert not errors, f"JavaScript errors: {errors}"
    print(f"screenshots in {tmp_path}")


BAD = [
    ({"q": "a church"}, 400, "missing parameter 'city'"),
    ({"city": "", "q": "a church"}, 400, "missing parameter 'city'"),
    ({"city": "atlantis", "q": "a church"}, 404, "city 'atlantis' is not loaded"),
    ({"city": CITY.upper(), "q": "a church"}, 404,
     f"city {CITY.upper()!r} is not loaded (did you mean {CITY!r}?)"),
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
    ({"city": CITY, "q": "a church", "k": "5_0"}, 400, "k must be an integer"),
    ({"city": CITY, "q": "a church", "k": " 5"}, 400, "k must be an integer"),
    ({"city": CITY, "q": "a church", "method": "ged"}, 403, "start gotpr serve with --allow"),
    ({"city": CITY, "q": "a church", "method": "rerank_all"}, 403, "is not served here"),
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


def test_other_http_methods_get_a_json_405(server):
    base, _ = server
    request = urllib.request.Request(_locate_url(base, city=CITY, q="a church"), method="POST",
                                     data=b"")
    try:
        urllib.request.urlopen(request, timeout=60)
        raise AssertionError("POST was answered")
    except urllib.error.HTTPError as exc:
        assert exc.code == 405
        assert json.loads(exc.read())["error"] == ("method POST is not allowed on /locate; "
                                                   "use GET")


def _start(built, *extra) -> tuple[str, subprocess.Popen]:
    port = _free_port()
    env = dict(os.environ, GOTPR_WAREHOUSE=str(built), GOTPR_CITIES=str(TEST_CITIES),
               HF_HUB_OFFLINE="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "pipelines.cli", "serve", "--city", CITY, "--port", str(port),
         *extra], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        start_new_session=True)
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            if _get(base + "/health")[0] == 200:
                return base, proc
        except OSError:
            time.sleep(0.3)
    proc.kill()
    pytest.fail(f"gotpr serve did not start: {proc.communicate()[1][-2000:]}")


def _raw(port: int, head: bytes) -> socket.socket:
    sock = socket.create_connection(("127.0.0.1", port), timeout=60)
    sock.sendall(head)
    return sock


def _timed_get(url: str) -> float:
    started = time.monotonic()
    status, _, body = _get(url)
    assert status == 200, body
    return time.monotonic() - started


@pytest.mark.slow
def test_hung_up_heavy_requests_are_dropped_and_half_sent_heads_closed(built):
    """Row 5: clients that hang up stop costing anything, and half-sent requests do not
    hold connections. Times here are relative to one heavy request of the same run."""
    base, proc = _start(built, "--allow-heavy", "--request-budget", "120")
    port = int(base.rsplit(":", 1)[1])
    try:
        heavy = _locate_url(base, city=CITY, q=TEXTS[1], k=100, method="rerank_all")
        one = min(_timed_get(heavy) for _ in range(3))
        head = (f"GET {heavy[len(base):]} HTTP/1.1\r\nHost: x\r\n\r\n").encode()
        n = 80
        flood = [_raw(port, head) for _ in range(n)]
        time.sleep(0.5)
        for sock in flood:  # every client hangs up before its answer
            sock.close()
        # Queued behind n heavy requests this would take about n * one; dropped, it does not.
        waited = _timed_get(_locate_url(base, city=CITY, q=TEXTS[0], k=3, method="bm25"))
        print(f"one heavy request {one:.2f} s; bm25 after {n} hung-up heavy ones {waited:.2f} s")
        # All n computed would take n * one at least; dropped, it takes about one query.
        assert waited < n * one / 2

        half = [_raw(port, b"GET /health HTTP/1.1\r\nHost: x\r\n") for _ in range(50)]
        assert _get(base + "/health")[0] == 200  # still answering while they hang
        deadline = time.monotonic() + 60
        for sock in half:  # the server closes each after its head timeout
            sock.settimeout(max(1.0, deadline - time.monotonic()))
            assert sock.recv(1024) == b""
            sock.close()
        assert proc.poll() is None
    finally:
        stop_process(proc)


def test_a_request_over_its_budget_is_a_json_503(built):
    base, proc = _start(built, "--allow-heavy", "--request-budget", "0.001")
    try:
        status, ctype, body = _get(_locate_url(base, city=CITY, q=TEXTS[1], k=5,
                                               method="rerank_all"))
        assert status == 503 and ctype.startswith("application/json")
        assert "longer than its budget of 0.001 s" in json.loads(body)["error"]
        assert _get(base + "/health")[0] == 200
    finally:
        stop_process(proc)


def test_a_busy_or_bad_port_is_one_line(built):
    env = dict(os.environ, GOTPR_WAREHOUSE=str(built), GOTPR_CITIES=str(TEST_CITIES),
               HF_HUB_OFFLINE="1")
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        for port, message in ((busy.getsockname()[1], "cannot listen on 127.0.0.1:"),
                              (99999, "--port must be between 1 and 65535, got 99999")):
            done = subprocess.run([sys.executable, "-m", "pipelines.cli", "serve", "--city",
                                   CITY, "--port", str(port)], env=env, capture_output=True,
                                  text=True, timeout=120, start_new_session=True)
            assert done.returncode == 2, done.stderr
            assert message in done.stderr and done.stderr.count("\n") == 1


@pytest.mark.slow  # a second server process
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


def _republish_with_street_names(root: Path, name: str) -> None:
    """A second generation of the city whose named streets are all called ``name``."""
    from gotpr.store import generations
    from gotpr.store import warehouse as wh

    frame = wh.read_table("osm_features", CITY, root)
    streets = frame["tags"].str.contains('"highway"') & frame["name"].notna()
    frame.loc[streets, "name"] = name
    frame.loc[streets, "tags"] = [json.dumps({**json.loads(t), "name": name})
                                  for t in frame.loc[streets, "tags"]]
    generations.join(root, CITY, "republish")
    try:
        wh.write_table("osm_features", CITY, frame, root)
        generations.publish(root, CITY, "republish")
    finally:
        generations.leave(root, CITY)


def test_the_map_is_drawn_from_the_generation_the_locator_opened(kitti_copy):
    """A city republished while a locator (or ``gotpr serve``) is open: its questions and
    its map still come from the generation its answers do; a locator opened after draws
    the new one."""
    from gotpr.report.svgmap import city_drawing
    from gotpr.store import generations

    renamed = "Zweite Generationsstrasse"
    before = Locator.open(CITY, root=kitti_copy, cities_file=TEST_CITIES)
    base, proc = _start(kitti_copy)
    try:
        _republish_with_street_names(kitti_copy, renamed)
        assert before.generation is not None
        assert generations.current(kitti_copy, CITY) != before.generation
        drawn = {n for n in city_drawing(before).names if n}
        assert renamed not in drawn and len(drawn) > 5
        assert before.map_features() is before.map_features()  # read once, kept
        keys = before.questioner().keys
        assert not [k for k in keys if renamed in k]
        assert [k for k in keys if k.startswith("street|")]
        status, _, body = _get(_locate_url(base, city=CITY, q=TEXTS[0], k=3, map="svg"))
        svg = json.loads(body)["map_svg"]
        assert status == 200 and renamed not in svg
        assert _texts_of_class(svg, "street-name") & drawn
    finally:
        stop_process(proc)
    after = Locator.open(CITY, root=kitti_copy, cities_file=TEST_CITIES)
    assert renamed in set(city_drawing(after).names)


def _texts_of_class(svg: str, cls: str) -> set[str]:
    return {"".join(el.itertext()) for el in ET.fromstring(svg).iter()
            if cls in (el.get("class") or "").split()}


def _republish(root: Path, snapshot_id: str) -> dict:
    """A new generation of the city (its tables carried over) recorded as ``snapshot_id``."""
    from gotpr.store import generations

    generations.join(root, CITY, f"republish-{snapshot_id}")
    try:
        return generations.publish(root, CITY, f"republish-{snapshot_id}",
                                   snapshot_id=snapshot_id)
    finally:
        generations.leave(root, CITY)


def test_a_served_city_keeps_its_generation_through_later_publishes(kitti_copy):
    """Six publishes while ``gotpr serve`` runs (pruning keeps four superseded snapshots):
    the generation the server opened is held, so its first map and questions, read only
    then, still come from it; once the server is gone the next publish prunes it."""
    from gotpr.report.svgmap import city_drawing
    from gotpr.store import generations

    opened = generations.current(kitti_copy, CITY)
    local = Locator.open(CITY, root=kitti_copy, cities_file=TEST_CITIES)
    base, proc = _start(kitti_copy)
    try:
        pruned = [p for i in range(6) for p in _republish(kitti_copy, f"t{i}")["pruned"]]
        assert pruned and opened.name not in pruned and opened.is_dir()
        status, _, body = _get(_locate_url(base, city=CITY, q=TEXTS[1], k=3, map="svg"))
        assert status == 200, body
        assert _texts_of_class(json.loads(body)["map_svg"], "street-name")
        assert local.map_features() is not None and local.questioner() is not None
        assert {n for n in city_drawing(local).names if n}
    finally:
        stop_process(proc)
    local.close()
    assert opened.name in _republish(kitti_copy, "t6")["pruned"] and not opened.exists()


def test_why_names_an_object_only_for_a_label_of_its_kind(locator):
    """Every object "why" names is like the text's word (label similarity 0.5 or more
    with one of its descriptors), though weaker likenesses still score: "a church" is
    never answered with a restaurant's name. The confidence is the same as before the
    weak ones were left out (it reads them all)."""
    from gotpr.position.refine import WHY_MIN_SIMILARITY

    city, sim = locator.retriever.city, locator.retriever.sim
    cell_of = {(t, int(i)): (r, c) for r, c, t, i in zip(
        city.nodes["cell_id"].map(dict(zip(city.cell_ids.tolist(), range(len(city)),
                                           strict=True))),
        city.nodes["node_id"], city.nodes["osm_type"], city.nodes["osm_id"], strict=True)}
    shown = 0
    for text in [*TEXTS, "a restaurant south of me and a church to my west",
                 "a school to my north, a playground beside it"]:
        answer = locator.locate(text, top_k=5)
        for result in answer.results:
            for m in result.matches:
                row, col = cell_of[(m.osm_type, m.osm_id)]
                terms = [city.terms[t] for t in city.term_idx[row, col] if t >= 0]
                assert sim([m.query_label], terms).max() >= WHY_MIN_SIMILARITY, (text, m)
                shown += 1
    assert shown > 10
