"""Build hook: the wheel carries the top-level data folders inside the package.

``sql/``, ``models/`` and ``bench/data/human_*`` stay top-level folders of the checkout
(the design card's layout); a wheel gets a copy of each as ``gotpr/_data/<name>``, where
:func:`gotpr.settings.package_data` finds it through ``importlib.resources``. The mapping
is :data:`gotpr.settings.PACKAGE_DATA`; everything else is in pyproject.toml.
"""

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
# The same mapping as gotpr.settings.PACKAGE_DATA (not imported: building imports no gotpr).
PACKAGE_DATA = {
    "sql": "sql",
    "models": "models",
    "human_dev": "bench/data/human_dev",
    "human_hurried": "bench/data/human_hurried",
    "human_more": "bench/data/human_more",
    "human_fresh": "bench/data/human_fresh",
}


class BuildPyWithData(build_py):
    """``build_py`` that also copies each data folder to ``gotpr/_data/<name>``."""

    def run(self):
        super().run()
        for name, folder in PACKAGE_DATA.items():
            source = HERE / folder
            if source.is_dir():
                self.copy_tree(str(source), str(Path(self.build_lib, "gotpr", "_data", name)))


setup(cmdclass={"build_py": BuildPyWithData})
