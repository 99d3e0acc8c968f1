"""orrery.Model: loading, listing, ratios, statics, simulate and errors.

Expected ratios and torques come from an independent computation here
(Willis' equation of each simple planetary set and the static balance of
every member, solved with NumPy from the tooth counts and connections of
models/nine_speed.gear and models/simpson.gear), not from the Rust code.
"""

from __future__ import annotations

import json
import math
import pathlib
import subprocess

import numpy as np
import pandas as pd
import pytest

import orrery

# models/nine_speed.gear: members, gear sets (sun, carrier, ring, z_sun,
# z_ring), shift elements (from, to; from None = a brake to the housing).
NINE_SPEED = {
    "members": ["in", "b2", "b1c2", "a1", "c1a3", "b3c4", "a4", "c3b4"],
    "input": "in",
    "output": "c3b4",
    "sets": {
        "EG1": ("a1", "b1c2", "c1a3", 46, 86),
        "EG2": ("in", "b2", "b1c2", 42, 122),
        "EG3": ("c1a3", "b3c4", "c3b4", 47, 139),
        "EG4": ("a4", "c3b4", "b3c4", 45, 91),
    },
    "elements": {
        "FC1": (None, "b2"),
        "FC2": (None, "a1"),
        "FC3": ("b2", "c1a3"),
        "FC4": (None, "b3c4"),
        "FC5": ("in", "b3c4"),
        "FC6": ("in", "a4"),
    },
    "gears": {
        "R": ["FC2", "FC3", "FC4"],
        "1": ["FC1", "FC2", "FC4"],
        "2": ["FC1", "FC4", "FC6"],
        "3": ["FC1", "FC2", "FC6"],
        "4": ["FC1", "FC3", "FC6"],
        "5": ["FC2", "FC3", "FC6"],
        "6": ["FC3", "FC5", "FC6"],
        "7": ["FC2", "FC3", "FC5"],
        "8": ["FC1", "FC3", "FC5"],
        "9": ["FC1", "FC2", "FC5"],
    },
}

# models/simpson.gear.
SIMPSON = {
    "members": ["inp", "sun", "ring_f", "carrier_r", "out"],
    "input": "inp",
    "output": "out",
    "sets": {
        "front": ("sun", "out", "ring_f", 30, 70),
        "rear": ("sun", "carrier_r", "out", 30, 70),
    },
    "elements": {
        "C1": ("inp", "ring_f"),
        "C2": ("inp", "sun"),
        "B1": (None, "sun"),
        "B2": (None, "carrier_r"),
    },
    "gears": {"1": ["C1", "B2"], "2": ["C1", "B1"], "3": ["C1", "C2"]},
}


def willis_speeds(box: dict, engaged: list[str]) -> dict[str, float]:
    """Member speeds with ω_in = 1: z_s·ω_s + z_r·ω_r = (z_s + z_r)·ω_c per set,
    ω_to = ω_from (0 for a brake) per engaged element."""
    members = box["members"]
    col = {m: i for i, m in enumerate(members)}
    rows, rhs = [], []
    for sun, carrier, ring, zs, zr in box["sets"].values():
        row = np.zeros(len(members))
        row[col[sun]] += zs
        row[col[ring]] += zr
        row[col[carrier]] -= zs + zr
        rows.append(row)
        rhs.append(0.0)
    for name in engaged:
        frm, to = box["elements"][name]
        row = np.zeros(len(members))
        row[col[to]] = 1.0
        if frm is not None:
            row[col[frm]] = -1.0
        rows.append(row)
        rhs.append(0.0)
    row = np.zeros(len(members))
    row[col[box["input"]]] = 1.0
    rows.append(row)
    rhs.append(1.0)
    a = np.array(rows)
    assert np.linalg.matrix_rank(a) == len(members), "the gear must fix every member"
    speeds = np.linalg.lstsq(a, np.array(rhs), rcond=None)[0]
    return {m: speeds[col[m]] for m in members}


def test_built_in_model_loads_with_its_name_and_engine():
    m = orrery.Model("nine-speed")
    assert m.name == "nine-speed"
    assert m.engine == "compiled"
    assert m.origin == "built-in model `nine-speed`"
    assert orrery.Model().name == "nine-speed"
    assert orrery.built_in_models() == ["nine-speed", "simpson"]
    assert "run-up" in orrery.built_in_scenarios()
    assert "shift-4-5" in orrery.built_in_scenarios()


