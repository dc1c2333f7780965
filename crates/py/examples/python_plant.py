"""A hybrid car written in Python, driven by capsimo like a built-in plant.

``SimpleHybrid`` implements ``capsimo.PlantProtocol``: a compact car on a
road with rolling and aerodynamic load, a 6-speed transmission with constant
efficiency, a gasoline engine whose friction rises when it is cold, an
electric machine on the engine shaft (EM1), optionally a second one at the
rear wheels (EM2), a battery with an open-circuit voltage that rises with
soc, an auxiliary electrical load and a lumped coolant mass. Its own
controller holds the demanded speed with a first-order response as long as
the enabled sources can; the engine takes the shaft torque first and EM1 the
rest; gears shift at a fixed shaft speed. The extra loads the tool applies
reach the powertrain through a first-order lag, so every signal settles
smoothly after an input step. States are integrated with classic RK4 on a
numpy state vector ``[v, F_load lagged, tau_load lagged, T, soc]``.

Run it through a whole study (one case on JP 10-15, small grids)::

    python crates/py/examples/python_plant.py

Everything is SI; temperatures in degC.
"""

from __future__ import annotations

import time

import numpy as np

LHV_J_PER_KG = 43.0e6


class SimpleHybrid:
    """A mild (EM1 only) or combined (EM1 + EM2) hybrid; see the module docs."""

    has_em2 = False
    mass_kg = 1500.0
    wheel_radius_m = 0.3
    ratios = np.array([14.0, 8.5, 5.8, 4.4, 3.5, 2.9])  # gearbox x final drive
    eta_trn = 0.95
    f0_n = 150.0  # rolling resistance, N
    f2_n_per_mps2 = 0.4  # aerodynamic drag, N/(m/s)^2
    tau_v_s = 0.5  # speed response of the driver, s
    tau_load_s = 0.6  # lag of the tool's extra loads, s
    ice_tau_max_nm = 150.0
    omega_max_rad_s = 650.0
    eta_ice = 0.38  # indicated efficiency
    em1_tau_max_nm = 80.0
    em2_f_max_n = 2500.0
    aux_w = 300.0
    capacity_c = 5.0 * 3600.0  # battery charge, C
    heat_capacity_j_per_k = 20_000.0
    max_step_s = 0.05  # RK4 step, s

    def __init__(self) -> None:
        self.t = 0.0
        self.x = np.zeros(5)
        self.inputs: dict = {}
        self.enables = {"ice": True, "em1": True, "em2": True, "brake": True}
        self._obs: dict = {}
        self.python_s = 0.0  # time spent in this model's methods, s

    # --- the protocol -----------------------------------------------------
    def info(self) -> dict:
        return {
            "name": "simple-hybrid-combined" if self.has_em2 else "simple-hybrid-mild",
            "gears": len(self.ratios),
            "has_em2": self.has_em2,
            "split_commands": False,
            "mass_kg": self.mass_kg,
            "fuel_lhv_j_per_kg": LHV_J_PER_KG,
            "fuel_density_kg_per_m3": 745.0,
        }

    def reset(self, soc: float, coolant_temp_c: float, v_veh_mps: float) -> None:
        self.t = 0.0
        self.x = np.array([v_veh_mps, 0.0, 0.0, coolant_temp_c, soc])
        self.set_inputs({"v_dem_mps": v_veh_mps})
        self._update_obs()

    def set_inputs(self, inputs: dict) -> None:
        self.inputs = inputs
        self.enables = inputs.get("enables", {"ice": True, "em1": True, "em2": True, "brake": True})
        self.gear_hold = inputs.get("gear_hold")
        self.v_dem = inputs.get("v_dem_mps", 0.0)
        self.f_load = inputs.get("f_load_n", 0.0)
        self.tau_load = inputs.get("tau_load_nm", 0.0)
        self.soc_ext = inputs.get("soc_ext_per_s", 0.0)
        self.coolant_ext = inputs.get("coolant_ext_k_per_s", 0.0)
        self.slope = inputs.get("slope_rad", 0.0)

    def advance(self, dt_s: float) -> None:
        start = time.perf_counter()
        n = max(1, int(np.ceil(dt_s / self.max_step_s - 1e-9)))
        h = dt_s / n
        x = self.x
        for _ in range(n):
            k1 = self._deriv(x)[0]
            k2 = self._deriv(x + 0.5 * h * k1)[0]
            k3 = self._deriv(x + 0.5 * h * k2)[0]
            k4 = self._deriv(x + h * k3)[0]
            x = x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            x[0] = max(x[0], 0.0)
        self.x = x
        self.t += dt_s
        self._update_obs()
        self.python_s += time.perf_counter() - start

    def observe(self) -> dict:
        return self._obs

    # --- the model ----------------------------------------------------------
    def road_n(self, v: float) -> float:
        grade_n = self.mass_kg * 9.81 * np.sin(self.slope)
        return (self.f0_n + self.f2_n_per_mps2 * v * v if v > 0.0 else 0.0) + grade_n

    def friction_nm(self, omega: float, temp_c: float) -> float:
        """Engine friction, rising when cold (a cold start costs fuel)."""
        return 8.0 + 0.02 * omega + 0.1 * (100.0 - temp_c)

    def ocv_v(self, soc: float) -> float:
        return 300.0 + 50.0 * soc

    def _gear(self, v: float) -> int:
        if self.gear_hold is not None:
            return int(self.gear_hold)
        omegas = v * self.ratios / self.wheel_radius_m
        below = np.nonzero(omegas < 300.0)[0]
        return int(below[0]) + 1 if below.size else len(self.ratios)

    def _trn_tau(self, gear: int, f: float) -> float:
        i = self.ratios[gear - 1]
        return f * self.wheel_radius_m / (i * self.eta_trn) if f >= 0.0 else f * self.wheel_radius_m * self.eta_trn / i

    def _trn_force(self, gear: int, tau: float) -> float:
        i = self.ratios[gear - 1]
        return tau * i * self.eta_trn / self.wheel_radius_m if tau >= 0.0 else tau * i / (self.wheel_radius_m * self.eta_trn)

    def _split(self, x: np.ndarray):
        e = self.enables
        em2_on = e["em2"] and self.has_em2
        v, lf, lt, temp, _soc = x
        gear = self._gear(v)
        omega = 0.0 if gear == 0 else v * self.ratios[gear - 1] / self.wheel_radius_m
        fric = self.friction_nm(omega, temp)
        if gear == 0:
            ice_lo = ice_hi = 0.0
        elif e["ice"]:
            ice_lo, ice_hi = -fric, self.ice_tau_max_nm
        else:
            ice_lo = ice_hi = -fric  # the unfuelled engine is dragged
        em1_lo, em1_hi = (-self.em1_tau_max_nm, self.em1_tau_max_nm) if e["em1"] and gear != 0 else (0.0, 0.0)
        em2_lo, em2_hi = (-self.em2_f_max_n, self.em2_f_max_n) if em2_on else (0.0, 0.0)
        if gear == 0:
            trn_lo = trn_hi = 0.0
        else:
            trn_lo = self._trn_force(gear, ice_lo + em1_lo - lt)
            trn_hi = self._trn_force(gear, ice_hi + em1_hi - lt)
        brake_lo = -np.inf if e["brake"] else 0.0
        road = self.road_n(v)
        v_ref = self.v_dem
        if gear != 0:
            v_ref = min(v_ref, self.omega_max_rad_s * self.wheel_radius_m / self.ratios[gear - 1])
        f_des = self.mass_kg * (v_ref - v) / self.tau_v_s + road + lf
        f_lo, f_hi = em2_lo + trn_lo + brake_lo, em2_hi + trn_hi
        f_act = min(max(f_des, min(f_lo, f_hi)), f_hi)
        f_em2 = min(max(f_act, em2_lo), em2_hi)
        f_trn = min(max(f_act - f_em2, trn_lo), trn_hi)
        tau_src = 0.0 if gear == 0 else self._trn_tau(gear, f_trn) + lt
        tau_ice = min(max(tau_src, ice_lo), ice_hi)
        tau_em1 = min(max(tau_src - tau_ice, em1_lo), em1_hi)
        fuel = max((tau_ice + fric) * omega / (self.eta_ice * LHV_J_PER_KG), 0.0) if e["ice"] and gear != 0 else 0.0
        power_w = self.aux_w
        if e["em1"] and gear != 0:
            power_w += tau_em1 * omega + 0.5 * tau_em1**2 + 0.01 * omega**2
        if em2_on:
            power_w += f_em2 * v + 1e-4 * f_em2**2 + 20.0
        accel = (f_act - road - lf) / self.mass_kg
        return accel, gear, omega, tau_ice + tau_em1, f_act, fuel, power_w

    def _deriv(self, x: np.ndarray):
        accel, gear, omega, tau_s, f_veh, fuel, power_w = s = self._split(x)
        if x[0] <= 0.0 and accel < 0.0:
            accel = 0.0
        dsoc = -power_w / (self.ocv_v(x[4]) * self.capacity_c) + self.soc_ext
        dtemp = (0.3 * fuel * LHV_J_PER_KG - 40.0 * (x[3] - 20.0)) / self.heat_capacity_j_per_k + self.coolant_ext
        d = np.array([accel, (self.f_load - x[1]) / self.tau_load_s, (self.tau_load - x[2]) / self.tau_load_s, dtemp, dsoc])
        return d, s

    def _update_obs(self) -> None:
        d, (_, gear, omega, tau_s, f_veh, fuel, _) = self._deriv(self.x)
        self._obs = {
            "t_s": self.t,
            "soc": float(self.x[4]),
            "dsoc_dt_per_s": float(d[4]),
            "coolant_temp_c": float(self.x[3]),
            "dcoolant_dt_k_per_s": float(d[3]),
            "gear": gear,
            "fuel_flow_kg_s": float(fuel),
            "v_veh_mps": float(self.x[0]),
            "f_veh_n": float(f_veh),
            "tau_s_nm": float(tau_s),
            "omega_s_rad_s": float(omega),
        }


