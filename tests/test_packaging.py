"""The package as pip installs it: every subpackage listed in pyproject.toml.

setuptools installs only the packages listed there; a subpackage left out works in the
editable checkout but is missing from a wheel or a non-editable install.
"""

import tomllib

from flexarm import paths


def test_every_subpackage_is_listed_in_pyproject():
    listed = set(tomllib.loads((paths.ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {
        ".".join(p.parent.relative_to(paths.ROOT).parts)
        for p in (paths.ROOT / "flexarm").rglob("__init__.py")
        if "__pycache__" not in p.parts
    }
    assert found == listed
