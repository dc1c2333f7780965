"""Plants written in Python: the example through the whole pipeline, the
protocol's errors, and the overhead of driving Python from Rust."""

import threading
import time

import numpy as np
import pytest

import capsimo
from python_plant import SimpleHybrid, small_study


def coarse_em1_and_trn(maps: dict) -> dict:
    """The example's map grids with coarser EM1 and transmission grids (the
    Python plant's map runs dominate these tests)."""
    g = lambda start, stop, n: {"start": start, "stop": stop, "n": n}  # noqa: E731
    return {**maps, "em1": {**maps["em1"], "omega_s_rad_s": g(80.0, 600.0, 3), "tau_em1_nm": g(-80.0, 80.0, 5)},
            "trn": {"v_veh_mps": g(1.0, 25.0, 3), "f_trn_n": g(-3000.0, 4000.0, 6)}}


def test_the_example_plant_goes_through_a_whole_study(tmp_path):
    out = tmp_path / "mine.h5"
    stages = []
    start = time.perf_counter()
    r = capsimo.run(small_study(), plants={"mine": SimpleHybrid}, output=out, progress=lambda s, w: stages.append(s))
    wall = time.perf_counter() - start
    assert {"demand", "maps", "map", "dp", "verify"} <= set(stages)
    (case,) = r.cases
    assert case.plant == "mine" and case.case == "hot"
    assert 50.0 < case.fuel_g < 400.0 and case.normalized == 1.0
    assert abs(case.soc_final - 0.5) <= 0.02
    assert case.verify["fuel_g"] > 0.0 and not case.verify["split_forced"]
    assert r.summary["plants"][0]["maps_cached"] is False  # Python plants are never cached
    assert r.maps("mine").em2 is None and r.maps("mine").info["plant_name"] == "simple-hybrid-mild"
    calls = r.python_plants["mine"]
    assert calls["class"] == "SimpleHybrid" and calls["calls"] > 10_000
    assert calls["share_of_wall"] > 0.0  # summed over worker threads: may exceed 1
    print(
        f"\nPython plant study: wall {wall:.1f} s, {calls['calls']} calls, {calls['python_s']:.1f} s in Python "
        f"({calls['share_of_wall'] * 100:.0f} % of wall), {calls['calls_per_s']:.0f} calls/s"
    )
    back = capsimo.load_results(out)
    assert back.cases[0].fuel_g == case.fuel_g


def test_simulate_and_generate_maps_take_a_python_class(tmp_path):
    s = capsimo.simulate(SimpleHybrid, "jp_10_15", t0=90.0)
    assert s.summary["plant"] == "simple-hybrid-mild" and s.summary["max_speed_error_kmh"] < 3.0
    assert len(s.trajectory["t"]) == 661 and s.trajectory["gear"].dtype == np.uint8
    assert s.python_plants["simple-hybrid-mild"]["calls"] > 1000
    # The engine map is what is checked below: the example's ICE grid.
    g = coarse_em1_and_trn(small_study()["maps"])
    path = tmp_path / "maps.h5"
    m = capsimo.generate_maps(SimpleHybrid, grids=g, output=path, threads=2)
    assert m.report["ice"]["points"] > 0 and m.report["unsettled"] == []
    ice = m.ice
    # The engine map of an analytic engine: fuel = (tau + friction) * omega / (eta * LHV) where feasible.
    p = SimpleHybrid()
    w, temp, tau = np.meshgrid(ice["omega_s"], ice["temp"], ice["tau_s"], indexing="ij")
    fuel = np.maximum((tau + p.friction_nm(w, temp)) * w / (p.eta_ice * 43.0e6), 0.0)
    ok = ice["feasible"]
    assert ok.sum() > 20
    np.testing.assert_allclose(ice["fuel_flow"][ok], fuel[ok], rtol=0.02, atol=2e-5)
    again = capsimo.load_maps(path)
    np.testing.assert_array_equal(again.ice["fuel_flow"], ice["fuel_flow"])
    assert again.report is None


class Exploding(SimpleHybrid):
    """Raises in advance once the simulation passes 2 s."""

    def advance(self, dt_s):
        if self.t >= 2.0:
            raise ValueError("the model diverged")
        super().advance(dt_s)


def test_an_exception_in_advance_names_the_call_and_the_time(tmp_path):
    out = tmp_path / "never.h5"
    with pytest.raises(capsimo.PlantError) as info:
        capsimo.run(small_study(), plants={"mine": Exploding}, output=out, cache_dir=tmp_path / "cache")
    message = str(info.value)
    assert "Python plant: Exploding.advance(dt=0.05) at t = 2.000 s raised ValueError: the model diverged" in message
    assert isinstance(info.value.__cause__, ValueError)
    assert list(tmp_path.iterdir()) == []  # no results file, no temporary file, no cache
    with pytest.raises(capsimo.PlantError, match=r"Exploding.advance\(dt=0.05\) at t = 2.000 s"):
        capsimo.simulate(Exploding, "jp_10_15")


