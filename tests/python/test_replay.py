"""The dynamic replay per sample time: the results file (h5py) and
`CaseResult.replay`, the soc-corrected discrepancy and the value of charge."""

import math
import shutil

import h5py
import numpy as np
import pytest

import capsimo

REPLAY = {"soc": "1", "coolant_temp": "degC", "fuel": "g", "v_veh": "m/s"}


def run_cases(table1):
    """(plant, case, its summary) of the Table 1 run, in study order."""
    return [(c["plant"], c["case"], c) for c in table1["py"].summary["cases"]]


def test_results_file_has_the_replay_trace(table1):
    with h5py.File(table1["h5"], "r") as f:
        assert f["cycles/nedc/t"].shape == (1181,)
        for plant, case, summary in run_cases(table1):
            g = f[f"cases/{plant}/{case}"]
            a = g.attrs
            n = len(g["t"])
            assert n == 1180
            for name, units in REPLAY.items():
                d = g[f"verify/{name}"]
                assert d.attrs["units"] == units, (plant, case, name)
                assert d.shape == (n + 1,), (plant, case, name)
                assert d.dtype == np.float64 and np.all(np.isfinite(d[()])), (plant, case, name)
            soc, temp, fuel, v = (g[f"verify/{name}"][()] for name in REPLAY)
            # The replay starts where the DP starts and ends at its own figures.
            assert soc[0] == g["soc"][0] and temp[0] == a["t0_c"] and fuel[0] == 0.0
            assert soc[-1] == a["verify_soc_final"]
            assert math.isclose(fuel[-1], a["verify_fuel_g"], rel_tol=1e-9)
            assert np.all(np.diff(fuel) >= 0.0), (plant, case)
            # The speeds are those the replay's speed error was taken of.
            v_dem = f["cycles/nedc/v_dem"][()]
            assert v[0] == v_dem[0]
            err_kmh = np.max(np.abs(v[1:] - v_dem[1:])) * 3.6
            assert math.isclose(err_kmh, summary["verify"]["max_speed_error_kmh"], rel_tol=1e-9), (plant, case)
            # The soc difference priced at the DP's marginal value of charge.
            value = a["soc_value_g"]
            assert 100.0 < value < 2000.0, (plant, case, value)
            corrected = a["verify_fuel_g"] - value * (a["verify_soc_final"] - a["soc_final"])
            assert math.isclose(a["verify_fuel_soc_corrected_g"], corrected, rel_tol=1e-9), (plant, case)
            pct = (a["verify_fuel_soc_corrected_g"] - a["fuel_g"]) / a["fuel_g"] * 100.0
            assert math.isclose(a["verify_corrected_discrepancy_pct"], pct, rel_tol=1e-9, abs_tol=1e-9), (plant, case)
            # The uncorrected discrepancy, as before.
            pct = (a["verify_fuel_g"] - a["fuel_g"]) / a["fuel_g"] * 100.0
            assert math.isclose(a["verify_discrepancy_pct"], pct, rel_tol=1e-9, abs_tol=1e-9)
            # The file holds what the same run printed (JSON floats round-trip exactly).
            assert summary["soc_value_g"] == value
            assert summary["verify"]["fuel_soc_corrected_g"] == a["verify_fuel_soc_corrected_g"]
            assert summary["verify"]["corrected_discrepancy_pct"] == a["verify_corrected_discrepancy_pct"]
            print(
                f"\n{plant}/{case}: soc value {value:.1f} g, discrepancy {a['verify_discrepancy_pct']:+.2f} %"
                f" -> soc-corrected {a['verify_corrected_discrepancy_pct']:+.2f} %",
                end="",
            )


def test_replay_getter_returns_the_file_arrays(table1):
    loaded = capsimo.load_results(table1["h5"])
    run = table1["py"]
    with h5py.File(table1["h5"], "r") as f:
        t_cycle = f["cycles/nedc/t"][()]
        for plant, case, _ in run_cases(table1):
            g = f[f"cases/{plant}/{case}"]
            for c in (loaded.case(plant, case), run.case(plant, case)):
                r = c.replay
                assert set(r) == {"t", *REPLAY}
                n = len(c.trajectory["t"])
                for name in REPLAY:
                    np.testing.assert_array_equal(r[name], g[f"verify/{name}"][()], err_msg=f"{plant}/{case} {name}")
                    assert r[name].dtype == np.float64 and not r[name].flags.writeable
                    assert r[name].base is not None  # a view on the Rust data
                assert len(r["t"]) == n + 1
                np.testing.assert_array_equal(r["t"], t_cycle)
                np.testing.assert_array_equal(r["t"][:-1], c.trajectory["t"])
                assert r["soc"][-1] == c.verify["soc_final"]
                assert r["fuel"][-1] == pytest.approx(c.verify["fuel_g"], rel=1e-9)
                assert c.soc_value_g == g.attrs["soc_value_g"]
                assert c.verify["fuel_soc_corrected_g"] == g.attrs["verify_fuel_soc_corrected_g"]
                assert c.verify["corrected_discrepancy_pct"] == g.attrs["verify_corrected_discrepancy_pct"]
                assert c.summary["soc_value_g"] == c.soc_value_g


def test_replay_is_empty_for_a_file_without_it(table1, tmp_path):
    old = tmp_path / "old.h5"
    shutil.copyfile(table1["h5"], old)
    with h5py.File(old, "r+") as f:
        for plant, case, _ in run_cases(table1):
            g = f[f"cases/{plant}/{case}"]
            del g["verify"]
            for name in ("soc_value_g", "verify_fuel_soc_corrected_g", "verify_corrected_discrepancy_pct"):
                del g.attrs[name]
    # Edited on purpose: the checksum no longer matches, so it is read unchecked.
    with pytest.raises(capsimo.OutputError, match="damaged or was changed after capsimo wrote it"):
        capsimo.load_results(old)
    c = capsimo.load_results(old, verify=False).case("combined", "cold")
    r = c.replay
    assert set(r) == {"t", *REPLAY}
    assert all(a.shape == (0,) and a.dtype == np.float64 for a in r.values())
    assert math.isnan(c.soc_value_g)
    assert c.verify["fuel_soc_corrected_g"] is None and c.verify["corrected_discrepancy_pct"] is None
    assert c.verify["fuel_g"] > 0 and len(c.trajectory["soc"]) == 1181
