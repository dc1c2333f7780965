"""A small parallel HEV as a pythonfmu co-simulation slave: a third-party FMU
for capsimo's tests (built with `pythonfmu build -f toy_hev.py`).

Point-mass car (1300 kg) with a 5-speed gearbox, an engine and EM1 on the
shaft, friction brakes, a battery and a lumped coolant mass; a PI driver and a
rule-based split (engine first, EM1 fills in and regenerates). Its own names
and units differ from capsimo's contract on purpose: the speed demand and the
initial speed are in km/h and temperatures in kelvin, so the plant file must
convert them (scale/offset).
"""
import math

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real

G = 9.81
MASS = 1300.0  # kg
R_WHEEL = 0.3  # m
RATIOS = [14.0, 8.5, 5.8, 4.4, 3.5]  # overall shaft/wheel ratios
EFF = 0.95
LHV = 42.6e6  # J/kg
DT = 0.05  # s, internal Euler step
IDLE = 80.0  # rad/s


def ice_max_torque(omega):
    if omega < 60.0 or omega > 620.0:
        return 0.0
    return 100.0 + 50.0 * math.exp(-(((omega - 350.0) / 200.0) ** 2))


def friction_torque(omega, temp_c):
    return (8.0 + 0.01 * omega) * (1.0 + 0.015 * max(0.0, 90.0 - temp_c))


class ToyHev(Fmi2Slave):
    author = "capsimo tests"
    description = "Toy parallel HEV (point mass, 5 gears, ICE + EM1, battery, coolant)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        # Inputs.
        self.ice_on = True
        self.em1_on = True
        self.brake_on = True
        self.load_force = 0.0  # N
        self.load_torque = 0.0  # N m
        self.soc_rate_ext = 0.0  # 1/s
        self.heat_rate_ext = 0.0  # K/s
        self.hold_gear = -1
        self.speed_demand = 0.0  # km/h
        # Parameters.
        self.soc_start = 0.5
        self.temp_start = 293.15  # K
        self.speed_start = 0.0  # km/h
        # Outputs.
        self.soc = 0.5
        self.soc_der = 0.0
        self.temp = 293.15  # K
        self.temp_der = 0.0  # K/s
        self.gear = 1
        self.fuel = 0.0  # kg/s
        self.speed = 0.0  # m/s
        self.force = 0.0  # N
        self.shaft_torque = 0.0  # N m
        self.shaft_speed = 0.0  # rad/s
        self.integrator = 0.0
        inp, par, out = Fmi2Causality.input, Fmi2Causality.parameter, Fmi2Causality.output
        for name in ["ice_on", "em1_on", "brake_on"]:
            self.register_variable(Boolean(name, causality=inp, variability=Fmi2Variability.discrete))
        for name in ["load_force", "load_torque", "soc_rate_ext", "heat_rate_ext", "speed_demand"]:
            self.register_variable(Real(name, causality=inp))
        self.register_variable(Integer("hold_gear", causality=inp, variability=Fmi2Variability.discrete))
        for name in ["soc_start", "temp_start", "speed_start"]:
            self.register_variable(Real(name, causality=par, variability=Fmi2Variability.tunable))
        for name in ["soc", "soc_der", "temp", "temp_der", "fuel", "speed", "force", "shaft_torque", "shaft_speed"]:
            self.register_variable(Real(name, causality=out))
        self.register_variable(Integer("gear", causality=out, variability=Fmi2Variability.discrete))

    def exit_initialization_mode(self):
        self.soc = self.soc_start
        self.temp = self.temp_start
        self.speed = self.speed_start / 3.6
        self.integrator = 0.0
        self.gear = self.pick_gear()
        self.evaluate(0.0)

    def pick_gear(self):
        if self.hold_gear >= 0:
            return min(self.hold_gear, len(RATIOS))
        gear = 1
        for k, ratio in enumerate(RATIOS, start=1):
            if ratio * self.speed / R_WHEEL >= 130.0:
                gear = k
        return gear

    def evaluate(self, dt):
        """Forces, torques and rates at the present state; integrates the driver over dt."""
        v = self.speed
        temp_c = self.temp - 273.15
        road = MASS * G * 0.01 * math.tanh(v / 0.1) + 0.5 * 1.2 * 0.6 * v * v + self.load_force
        error = self.speed_demand / 3.6 - v
        force_req = road + MASS * 2.0 * error + self.integrator
        if self.speed_demand <= 0.0:
            self.integrator = 0.0  # standing: no wind-up for the next start
        else:
            self.integrator = max(-MASS, min(MASS, self.integrator + MASS * 1.0 * error * dt))
        gear = self.gear
        if gear > 0:
            ratio = RATIOS[gear - 1]
            omega = ratio * v / R_WHEEL
            wheel_torque = force_req * R_WHEEL
            tau_req = wheel_torque / (ratio * EFF) if wheel_torque > 0 else wheel_torque * EFF / ratio
            tau_needed = tau_req + self.load_torque
        else:
            ratio, omega, tau_needed = 0.0, (IDLE if self.ice_on else 0.0), 0.0
        fric = friction_torque(omega, temp_c)
        em1_max = min(80.0, 15000.0 / max(omega, 1.0)) if self.em1_on else 0.0
        if self.ice_on and gear > 0:
            tau_ice = max(-fric, min(tau_needed, ice_max_torque(omega)))
        else:
            tau_ice = -fric if gear > 0 else 0.0
        tau_em1 = max(-em1_max, min(em1_max, tau_needed - tau_ice))
        fuel = (tau_ice + fric) * omega / (0.36 * LHV) if self.ice_on and (tau_ice > -fric or gear == 0) else 0.0
        if gear == 0 and self.ice_on:
            fuel = fric * omega / (0.36 * LHV)
        tau_src = tau_ice + tau_em1
        if gear > 0:
            to_wheels = tau_src - self.load_torque
            f_trn = to_wheels * ratio * EFF / R_WHEEL if to_wheels > 0 else to_wheels * ratio / (EFF * R_WHEEL)
        else:
            f_trn, tau_src = 0.0, 0.0
        f_brk = min(0.0, force_req - f_trn) if self.brake_on and v > 0.05 else 0.0
        self.force = f_trn + f_brk
        self.shaft_torque = tau_src
        self.shaft_speed = omega
        self.fuel = fuel
        p_em1 = tau_em1 * omega
        p_batt = (p_em1 / 0.9 if p_em1 > 0 else p_em1 * 0.9) + 250.0
        u, r = 350.0, 0.15
        current = (u - math.sqrt(max(u * u - 4.0 * r * p_batt, 0.0))) / (2.0 * r)
        self.soc_der = -current / (5.5 * 3600.0) + self.soc_rate_ext
        heat = 0.3 * fuel * LHV
        cooling = 30.0 * (temp_c - 20.0) * (1.0 + 10.0 / (1.0 + math.exp(-(temp_c - 92.0) / 2.0)))
        self.temp_der = (heat - cooling) / 20000.0 + self.heat_rate_ext
        return (self.force - road) / (1.05 * MASS)

    def do_step(self, current_time, step_size):
        self.gear = self.pick_gear()
        n = max(1, int(math.ceil(step_size / DT - 1e-9)))
        h = step_size / n
        for _ in range(n):
            accel = self.evaluate(h)
            self.speed = max(0.0, self.speed + accel * h)
            self.soc += self.soc_der * h
            self.temp += self.temp_der * h
        self.evaluate(0.0)
        return True
