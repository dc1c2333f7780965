"""The types of capsimo's Python faces that are plain Python: the plant
protocol a Python plant follows, the dicts it exchanges with capsimo, and the
aliases of the native module's signatures (its stub, ``_capsimo.pyi``,
imports them from here). They exist at runtime too, so a plant can be
annotated with ``capsimo.PlantInputs`` and checked with
``isinstance(obj, capsimo.PlantProtocol)``."""

import os
from typing import Callable, Protocol, TypedDict, runtime_checkable

import numpy as np
import numpy.typing as npt

StrPath = str | os.PathLike[str]
"""A path: str or os.PathLike."""
Progress = bool | Callable[[str, str], object] | None
"""``progress=``: True prints stage lines on stderr, a callable gets ``(stage, what)``."""
F64 = npt.NDArray[np.float64]


class Enables(TypedDict):
    """Which sources may deliver: a disabled one delivers nothing."""

    ice: bool
    em1: bool
    em2: bool
    brake: bool


class Split(TypedDict):
    """Split commands, each None unless ``info()["split_commands"]`` is True:
    engine torque N*m, EM2 force N, shaft speed rad/s, engine on."""

    ice_torque_nm: float | None
    em2_force_n: float | None
    shaft_speed_rad_s: float | None
    engine_on: bool | None


class PlantInputs(TypedDict):
    """What ``set_inputs`` receives (held over the following ``advance`` calls):
    loads N and N*m, external rates 1/s and K/s, the reference speed m/s and
    slope rad."""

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
    """What ``observe`` returns: the keys of ``capsimo.PROTOCOL["observation_keys"]``
    (``t_s`` optional), then the engine-out flows (kg/s) of
    ``PROTOCOL["engine_out_keys"]`` for the species ``info()["emissions"]`` lists,
    then ``battery_power_w`` (``PROTOCOL["battery_power_keys"]``: the electrical
    power out of the traction battery's terminals, W, > 0 discharging, < 0
    charging) when ``info()["battery_power"]`` is True."""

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
    nox_flow_kg_s: float
    hc_flow_kg_s: float
    co_flow_kg_s: float
    battery_power_w: float


class PlantInfoDict(TypedDict, total=False):
    """What ``info`` returns: ``gears`` (0: a fixed reduction, no gearbox),
    ``has_em2`` and ``mass_kg`` [kg] are required; ``has_em1``,
    ``has_battery`` and ``stop_start`` (default True: a hybrid's parts)
    optional, as are ``fuel_lhv_j_per_kg`` [J/kg], ``fuel_density_kg_per_m3``
    [kg/m^3], ``battery_capacity_ah`` [A*h] and ``battery_nominal_voltage_v``
    [V] optional; ``emissions`` lists the engine-out flows observe() reports
    ("nox", "hc", "co"); ``battery_power`` (default False; True only with a
    traction battery) says observe() reports ``battery_power_w`` [W]."""

    name: str
    gears: int
    has_em2: bool
    has_em1: bool
    has_battery: bool
    stop_start: bool
    split_commands: bool
    mass_kg: float
    fuel_lhv_j_per_kg: float
    fuel_density_kg_per_m3: float
    battery_capacity_ah: float
    battery_nominal_voltage_v: float
    emissions: list[str]
    battery_power: bool


@runtime_checkable
class PlantProtocol(Protocol):
    """A plant written in Python; capsimo calls the class with no arguments to
    create one instance per worker and drives it through these methods only
    (see the module docs of capsimo)."""

    def info(self) -> PlantInfoDict:
        """Static facts (gears, has_em2, mass_kg, ...)."""
        ...

    def reset(self, soc: float, coolant_temp_c: float, v_veh_mps: float) -> None:
        """Restart at time 0 with these kept states (soc 1, degC, m/s);
        inputs return to their defaults."""
        ...

    def set_inputs(self, inputs: PlantInputs) -> None:
        """Inputs held over the following advance calls."""
        ...

    def advance(self, dt_s: float) -> None:
        """Integrate the hidden dynamics and run the plant's controller for dt_s seconds."""
        ...

    def observe(self) -> Observation:
        """The current observation."""
        ...


PlantArg = StrPath | Callable[[], PlantProtocol]
"""A plant: a plant file, or a Python plant class (called with no arguments)."""


class CycleSummary(TypedDict):
    """One shipped cycle: duration s, distance km, top speed km/h."""

    name: str
    samples: int
    duration_s: float
    distance_km: float
    max_speed_kmh: float
    description: str


PlantCalls = TypedDict(
    "PlantCalls", {"class": str, "calls": int, "python_s": float, "calls_per_s": float, "share_of_wall": float}
)
"""Calls into one Python plant: ``python_s`` [s] is summed over worker
threads, ``calls_per_s`` [1/s], ``share_of_wall`` [1]."""
