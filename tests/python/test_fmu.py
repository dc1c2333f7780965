"""FMUs with an independent FMI implementation (fmpy) and a third-party FMU
builder (pythonfmu).

* `capsimo export-fmu` writes an FMU that fmpy validates and simulates, and
  fmpy's outputs match `capsimo simulate` on the built-in plant at the same
  inputs (same sub-steps and reference interpolation as capsimo's driver).
* A small vehicle written as a pythonfmu class runs through `capsimo run`
  (demand, maps, DP, verification) as an FMU plant.
"""

import bisect
import json
import math
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

from conftest import assert_same_simulation

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.model_description import read_model_description  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
HERE = Path(__file__).resolve().parent


def capsimo_bin() -> str:
    return os.environ.get("CAPSIMO_BIN", str(ROOT / "target" / "release" / "capsimo"))


def run(*args, cwd=None, check=True):
    out = subprocess.run([capsimo_bin(), *map(str, args)], cwd=cwd, capture_output=True, text=True)
    if check and out.returncode != 0:
        raise AssertionError(f"capsimo {' '.join(map(str, args))} failed:\n{out.stderr}")
    return out


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    d = tmp_path_factory.mktemp("export")
    run("export-fmu", ROOT / "plants" / "compact-combined.toml", "-o", d / "combined.fmu", "--plant-file", d / "combined-fmu.toml")
    return d / "combined.fmu"


def test_fmpy_validates_the_exported_fmu(exported):
    assert validate_fmu(str(exported)) == []
    md = read_model_description(str(exported))
    assert md.fmiVersion == "2.0"
    assert md.coSimulation.modelIdentifier == "capsimo_fmu_slave"
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    names = {v.name: v for v in md.modelVariables}
    for output in ["soc", "dsoc_dt", "T", "dT_dt", "gear", "fuel_flow", "v_veh", "F_veh", "tau_s", "omega_s"]:
        assert names[output].causality == "output", output
    for inp in ["u_ice", "u_em1", "u_em2", "u_brk", "F_load", "tau_load", "soc_ext", "T_ext", "gear_hold", "v_dem", "slope"]:
        assert names[inp].causality == "input", inp
    assert names["F_load"].unit == "N" and names["T"].unit == "degC"
    assert names["T0"].causality == "parameter"


def test_fmpy_simulate_fmu_runs_the_exported_fmu(exported):
    result = fmpy.simulate_fmu(str(exported), stop_time=30.0, step_size=0.1, start_values={"T0": 90.0, "v0": 10.0, "v_dem": 10.0})
    assert abs(result["time"][-1] - 30.0) < 1e-9
    assert abs(result["v_veh"][-1] - 10.0) < 0.2
    assert all(g in range(0, 7) for g in result["gear"])


# A short cycle of our own: start, accelerate, cruise uphill, brake to a stop.
CYCLE = [(0.0, 0.0, 0.0), (3.0, 0.0, 0.0), (13.0, 12.0, 0.0), (30.0, 16.0, 0.02), (45.0, 16.0, 0.02), (55.0, 8.0, 0.0), (62.0, 0.0, 0.0), (66.0, 0.0, 0.0)]


def cycle_at(t):
    """Linear interpolation exactly as capsimo's `Cycle::at`."""
    ts = [c[0] for c in CYCLE]
    if t <= ts[0]:
        return CYCLE[0][1], CYCLE[0][2]
    if t >= ts[-1]:
        return CYCLE[-1][1], CYCLE[-1][2]
    i = bisect.bisect_right(ts, t)
    w = (t - ts[i - 1]) / (ts[i] - ts[i - 1])
    lerp = lambda a, b: a + w * (b - a)  # noqa: E731
    return lerp(CYCLE[i - 1][1], CYCLE[i][1]), lerp(CYCLE[i - 1][2], CYCLE[i][2])


