"""A study keeps every plant and case that succeeded: the failed ones are in
StudyResult.failures (also after a round trip through the results file),
and capsimo.run raises only when nothing succeeded or with strict=True."""

import math

import pytest

import capsimo
from conftest import ROOT

COARSE = """
[dp]
soc_points = 21
coolant_points = 3
ice_torque_points = 5
[maps.ice]
omega_s_rad_s = { start = 100.0, stop = 500.0, n = 3 }
temp_c = { start = 40.0, stop = 90.0, n = 2 }
tau_s_nm = { start = -40.0, stop = 160.0, n = 6 }
[maps.em1]
omega_s_rad_s = { start = 100.0, stop = 500.0, n = 3 }
soc = { start = 0.4, stop = 0.6, n = 2 }
tau_em1_nm = { start = -80.0, stop = 80.0, n = 5 }
[maps.trn]
v_veh_mps = { start = 2.0, stop = 34.0, n = 3 }
f_trn_n = { start = -3000.0, stop = 4000.0, n = 6 }
[maps.em2]
v_veh_mps = { start = 2.0, stop = 34.0, n = 3 }
soc = { start = 0.4, stop = 0.6, n = 2 }
f_em2_n = { start = -2000.0, stop = 2000.0, n = 5 }
"""


def write_study(tmp_path, plants, baseline=None):
    sick = tmp_path / "sick.toml"
    sick.write_text(
        f'kind = "faulty"\nwraps = "{ROOT / "plants" / "compact-combined.toml"}"\n\n'
        '[fault]\nkind = "nan"\nafter_s = 40.0\n'
    )
    files = {"healthy": ROOT / "plants" / "compact-combined.toml", "sick": sick}
    text = 'name = "iso"\ncycle = "nedc"\n'
    if baseline:
        text += f'baseline = "{baseline}"\n'
    for name in plants:
        text += f'\n[[plant]]\nname = "{name}"\nfile = "{files[name]}"\n'
    text += '\n[[case]]\nname = "hot"\nt0_c = 90.0\n' + COARSE
    path = tmp_path / "study.toml"
    path.write_text(text)
    return path


def test_a_failed_plant_is_recorded_and_the_other_kept(tmp_path):
    study = write_study(tmp_path, ["healthy", "sick"])
    out = tmp_path / "results.h5"
    r = capsimo.run(study, output=out, cache_dir=tmp_path / "cache")
    assert [(c.plant, c.case) for c in r.cases] == [("healthy", "hot")]
    assert r.plants == ["healthy"]
    [f] = r.failures
    assert (f["plant"], f["case"], f["stage"]) == ("sick", None, "demand")
    assert "`fuel_flow` = NaN" in f["message"] and "sick" in f["message"]
    assert r.summary["failed"] == r.failures
    with pytest.raises(KeyError, match="it failed in demand: .*NaN"):
        r.case("sick", "hot")
    back = capsimo.load_results(out)
    assert back.failures == r.failures
    assert back.case("healthy", "hot").fuel_g == r.case("healthy", "hot").fuel_g
    alone = capsimo.run(write_study(tmp_path, ["healthy"]), cache_dir=tmp_path / "cache")
    assert alone.failures == []
    assert alone.case("healthy", "hot").fuel_g == r.case("healthy", "hot").fuel_g
    assert alone.case("healthy", "hot").summary["normalized"] == 1.0


def test_strict_raises_and_so_does_a_run_where_nothing_succeeded(tmp_path):
    study = write_study(tmp_path, ["healthy", "sick"], baseline="sick/hot")
    with pytest.raises(capsimo.PlantError, match="NaN"):
        capsimo.run(study, cache_dir=tmp_path / "cache", strict=True)
    r = capsimo.run(study, cache_dir=tmp_path / "cache")
    assert math.isnan(r.case("healthy", "hot").normalized)
    with pytest.raises(capsimo.PlantError, match="NaN"):
        capsimo.run(write_study(tmp_path, ["sick"]), cache_dir=tmp_path / "cache")
