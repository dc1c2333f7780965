"""capsimo.run on the paper's study against the CLI, results objects, HDF5."""

import math

import h5py
import numpy as np
import pytest

import capsimo

from conftest import ROOT

TRAJECTORY = {
    "t": "s", "v_veh": "m/s", "f_veh": "N", "soc": "1", "coolant_temp": "degC", "gear": "1", "engine_on": "1",
    "tau_ice": "N*m", "tau_em1": "N*m", "tau_s": "N*m", "omega_s": "rad/s", "f_em2": "N", "f_trn": "N",
    "f_brk": "N", "fuel_flow": "kg/s", "nox_flow": "kg/s", "hc_flow": "kg/s", "co_flow": "kg/s",
}


def test_the_trajectory_series_constant_names_every_series_with_its_unit():
    assert capsimo.SERIES["trajectory"] == TRAJECTORY


def test_python_results_are_bit_identical_to_the_cli(small_cli):
    cli, py = small_cli["cli"], small_cli["py"].summary
    assert [(c["plant"], c["case"]) for c in py["cases"]] == [(c["plant"], c["case"]) for c in cli["cases"]]
    for p, c in zip(py["cases"], cli["cases"]):
        # JSON floats round-trip exactly: equal means bit-identical.
        for key in ("fuel_g", "fuel_l_per_100km", "normalized", "soc_final", "cost", "engine_starts", "gear_shifts"):
            assert p[key] == c[key], (p["plant"], p["case"], key)
        assert p["verify"]["fuel_g"] == c["verify"]["fuel_g"]
    assert py["study"] == cli["study"] == "table1"
    assert all(p["maps_cached"] for p in py["plants"])
    # The CLI's results file reads back as what Python computed.
    back = capsimo.load_results(small_cli["cli_h5"])
    assert [c.fuel_g for c in back.cases] == [c["fuel_g"] for c in py["cases"]]


def test_cases_differing_only_in_the_start_share_one_backward_pass(small_cli):
    """Cold and hot differ only in t0_c: hot reuses cold's value function
    (JSON, Python, HDF5 say so); cold-free has other weights: its own pass."""
    cli = {(c["plant"], c["case"]): c for c in small_cli["cli"]["cases"]}
    py = {(c.plant, c.case): c for c in small_cli["py"].cases}
    with h5py.File(small_cli["cli_h5"], "r") as f:
        for plant in ("mild", "combined"):
            for case, shared in (("cold", None), ("hot", "cold"), ("cold-free", None)):
                assert cli[(plant, case)]["dp_backward_from"] == shared, (plant, case)
                assert py[(plant, case)].dp_backward_from == shared, (plant, case)
                stored = f[f"cases/{plant}/{case}"].attrs.get("dp_backward_from")
                stored = stored.decode() if isinstance(stored, bytes) else stored
                assert stored == shared, (plant, case)


def test_case_objects_and_trajectory_arrays(table1):
    r = table1["py"]
    assert r.plants == ["mild", "combined"]
    assert len(r.cases) == 6
    c = r.case("combined", "cold")
    assert c.plant == "combined" and c.case == "cold" and c.t0_c == 30.0
    assert c.fuel_g == r.summary["cases"][3]["fuel_g"]
    assert c.summary["fuel_g"] == c.fuel_g and set(c.verify) >= {"fuel_g", "discrepancy_pct", "split_forced"}
    t = c.trajectory
    assert set(t) == set(TRAJECTORY) and list(t) == list(capsimo.SERIES["trajectory"])
    n = len(t["t"])
    assert n == 1180
    assert len(t["soc"]) == len(t["coolant_temp"]) == n + 1
    assert t["gear"].dtype == np.uint8 and t["engine_on"].dtype == np.bool_
    assert t["fuel_flow"].dtype == np.float64 and not t["fuel_flow"].flags.writeable
    assert t["soc"][0] == 0.5 and abs(t["soc"][-1] - 0.5) <= 0.005
    # A view on the Rust data, not a copy: the same buffer on every access.
    assert t["soc"].base is not None
    assert c.trajectory["soc"].__array_interface__["data"][0] == t["soc"].__array_interface__["data"][0]
    assert math.isclose(t["fuel_flow"].sum() * 1.0 * 1000.0, c.fuel_g, rel_tol=1e-12)
    assert c.engine_starts == int(np.sum(t["engine_on"][1:] & ~t["engine_on"][:-1]) + t["engine_on"][0])
    with pytest.raises(KeyError, match="no case"):
        r.case("combined", "lukewarm")
    assert "Normalized fuel" in r.table() and "Improvement" in r.table()
    assert "replay g" in r.details()
    assert r.cycle["name"] == "nedc" and len(r.cycle["t"]) == 1181
    assert [k["name"] for k in r.cycles] == ["nedc"] and c.cycle == "nedc"
    d = r.demand("mild")
    assert len(d["v_veh"]) == 1181 and len(d["f_interval"]) == 1180
    np.testing.assert_array_equal(r.demand("mild", "nedc")["f_veh"], d["f_veh"])
    with pytest.raises(KeyError, match="no demand of plant \"mild\" on cycle \"hwfet\""):
        r.demand("mild", "hwfet")
    assert "table1" in r.study_toml and r.wall_s > 0
    assert r.python_plants == {}
    assert "StudyResult" in repr(r) and "combined/cold" in repr(c)


