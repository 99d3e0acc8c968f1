"""Fixtures of the FMU tests: the FMUs exported by `orrery fmu` and the
reference take-off computed by orrery's own simulator.

Run through `.ci/fmu.sh`, which builds the generic library and the CLI and
sets ORRERY_BIN (the `orrery` executable) and ORRERY_FMU_LIBRARY (the
library). Without them the tests fail with that message: they are never
skipped.
"""

import csv
import os
import pathlib
import subprocess

import numpy as np
import pytest

HERE = pathlib.Path(__file__).resolve().parent
MODELS = {"NineSpeed": "nine-speed", "Simpson": "simpson"}
KINDS = ("me", "cs", "both")


def _required_env(name):
    value = os.environ.get(name)
    if not value:
        raise RuntimeError(
            f"environment variable {name} is not set; run the tests through .ci/fmu.sh "
            "(it builds the FMU library and the orrery CLI and sets ORRERY_BIN and "
            "ORRERY_FMU_LIBRARY)"
        )
    if not pathlib.Path(value).is_file():
        raise RuntimeError(f"{name}={value} is not a file")
    return value


@pytest.fixture(scope="session")
def orrery():
    return _required_env("ORRERY_BIN")


@pytest.fixture(scope="session")
def library():
    return _required_env("ORRERY_FMU_LIBRARY")


def run(cmd):
    """Runs a command; a failure shows its output."""
    p = subprocess.run(cmd, capture_output=True, text=True)
    assert p.returncode == 0, f"{cmd} exited with {p.returncode}:\n{p.stdout}\n{p.stderr}"
    return p


@pytest.fixture(scope="session")
def fmus(orrery, library, tmp_path_factory):
    """{(model, kind): path} for both models and every --kind."""
    out = tmp_path_factory.mktemp("fmus")
    paths = {}
    for name, spec in MODELS.items():
        for kind in KINDS:
            path = out / f"{name}-{kind}.fmu"
            run([orrery, "fmu", spec, "--out", str(path), "--kind", kind, "--library", library])
            paths[(name, kind)] = str(path)
    return paths


def read_csv(path):
    """A results.csv as {column: numpy array}."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    return {name: data[:, i] for i, name in enumerate(header)}


@pytest.fixture(scope="session")
def reference(orrery, tmp_path_factory):
    """orrery's own take-off (generated code, Rodas4 at rtol 1e-10)."""
    out = tmp_path_factory.mktemp("reference")
    run([orrery, "simulate", "--scenario", str(HERE / "take-off-reference.toml"),
         "--out", str(out), "--no-plots"])
    return read_csv(out / "results.csv")
