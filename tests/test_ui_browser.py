"""The Dagster UI after a demo build, seen in headless Chromium (Debian's ``chromium``).

The test builds the ``kitti`` test city (warehouse, text, retrieval and evaluation
groups) into a persistent ``DAGSTER_HOME``, starts ``dagster dev`` on loopback on that
instance and opens its pages with Playwright driving ``/usr/bin/chromium``. It fails on
a missing element and on any JavaScript error the pages raise; each page's screenshot is
kept under the test's tmp folder (pytest's basetemp, never the repo) and its path printed.
"""

from __future__ import annotations

import json
import os
import re
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest
from conftest import TEST_CITIES

from gotpr import settings
from gotpr.cities import load_cities

pytestmark = pytest.mark.slow  # a headless browser over a built city

CHROMIUM = Path("/usr/bin/chromium")
CITY = "kitti"
WAREHOUSE_ASSETS = ("osm_features", "cells", "scene_nodes", "scene_edges",
                    "scene_node_terms", "snapshots")
QUERY = "{ assetNodes { assetKey { path } } }"
TIMEOUT_MS = 20_000


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_code_location(port: int, proc: subprocess.Popen, log: Path,
                            seconds: float = 120) -> None:
    """Wait until ``dagster dev`` answers GraphQL with the code location's assets.

    Raises
    ------
    AssertionError
        The server exited, or did not list the assets within ``seconds``.
    """
    req = urllib.request.Request(
        f"http://127.0.0.1:{port}/graphql", data=json.dumps({"query": QUERY}).encode(),
        headers={"Content-Type": "application/json"})
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        assert proc.poll() is None, f"dagster dev exited: {log.read_text()[-3000:]}"
        try:
            with urllib.request.urlopen(req, timeout=5) as resp:
                if json.loads(resp.read())["data"]["assetNodes"]:
                    return
        except (OSError, KeyError, TypeError, ValueError):
            pass
        time.sleep(1)
    raise AssertionError(f"dagster dev listed no assets within {seconds:.0f} s: "
                         f"{log.read_text()[-3000:]}")


@pytest.fixture()
def sync_playwright():
    """Playwright's ``sync_playwright``, or a skip saying what is missing.

    Requested before ``demo_ui``, so that a machine without a browser skips before the
    build.
    """
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} not found: install Debian's chromium package "
                    "(apt-get install chromium; .ci/run does)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        pytest.skip("the playwright Python package is not installed (pip install -e '.[dev]')")
    return sync_playwright


@pytest.fixture()
def demo_ui(tmp_path, monkeypatch, shared_osm):
    """A ``kitti`` demo build recorded in a persistent instance, served by ``dagster dev``.

    Yields the UI's base URL.
    """
    shared_osm("karlsruhe-kitti-0005.osm.bz2")
    home = tmp_path / "dagster_home"
    home.mkdir()
    monkeypatch.setenv("DAGSTER_HOME", str(home))
    monkeypatch.setenv("GOTPR_WAREHOUSE", str(tmp_path / "wh"))
    from pipelines.build import build_city

    result = build_city(CITY, select="warehouse,text,retrieval,evaluation")
    assert result.success
    port = _free_port()
    log = tmp_path / "dagster-dev.log"
    dagster = os.path.join(os.path.dirname(sys.executable), "dagster")
    with open(log, "wb") as out:
        # dagster dev ignores SIGTERM from a non-interactive parent; run it in its own
        # session and stop that process group.
        proc = subprocess.Popen([dagster, "dev", "-h", "127.0.0.1", "-p", str(port)],
                                cwd=settings.REPO_ROOT, env=dict(os.environ), stdout=out,
                                stderr=subprocess.STDOUT, start_new_session=True)
    try:
        _wait_for_code_location(port, proc, log)
        yield f"http://127.0.0.1:{port}"
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)


class _Pages:
    """One browser page: visits, screenshots and the JavaScript errors seen so far."""

    def __init__(self, page, base: str, shots: Path):
        self.page, self.base, self.shots = page, base, shots
        self.errors: list[str] = []
        self.paths: list[Path] = []
        page.on("pageerror", lambda exc: self.errors.append(f"{page.url}: {exc}"))
        page.set_default_timeout(TIMEOUT_MS)

    def open(self, path: str, ready: str):
        """Go to ``path`` and wait until the text ``ready`` is visible."""
        self.page.goto(self.base + path)
        self.page.get_by_text(ready, exact=True).first.wait_for(state="visible")
        return self.page

    def shot(self, name: str) -> Path:
        """Screenshot the page as ``<name>.png``; fail if a JavaScript error was raised."""
        path = self.shots / f"{len(self.paths):02d}-{name}.png"
        self.page.screenshot(path=str(path))
        self.paths.append(path)
        print(f"screenshot: {path}")
        assert not self.errors, f"JavaScript errors: {self.errors}"
        return path

    def markdown(self, key: str):
        """Open the ``[Show Markdown]`` dialog of the metadata row ``key``; return it."""
        row = self.page.locator("tr").filter(
            has=self.page.get_by_text(key, exact=True)).filter(has_text="[Show Markdown]")
        row.first.get_by_text("[Show Markdown]").click()
        dialog = self.page.get_by_role("dialog")
        dialog.get_by_text(key, exact=True).first.wait_for(state="visible")
        return dialog

    def close_dialog(self) -> None:
        """Close the open dialog and wait until it is gone."""
        self.page.get_by_role("dialog").get_by_role("button", name="Close").click()
        self.page.get_by_role("dialog").wait_for(state="detached")


def _at_least(locator, n: int) -> None:
    """Wait until ``locator`` matches ``n`` or more visible elements; fail if it does not."""
    locator.nth(n - 1).wait_for(state="visible")
    assert locator.count() >= n, (locator, locator.count())