def test_maps_of_a_result(table1):
    m = table1["py"].maps("combined")
    assert m.names() == ["ice", "em1", "trn", "em2", "engine_off"] and "em2" in m
    ice = m["ice"]
    assert ice["axes"] == ["omega_s", "temp", "tau_s"] and ice["units"]["fuel_flow"] == "kg/s"
    shape = (len(ice["omega_s"]), len(ice["temp"]), len(ice["tau_s"]))
    assert ice["fuel_flow"].shape == ice["feasible"].shape == shape
    assert ice["tau_s_min"].shape == shape[:2]
    assert ice["feasible"].dtype == np.bool_ and ice["feasible"].any()
    assert np.all(ice["fuel_flow"][ice["feasible"]] >= -1e-12)
    assert m.ice["title"] == "f_ICE" and m.trn["title"] == "f_trn" and m.em2["title"] == "f_EM2"
    assert len(m.engine_off["temp"]) == len(m.engine_off["dtemp_dt"])
    assert table1["py"].maps("mild").em2 is None
    assert m.info["has_em2"] and len(m.info["ratios_rad_per_m"]) == m.info["gears"]
    with pytest.raises(KeyError):
        table1["py"].maps("hybrid")


def test_to_hdf5_is_read_by_h5py_with_the_documented_layout(table1, tmp_path):
    r = table1["py"]
    path = tmp_path / "table1.h5"
    r.to_hdf5(path)
    assert [p.name for p in tmp_path.iterdir()] == ["table1.h5"]
    with h5py.File(path, "r") as f:
        assert f.attrs["format"] == "capsimo-results" and f.attrs["format_version"] == 2
        assert f.attrs["study_name"] == "table1" and "[[case]]" in f.attrs["study_toml"]
        assert list(f["cycles"]) == ["nedc"] and f["cycles/nedc"].attrs["order"] == 0
        assert f["cycles/nedc"].attrs["cases"] == "cold\nhot\ncold-free"
        assert f["cycles/nedc/t"].attrs["units"] == "s" and f["cycles/nedc/v_dem"].attrs["units"] == "m/s"
        for plant in ("mild", "combined"):
            g = f[f"plants/{plant}"]
            assert g.attrs["gears"] == 6 and g.attrs["has_em2"] == (plant == "combined")
            assert list(g["demand"]) == ["nedc"] and g["demand/nedc/f_veh"].attrs["units"] == "N"
            assert g["demand/nedc"].attrs["own_controller_fuel_g"] > 0
            assert g["maps"].attrs["format"] == "capsimo-maps"
            assert g["maps/ice/fuel_flow"].attrs["units"] == "kg/s"
            np.testing.assert_array_equal(g["maps/ice/fuel_flow"][()], r.maps(plant).ice["fuel_flow"])
        for c in r.cases:
            g = f[f"cases/{c.plant}/{c.case}"]
            assert g.attrs["fuel_g"] == c.fuel_g and g.attrs["normalized"] == c.normalized
            assert g.attrs["cycle"] == "nedc"
            for name, units in TRAJECTORY.items():
                assert g[name].attrs["units"] == units, name
                np.testing.assert_array_equal(g[name][()], c.trajectory[name].astype(g[name].dtype))


def test_load_results_reads_back_what_to_hdf5_wrote(table1, tmp_path):
    r = table1["py"]
    path = tmp_path / "r.h5"
    r.to_hdf5(path)
    back = capsimo.load_results(path)
    assert back.plants == r.plants
    assert [(c.plant, c.case) for c in back.cases] == [(c.plant, c.case) for c in r.cases]
    for a, b in zip(back.cases, r.cases):
        assert a.fuel_g == b.fuel_g and a.cost == b.cost and a.verify["soc_difference"] == b.verify["soc_difference"]
        for name in TRAJECTORY:
            np.testing.assert_array_equal(a.trajectory[name], b.trajectory[name])
    # The file holds the run's results: the summary reads the same, bar the
    # Python-call accounting a file does not keep.
    assert back.summary == r.summary
    np.testing.assert_array_equal(back.maps("combined").em1["dsoc_em1_dt"], r.maps("combined").em1["dsoc_em1_dt"])
    np.testing.assert_array_equal(back.demand("mild")["f_veh"], r.demand("mild")["f_veh"])
    copy = tmp_path / "copy.h5"
    back.to_hdf5(copy)
    assert capsimo.load_results(copy).cases[0].fuel_g == r.cases[0].fuel_g
    # Loaded results are the same type as a run's: the reports work on them.
    assert back.table() == r.table() and back.details() == r.details()


def test_load_results_rejects_other_files(tmp_path):
    with pytest.raises(FileNotFoundError):
        capsimo.load_results(tmp_path / "missing.h5")
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f.attrs["format"] = "something-else"
    with pytest.raises(capsimo.OutputError, match="carries no capsimo checksum"):
        capsimo.load_results(other)
    with pytest.raises(capsimo.OutputError, match="not a capsimo results file"):
        capsimo.load_results(other, verify=False)


def test_check_estimates_the_dp():
    e = capsimo.check(ROOT / "studies" / "table1.toml")
    assert e["study"] == "table1" and e["cases"] == 3 and e["samples"] == 1180
    assert e["dp_memory_bytes"] < e["dp_memory_limit_bytes"]