class RaisesInMaps(SimpleHybrid):
    """Fine over the cycle, raises when a map run holds the engine temperature."""

    def set_inputs(self, inputs):
        if inputs.get("coolant_ext_k_per_s", 0.0) != 0.0:
            raise RuntimeError("no external heating in this model")
        super().set_inputs(inputs)


def test_an_exception_in_a_map_worker_surfaces_without_deadlock():
    done = threading.Event()
    with pytest.raises(capsimo.PlantError, match=r"RaisesInMaps.set_inputs\(...\) at t = .* raised RuntimeError"):
        capsimo.generate_maps(RaisesInMaps, grids=small_study()["maps"], threads=2)
    done.set()
    assert done.is_set()


class BadObservation(SimpleHybrid):
    def observe(self):
        obs = dict(super().observe())
        if self.t > 1.0:
            obs["fuel_flow_kg_s"] = float("nan")
        return obs


class MissingKey(SimpleHybrid):
    def observe(self):
        obs = dict(super().observe())
        del obs["soc"]
        return obs


def test_broken_observations_are_plant_errors():
    with pytest.raises(capsimo.PlantError, match=r"observation `fuel_flow` = NaN at t = 1\.0[05]0 s: expected a finite number"):
        capsimo.simulate(BadObservation, "jp_10_15")
    with pytest.raises(capsimo.PlantError, match=r"MissingKey.observe\(\) at t = 0.000 s returned no `soc`"):
        capsimo.simulate(MissingKey, "jp_10_15")


def test_not_a_plant_is_a_type_error():
    class NoAdvance:
        def info(self):
            return {}

        def reset(self, soc, coolant_temp_c, v_veh_mps):
            pass

        def set_inputs(self, inputs):
            pass

        def observe(self):
            return {}

    with pytest.raises(TypeError, match="no method `advance`"):
        capsimo.simulate(NoAdvance, "nedc")
    with pytest.raises(TypeError, match="must be a class"):
        capsimo.simulate(SimpleHybrid(), "nedc")

    class BadInfo(SimpleHybrid):
        def info(self):
            return {"gears": 6}

    with pytest.raises(capsimo.PlantError, match=r"BadInfo.info\(\) raised KeyError"):
        capsimo.simulate(BadInfo, "nedc")


def test_python_plant_overhead_per_call():
    """Calls per second through the contract against the model's own time."""
    s = capsimo.simulate(SimpleHybrid, "jp_10_15", t0=90.0)
    stats = s.python_plants["simple-hybrid-mild"]
    start = time.perf_counter()
    p = SimpleHybrid()
    p.reset(0.5, 90.0, 0.0)
    n = 2000
    for k in range(n):
        p.set_inputs({"v_dem_mps": 5.0})
        p.advance(0.05)
        p.observe()
    direct = (time.perf_counter() - start) / (3 * n)
    through = stats["python_s"] / stats["calls"]
    print(
        f"\nPython plant: {stats['calls_per_s']:.0f} calls/s through capsimo "
        f"({through * 1e6:.1f} us per call, {direct * 1e6:.1f} us called directly from Python), "
        f"{stats['share_of_wall'] * 100:.0f} % of the simulation's wall time in Python"
    )
    assert stats["share_of_wall"] > 0.5


class Sooty(SimpleHybrid):
    """Reports engine-out NOx as 15 g per kg of fuel (and no HC or CO)."""

    def info(self):
        return {**super().info(), "emissions": ["nox"]}

    def observe(self):
        obs = dict(super().observe())
        obs["nox_flow_kg_s"] = 15e-3 * obs["fuel_flow_kg_s"]
        return obs


def test_a_python_plants_engine_out_flow_reaches_the_map_and_the_metrics():
    study = small_study()
    study["maps"] = coarse_em1_and_trn(study["maps"])
    study["case"] = [{"name": "hot", "t0_c": 90.0}, {"name": "weighted", "t0_c": 90.0, "c_nox_per_g": 50.0}]
    r = capsimo.run(study, plants={"mine": Sooty})
    # The maps the study generated (a Python plant's maps are generated
    # for each run, so a separate generate_maps would make them twice).
    m = r.maps("mine")
    ice = m.ice
    ok = ice["feasible"]
    np.testing.assert_allclose(ice["nox_flow"][ok], 15e-3 * ice["fuel_flow"][ok], rtol=1e-9, atol=1e-15)
    assert not ice["hc_flow"].any() and not ice["co_flow"].any()
    assert m.info["emissions"] == ["nox"]
    for case in r.cases:
        metrics = case.metrics
        assert metrics["nox_g"] > 0.0 and "hc_g" not in metrics and "co_g" not in metrics
        # The QS optimum's NOx is 15 g/kg of its fuel, as the plant's is.
        assert abs(metrics["nox_g"] / metrics["fuel_g"] - 15e-3) < 1e-3 * 15e-3
        assert abs(case.verify["metrics"]["nox_g"] / case.verify["metrics"]["fuel_g"] - 15e-3) < 1e-3 * 15e-3