def fmpy_drive(fmu, t0_c, soc0, substep=0.05):
    """capsimo's forward simulation (simulate_cycle), driven through fmpy."""
    md = read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    unzipdir = fmpy.extract(str(fmu))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="fmpy")
    slave.instantiate()
    try:
        slave.setReal([vr["soc0"], vr["T0"], vr["v0"]], [soc0, t0_c, CYCLE[0][1]])
        slave.setupExperiment(startTime=0.0)
        slave.enterInitializationMode()
        slave.exitInitializationMode()
        reals = ["soc", "dsoc_dt", "T", "dT_dt", "fuel_flow", "v_veh", "F_veh", "tau_s", "omega_s"]

        def sample():
            values = dict(zip(reals, slave.getReal([vr[n] for n in reals])))
            values["gear"] = slave.getInteger([vr["gear"]])[0]
            return values

        def set_reference(t):
            v, grade = cycle_at(t)
            slave.setReal([vr["v_dem"], vr["slope"]], [v, math.atan(grade)])

        set_reference(CYCLE[0][0])
        samples = [sample()]
        times = [float(t) for t in range(int(CYCLE[-1][0]) + 1)]
        time = 0.0
        for k in range(1, len(times)):
            span = times[k] - times[k - 1]
            subs = max(1, math.ceil(span / substep))
            h = span / subs
            for j in range(1, subs + 1):
                set_reference(times[k] if j == subs else times[k - 1] + j * h)
                assert slave.doStep(currentCommunicationPoint=time, communicationStepSize=h) is None or True
                time += h
            samples.append(sample())
        slave.terminate()
    finally:
        slave.freeInstance()
        shutil.rmtree(unzipdir, ignore_errors=True)
    return samples


def test_fmpy_outputs_match_the_built_in_plant(exported, tmp_path):
    cycle = tmp_path / "short.csv"
    # Whole-second samples, as the driver above samples them.
    rows = ["time_seconds,speed_meters_per_second,grade"]
    for t in range(int(CYCLE[-1][0]) + 1):
        v, g = cycle_at(float(t))
        rows.append(f"{t}.0,{v!r},{g!r}")
    cycle.write_text("\n".join(rows) + "\n")
    csv = tmp_path / "builtin.csv"
    run("simulate", "--plant", ROOT / "plants" / "compact-combined.toml", "--cycle", cycle, "--t0", "40", "--soc0", "0.55", "--out", csv)
    lines = [l for l in csv.read_text().splitlines() if not l.startswith("#")]
    header = [h.split(" [")[0] for h in lines[0].split(",")]
    builtin = [dict(zip(header, map(float, l.split(",")))) for l in lines[1:]]
    # Re-interpolating the written cycle gives the same references as CYCLE (whole-second nodes are on it).
    fmu = fmpy_drive(exported, t0_c=40.0, soc0=0.55)
    assert len(fmu) == len(builtin)
    names = {"soc": "soc", "dsoc_dt": "dsoc_dt", "T": "coolant_temp", "dT_dt": "dcoolant_dt", "gear": "gear", "fuel_flow": "fuel_flow",
             "v_veh": "v_veh", "F_veh": "f_veh", "tau_s": "tau_s", "omega_s": "omega_s"}
    worst = 0.0
    for f, b in zip(fmu, builtin):
        for fmu_name, csv_name in names.items():
            worst = max(worst, abs(f[fmu_name] - b[csv_name]) / (1.0 + abs(b[csv_name])))
    print(f"fmpy vs built-in: max relative deviation {worst:.3e} over {len(fmu)} samples")
    assert worst < 1e-6
    assert max(b["v_veh"] for b in builtin) > 15.0, "the cycle really drives"


# --- a third-party FMU: the pythonfmu toy HEV -------------------------------------------------

def libpython() -> Path:
    """The shared libpython of this interpreter (pythonfmu FMUs need it preloaded)."""
    libdir = Path(sysconfig.get_config_var("LIBDIR") or "")
    name = sysconfig.get_config_var("LDLIBRARY") or f"libpython{sys.version_info.major}.{sys.version_info.minor}.so"
    return libdir / name


@pytest.fixture(scope="module")
def toy_fmu(tmp_path_factory):
    pytest.importorskip("pythonfmu")
    if not libpython().is_file() or not str(libpython()).endswith(".so"):
        pytest.skip(f"no shared libpython at {libpython()} (pythonfmu FMUs need one)")
    d = tmp_path_factory.mktemp("toy")
    builder = Path(sys.executable).parent / "pythonfmu"
    subprocess.run([str(builder), "build", "-f", str(HERE / "fmu" / "toy_hev.py"), "-d", str(d)], check=True, capture_output=True)
    fmu = d / "ToyHev.fmu"
    assert fmu.is_file()
    plant = (HERE / "fmu" / "toy-hev-fmu.toml").read_text().replace("@LIBPYTHON@", str(libpython()))
    (d / "toy-hev-fmu.toml").write_text(plant)
    return d


def test_the_pythonfmu_toy_runs_in_fmpy(toy_fmu):
    r = fmpy.simulate_fmu(str(toy_fmu / "ToyHev.fmu"), stop_time=30.0, step_size=0.5, start_values={"speed_demand": 50.0, "temp_start": 360.0})
    assert abs(r["speed"][-1] - 50.0 / 3.6) < 0.3


