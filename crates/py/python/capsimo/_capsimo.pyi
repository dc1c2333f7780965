"""Type stub of the native module ``capsimo._capsimo`` (the pyo3 crate
crates/py): every class, function and constant it defines, re-exported by
``capsimo``. Kept by hand; tests/python/test_stubs.py runs mypy's stubtest
against the built module, so a signature, default, property or name that
disagrees with the Rust side fails the suite."""

from typing import Any, Callable, Literal, final

import numpy as np
import numpy.typing as npt

from capsimo._types import F64, CycleSummary, PlantArg, PlantCalls, PlantProtocol, Progress, StrPath

# pyo3 keeps the module's __all__: every function, class, exception and constant added.
__all__ = [
    "CapsimoError",
    "StudyError",
    "PlantError",
    "CycleError",
    "MapError",
    "DpError",
    "OutputError",
    "StudyResult",
    "CaseResult",
    "Maps",
    "Simulation",
    "cycles",
    "load_cycle",
    "run",
    "check",
    "simulate",
    "performance",
    "generate_maps",
    "load_maps",
    "load_results",
    "sweep_plan",
    "sweep_variant",
    "sweep_run",
    "sweep_table",
    "_set_fmu_host_command",
    "_fmu_host_serve",
    "PROTOCOL",
    "SERIES",
    "METRICS",
    "__version__",
]

__version__: str

PROTOCOL: dict[str, list[str]]
"""``methods`` of a Python plant, the ``observation_keys`` of observe(), its
``engine_out_keys`` (kg/s, for the species ``info()["emissions"]`` lists) and
its ``battery_power_keys`` (``battery_power_w``, W, > 0 discharging, when
``info()["battery_power"]`` is True)."""

SERIES: dict[str, dict[str, str]]
"""Name -> unit of every array of ``CaseResult.trajectory`` (``"trajectory"``),
``CaseResult.replay`` (``"replay"``) and ``Simulation.trajectory``
(``"simulation"``), in the order of those dicts; from the Rust lists.
``Simulation.trajectory`` has the last, ``battery_power`` [W], only for a
plant reporting it."""

METRICS: list[str]
"""The names of ``CaseResult.metrics`` (and ``verify["metrics"]``), from the
Rust list; a case lacks those its plant cannot support."""

class CapsimoError(Exception):
    """Base class of every capsimo error."""

class StudyError(CapsimoError):
    """A study (file or dict) is unreadable or invalid; the message names the key."""

class PlantError(CapsimoError):
    """A plant failed: bad parameters, a failed step, a broken contract, a Python
    plant that raised (then ``__cause__`` is its exception), or a plant that
    cannot follow the cycle."""

class CycleError(CapsimoError):
    """A driving cycle name or file is invalid."""

class MapError(CapsimoError):
    """Map generation, a map configuration or a map file failed."""

class DpError(CapsimoError):
    """The dynamic programme failed: infeasible, too large for the memory limit, ..."""

class OutputError(CapsimoError):
    """Writing (or reading back) a results file failed."""

# A pyo3 class without `subclass`: final.
@final
class CaseResult:
    """One (plant, case) of a study."""

    @property
    def plant(self) -> str: ...
    @property
    def case(self) -> str: ...
    @property
    def cycle(self) -> str:
        """The name of the case's cycle (one of ``StudyResult.cycles``)."""
    @property
    def t0_c(self) -> float:
        """Initial coolant temperature, degC."""
    @property
    def fuel_g(self) -> float:
        """Optimal fuel, g."""
    @property
    def fuel_l_per_100km(self) -> float: ...
    @property
    def normalized(self) -> float:
        """Fuel relative to the case's baseline on its cycle (NaN when the
        baseline did not run)."""
    @property
    def soc_final(self) -> float: ...
    @property
    def engine_starts(self) -> int: ...
    @property
    def gear_shifts(self) -> int: ...
    @property
    def cost(self) -> float:
        """Total DP cost (eq. 6 plus the terminal cost)."""
    @property
    def dp_wall_s(self) -> float:
        """DP wall time, s (only the forward pass when dp_backward_from is set)."""
    @property
    def dp_backward_from(self) -> str | None:
        """The case of the same plant whose backward pass this case reused, or None."""
    @property
    def soc_value_g(self) -> float:
        """Marginal value of charge from the DP, g of fuel per unit soc (NaN
        when unknown)."""
    @property
    def verify(self) -> dict[str, Any]:
        """The replay in the dynamic plant: fuel_g [g], discrepancy_pct [%],
        soc_final [1], soc_difference [1] (replay - QS), fuel_soc_corrected_g
        [g] (fuel_g - soc_value_g * soc_difference), corrected_discrepancy_pct
        [%], max_speed_error_kmh [km/h], split_forced, metrics (as ``metrics``,
        of the replay); NaN figures are None."""
    @property
    def metrics(self) -> dict[str, float]:
        """Every metric of the optimum (names in ``capsimo.METRICS``: g, g/km,
        L/100 km, A*h, kWh, money units as the names say); a metric is absent
        where the plant lacks what it needs (battery facts, an engine-out flow)."""
    @property
    def summary(self) -> dict[str, Any]:
        """This case's entry of StudyResult.summary."""
    @property
    def trajectory(self) -> dict[str, npt.NDArray[Any]]:
        """Read-only numpy views, one value per interval (soc and coolant_temp
        N+1): the names and units of ``capsimo.SERIES["trajectory"]``, gear
        uint8, engine_on bool."""
    @property
    def replay(self) -> dict[str, npt.NDArray[np.float64]]:
        """The replay in the dynamic plant per sample time (N+1 values, like
        trajectory["soc"]), read-only numpy views with the names and units of
        ``capsimo.SERIES["replay"]``: t is trajectory["t"] and the final time,
        fuel is cumulative (fuel[-1] == verify["fuel_g"]). Empty arrays when
        the replay was not recorded."""

