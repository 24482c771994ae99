"""The import graph of gotpr, assets and pipelines points down the layers, with no cycle."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def check_layers():
    path = ROOT / "tools" / "check_layers.py"
    spec = importlib.util.spec_from_file_location("check_layers", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["check_layers"] = module
    spec.loader.exec_module(module)
    return module


def test_project_imports_point_down_without_cycles(check_layers):
    # Known violations still awaiting their fix are in check_layers.ALLOWED, each with
    # the work that removes it: store.sql <-> store.warehouse, and pipelines build <->
    # definitions <-> jobs (both issue 17).
    assert check_layers.violations() == []


def _write(root: Path, files: dict[str, str]) -> None:
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")


def test_checker_reports_upward_arrows_cycles_and_stale_entries(check_layers, tmp_path):
    _write(tmp_path, {
        "pkg/__init__.py": "",
        "pkg/low/__init__.py": "",
        "pkg/low/a.py": "from pkg.low import b\n",
        "pkg/low/b.py": "def f():\n    from pkg.low.a import x  # lazy: still an arrow\n",
        "pkg/low/c.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                        "    from pkg.low.d import D\n",
        "pkg/low/d.py": "from pkg.low import c\n",
        "pkg/high/__init__.py": "",
        "pkg/high/h.py": "from ..low import a\n",
        "pkg/low/e.py": "import pkg.high.h\n",
    })
    layers = (("pkg.low",), ("pkg.high",), ("pkg",))
    found = check_layers.violations(tmp_path, ("pkg",), layers, {("pkg.low.x", "pkg.y"): ""})
    assert "upward import: pkg.low.e -> pkg.high.h" in found
    assert "import cycle: pkg.low.a -> pkg.low.b, pkg.low.b -> pkg.low.a" in found
    # A type-only import closes a loop too (annotations tie modules for the reader).
    assert "import cycle: pkg.low.c -> pkg.low.d, pkg.low.d -> pkg.low.c" in found
    assert "stale allow-list entry (no longer imported): pkg.low.x -> pkg.y" in found
    assert len(found) == 4
    allowed = {("pkg.low.a", "pkg.low.b"): "", ("pkg.low.b", "pkg.low.a"): "",
               ("pkg.low.c", "pkg.low.d"): "", ("pkg.low.d", "pkg.low.c"): "",
               ("pkg.low.e", "pkg.high.h"): ""}
    assert check_layers.violations(tmp_path, ("pkg",), layers, allowed) == []