def test_gear_file_runs_through_the_interpreter(repo, tmp_path):
    # The Simpson source under another name: not the built-in text, so it is
    # interpreted, and its declared name is the model's name.
    text = (repo / "models" / "simpson.gear").read_text()
    path = tmp_path / "my_simpson.gear"
    path.write_text(text + "\n// a user's copy\n")
    m = orrery.Model.from_file(path)
    assert m.engine == "interpreted"
    assert m.origin == str(path)
    assert m.name == orrery.Model.from_file(path).name
    assert m.name != "simpson"  # the declared name, not a built-in name
    assert orrery.Model(str(path)).engine == "interpreted"
    # The unchanged text is recognised as the built-in model.
    same = tmp_path / "simpson.gear"
    same.write_text(text)
    assert orrery.Model.from_file(same).engine == "compiled"


@pytest.mark.parametrize("name,box", [("nine-speed", NINE_SPEED), ("simpson", SIMPSON)])
def test_ratios_match_willis_equations(name, box):
    table = orrery.Model(name).ratios()
    assert list(table.index) == list(box["gears"])
    for gear, engaged in box["gears"].items():
        speeds = willis_speeds(box, engaged)
        expected = speeds[box["input"]] / speeds[box["output"]]
        assert table.loc[gear, "ratio"] == pytest.approx(expected, rel=1e-12), gear
        assert table.loc[gear, "dof"] == 1
        assert sorted(table.loc[gear, "elements"]) == sorted(engaged)


def test_known_ratios_and_closed_forms():
    nine = orrery.Model("nine-speed").ratios()
    # The value the issue names (4th gear), and the direct gear.
    assert nine.loc["4", "ratio"] == pytest.approx(1.51099, abs=5e-6)
    assert nine.loc["6", "ratio"] == pytest.approx(1.0, abs=1e-12)
    assert nine.loc["R", "ratio"] < 0
    assert nine.loc["2", "idle"] == ["FC1"] and nine.loc["6", "idle"] == ["FC3"]
    simpson = orrery.Model("simpson").ratios()
    # 2nd: sun held, input on the front ring, output on the front carrier.
    assert simpson.loc["2", "ratio"] == pytest.approx(1 + 30 / 70, rel=1e-12)
    assert simpson.loc["3", "ratio"] == pytest.approx(1.0, rel=1e-12)


def test_ratios_all_combinations_contains_the_shift_matrix():
    table = orrery.Model("simpson").ratios(all_combinations=True)
    assert (table["dof"] == 1).all()
    ratios = set(np.round(table["ratio"].dropna(), 9))
    for r in orrery.Model("simpson").ratios()["ratio"]:
        assert round(r, 9) in ratios


def test_statics_balance_every_member():
    box = NINE_SPEED
    st = orrery.Model("nine-speed").statics()
    assert list(st.index) == list(box["gears"])
    for gear, engaged in box["gears"].items():
        row = st.loc[gear]
        speeds = willis_speeds(box, engaged)
        ratio = speeds["in"] / speeds["c3b4"]
        # Lossless: output torque = ratio per unit input torque.
        assert row["output"] == pytest.approx(ratio, rel=1e-9)
        assert row["ratio"] == pytest.approx(ratio, rel=1e-9)
        net = {m: 0.0 for m in box["members"]}
        net["in"] += 1.0
        net["c3b4"] -= row["output"]
        for set_name, (sun, carrier, ring, zs, zr) in box["sets"].items():
            ts, tc, tr = (row[f"{set_name}.{p}"] for p in ("sun", "carrier", "ring"))
            # A simple set: torques sum to zero, ring/sun = z_r/z_s, and it
            # neither makes nor takes power.
            assert ts + tc + tr == pytest.approx(0.0, abs=1e-9)
            assert tr == pytest.approx(ts * zr / zs, abs=1e-9)
            power = ts * speeds[sun] + tc * speeds[carrier] + tr * speeds[ring]
            assert power == pytest.approx(0.0, abs=1e-9)
            net[sun] += ts
            net[carrier] += tc
            net[ring] += tr
        for name, (frm, to) in box["elements"].items():
            t = row[name]
            if name not in engaged:
                assert math.isnan(t), (gear, name)
                continue
            net[to] += t
            if frm is not None:
                net[frm] -= t
        for member, total in net.items():
            assert total == pytest.approx(0.0, abs=1e-9), (gear, member)
        for name in row["idle"]:
            assert row[name] == 0.0
    assert st.loc["2", "idle"] == ["FC1"]
    assert (st["note"] == "").all()


