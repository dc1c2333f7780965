"""Type stubs of the capsimo package (see the module docstring of capsimo)."""

import os
from typing import Any, Callable, Literal, Protocol, TypedDict, runtime_checkable

import numpy as np
import numpy.typing as npt

__version__: str

StrPath = str | os.PathLike[str]
Progress = bool | Callable[[str, str], object] | None
F64 = npt.NDArray[np.float64]

PROTOCOL: dict[str, list[str]]
"""``methods`` of a Python plant and the ``observation_keys`` of observe()."""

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

class Enables(TypedDict):
    ice: bool
    em1: bool
    em2: bool
    brake: bool

class Split(TypedDict):
    ice_torque_nm: float | None
    em2_force_n: float | None
    shaft_speed_rad_s: float | None
    engine_on: bool | None

class PlantInputs(TypedDict):
    """What ``set_inputs`` receives (held over the following ``advance`` calls)."""

    enables: Enables
    f_load_n: float
    tau_load_nm: float
    soc_ext_per_s: float
    coolant_ext_k_per_s: float
    gear_hold: int | None
    v_dem_mps: float
    slope_rad: float
    split: Split

class Observation(TypedDict, total=False):
    """What ``observe`` returns (``t_s`` optional)."""

    t_s: float
    soc: float
    dsoc_dt_per_s: float
    coolant_temp_c: float
    dcoolant_dt_k_per_s: float
    gear: int
    fuel_flow_kg_s: float
    v_veh_mps: float
    f_veh_n: float
    tau_s_nm: float
    omega_s_rad_s: float
    # Engine-out flows, kg/s: required for the species ``info()["emissions"]`` lists.
    nox_flow_kg_s: float
    hc_flow_kg_s: float
    co_flow_kg_s: float

class PlantInfoDict(TypedDict, total=False):
    """What ``info`` returns: ``gears``, ``has_em2`` and ``mass_kg`` are required."""

    name: str
    gears: int
    has_em2: bool
    split_commands: bool
    mass_kg: float
    fuel_lhv_j_per_kg: float
    fuel_density_kg_per_m3: float
    battery_capacity_ah: float
    battery_nominal_voltage_v: float
    # The engine-out flows observe() reports: a list of "nox", "hc", "co".
    emissions: list[str]

@runtime_checkable
class PlantProtocol(Protocol):
    """A plant written in Python; capsimo calls the class with no arguments to
    create one instance per worker and drives it through these methods only."""

    def info(self) -> PlantInfoDict:
        """Static facts (gears, has_em2, mass_kg, ...)."""
    def reset(self, soc: float, coolant_temp_c: float, v_veh_mps: float) -> None:
        """Restart at time 0 with these kept states; inputs return to their defaults."""
    def set_inputs(self, inputs: PlantInputs) -> None:
        """Inputs held over the following advance calls."""
    def advance(self, dt_s: float) -> None:
        """Integrate the hidden dynamics and run the plant's controller for dt_s seconds."""
    def observe(self) -> Observation:
        """The current observation."""

PlantArg = StrPath | Callable[[], PlantProtocol]

class CycleSummary(TypedDict):
    name: str
    samples: int
    duration_s: float
    distance_km: float
    max_speed_kmh: float
    description: str

# Calls into one Python plant: ``python_s`` is summed over worker threads.
PlantCalls = TypedDict(
    "PlantCalls", {"class": str, "calls": int, "python_s": float, "calls_per_s": float, "share_of_wall": float}
)

class CaseResult:
    """One (plant, case) of a study."""

    @property
    def plant(self) -> str: ...
    @property
    def case(self) -> str: ...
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
        """Fuel relative to the baseline case."""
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
    def dp_wall_s(self) -> float: ...
    @property
    def soc_value_g(self) -> float:
        """Marginal value of charge from the DP, g of fuel per unit soc (NaN
        when unknown)."""
    @property
    def verify(self) -> dict[str, Any]:
        """The replay in the dynamic plant: fuel_g [g], discrepancy_pct [%],
        soc_final [1], soc_difference [1] (replay - QS), fuel_soc_corrected_g
        [g] (fuel_g - soc_value_g * soc_difference), corrected_discrepancy_pct
        [%], max_speed_error_kmh [km/h], split_forced; NaN figures are None."""
    @property
    def summary(self) -> dict[str, Any]:
        """This case's entry of StudyResult.summary."""
    @property
    def trajectory(self) -> dict[str, npt.NDArray[Any]]:
        """Read-only numpy views: t, v_veh, f_veh, soc (N+1), coolant_temp (N+1),
        gear (uint8), engine_on (bool), tau_ice, tau_em1, tau_s, omega_s,
        f_em2, f_trn, f_brk, fuel_flow, nox_flow, hc_flow, co_flow (kg/s)."""
    @property
    def replay(self) -> dict[str, npt.NDArray[np.float64]]:
        """The replay in the dynamic plant per sample time (N+1 values, like
        trajectory["soc"]), read-only numpy views: t [s] (trajectory["t"] and
        the final time), soc [1], coolant_temp [degC], fuel [g] (cumulative;
        fuel[-1] == verify["fuel_g"]), v_veh [m/s]. Empty arrays when the
        replay was not recorded."""