def _images(dialog) -> list[dict]:
    return dialog.locator("img").evaluate_all(
        "els => els.map(e => ({src: e.src.slice(0, 22), width: e.naturalWidth,"
        " complete: e.complete}))")


def _assert_rendered_png(dialog, what: str) -> None:
    dialog.locator("img").first.wait_for(state="visible")
    dialog.page.wait_for_function(
        "els => els.every(e => e.complete)", arg=dialog.locator("img").element_handles())
    images = _images(dialog)
    assert images, f"{what}: no <img> in the markdown dialog"
    assert all(i["src"].startswith("data:image/png") and i["width"] > 0 for i in images), (
        f"{what}: images not rendered: {images}")


def test_dagster_ui_in_headless_chromium(sync_playwright, demo_ui, tmp_path):
    """Graph, partitions, metadata images and tables, checks and the schedule render."""
    shots = tmp_path / "screenshots"
    shots.mkdir()
    started = time.monotonic()
    with sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=str(CHROMIUM), headless=True)
        try:
            # Tall enough for the whole city_warehouse graph: every per-city asset feeds
            # snapshots (the publishing step), so the group's lineage no longer fits 1000 px.
            ui = _Pages(browser.new_page(viewport={"width": 2400, "height": 3200}),
                        demo_ui, shots)
            # First visit on a fresh instance: the community dialog covers the page.
            page = ui.page
            page.goto(demo_ui + "/asset-groups")
            page.get_by_text("Join the Dagster community").wait_for(state="visible")
            ui.shot("community-dialog")
            page.get_by_role("button", name="Skip").click()
            page.get_by_text("Join the Dagster community").wait_for(state="detached")

            # The global lineage: one node per asset group.
            for group in ("city_warehouse", "text", "retrieval", "evaluation"):
                assert page.get_by_text(group, exact=True).count() >= 1, group
            ui.shot("global-lineage")

            # The city_warehouse group's graph: every asset, checks passed, partitions.
            page = ui.open("/locations/gotpr/asset-groups/city_warehouse", "scene_nodes")
            for asset in WAREHOUSE_ASSETS:
                page.get_by_text(asset, exact=True).first.wait_for(state="visible")
            _at_least(page.get_by_text("2 / 2 Passed"), 2)  # scene_nodes, scene_edges
            _at_least(page.get_by_text("1 / 1 Passed"), 1)  # cells
            _at_least(page.get_by_text("Latest event"), len(WAREHOUSE_ASSETS))
            n_cities = len(load_cities(TEST_CITIES))
            _at_least(page.get_by_text(f"{n_cities} partitions"), len(WAREHOUSE_ASSETS))
            ui.shot("city-warehouse-graph")

            # The city partitions of an asset; kitti is the materialized one.
            page = ui.open("/assets/cells?view=partitions", CITY)
            for city in ("kitti", "sydney_cbd", "toronto_downtown", "krems_dev"):
                page.get_by_text(city, exact=True).first.wait_for(state="visible")
            page.get_by_text("Materialized (1)").wait_for(state="visible")
            ui.shot("cells-partitions")

            # The cells metadata of kitti: scalar rows, and the cell map as a PNG.
            page = ui.open(f"/assets/cells?partition={CITY}", "mean_nodes")
            for key in ("bytes", "splits", "mean_nodes", "map", "map_path"):
                page.get_by_text(key, exact=True).first.wait_for(state="visible")
            assert page.get_by_text(re.compile(r'"train": \d+')).count() == 1
            ui.shot("cells-metadata")
            dialog = ui.markdown("map")
            _assert_rendered_png(dialog, "cell map")
            ui.shot("cells-map")
            ui.close_dialog()

            # The recall metadata: markdown tables and the recall@k plot.
            page = ui.open(f"/assets/recall?partition={CITY}", "recall_exact_cell")
            ui.shot("recall-metadata")
            dialog = ui.markdown("recall_exact_cell")
            table = dialog.locator("table")
            table.wait_for(state="visible")
            headers = table.locator("th").all_inner_texts()
            assert headers[:3] == ["tier", "method", "R@1"], headers
            rows = table.locator("tbody tr")
            assert rows.count() >= 3, rows.count()
            assert re.fullmatch(r"[01]\.\d{3}", rows.first.locator("td").nth(2).inner_text())
            ui.shot("recall-table")
            ui.close_dialog()
            dialog = ui.markdown("plot")
            _assert_rendered_png(dialog, "recall plot")
            ui.shot("recall-plot")
            ui.close_dialog()

            # The asset checks of scene_nodes, with their latest results.
            page = ui.open(f"/assets/scene_nodes?view=checks&partition={CITY}",
                           "positions_finite")
            page.get_by_text("positions_in_radius", exact=True).first.wait_for(state="visible")
            _at_least(page.get_by_text("Succeeded", exact=True), 2)
            page.get_by_text("Passed", exact=True).first.wait_for(state="visible")
            page.get_by_text("This is a blocking asset check.").wait_for(state="visible")
            ui.shot("scene-nodes-checks")

            # The schedule.
            page = ui.open("/automation", "weekly_city_refresh")
            page.get_by_text(re.compile("At 03:00 AM UTC, only on Monday")).first.wait_for(
                state="visible")
            ui.shot("automation")
        finally:
            browser.close()
    assert not ui.errors, f"JavaScript errors: {ui.errors}"
    assert len(ui.paths) == 11 and all(p.stat().st_size > 10_000 for p in ui.paths)
    print(f"browser checks took {time.monotonic() - started:.1f} s; "
          f"screenshots in {shots}")