def test_listing_is_the_cli_listing(orrery_bin):
    cli = subprocess.run(
        [str(orrery_bin), "equations", "nine-speed"], check=True, capture_output=True, text=True
    ).stdout
    listing = orrery.Model("nine-speed").listing()
    assert listing.rstrip("\n") == cli.rstrip("\n")
    assert "J_in · ω̇_in = T_in + T_a2 − T_FC5 − T_FC6" in listing


def test_simulate_shift_4_5(orrery_bin, tmp_path):
    m = orrery.Model("nine-speed")
    df = m.simulate("shift-4-5")
    assert isinstance(df, pd.DataFrame)
    assert df.columns[0] == "t"
    for column in ["omega_in", "omega_c3b4", "v_vehicle", "p_FC1", "T_FC2", "slip_FC2", "gear"]:
        assert column in df.columns
    assert (df.dtypes == np.float64).all()
    # 3 s sampled every 1 ms.
    assert len(df) == 3001
    assert df["t"].iloc[0] == 0.0 and df["t"].iloc[-1] == pytest.approx(3.0)
    # `gear` is NaN here: the scenario commands pressures, no controller
    # tracks a gear.
    assert np.isfinite(df.drop(columns="gear").to_numpy()).all()
    last = df.iloc[-1]
    # The end is 5th gear: FC2 applied and locked, FC1 released, the speed
    # ratio that of 5th gear (Willis), the vehicle faster than at 50 km/h.
    ratio5 = 1 / willis_speeds(NINE_SPEED, NINE_SPEED["gears"]["5"])["c3b4"]
    assert last["omega_in"] / last["omega_c3b4"] == pytest.approx(ratio5, rel=1e-3)
    assert last["p_FC2"] == pytest.approx(20e5, rel=1e-6)
    assert abs(last["p_FC1"]) < 1e3
    assert last["v_vehicle"] * 3.6 > 50.0
    assert df["v_vehicle"].iloc[0] * 3.6 == pytest.approx(50.0, rel=1e-9)
    kinds = [(e["kind"], e["subject"]) for e in df.attrs["events"]]
    assert ("unlock", "FC1") in kinds and ("lock", "FC2") in kinds
    assert df.attrs["units"]["t"] == "s"
    assert df.attrs["scenario"] == "shift-4-5"
    assert df.attrs["engine"] == "compiled"
    assert df.attrs["stats"]["accepted"] > 0
    audit = df.attrs["energy_audit"]
    assert audit is not None

    # The same run through the CLI: identical samples.
    out = tmp_path / "cli"
    subprocess.run(
        [str(orrery_bin), "simulate", "nine-speed", "--scenario", "shift-4-5", "--out", str(out),
         "--no-plots"],
        check=True,
        capture_output=True,
    )
    # pandas 3 parses floats exactly (round trip) by default.
    cli = pd.read_csv(out / "results.csv")
    assert list(cli.columns) == list(df.columns)
    np.testing.assert_array_equal(cli.to_numpy(), df.to_numpy())


def test_simulate_sets_parameters_by_name():
    m = orrery.Model("nine-speed")
    base = m.simulate("shift-4-5")
    heavy = m.simulate("shift-4-5", params={"m_vehicle": 7000.0})
    # Twice the mass: less acceleration from the same start.
    gain = lambda df: df["v_vehicle"].iloc[-1] - df["v_vehicle"].iloc[0]
    assert 0 < gain(heavy) < gain(base)


def test_simulate_default_and_run_up_scenarios():
    simpson = orrery.Model("simpson")
    df = simpson.simulate()  # a model other than the default: the run-up
    assert df.attrs["scenario"] == "run-up"
    assert np.isfinite(df.to_numpy()).all()
    # The run-up shifts through the gears: 1st to 3rd.
    assert df["gear"].iloc[0] == 1 and df["gear"].iloc[-1] == 3


def test_unknown_model_raises_with_the_names():
    with pytest.raises(ValueError, match=r"unknown model `no-such-box`.*`nine-speed`, `simpson`"):
        orrery.Model("no-such-box")


