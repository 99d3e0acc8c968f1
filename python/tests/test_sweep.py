"""orrery.Sweep: loading, typed columns, runs, the store, errors."""

from __future__ import annotations

import pathlib
import subprocess

import numpy as np
import pandas as pd
import pytest

import orrery

DATA = pathlib.Path(__file__).resolve().parent / "data"
SMALL = DATA / "ramps-small.toml"


def test_sweep_loads_with_its_columns():
    sweep = orrery.Sweep(SMALL)
    assert len(sweep) == 2 * 3 * 2
    assert sweep.name == "ramps-small"
    assert sweep.varied == ["on_ramp_s", "off_release_s", "m_vehicle"]
    assert sweep.grid_shape == [2, 3, 2]
    names = [name for name, _ in sweep.columns]
    assert names[:4] == ["run", "on_ramp_s", "off_release_s", "m_vehicle"]
    kinds = dict(sweep.columns)
    assert kinds["run"] == "int" and kinds["status"] == "text" and kinds["steps"] == "int"
    assert kinds["on_ramp_s"] == "float"
    assert sweep.path == str(SMALL)


def test_run_gives_typed_rows_in_grid_order():
    sweep = orrery.Sweep(SMALL)
    df = sweep.run()
    assert list(df.columns) == [name for name, _ in sweep.columns]
    for name, kind in sweep.columns:
        if kind == "int":
            assert df[name].dtype == np.int64, name
        elif kind == "float":
            assert df[name].dtype == np.float64, name
        else:
            assert pd.api.types.is_string_dtype(df[name]), name
    assert df["run"].tolist() == list(range(12))
    # Row-major grid, the last [[vary]] fastest.
    ramps, releases, masses = [0.15, 0.4], [0.1, 0.25, 0.4], [3500.0, 4500.0]
    expected = [(a, b, c) for a in ramps for b in releases for c in masses]
    got = list(zip(df["on_ramp_s"], df["off_release_s"], df["m_vehicle"]))
    np.testing.assert_allclose(np.array(got), np.array(expected), rtol=1e-12)
    assert (df["status"] == "ok").all()
    assert (df["error"] == "").all()
    assert (df["steps"] > 0).all()
    # The scenario has one shift; the second shift's metric columns (when the
    # sweep has metrics) are null: NaN in float64.
    second = [name for name, kind in sweep.columns if kind == "float" and name.startswith("s2_")]
    for name in second:
        assert df[name].isna().all(), name


def test_run_subset_matches_the_full_run_and_is_deterministic():
    sweep = orrery.Sweep(SMALL)
    full = sweep.run(jobs=2)
    part = sweep.run([7, 2, 7], jobs=1)
    assert part["run"].tolist() == [7, 2, 7]
    expected = full.iloc[[7, 2, 7]].reset_index(drop=True)
    pd.testing.assert_frame_equal(part, expected)


def test_a_run_is_the_simulation_of_its_values(repo, tmp_path):
    # Run 7 of the grid: on_ramp_s = 0.4, off_release_s = 0.1, m_vehicle =
    # 4500. The same run by hand: the base scenario with the pressure
    # corners moved as the sweep file says, the mass set by name.
    sweep = orrery.Sweep(SMALL)
    row = sweep.run([7]).iloc[0]
    assert (row["on_ramp_s"], row["off_release_s"], row["m_vehicle"]) == (0.4, 0.1, 4500.0)
    text = (repo / "scenarios" / "shift-4-5.toml").read_text()
    fc1 = "FC1 = [[0.0, 20.0], [0.9, 20.0], [1.0, 6.0], [1.3, 0.0]]"
    fc2 = "FC2 = [[0.0, 0.0], [0.95, 0.0], [1.0, 2.0], [1.3, 10.0], [1.8, 20.0]]"
    assert fc1 in text and fc2 in text
    text = text.replace(fc1, f"FC1 = [[0.0, 20.0], [0.9, 20.0], [1.0, 6.0], [{1.0 + 0.1!r}, 0.0]]")
    text = text.replace(
        fc2, f"FC2 = [[0.0, 0.0], [0.95, 0.0], [1.0, 2.0], [{1.0 + 0.4!r}, 10.0], [{1.5 + 0.4!r}, 20.0]]"
    )
    scenario = tmp_path / "run7.toml"
    scenario.write_text(text)
    df = orrery.Model("nine-speed").simulate(scenario, params={"m_vehicle": 4500.0})
    assert row["status"] == "ok"
    assert row["steps"] == df.attrs["stats"]["steps"]
    other = orrery.Model("nine-speed").simulate(scenario)
    assert other.attrs["stats"]["steps"] != row["steps"] or not np.array_equal(
        other["v_vehicle"].to_numpy(), df["v_vehicle"].to_numpy()
    )


