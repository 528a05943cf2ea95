"""Every Python package of the source tree is installed by a plain `pip install .`."""

import tomllib
from pathlib import Path

from setuptools import find_packages

ROOT = Path(__file__).resolve().parents[1]


def test_every_source_package_is_in_the_distribution():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())
    include = cfg["tool"]["setuptools"]["packages"]["find"]["include"]
    shipped = set(find_packages(str(ROOT), include=include))
    source = {
        str(p.parent.relative_to(ROOT)).replace("/", ".")
        for top in ("cosim", "planners", "v2x", "hdmap", "perception", "sumo_nets")
        for p in (ROOT / top).rglob("__init__.py")
    }
    assert source <= shipped, f"not shipped: {sorted(source - shipped)}"
