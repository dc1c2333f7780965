"""Every metric in every case (JSON `metrics`, HDF5 `metric_*`, Python
`Case.metrics`), recomputed here from the trajectory and the plant's battery
facts as read by h5py."""

import math

import h5py
import numpy as np

KEYS = ["fuel_g", "fuel_l_per_100km", "co2_g", "co2_g_per_km", "battery_throughput_ah",
        "electricity_kwh", "energy_cost", "nox_g", "nox_g_per_km", "hc_g", "hc_g_per_km",
        "co_g", "co_g_per_km"]


def test_the_metrics_constant_names_every_metric_once():
    import capsimo

    assert sorted(capsimo.METRICS) == sorted(KEYS) and len(capsimo.METRICS) == len(KEYS)


def test_every_case_reports_every_metric_and_they_follow_from_the_trajectory(table1):
    r = table1["py"]
    summary = {(c["plant"], c["case"]): c for c in r.summary["cases"]}
    with h5py.File(table1["h5"], "r") as f:
        km = {}
        for c in r.cases:
            m = c.metrics
            assert sorted(m) == sorted(KEYS), (c.plant, c.case, m)
            assert summary[(c.plant, c.case)]["metrics"] == m
            assert sorted(c.verify["metrics"]) == sorted(KEYS)
            g = f[f"cases/{c.plant}/{c.case}"]
            p = f[f"plants/{c.plant}"].attrs
            for key in KEYS:
                assert g.attrs[f"metric_{key}"] == m[key], key
                assert g.attrs[f"verify_metric_{key}"] == c.verify["metrics"][key], key
            # Independent recomputation (defaults of the study: 3.17 kg CO2 per kg
            # fuel, 250 g/kWh, 1.80 per L, 0.30 per kWh, charger 0.9).
            soc = g["soc"][()]
            cap, volt = p["battery_capacity_ah"], p["battery_nominal_voltage_v"]
            assert cap > 0 and volt > 0
            assert math.isclose(m["fuel_g"], c.fuel_g, rel_tol=1e-12)
            assert math.isclose(m["battery_throughput_ah"], np.abs(np.diff(soc)).sum() * cap, rel_tol=1e-9)
            e = (soc[0] - soc[-1]) * cap * volt / 1000.0
            assert math.isclose(m["electricity_kwh"], e, rel_tol=1e-9, abs_tol=1e-12)
            assert math.isclose(m["co2_g"], c.fuel_g * 3.17 + e * 250.0, rel_tol=1e-9)
            litres = c.fuel_g / p["fuel_density"]
            assert math.isclose(m["energy_cost"], litres * 1.80 + e / 0.9 * 0.30, rel_tol=1e-9)
            # One distance per plant (its demand run's), as for L/100 km.
            km_case = m["co2_g"] / m["co2_g_per_km"]
            km.setdefault(c.plant, km_case)
            assert math.isclose(km_case, km[c.plant], rel_tol=1e-9), (c.plant, c.case)
            assert math.isclose(m["fuel_l_per_100km"], c.fuel_l_per_100km, rel_tol=1e-9)
            rm = c.verify["metrics"]
            # Engine-out emissions: the trajectory's flows (kg/s) over 1 s steps.
            for species in ("nox", "hc", "co"):
                flow = g[f"{species}_flow"]
                assert flow.attrs["units"] == "kg/s"
                grams = flow[()].sum() * 1.0 * 1000.0
                assert math.isclose(m[f"{species}_g"], grams, rel_tol=1e-9), species
                assert math.isclose(m[f"{species}_g_per_km"], grams / km[c.plant], rel_tol=1e-9)
                assert m[f"{species}_g"] > 0.0
            # HC is 8.3 g per kg of fuel hot, up to twice that cold.
            assert 8.3e-3 <= m["hc_g"] / m["fuel_g"] <= 2 * 8.3e-3 + 1e-12
            assert abs(rm["nox_g"] / m["nox_g"] - 1.0) < 0.15, (c.plant, c.case, rm["nox_g"], m["nox_g"])
            # The replay is measured the same way and agrees with the optimum.
            assert math.isclose(rm["fuel_g"], c.verify["fuel_g"], rel_tol=1e-12)
            assert abs(rm["co2_g_per_km"] / m["co2_g_per_km"] - 1.0) < 0.05
        assert all(10.9 < d < 11.1 for d in km.values()), km  # NEDC: 11.0 km
    # The combined car emits less CO2 than the mild one in every case.
    for case in ("cold", "hot", "cold-free"):
        assert summary[("combined", case)]["metrics"]["co2_g_per_km"] < summary[("mild", case)]["metrics"]["co2_g_per_km"]
