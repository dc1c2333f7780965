"""Bad inputs raise the documented exceptions with the CLI's messages."""

import subprocess

import pytest

import capsimo
from conftest import ROOT, capsimo_bin
from python_plant import SimpleHybrid, small_study


def test_exception_hierarchy():
    for cls in (capsimo.StudyError, capsimo.PlantError, capsimo.CycleError, capsimo.MapError, capsimo.DpError, capsimo.OutputError):
        assert issubclass(cls, capsimo.CapsimoError) and cls.__module__ == "capsimo"
    assert issubclass(capsimo.CapsimoError, Exception)


def test_unknown_dict_key_is_a_study_error_naming_the_key():
    s = small_study()
    s["dp"]["soc_pionts"] = 3
    with pytest.raises(capsimo.StudyError, match=r"key `dp.soc_pionts`: unknown field `soc_pionts`"):
        capsimo.run(s, plants={"mine": SimpleHybrid})
    s = small_study()
    s["case"][0]["t0"] = 20
    with pytest.raises(capsimo.StudyError, match=r"key `case\[0\].t0`: unknown field `t0`"):
        capsimo.run(s, plants={"mine": SimpleHybrid})
    s = small_study()
    del s["cycle"]
    with pytest.raises(capsimo.StudyError, match=r"missing field `cycle`"):
        capsimo.run(s, plants={"mine": SimpleHybrid})


def test_values_without_toml_equivalent_name_the_key():
    s = small_study()
    s["case"][0]["t0_c"] = None
    with pytest.raises(capsimo.StudyError, match=r"key `case\[0\].t0_c`: None has no TOML equivalent"):
        capsimo.run(s, plants={"mine": SimpleHybrid})
    s = small_study()
    s["criterion"]["soc0"] = {1, 2}
    with pytest.raises(capsimo.StudyError, match=r"key `criterion.soc0`: a value of type set"):
        capsimo.check(s)


def test_bad_values_have_the_cli_message(tmp_path):
    s = small_study()
    s["case"][0]["t0_c"] = 300.0
    with pytest.raises(capsimo.StudyError, match=r'case "hot" t0_c = 300: expected a coolant temperature in -40..=130 degC'):
        capsimo.run(s, plants={"mine": SimpleHybrid})
    s = small_study()
    s["plant"] = [{"name": "mine"}]
    with pytest.raises(capsimo.StudyError, match=r'plant "mine": no `file` given'):
        capsimo.run(s)  # no Python plant supplied
    with pytest.raises(capsimo.StudyError, match=r'plants: "yours" is not a \[\[plant\]\] of the study'):
        capsimo.run(small_study(), plants={"yours": SimpleHybrid})
    # The same file through the CLI and Python: the same message.
    bad = tmp_path / "bad.toml"
    bad.write_text((ROOT / "studies" / "table1.toml").read_text().replace("step_s = 1.0", "step_s = 1.0\ncolour = 3"))
    cli = subprocess.run([capsimo_bin(), "run", str(bad)], capture_output=True, text=True)
    assert cli.returncode != 0
    with pytest.raises(capsimo.StudyError) as info:
        capsimo.run(bad)
    assert cli.stderr.strip() == f"error: {info.value}"
    assert "unknown field `colour`" in str(info.value) and "line 15" in str(info.value)


def test_missing_files_are_file_not_found():
    with pytest.raises(FileNotFoundError):
        capsimo.run("studies/no-such-study.toml")
    with pytest.raises(FileNotFoundError):
        capsimo.simulate("plants/no-such-plant.toml", "nedc")
    with pytest.raises(FileNotFoundError):
        capsimo.load_maps("no-such-maps.h5")
    with pytest.raises(TypeError, match="study must be a path"):
        capsimo.run(42)


def test_bad_cycles_are_cycle_errors(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("time,speed\n0,0\n1,nan\n")
    with pytest.raises(capsimo.CycleError, match=r"bad.csv:3"):
        capsimo.simulate(ROOT / "plants" / "compact-mild.toml", bad)
    s = small_study(cycle=str(bad))
    with pytest.raises(capsimo.CycleError, match=r"bad.csv:3"):
        capsimo.run(s, plants={"mine": SimpleHybrid})
    with pytest.raises(capsimo.CycleError, match="unknown cycle"):
        capsimo.simulate(SimpleHybrid, "no-such-cycle")


def test_bad_map_grids_are_map_errors():
    with pytest.raises(capsimo.MapError, match=r"ice.tau_s_nm"):
        capsimo.generate_maps(SimpleHybrid, grids={"ice": {"tau_s_nm": {"start": 5.0, "stop": 1.0, "n": 3}}})
    with pytest.raises(capsimo.MapError, match=r"omega_rpm"):
        capsimo.generate_maps(SimpleHybrid, grids={"ice": {"omega_rpm": 3}})


def test_a_dp_too_large_is_a_dp_error():
    s = small_study()
    s["dp"].update(soc_points=2001, coolant_points=101, memory_limit_gib=0.001)
    with pytest.raises(capsimo.DpError, match="memory"):
        capsimo.check(s)


def test_cannot_follow_is_a_plant_error():
    s = small_study()
    s["max_speed_error_kmh"] = 0.01
    with pytest.raises(capsimo.PlantError, match=r'plant "mine" cannot follow cycle jp_10_15: at t = '):
        capsimo.run(s, plants={"mine": SimpleHybrid})


def test_unwritable_output_is_an_output_error_before_the_run(tmp_path):
    stages = []
    with pytest.raises(capsimo.OutputError, match=r"the folder .*no/dir does not exist"):
        capsimo.run(
            small_study(),
            plants={"mine": SimpleHybrid},
            output=tmp_path / "no" / "dir" / "r.h5",
            progress=lambda stage, what: stages.append(stage),
        )
    assert stages == [], "refused before any simulation"
    assert list(tmp_path.iterdir()) == []


def test_a_criterion_term_the_plant_cannot_feed_names_plant_case_and_key():
    # The example Python plant tells no battery facts; wear needs them.
    # The run refuses after the demand run (which gives the plant's info) and
    # before any map is made: the progress stages show it.
    s = small_study()
    s["criterion"]["c_wear_per_ah"] = 1.0
    stages = []
    with pytest.raises(capsimo.PlantError, match=r'plant "mine" does not tell its battery .*criterion.c_wear_per_ah of case "hot"'):
        capsimo.run(s, plants={"mine": SimpleHybrid}, progress=lambda stage, what: stages.append((stage, what)))
    assert stages == [("demand", "mine")]
    s = small_study()
    s["criterion"]["fuel_price_per_l"] = -1.0
    with pytest.raises(capsimo.StudyError, match=r"criterion.fuel_price_per_l = -1: expected a price >= 0 per L"):
        capsimo.run(s, plants={"mine": SimpleHybrid}, progress=lambda stage, what: stages.append((stage, what)))
    assert stages == [("demand", "mine")], "refused before any simulation"


def test_a_python_plants_battery_facts_come_in_pairs():
    class HalfBattery(SimpleHybrid):
        def info(self):
            return {**super().info(), "battery_capacity_ah": 6.5}

    with pytest.raises(capsimo.PlantError, match=r"HalfBattery.info\(\).*'battery_capacity_ah' and 'battery_nominal_voltage_v' go together"):
        capsimo.run(small_study(), plants={"mine": HalfBattery})
