"""The fuel-NOx trade-off of studies/fuel-nox.toml, on a coarser DP grid and
three of its weights: as the NOx weight rises, NOx falls and the rest of the
cost (mostly fuel) rises, and the trade-off plot is drawn."""

import tomllib

import capsimo
from conftest import ROOT, SHARED_CACHE


def test_weighing_nox_cuts_nox_and_costs_fuel(tmp_path):
    study = tomllib.loads((ROOT / "studies" / "fuel-nox.toml").read_text())
    study["plant"][0]["file"] = str(ROOT / "plants" / "compact-combined.toml")
    study["dp"].update(soc_points=61, coolant_points=5, ice_torque_points=9, em2_force_points=9)
    weights = {"nox-0": 0.0, "nox-30": 30.0, "nox-300": 300.0}
    study["case"] = [c for c in study["case"] if c["name"] in weights]
    r = capsimo.run(study, output=tmp_path / "r.h5", cache_dir=SHARED_CACHE)
    points = [(weights[c.case], c.metrics["nox_g"], c.fuel_g, c.cost, c.soc_final) for c in r.cases]
    assert [p[0] for p in points] == sorted(weights.values())
    for (w0, nox0, fuel0, cost0, _), (w1, nox1, fuel1, cost1, _) in zip(points, points[1:]):
        # Exact for an optimiser (add the two optimality inequalities); the DP
        # meets it within its grid tolerance (0.25 % on Table 1's grids).
        assert nox1 <= nox0 * 1.0025, points
        rest0, rest1 = cost0 - w0 * nox0, cost1 - w1 * nox1
        assert rest1 >= rest0 * (1 - 0.0025), points
    assert points[-1][1] < 0.8 * points[0][1], f"NOx not cut by 20 %: {points}"
    assert points[-1][2] > points[0][2], points
    # Each case's replay measures its NOx in the dynamic plant.
    for c in r.cases:
        assert c.verify["metrics"]["nox_g"] > 0.0
