"""``pip install .`` works outside the checkout: the wheel carries views.sql and the SQL
examples, the committed models and the human sets, and gotpr finds them through
:func:`gotpr.settings.package_data` (importlib.resources), not through the checkout."""

from __future__ import annotations

import ast
import json
import os
import shutil
import subprocess
import sys

import pytest

from gotpr import settings

_NOT_SOURCE = shutil.ignore_patterns(".git", ".venv", "build", "*.egg-info", "__pycache__",
                                     "warehouse", ".dagster_home", ".pytest_cache",
                                     ".ruff_cache", ".hypothesis", "_data")

#: Run from an empty folder with only the installed wheel on the path (the main
#: environment's site-packages supply the dependencies).
_USE_IT = """
import json, sys
from pathlib import Path
import pandas as pd
import gotpr
from gotpr import settings
from gotpr.evaluate.human import load_set
from gotpr.retrieval.paths import checkpoint_path
from gotpr.store import sql, warehouse

root = Path("wh")
warehouse.write_table("cells", "q", pd.DataFrame({"city": ["q"], "cell_id": [0], "lat": [1.0],
                      "lon": [2.0], "n_nodes": [6], "split": ["train"]}), root)
print(json.dumps({
    "gotpr": gotpr.__file__,
    "data": {name: str(settings.package_data(name)) for name in settings.PACKAGE_DATA},
    "checkpoint": str(checkpoint_path()), "checkpoint_is_file": checkpoint_path().is_file(),
    "human_dev_rows": len(load_set()),
    "cells": int(sql.query("SELECT count(*) AS n FROM cells", root)["n"].iloc[0]),
    "examples": sorted(p.name for p in sql.EXAMPLES_DIR.glob("*.sql")),
}))
"""


def test_setup_py_copies_the_folders_settings_names():
    tree = ast.parse((settings.REPO_ROOT / "setup.py").read_text(encoding="utf-8"))
    mapping = next(ast.literal_eval(node.value) for node in tree.body
                   if isinstance(node, ast.Assign) and node.targets[0].id == "PACKAGE_DATA")
    assert mapping == settings.PACKAGE_DATA
    for name in ("sql", "models", "human_dev"):
        assert settings.package_data(name) == settings.REPO_ROOT / settings.PACKAGE_DATA[name]


@pytest.mark.slow
def test_the_wheel_works_outside_the_checkout(tmp_path):
    source = tmp_path / "source"  # built from a copy: building writes build/ and egg-info
    shutil.copytree(settings.REPO_ROOT, source, ignore=_NOT_SOURCE)
    pip = [sys.executable, "-m", "pip"]
    subprocess.run([*pip, "wheel", "--no-deps", "--no-build-isolation", "-q",
                    "-w", str(tmp_path / "dist"), str(source)],
                   check=True, capture_output=True, timeout=600)
    (wheel,) = (tmp_path / "dist").glob("gotpr-*.whl")
    site = tmp_path / "site"
    subprocess.run([*pip, "install", "--no-deps", "--no-index", "-q", "--target", str(site),
                    str(wheel)], check=True, capture_output=True, timeout=600)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("GOTPR_MODELS", "PYTHONPATH")}
    out = subprocess.run([sys.executable, "-c", _USE_IT], cwd=elsewhere, check=True,
                         env=env | {"PYTHONPATH": str(site)}, capture_output=True, text=True,
                         timeout=600).stdout
    got = json.loads(out.strip().splitlines()[-1])
    assert got["gotpr"].startswith(str(site))
    for name, path in got["data"].items():
        assert path == str(site / "gotpr" / "_data" / name), name
    assert got["checkpoint"].startswith(str(site)) and got["checkpoint_is_file"]
    assert got["human_dev_rows"] > 0 and got["cells"] == 1
    assert got["examples"] == sorted(p.name for p in
                                     (settings.REPO_ROOT / "sql" / "examples").glob("*.sql"))
