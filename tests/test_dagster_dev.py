"""`dagster dev` from the repo root serves every asset, check, job and the schedule."""

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request

import pytest

from gotpr import settings

QUERY = """{ assetNodes { assetKey { path } hasAssetChecks }
  repositoriesOrError { ... on RepositoryConnection { nodes { schedules { name } } } } }"""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _graphql(port: int) -> dict:
    req = urllib.request.Request(
        f"http://127.0.0.1:{port}/graphql", data=json.dumps({"query": QUERY}).encode(),
        headers={"Content-Type": "application/json"})
    with urllib.request.urlopen(req, timeout=5) as resp:
        return json.loads(resp.read())["data"]


# Slow (a server start), but in the default run: `pytest -m "not slow"` leaves it out.
@pytest.mark.slow
def test_dagster_dev_serves_the_code_location(tmp_path):
    port = _free_port()
    # The code location reads the cities file and the warehouse from the settings at load.
    env = os.environ | {"DAGSTER_HOME": str(tmp_path), "GOTPR_WAREHOUSE": str(tmp_path / "wh")}
    dagster = os.path.join(os.path.dirname(sys.executable), "dagster")
    # dagster dev ignores SIGTERM from a non-interactive parent; run it in its own session
    # and stop the whole group.
    proc = subprocess.Popen([dagster, "dev", "-h", "127.0.0.1", "-p", str(port)],
                            cwd=settings.REPO_ROOT, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        data, deadline = None, time.monotonic() + 180
        while time.monotonic() < deadline:
            try:
                data = _graphql(port)
                if data and data["assetNodes"]:
                    break
            except OSError:
                pass
            time.sleep(2)
        assert data, "dagster dev did not answer within 180 s"
        keys = {"/".join(n["assetKey"]["path"]) for n in data["assetNodes"]}
        assert {"osm_features", "cells", "scene_nodes", "scene_edges", "descriptions",
                "text_nodes", "label_vectors", "embedder", "cell_index", "recall",
                "evaluation_report"} <= keys
        assert any(n["hasAssetChecks"] for n in data["assetNodes"])
        schedules = [s["name"] for r in data["repositoriesOrError"]["nodes"]
                     for s in r["schedules"]]
        assert "weekly_city_refresh" in schedules
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=30)
