"""Shared fixtures of the orrery package's tests.

The tests run against the installed wheel (``.ci/python.sh`` builds and
installs it); comparisons with the command line use the ``orrery`` binary
named by ``ORRERY_BIN`` (set by ``.ci/python.sh``), else the one in cargo's
target directory. A missing binary fails the tests that need it, never
skips them.
"""

from __future__ import annotations

import json
import os
import pathlib
import subprocess

import pytest

#: The repository root (python/tests/ -> ../..).
REPO = pathlib.Path(__file__).resolve().parents[2]


def _find_orrery_bin() -> pathlib.Path:
    """The orrery CLI: $ORRERY_BIN, else <cargo target dir>/debug/orrery."""
    env = os.environ.get("ORRERY_BIN")
    if env:
        return pathlib.Path(env)
    meta = subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--no-deps"],
        cwd=REPO,
        check=True,
        capture_output=True,
        text=True,
    )
    return pathlib.Path(json.loads(meta.stdout)["target_directory"]) / "debug" / "orrery"


@pytest.fixture(scope="session")
def orrery_bin() -> pathlib.Path:
    """Path of the orrery CLI binary; fails (not skips) if it is missing."""
    path = _find_orrery_bin()
    if not path.is_file():
        pytest.fail(
            f"the orrery CLI is not at {path}: build it (cargo build --profile test --bin orrery) "
            "or set ORRERY_BIN"
        )
    return path


@pytest.fixture(scope="session")
def repo() -> pathlib.Path:
    """The repository root."""
    return REPO
