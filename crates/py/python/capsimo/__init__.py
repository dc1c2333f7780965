"""capsimo: the optimal fuel-saving potential of a hybrid powertrain concept.

A thin Python skin over the Rust crates: every function here calls into the
native module ``capsimo._capsimo``; long calls release the GIL. Units are SI
(m/s, N, N*m, rad/s, kg, s, W); coolant temperature in degC.

Functions
---------
``run(study, *, plants=None, ...)``
    A whole study (a TOML path or a dict of the same schema): demand, maps,
    DP per case, verification. Returns a ``StudyResult``.
``check(study)``
    Validates a study and estimates the DP's memory and time.
``simulate(plant, cycle, *, t0=20.0, soc0=0.5)``
    A plant over a cycle with its own controller. Returns a ``Simulation``.
``performance(plant, *, soc0=0.5, coolant_c=90.0, ...)``
    The plant's performance figures (acceleration, top speed, grades,
    electric range) with its ratings, as a dict.
``generate_maps(plant, *, grids=None, ...)`` / ``load_maps(path)``
    The quasi-static maps of a plant. Returns a ``Maps``.
``load_results(path)``
    A results file (``capsimo run -o``, ``StudyResult.to_hdf5``) read back.
``cycles()`` / ``load_cycle(name_or_path, h=None)``
    The shipped driving cycles.
``sweep(study, out, *, executor=None, jobs=1, fresh=False)``
    Every variant of a study's ``[sweep]`` (resumable), here or on an
    executor such as a Dask cluster; returns the table of ``out/sweep.csv``
    (a pandas DataFrame when pandas is installed, else a dict of arrays).

Plants written in Python
------------------------
Any class with the methods of ``PlantProtocol`` can stand where a plant file
can: ``run(study, plants={"mine": MyPlant})`` (the study's ``[[plant]]``
entry named ``mine`` then needs no ``file``), ``simulate(MyPlant, "nedc")``,
``generate_maps(MyPlant)``. capsimo creates one instance per worker thread by
calling the class with no arguments and drives it exactly like a built-in
plant, through nothing but this contract:

``info() -> dict``
    Static facts: ``gears`` (forward gears, int; 0: a fixed reduction),
    ``has_em2`` (bool), ``mass_kg``; optional ``has_em1``, ``has_battery``
    and ``stop_start`` (bools, default True: the parts of a hybrid; a
    conventional car has none of them, a series car no gearbox), ``name``
    (default: the class name),
    ``split_commands`` (default False), ``fuel_lhv_j_per_kg`` (default
    42.6e6), ``fuel_density_kg_per_m3`` (default 745), and together
    ``battery_capacity_ah`` [A·h] and ``battery_nominal_voltage_v`` [V]
    (the battery metrics need them).
``reset(soc, coolant_temp_c, v_veh_mps)``
    Restart at time 0 with these kept states; inputs return to their
    defaults with ``v_dem_mps = v_veh_mps``.
``set_inputs(inputs)``
    ``inputs`` is a dict held over the following ``advance`` calls:
    ``enables`` (dict of bools ``ice``, ``em1``, ``em2``, ``brake``: a
    disabled source delivers nothing), ``f_load_n`` (extra load at the
    wheels, N), ``tau_load_nm`` (extra load on the shaft between EM1 and the
    transmission, N*m), ``soc_ext_per_s`` and ``coolant_ext_k_per_s``
    (added to d soc/dt and dT/dt, so the tool can hold those states),
    ``gear_hold`` (None: your shift logic; int: hold that gear, 0 =
    neutral), ``v_dem_mps`` and ``slope_rad`` (the reference), ``split``
    (dict ``ice_torque_nm``, ``em2_force_n``, ``shaft_speed_rad_s``,
    ``engine_on``, each None unless ``split_commands`` is True). Inputs are
    checked against the contract before they reach the plant.
``advance(dt_s)``
    Integrate the hidden dynamics and run the plant's own controller for
    ``dt_s`` seconds.
``observe() -> dict``
    ``soc``, ``dsoc_dt_per_s``, ``coolant_temp_c``, ``dcoolant_dt_k_per_s``,
    ``gear`` (int), ``fuel_flow_kg_s``, ``v_veh_mps``, ``f_veh_n`` (traction
    force at the wheels), ``tau_s_nm`` and ``omega_s_rad_s`` (shaft between
    EM1 and the transmission); ``t_s`` optional. capsimo calls it after every
    ``reset`` and ``advance`` and checks that the values are finite and the
    gear in range.

An exception raised by any of these methods stops the run with a
``PlantError`` naming the call and the simulation time, e.g. ``Python
plant: MyPlant.advance(dt=0.1) at t = 12.300 s raised ValueError: ...``,
with the original exception as ``__cause__``; nothing is written.
``StudyResult.python_plants`` tells how many calls were made and how much
time was spent in Python. ``crates/py/examples/python_plant.py`` is a
complete example.

Exceptions
----------
Every error is a ``CapsimoError``: ``StudyError``, ``PlantError``,
``CycleError``, ``MapError``, ``DpError``, ``OutputError``, with the
messages of the CLI. A missing input file raises ``FileNotFoundError``.
"""

from capsimo._capsimo import (
    METRICS,
    PROTOCOL,
    SERIES,
    CapsimoError,
    CaseResult,
    CycleError,
    DpError,
    MapError,
    Maps,
    OutputError,
    PlantError,
    Simulation,
    StudyError,
    StudyResult,
    __version__,
    check,
    cycles,
    generate_maps,
    load_cycle,
    load_maps,
    load_results,
    performance,
    run,
    simulate,
)
from capsimo._sweep import sweep
from capsimo._types import (
    F64,
    CycleSummary,
    Enables,
    Observation,
    PlantArg,
    PlantCalls,
    PlantInfoDict,
    PlantInputs,
    PlantProtocol,
    Progress,
    Split,
    StrPath,
)

import sys as _sys

from capsimo._capsimo import _set_fmu_host_command

# FMU plants with isolation = "process" (the default for FMUs capsimo did not
# export) run each instance in a child process: here this interpreter running
# capsimo._fmu_host, so that no capsimo executable is needed.
if _sys.executable:
    _set_fmu_host_command(_sys.executable, ["-m", "capsimo._fmu_host"])

__all__ = [
    "F64",
    "METRICS",
    "PROTOCOL",
    "SERIES",
    "CapsimoError",
    "CaseResult",
    "CycleError",
    "CycleSummary",
    "DpError",
    "Enables",
    "MapError",
    "Maps",
    "Observation",
    "OutputError",
    "PlantArg",
    "PlantCalls",
    "PlantError",
    "PlantInfoDict",
    "PlantInputs",
    "PlantProtocol",
    "Progress",
    "Simulation",
    "Split",
    "StrPath",
    "StudyError",
    "StudyResult",
    "__version__",
    "check",
    "cycles",
    "generate_maps",
    "load_cycle",
    "load_maps",
    "load_results",
    "performance",
    "run",
    "simulate",
    "sweep",
]