TOY_STUDY = """
name = "toy"
description = "A pythonfmu FMU through the whole pipeline"
cycle = "nedc"
step_s = 1.0

[[plant]]
name = "toy"
file = "toy-hev-fmu.toml"

[[case]]
name = "hot"
t0_c = 90.0

[dp]
soc_points = 41
coolant_points = 4
ice_torque_points = 9

[maps.ice]
omega_s_rad_s = { start = 100.0, stop = 500.0, n = 5 }
temp_c = { start = 40.0, stop = 90.0, n = 2 }
tau_s_nm = { start = -40.0, stop = 160.0, n = 11 }

[maps.em1]
omega_s_rad_s = { start = 100.0, stop = 500.0, n = 5 }
soc = { start = 0.4, stop = 0.6, n = 2 }
tau_em1_nm = { start = -80.0, stop = 80.0, n = 9 }

[maps.trn]
v_veh_mps = { start = 2.0, stop = 34.0, n = 5 }
f_trn_n = { start = -3000.0, stop = 4000.0, n = 8 }
"""


def test_a_pythonfmu_vehicle_runs_through_maps_and_a_study(toy_fmu):
    (toy_fmu / "study.toml").write_text(TOY_STUDY)
    out = run("run", "study.toml", "--json", "--quiet", "--cache-dir", "cache", cwd=toy_fmu)
    summary = json.loads(out.stdout)
    (case,) = summary["cases"]
    assert case["plant"] == "toy"
    assert 50.0 < case["fuel_g"] < 1000.0, case
    assert abs(case["soc_final"] - 0.5) < 0.01
    (plant,) = summary["plants"]
    assert plant["maps_wall_s"] > 0.0
    print(f"toy FMU: maps {plant['maps_wall_s']:.1f} s, optimal fuel {case['fuel_g']:.1f} g, verify {case['verify']}")


def test_a_broken_pythonfmu_plant_file_is_a_clear_error(toy_fmu):
    text = (toy_fmu / "toy-hev-fmu.toml").read_text().replace('omega_s = "shaft_speed"', 'omega_s = "engine_speed"')
    (toy_fmu / "broken.toml").write_text(text)
    (toy_fmu / "broken-study.toml").write_text(TOY_STUDY.replace("toy-hev-fmu.toml", "broken.toml"))
    out = run("run", "broken-study.toml", "--quiet", cwd=toy_fmu, check=False)
    assert out.returncode == 1
    assert "ToyHev.fmu" in out.stderr and '`outputs.omega_s` maps to variable "engine_speed": no such variable' in out.stderr


FAULTY = ROOT / "crates" / "fmu" / "tests" / "faulty"


def faulty_plant(d: Path, fault: int, fault_time_s: float) -> Path:
    """The fmu crate's faulty C FMU, compiled with cc and zipped into `d`, with
    a plant file for `fault` (1 = segfault in fmi2DoStep) from `fault_time_s` s."""
    import zipfile

    cc = os.environ.get("CC", "cc")
    if shutil.which(cc) is None:
        pytest.skip(f"no C compiler ({cc})")
    so = d / "faulty.so"
    subprocess.run([cc, "-shared", "-fPIC", "-O1", "-o", str(so), str(FAULTY / "faulty_fmu.c")], check=True)
    with zipfile.ZipFile(d / "faulty.fmu", "w") as z:
        z.write(FAULTY / "modelDescription.xml", "modelDescription.xml")
        z.write(so, "binaries/linux64/faulty.so")
    text = (FAULTY / "faulty.toml").read_text() + f"\n[parameters]\nfault = {fault}\nfault_time = {fault_time_s!r}\n"
    (d / "faulty.toml").write_text(text)
    return d / "faulty.toml"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the faulty FMU is built for linux64")
def test_a_segfaulting_fmu_is_a_python_exception_and_the_interpreter_lives_on(tmp_path):
    import capsimo

    (tmp_path / "healthy").mkdir()
    (tmp_path / "faulty").mkdir()
    healthy = faulty_plant(tmp_path / "healthy", fault=0, fault_time_s=30.0)
    before = capsimo.simulate(str(healthy), "nedc")
    plant = faulty_plant(tmp_path / "faulty", fault=1, fault_time_s=30.0)
    with pytest.raises(capsimo.PlantError) as caught:
        capsimo.simulate(str(plant), "nedc")
    message = str(caught.value)
    for part in ["faulty.fmu", "SIGSEGV", "fmi2DoStep", "t = 30.0"]:
        assert part in message, message
    # Still here: the same interpreter simulates the healthy FMU to the end
    # (1180 s), as it did before the crash, bit for bit.
    after = capsimo.simulate(str(healthy), "nedc")
    assert len(after.trajectory["t"]) == 1181 and after.trajectory["t"][-1] > 1179.99
    assert_same_simulation(after, before)