class Maps:
    """The QS maps of one plant; ``maps["ice"]`` is a dict of axes, outputs
    (nx, ny, nz), ``feasible`` and the load-axis bounds."""

    def names(self) -> list[str]:
        """The maps present (em2 only with an EM2)."""
    def __contains__(self, name: str) -> bool: ...
    def __getitem__(self, name: Literal["ice", "em1", "trn", "em2", "engine_off"]) -> dict[str, Any]: ...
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
        """plant_name, gears, has_em2, mode, config_toml, ratios_rad_per_m."""
    @property
    def report(self) -> dict[str, Any] | None:
        """The generation report (generate_maps only)."""
    def save(self, path: StrPath) -> None:
        """Saves to an HDF5 map file, atomically."""

class StudyResult:
    """The results of a study (capsimo.run or capsimo.load_results)."""

    @property
    def summary(self) -> dict[str, Any]:
        """Exactly what ``capsimo run --json`` prints."""
    @property
    def cases(self) -> list[CaseResult]: ...
    def case(self, plant: str, case: str) -> CaseResult: ...
    @property
    def plants(self) -> list[str]: ...
    @property
    def study_toml(self) -> str: ...
    @property
    def wall_s(self) -> float: ...
    @property
    def cycle(self) -> dict[str, Any]:
        """name and numpy arrays t, v_dem, grade (resampled at step_s)."""
    @property
    def python_plants(self) -> dict[str, PlantCalls]:
        """Calls into Python plants during the run."""
    def maps(self, plant: str) -> Maps: ...
    def demand(self, plant: str) -> dict[str, F64]:
        """t, v_veh, f_veh per sample; v_interval, f_interval per interval."""
    def to_hdf5(self, path: StrPath) -> None:
        """Writes the results file (layout of ``capsimo run -o``), atomically."""
    def table(self) -> str:
        """The paper's Table 1 as text (of a run or of loaded results)."""
    def details(self) -> str:
        """Per-case details as text (of a run or of loaded results)."""

class Simulation:
    """A plant over a cycle with its own controller."""

    @property
    def summary(self) -> dict[str, Any]:
        """What ``capsimo simulate --json`` prints."""
    @property
    def trajectory(self) -> dict[str, npt.NDArray[Any]]:
        """t, v_dem and the observations per cycle sample."""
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
) -> StudyResult:
    """Runs a whole study (path or dict of the TOML schema): demand, maps
    (cached for plant files), DP per case, verification. ``plants`` supplies
    Python plants by study name; ``output`` writes the HDF5 results file;
    ``progress=True`` prints stage lines on stderr, a callable gets
    ``(stage, what)``. Raises StudyError, PlantError, CycleError, MapError,
    DpError, OutputError."""

def check(study: StrPath | dict[str, Any], *, base_dir: StrPath | None = None) -> dict[str, Any]:
    """Validates a study and estimates the DP per case (``capsimo check --json``)."""

def simulate(plant: PlantArg, cycle: StrPath, *, t0: float = 20.0, soc0: float = 0.5, substep_s: float = 0.05) -> Simulation:
    """A plant file or Python plant class over a cycle (shipped name or CSV)
    with the plant's own controller, from coolant temperature ``t0`` degC."""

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

def load_maps(path: StrPath) -> Maps:
    """A map file of ``capsimo maps`` or ``Maps.save``."""

def load_results(path: StrPath) -> StudyResult:
    """A results file of ``capsimo run -o`` or ``StudyResult.to_hdf5``."""

def cycles() -> list[CycleSummary]:
    """Summaries of the shipped driving cycles."""

def load_cycle(name_or_path: StrPath, h: float | None = None) -> tuple[F64, F64, F64]:
    """A cycle, optionally resampled at step ``h`` s: ``(time_s, speed_mps, grade)``."""