# A pyo3 class without `subclass`: final.
@final
class Maps:
    """The QS maps of one plant; ``maps["ice"]`` is a dict of axes, outputs
    (nx, ny, nz), ``feasible`` and the load-axis bounds."""

    def names(self) -> list[str]:
        """The maps present (em2 only with an EM2)."""
    def __contains__(self, name: str, /) -> bool: ...
    def __getitem__(self, name: Literal["ice", "em1", "trn", "em2", "engine_off"], /) -> dict[str, Any]: ...
    @property
    def ice(self) -> dict[str, Any]:
        """f_ICE(omega_s, temp, tau_s) -> fuel_flow, dtemp_dt, dsoc_aux_dt, nox_flow, hc_flow, co_flow."""
    @property
    def em1(self) -> dict[str, Any]:
        """f_EM1(omega_s, soc, tau_em1) -> dsoc_em1_dt."""
    @property
    def trn(self) -> dict[str, Any]:
        """f_trn(gear, v_veh, f_trn) -> omega_s, tau_s."""
    @property
    def em2(self) -> dict[str, Any] | None:
        """f_EM2(v_veh, soc, f_em2) -> dsoc_em2_dt, None without EM2."""
    @property
    def engine_off(self) -> dict[str, Any]:
        """temp, dtemp_dt, dsoc_aux_dt, soc, dsoc_aux_dt_vs_soc."""
    @property
    def info(self) -> dict[str, Any]:
        """plant_name, gears, has_em1, has_em2, has_battery, stop_start, mode, config_toml, ratios_rad_per_m,
        emissions."""
    @property
    def report(self) -> dict[str, Any] | None:
        """The generation report (generate_maps only)."""
    def save(self, path: StrPath) -> None:
        """Saves to an HDF5 map file, atomically."""

# A pyo3 class without `subclass`: final.
@final
class StudyResult:
    """The results of a study (capsimo.run or capsimo.load_results)."""

    @property
    def summary(self) -> dict[str, Any]:
        """Exactly what ``capsimo run --json`` prints."""
    @property
    def cases(self) -> list[CaseResult]: ...
    def case(self, plant: str, case: str) -> CaseResult: ...
    @property
    def failures(self) -> list[dict[str, Any]]:
        """The plants and cases that failed while the others went on:
        ``{plant, case (None: the whole plant), stage, message}``."""
    @property
    def assessments(self) -> list[dict[str, Any]]:
        """Every plant's ratings, performance figures, requirements and
        component cost: ``{plant, ratings, performance, performance_wall_s,
        meets_requirements, missed, evaluated, component_cost}``."""
    @property
    def cost_basis(self) -> dict[str, Any] | None:
        """The cost preset, its dollar year, source and the coefficients used."""
    @property
    def plants(self) -> list[str]: ...
    @property
    def study_toml(self) -> str: ...
    @property
    def wall_s(self) -> float: ...
    @property
    def cycle(self) -> dict[str, Any]:
        """The study's cycle: name and numpy arrays t, v_dem, grade
        (resampled at step_s)."""
    @property
    def cycles(self) -> list[dict[str, Any]]:
        """Every cycle of the study (its own first), each as ``cycle``."""
    @property
    def python_plants(self) -> dict[str, PlantCalls]:
        """Calls into Python plants during the run."""
    def maps(self, plant: str) -> Maps: ...
    def demand(self, plant: str, cycle: str | None = None) -> dict[str, F64]:
        """The plant's demand on ``cycle`` (a name; default its first): t,
        v_veh, f_veh per sample; v_interval, f_interval per interval."""
    def to_hdf5(self, path: StrPath) -> None:
        """Writes the results file (layout of ``capsimo run -o``), atomically."""
    def table(self) -> str:
        """The paper's Table 1 as text (of a run or of loaded results)."""
    def details(self) -> str:
        """Per-case details as text (of a run or of loaded results)."""

# A pyo3 class without `subclass`: final.
@final
class Simulation:
    """A plant over a cycle with its own controller."""

    @property
    def summary(self) -> dict[str, Any]:
        """What ``capsimo simulate --json`` prints."""
    @property
    def trajectory(self) -> dict[str, npt.NDArray[Any]]:
        """One numpy array per cycle sample with the names and units of
        ``capsimo.SERIES["simulation"]`` (t, v_dem, the observations; gear
        uint8; ``battery_power`` [W, > 0 discharging] only when the plant
        reports it)."""
    @property
    def python_plants(self) -> dict[str, PlantCalls]: ...