def test_emission_declarations_and_weights_the_plant_cannot_meet_are_named():
    class Unknown(SimpleHybrid):
        def info(self):
            return {**super().info(), "emissions": ["nox", "pm"]}

    with pytest.raises(capsimo.PlantError, match=r"info\(\)\['emissions'\] holds \"pm\": expected a list of 'nox', 'hc', 'co'"):
        capsimo.simulate(Unknown, "jp_10_15")

    class Silent(Sooty):
        def observe(self):
            obs = dict(super().observe())
            del obs["nox_flow_kg_s"]
            return obs

    with pytest.raises(capsimo.PlantError, match=r"Silent.observe\(\) at t = 0.000 s returned no `nox_flow_kg_s`"):
        capsimo.simulate(Silent, "jp_10_15")
    study = small_study()
    study["criterion"]["c_hc_per_g"] = 1.0
    with pytest.raises(capsimo.PlantError, match=r"c_hc_per_g.*engine-out HC flow"):
        capsimo.run(study, plants={"mine": Sooty})


class Metered(SimpleHybrid):
    """Reports the electrical power out of its battery's terminals, W (> 0
    discharging): the example's electrical load, which its ideal battery
    draws from the open-circuit voltage."""

    def info(self):
        return {**super().info(), "battery_power": True}

    def observe(self):
        obs = dict(super().observe())
        obs["battery_power_w"] = float(self._split(self.x)[6])
        return obs


def test_a_python_plants_battery_power_reaches_the_simulation():
    s = capsimo.simulate(Metered, "jp_10_15", t0=90.0)
    t = s.trajectory
    assert list(t) == list(capsimo.SERIES["simulation"]) and capsimo.SERIES["simulation"]["battery_power"] == "W"
    # The plant's power is what drains its soc: d soc/dt = -P / (OCV * capacity).
    p = Metered()
    expected = -t["dsoc_dt"] * p.ocv_v(t["soc"]) * p.capacity_c
    np.testing.assert_allclose(t["battery_power"], expected, rtol=1e-9, atol=1e-6)
    assert t["battery_power"].max() > 1e3 and t["battery_power"].min() < -1e3  # discharging and charging
    # A plant that does not report it has no such column.
    assert "battery_power" not in capsimo.simulate(SimpleHybrid, "jp_10_15", t0=90.0).trajectory
    assert capsimo.PROTOCOL["battery_power_keys"] == ["battery_power_w"]


def test_a_battery_power_the_plant_declares_but_does_not_give_is_named():
    class Silent(Metered):
        def observe(self):
            obs = dict(super().observe())
            del obs["battery_power_w"]
            return obs

    with pytest.raises(capsimo.PlantError, match=r"Silent.observe\(\) at t = 0.000 s returned no `battery_power_w`"):
        capsimo.simulate(Silent, "jp_10_15")

    class Broken(Metered):
        def observe(self):
            return {**super().observe(), "battery_power_w": float("inf")}

    with pytest.raises(capsimo.PlantError, match=r"observation `battery_power` = inf at t = 0.000 s: expected a finite power, W"):
        capsimo.simulate(Broken, "jp_10_15")


def test_a_battery_power_declaration_must_be_a_bool():
    class NotABool(SimpleHybrid):
        def info(self):
            return {**super().info(), "battery_power": 1}

    with pytest.raises(capsimo.PlantError, match=r"info\(\)\['battery_power'\] = 1: expected True or False"):
        capsimo.simulate(NotABool, "jp_10_15")


def test_a_battery_power_needs_a_battery():
    class NoBattery(Metered):
        def info(self):
            return {**super().info(), "has_battery": False, "has_em1": False}

    with pytest.raises(capsimo.PlantError, match=r"info\(\)\['battery_power'\] = True needs a traction battery"):
        capsimo.simulate(NoBattery, "jp_10_15")


def test_a_python_plant_declares_its_parts_and_an_unsupported_topology_is_named():
    class NoBattery(SimpleHybrid):
        def info(self):
            return {**super().info(), "has_battery": False}

    with pytest.raises(capsimo.PlantError, match=r"cannot optimise: EM1 without a traction battery \(has_battery = false\)"):
        capsimo.generate_maps(NoBattery)

    class Flag(SimpleHybrid):
        def info(self):
            return {**super().info(), "stop_start": "yes"}

    with pytest.raises(capsimo.PlantError, match=r"Flag.info\(\) raised TypeError: info\(\)\['stop_start'\] = yes: expected True or False"):
        capsimo.simulate(Flag, "jp_10_15")
