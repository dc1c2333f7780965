"""capsimo.simulate and capsimo.generate_maps with built-in plants, against the CLI."""

import json
import subprocess

import numpy as np
import pytest

import capsimo
from conftest import ROOT, capsimo_bin


def test_simulate_matches_the_cli():
    plant = ROOT / "plants" / "compact-combined.toml"
    s = capsimo.simulate(plant, "nedc", t0=30.0)
    out = subprocess.run([capsimo_bin(), "simulate", "--plant", str(plant), "--cycle", "nedc", "--t0", "30", "--json"],
                         check=True, capture_output=True, text=True)
    cli = json.loads(out.stdout)
    for key in ("plant", "cycle", "fuel_g", "fuel_l_per_100km", "distance_km", "max_speed_error_kmh"):
        assert s.summary[key] == cli[key], key
    # The soc can differ in the last bits between the two builds (cdylib vs binary).
    assert s.summary["soc_final"] == pytest.approx(cli["soc_final"], rel=1e-12)
    t = s.trajectory
    assert len(t["t"]) == 1181 and np.all(np.diff(t["t"]) > 0)
    # The reference plant reports its battery power (W), the last column.
    assert set(t) == {"t", "v_dem", "soc", "dsoc_dt", "coolant_temp", "dcoolant_dt", "gear", "fuel_flow", "v_veh",
                      "f_veh", "tau_s", "omega_s", "battery_power"}
    assert list(t) == list(capsimo.SERIES["simulation"]) and t["gear"].dtype == np.uint8
    assert s.python_plants == {}
    assert "Simulation" in repr(s)


def test_cycles_and_protocol_constants():
    assert "nedc" in [c["name"] for c in capsimo.cycles()]
    t, v, g = capsimo.load_cycle("jp_10_15")
    assert t.dtype == np.float64 and len(t) == len(v) == len(g) == 661
    assert capsimo.PROTOCOL["methods"] == ["info", "reset", "set_inputs", "advance", "observe"]
    assert "soc" in capsimo.PROTOCOL["observation_keys"]
    assert capsimo.PROTOCOL["engine_out_keys"] == ["nox_flow_kg_s", "hc_flow_kg_s", "co_flow_kg_s"]
    assert capsimo.SERIES["simulation"] == {
        "t": "s", "v_dem": "m/s", "soc": "1", "dsoc_dt": "1/s", "coolant_temp": "degC", "dcoolant_dt": "K/s",
        "gear": "1", "fuel_flow": "kg/s", "v_veh": "m/s", "f_veh": "N", "tau_s": "N*m", "omega_s": "rad/s",
        "battery_power": "W",
    }
    assert capsimo.SERIES["replay"] == {"t": "s", "soc": "1", "coolant_temp": "degC", "fuel": "g", "v_veh": "m/s"}
    from python_plant import SimpleHybrid

    assert isinstance(SimpleHybrid(), capsimo.PlantProtocol)