def test_missing_and_bad_files_raise_naming_the_file(tmp_path):
    missing = tmp_path / "missing.gear"
    with pytest.raises(ValueError, match=r"cannot read `.*missing\.gear`"):
        orrery.Model.from_file(missing)
    with pytest.raises(ValueError, match=r"cannot read .*: it is a directory"):
        orrery.Model.from_file(tmp_path)
    bad = tmp_path / "bad.gear"
    bad.write_text("pub model Bad;\nmember x { inertia: }\n")
    with pytest.raises(ValueError) as info:
        orrery.Model.from_file(bad)
    message = str(info.value)
    assert f"could not compile `{bad}`" in message
    assert f"{bad}:2:" in message  # file:line:col of the diagnostic
    binary = tmp_path / "binary.gear"
    binary.write_bytes(b"pub model B;\n\xff\xfe")
    with pytest.raises(ValueError, match=r"not UTF-8 text \(invalid byte on line 2\)"):
        orrery.Model.from_file(binary)


def test_simulate_errors(tmp_path):
    m = orrery.Model("nine-speed")
    with pytest.raises(ValueError, match=r"unknown scenario `nope`.*`shift-4-5`"):
        m.simulate("nope")
    with pytest.raises(ValueError, match=r"unknown parameter `J_nope`"):
        m.simulate("shift-4-5", params={"J_nope": 1.0})
    with pytest.raises(ValueError, match=r"parameter `J_in` = -1: it must be finite and > 0"):
        m.simulate("shift-4-5", params={"J_in": -1.0})
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nduration = "long"\n')
    with pytest.raises(ValueError, match=r"bad\.toml"):
        m.simulate(bad)
    # A scenario of another model: its shift elements are not this model's.
    with pytest.raises(ValueError, match=r"scenario `shift-4-5`.*FC1"):
        orrery.Model("simpson").simulate("shift-4-5")


@pytest.mark.parametrize("name", ["nine-speed", "simpson"])
def test_ratios_and_statics_are_the_clis_json(name, orrery_bin):
    # One record format for every front end (orrery::report): what the
    # package parses is exactly what `orrery ratios/statics --json` prints.
    model = orrery.Model(name)
    for command, native in [
        (["ratios"], model._native.ratios_json(False)),
        (["ratios", "--all-combinations"], model._native.ratios_json(True)),
        (["statics"], model._native.statics_json()),
        (["efficiency"], model._native.efficiency_json()),
    ]:
        cli = subprocess.run(
            [str(orrery_bin), *command, name, "--json"],
            check=True,
            capture_output=True,
            text=True,
        ).stdout
        assert json.loads(native) == json.loads(cli), command


def test_efficiency_of_a_lossy_set_with_its_ring_fixed(tmp_path):
    # One simple set, k = 3, eta0 = 0.97, ring bolted to the case, sun in,
    # carrier out: eta = (1 + k*eta0)/(1 + k), the housing holds k per unit
    # input torque.
    gear = tmp_path / "stage.gear"
    gear.write_text(
        "pub model Stage;\n"
        "input member inp { inertia: 0.05 }\n"
        "member sun { inertia: 0.01 }\n"
        "output member carrier { inertia: 0.05 }\n"
        "fixed member ring;\n"
        "gearset g: simple { sun: sun, carrier: carrier, ring: ring, teeth: 30 / 90, efficiency: 0.97 }\n"
        "friction wet { curve: [0 => 0.10, 20 => 0.12], sigma0: 3000 }\n"
        "clutch C1 from inp to sun { friction: wet, plates: 4, radius: 0.08, piston: 0.01, spring: 1000 }\n"
        "engine on inp { torque: [0 => 100, 6000 => 100] }\n"
        "load drag on carrier { viscous: 20 }\n"
        "gears { 1: C1 }\n"
    )
    m = orrery.Model(gear)
    eff = m.efficiency()
    assert eff.loc["1", "efficiency"] == pytest.approx((1 + 3 * 0.97) / 4, abs=1e-12)
    assert eff.loc["1", "g.flow"] == "sun drives"
    assert eff.loc["1", "g.loss"] == pytest.approx(1 - (1 + 3 * 0.97) / 4, abs=1e-12)
    st = m.statics()
    assert st.loc["1", "fixed.ring"] == pytest.approx(3.0, abs=1e-12)
