"""Component cost and TCO recomputed independently from a results file:
h5py reads the ratings, the preset's coefficients and each case's fuel and
electricity, and this file applies docs/cost.md's formulas by hand."""

import tomllib

import h5py
import numpy as np
import pytest

import capsimo
from conftest import COARSE, ROOT, SHARED_CACHE



@pytest.fixture(scope="module")
def priced(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cost")
    plants = ""
    for name, file in [("combined", "compact-combined"), ("mild", "compact-mild"),
                       ("small", "compact-combined-downsized")]:
        plants += f'[[plant]]\nname = "{name}"\nfile = "{ROOT / "plants" / file}.toml"\n'
    text = f"""name = "priced"
cycle = "nedc"
{plants}
[criterion]
fuel_price_per_l = 1.45
electricity_price_per_kwh = 0.21
charger_efficiency = 0.85
[performance]
accel = true
top_speed = false
grade_at_kmh = []
[requirements]
accel_0_100_s_max = 9.0
evaluate_failing = true
[cost]
preset = "epa-omega-2022"
battery_usd_per_kwh = 150.0
markup = 1.4
[tco]
years = 7.5
km_per_year = 13000.0
discount_rate = 0.06
[[case]]
name = "hot"
t0_c = 90.0
{COARSE}"""
    study = folder / "priced.toml"
    study.write_text(text)
    h5 = folder / "priced.h5"
    result = capsimo.run(study, output=h5, cache_dir=SHARED_CACHE)
    return {"result": result, "h5": h5, "study": tomllib.loads(text)}


def test_every_component_cost_is_the_preset_line_at_the_files_ratings(priced):
    with h5py.File(priced["h5"], "r") as f:
        cost = f["cost"].attrs
        assert cost["preset"] == "epa-omega-2022"
        assert int(cost["dollar_year"]) == 2022
        # The override and the markup are what was used.
        assert cost["battery_usd_per_kwh"] == 150.0
        assert cost["markup"] == 1.4
        seen = set()
        for plant, group in f["assessments"].items():
            r = group["ratings"].attrs
            c = group["component_cost"].attrs
            line = lambda part, size: cost[f"{part}_usd_per_{'kwh' if part == 'battery' else 'kw'}"] * size + cost[f"{part}_usd"]
            expected = {
                "engine_usd": line("engine", r["engine_kw"]),
                "em1_usd": line("em", r["em1_kw"]),
                "em2_usd": line("em", r["em2_kw"]) if "em2_kw" in r else 0.0,
                "battery_usd": line("battery", r["battery_kwh"]),
            }
            for key, value in expected.items():
                assert c[key] == pytest.approx(cost["markup"] * value, rel=1e-12), (plant, key)
            assert c["total_usd"] == pytest.approx(sum(c[k] for k in expected), rel=1e-12)
            seen.add(plant)
        assert seen == {"combined", "mild", "small"}
        # The mild car has no EM2, so pays for none.
        assert f["assessments/mild/component_cost"].attrs["em2_usd"] == 0.0


def test_every_tco_is_the_discounted_energy_of_the_cases_fuel_and_electricity(priced):
    study = priced["study"]
    crit, tco = study["criterion"], study["tco"]
    with h5py.File(priced["h5"], "r") as f:
        def km_of(cycle):
            t, v = f[f"cycles/{cycle}/t"][:], f[f"cycles/{cycle}/v_dem"][:]
            return np.sum(0.5 * (v[1:] + v[:-1]) * np.diff(t)) / 1000.0
        # Year by year, paid at the end of each year; the half year at 7.5.
        r, n = tco["discount_rate"], tco["years"]
        factor = sum((1 + r) ** -y for y in range(1, int(n) + 1)) + (n - int(n)) * (1 + r) ** -n
        checked = 0
        for plant, group in f["cases"].items():
            density = f[f"plants/{plant}"].attrs["fuel_density"]
            component = f[f"assessments/{plant}/component_cost"].attrs["total_usd"]
            for case in group.values():
                a = case.attrs
                km = km_of(a["cycle"])  # per km of the case's own cycle
                litres = a["fuel_g"] / 1000.0 / density * 1000.0
                kwh = a.get("metric_electricity_kwh", 0.0)
                per_km = (litres * crit["fuel_price_per_l"]
                          + kwh / crit["charger_efficiency"] * crit["electricity_price_per_kwh"]) / km
                assert a["tco_energy_cost_per_km"] == pytest.approx(per_km, rel=1e-9)
                energy = per_km * tco["km_per_year"] * factor
                assert a["tco_energy_discounted_usd"] == pytest.approx(energy, rel=1e-9)
                assert a["tco_component_usd"] == component
                assert a["tco_usd"] == pytest.approx(component + energy, rel=1e-9)
                assert a["tco_usd_per_km"] == pytest.approx((component + energy) / (n * tco["km_per_year"]), rel=1e-9)
                checked += 1
        assert checked == 3


def test_python_sees_the_same_assessments_as_the_file(priced):
    result = priced["result"]
    by_plant = {a["plant"]: a for a in result.assessments}
    assert by_plant["small"]["meets_requirements"] is False
    assert by_plant["small"]["evaluated"] is True  # evaluate_failing
    assert by_plant["combined"]["meets_requirements"] is True
    assert result.cost_basis["coefficients"]["markup"] == 1.4
    back = capsimo.load_results(priced["h5"])
    assert back.assessments == result.assessments
    tcos = [c["tco"] for c in result.summary["cases"]]
    assert all(t["tco_usd"] > t["component_usd"] > 0 for t in tcos)


def test_a_python_plant_declares_its_ratings_and_a_missing_one_is_named(tmp_path):
    import sys
    sys.path.insert(0, str(ROOT / "crates" / "py" / "examples"))
    from python_plant import SimpleHybrid, small_study

    study = small_study()
    study["cost"] = {"preset": "epa-omega-2019"}
    with pytest.raises(capsimo.CapsimoError) as err:
        capsimo.run(study, plants={"mine": SimpleHybrid}, cache_dir=tmp_path / "cache")
    message = str(err.value)
    assert "does not tell its rating `engine_kw` (kW)" in message and "[cost]" in message, message

    class Rated(SimpleHybrid):
        def info(self) -> dict:
            return {**super().info(), "engine_kw": 60.0, "engine_displacement_l": 1.2, "em1_kw": 15.0,
                    "battery_capacity_ah": 6.5, "battery_nominal_voltage_v": 200.0}

    result = capsimo.run(study, plants={"mine": Rated}, cache_dir=tmp_path / "cache")
    (a,) = result.assessments
    assert a["ratings"] == {"engine_kw": 60.0, "engine_displacement_l": 1.2, "em1_kw": 15.0,
                            "battery_kwh": 1.3, "battery_ah": 6.5, "mass_kg": pytest.approx(a["ratings"]["mass_kg"])}
    c = result.cost_basis["coefficients"]
    expected = c["markup"] * (c["engine_usd_per_kw"] * 60.0 + c["engine_usd"]
                              + c["em_usd_per_kw"] * 15.0 + c["em_usd"]  # a mild car: no EM2
                              + c["battery_usd_per_kwh"] * 1.3 + c["battery_usd"])
    assert a["component_cost"]["total_usd"] == pytest.approx(expected, rel=1e-12)
