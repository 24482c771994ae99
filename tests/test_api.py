"""The public API listed in ``gotpr/__init__.py``: every name resolves, and lazily."""

import subprocess
import sys

import gotpr


def test_every_public_name_resolves():
    assert gotpr.__all__ == sorted(gotpr._EXPORTS)
    for name in gotpr.__all__:
        assert getattr(gotpr, name) is not None


def test_import_gotpr_loads_no_sub_package():
    code = ("import sys, gotpr; "
            "print(sorted(m for m in sys.modules if m.startswith('gotpr.')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    assert out.strip() == "[]"