class SimpleHybridCombined(SimpleHybrid):
    """The same car with EM2 on the rear axle."""

    has_em2 = True


def small_study(cycle: str = "jp_10_15") -> dict:
    """A one-case study of the Python plant with small map and DP grids."""
    g = lambda start, stop, n: {"start": start, "stop": stop, "n": n}  # noqa: E731
    return {
        "name": "python-plant",
        "cycle": cycle,
        "step_s": 1.0,
        "plant": [{"name": "mine"}],
        "case": [{"name": "hot", "t0_c": 90.0}],
        "criterion": {"final_soc_tolerance": 0.01},
        "dp": {"soc_points": 21, "coolant_points": 3, "coolant_min_c": 20.0, "coolant_max_c": 110.0,
               "ice_torque_points": 6, "em2_force_points": 3, "series_speed_points": 1},
        "maps": {
            "ice": {"omega_s_rad_s": g(80.0, 600.0, 6), "temp_c": g(20.0, 100.0, 2), "tau_s_nm": g(-40.0, 160.0, 9)},
            "em1": {"omega_s_rad_s": g(80.0, 600.0, 6), "soc": g(0.3, 0.7, 2), "tau_em1_nm": g(-80.0, 80.0, 9)},
            "trn": {"v_veh_mps": g(1.0, 25.0, 6), "f_trn_n": g(-3000.0, 4000.0, 11)},
            "em2": {"v_veh_mps": g(1.0, 25.0, 4), "soc": g(0.3, 0.7, 2), "f_em2_n": g(-2500.0, 2500.0, 9)},
            "engine_off": {"temp_c": g(0.0, 110.0, 5), "soc": g(0.2, 0.8, 3)},
        },
    }


def main() -> None:
    import capsimo

    start = time.perf_counter()
    result = capsimo.run(small_study(), plants={"mine": SimpleHybrid}, progress=True)
    wall = time.perf_counter() - start
    for case in result.cases:
        print(case)
    calls = result.python_plants["mine"]
    print(
        f"wall {wall:.1f} s; {calls['calls']} plant calls, {calls['python_s']:.1f} s in Python "
        f"({calls['share_of_wall'] * 100:.0f} % of wall, {calls['calls_per_s']:.0f} calls/s)"
    )


if __name__ == "__main__":
    main()