def run(
    study: StrPath | dict[str, Any],
    *,
    plants: dict[str, Callable[[], PlantProtocol]] | None = None,
    base_dir: StrPath | None = None,
    output: StrPath | None = None,
    cache_dir: StrPath | None = None,
    no_cache: bool = False,
    progress: Progress = None,
    strict: bool = False,
) -> StudyResult:
    """Runs a whole study (path or dict of the TOML schema): demand, maps
    (cached for plant files), DP per case, verification. ``plants`` supplies
    Python plants by study name; ``output`` writes the HDF5 results file;
    ``progress=True`` prints stage lines on stderr, a callable gets
    ``(stage, what)``. A plant or case that fails is recorded in
    ``StudyResult.failures`` and the others go on; raises (StudyError,
    PlantError, CycleError, MapError, DpError, OutputError) only when nothing
    succeeded, or at the first failure with ``strict=True``."""

def check(study: StrPath | dict[str, Any], *, base_dir: StrPath | None = None) -> dict[str, Any]:
    """Validates a study and estimates the DP per case (``capsimo check --json``)."""

def simulate(plant: PlantArg, cycle: StrPath, *, t0: float = 20.0, soc0: float = 0.5, substep_s: float = 0.05) -> Simulation:
    """A plant file or Python plant class over a cycle (shipped name or CSV)
    with the plant's own controller, from coolant temperature ``t0`` degC."""

def performance(
    plant: PlantArg,
    *,
    soc0: float = 0.5,
    coolant_c: float = 90.0,
    accel: bool = True,
    top_speed: bool = True,
    grade_at_kmh: list[float] | None = None,
    electric_range_cycle: str | None = None,
    electric_range_soc_floor: float | None = None,
) -> dict[str, Any]:
    """The performance tests of a plant file or Python plant class with its
    own controller and driver (``capsimo performance --json``): from soc
    ``soc0`` and coolant ``coolant_c`` degC, acceleration 0-50, 0-100 and
    80-120 km/h (s; unless ``accel`` is false), sustained top speed (km/h;
    unless ``top_speed`` is false), the steepest grade (%) at
    each speed of ``grade_at_kmh`` (default 50 and 100 km/h) and, for a plug-in
    plant, the electric range (km) on ``electric_range_cycle`` down to
    ``electric_range_soc_floor``. Returns ``{"plant", "soc0", "coolant_c",
    "ratings": {key: value}, "figures": {key: {"value", "unit", "error"}},
    "wall_s"}``; a figure without value has its ``error``."""

def generate_maps(
    plant: PlantArg,
    *,
    grids: dict[str, Any] | None = None,
    threads: int | None = None,
    fixed_horizon_s: float | None = None,
    strict: bool = False,
    output: StrPath | None = None,
    progress: Progress = None,
) -> Maps:
    """The QS maps of a plant; ``grids`` is a study's ``[maps]`` table as a dict."""

def load_maps(path: StrPath, verify: bool = True) -> Maps:
    """A map file of ``capsimo maps`` or ``Maps.save``. Its SHA-256 checksum
    is checked before libhdf5 opens it unless ``verify`` is false (a file
    edited on purpose); its values are checked either way (``MapError``)."""

def load_results(path: StrPath, verify: bool = True) -> StudyResult:
    """A results file of ``capsimo run -o`` or ``StudyResult.to_hdf5``. Its
    SHA-256 checksum is checked before libhdf5 opens it unless ``verify`` is
    false (a file edited on purpose); a damaged file raises ``OutputError``."""

def cycles() -> list[CycleSummary]:
    """Summaries of the shipped driving cycles."""

def load_cycle(name_or_path: StrPath, h: float | None = None) -> tuple[F64, F64, F64]:
    """A cycle, optionally resampled at step ``h`` s: ``(time_s, speed_mps, grade)``."""

# The sweep's steps, put together by ``capsimo.sweep`` (capsimo/_sweep.py).
def sweep_plan(study: StrPath, out: StrPath, *, fresh: bool = False) -> list[dict[str, Any]]:
    """Every variant (id, index, parameters, added_mass_kg [kg], folder, done), each folder written."""

def sweep_variant(folder: StrPath, *, cache_dir: StrPath | None = None) -> dict[str, Any]:
    """Runs one variant folder and writes its result.json; returns the record."""

def sweep_run(
    study: StrPath, out: StrPath, *, jobs: int = 1, fresh: bool = False, cache_dir: StrPath | None = None
) -> tuple[int, int, float]:
    """Every unfinished variant here, jobs at a time: (skipped, failed, wall_s [s])."""

def sweep_table(study: StrPath, out: StrPath) -> dict[str, list[Any]]:
    """Writes sweep.csv and sweep.h5; returns the table's columns."""

def _set_fmu_host_command(program: StrPath, args: list[str]) -> None:
    """The command that starts FMU hosts for isolated FMU plants."""

def _fmu_host_serve() -> int:
    """Serves one isolated FMU instance on stdin/stdout; the exit status."""