def test_run_to_writes_a_store_and_resumes(tmp_path):
    sweep = orrery.Sweep(SMALL)
    out = tmp_path / "store"
    df = sweep.run_to(out, jobs=2)
    assert df.attrs["outcome"]["ran"] == 12 and df.attrs["outcome"]["skipped"] == 0
    assert (out / "sweep.json").is_file() and (out / "rows.csv").is_file()
    parts = sorted((out / "rows").glob("part-*.parquet"))
    assert parts
    reference = sweep.run()
    pd.testing.assert_frame_equal(df, reference)
    # pandas + pyarrow read the parts as one data set.
    parquet = pd.read_parquet(out / "rows").sort_values("run").reset_index(drop=True)
    np.testing.assert_array_equal(parquet["run"], reference["run"])
    for name, kind in sweep.columns:
        if kind == "float":
            np.testing.assert_array_equal(parquet[name].to_numpy(), reference[name].to_numpy())
        else:
            assert parquet[name].tolist() == reference[name].tolist(), name
    pd.testing.assert_frame_equal(orrery.read_store(out), reference)
    # Again: everything is in the store, nothing runs.
    again = sweep.run_to(out)
    assert again.attrs["outcome"]["ran"] == 0 and again.attrs["outcome"]["skipped"] == 12
    pd.testing.assert_frame_equal(again, reference)


def test_errors_raise_with_the_message(tmp_path):
    with pytest.raises(ValueError, match=r"missing\.toml"):
        orrery.Sweep(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text(SMALL.read_text().replace('param = "m_vehicle"', 'param = "m_nope"'))
    with pytest.raises(ValueError, match=r"bad\.toml.*m_nope"):
        orrery.Sweep(bad)
    unknown_key = tmp_path / "typo.toml"
    unknown_key.write_text(SMALL.read_text().replace("[sampling]", "[sampling]\nkindd = 1"))
    with pytest.raises(ValueError, match=r"typo\.toml.*kindd"):
        orrery.Sweep(unknown_key)
    sweep = orrery.Sweep(SMALL)
    with pytest.raises(ValueError, match=r"run 12 is out of range: the sweep `ramps-small` has 12 runs"):
        sweep.run([0, 12])
    with pytest.raises(ValueError, match=r">= 0"):
        sweep.run([-1])
    with pytest.raises(ValueError, match=r"jobs must be at least 1"):
        sweep.run([0], jobs=0)
    # A store of another sweep is refused, unless fresh.
    out = tmp_path / "store"
    other = tmp_path / "other.toml"
    other.write_text(SMALL.read_text().replace("values = [3500.0, 4500.0]", "values = [3600.0, 4500.0]"))
    orrery.Sweep(other).run_to(out, jobs=2)
    with pytest.raises(ValueError, match=r"store"):
        sweep.run_to(out)
    assert len(sweep.run_to(out, fresh=True)) == 12


def test_the_readme_sweep_gives_identical_rows_from_the_cli_and_python(repo, tmp_path, orrery_bin):
    """The README's 2-D sweep of the 4→5 shift (FC2 ramp × FC1 release,
    100 runs): ``orrery sweep`` and ``Sweep.run`` give the same rows, value
    for value, and every run shifts (its metrics are there)."""
    path = repo / "sweeps" / "shift-4-5-ramps.toml"
    sweep = orrery.Sweep(path)
    assert len(sweep) >= 100
    assert sweep.grid_shape is not None and len(sweep.grid_shape) == 2
    python_rows = sweep.run(jobs=2)

    out = tmp_path / "cli"
    subprocess.run(
        [str(orrery_bin), "sweep", str(path), "--out", str(out), "--no-plots", "--jobs", "2"],
        check=True,
        capture_output=True,
    )
    cli_rows = pd.read_parquet(out / "rows").sort_values("run").reset_index(drop=True)
    assert list(cli_rows.columns) == list(python_rows.columns)
    assert len(cli_rows) == len(python_rows) == len(sweep)
    for name, kind in sweep.columns:
        if kind == "float":
            np.testing.assert_array_equal(
                cli_rows[name].to_numpy(dtype=np.float64),
                python_rows[name].to_numpy(dtype=np.float64),
                err_msg=name,
            )
        elif kind == "int":
            assert cli_rows[name].astype(np.int64).tolist() == python_rows[name].tolist(), name
        else:
            assert cli_rows[name].astype(str).tolist() == python_rows[name].astype(str).tolist(), name

    assert (python_rows["status"] == "ok").all()
    shift = python_rows["s1_shift_time_s"].to_numpy()
    energy = python_rows["s1_energy_FC2_J"].to_numpy()
    assert np.isfinite(shift).all() and np.isfinite(energy).all()
    # A slower on-coming ramp (the first varied quantity) lengthens the
    # shift: at the shortest FC1 release, shift time rises along the ramp axis.
    n_ramp, n_release = sweep.grid_shape
    along_ramp = shift.reshape(n_ramp, n_release)[:, 0]
    assert np.all(np.diff(along_ramp) > 0), along_ramp
