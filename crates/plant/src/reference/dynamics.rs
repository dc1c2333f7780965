//! Continuous dynamics `f_veh,c` and outputs `g_veh` of the reference plants.
//!
//! States (`x_c`): vehicle speed, engine/EM1 shaft speed, half-shaft twist,
//! soc, coolant temperature, battery polarisation voltage, and an energy
//! ledger of pure quadratures (not error-controlled). The ECU's command is
//! held constant between ticks, so the right-hand side is smooth inside every
//! integration interval.

use super::components::smooth_sign;
use super::params::{DrivelineParams, MachineParams, PlantParams};
use crate::contract::PlantInputs;

/// Index of the vehicle speed, m/s.
pub(crate) const V: usize = 0;
/// Index of the engine/EM1 shaft speed, rad/s.
pub(crate) const W: usize = 1;
/// Index of the half-shaft twist at the wheels, rad.
pub(crate) const PHI: usize = 2;
/// Index of the state of charge, 1.
pub(crate) const SOC: usize = 3;
/// Index of the coolant temperature, °C.
pub(crate) const TEMP: usize = 4;
/// Index of the polarisation voltage of the RC branch, V.
pub(crate) const URC: usize = 5;
/// First index of the energy ledger, J (see [`Ledger`] for the order).
pub(crate) const LEDGER: usize = 6;
/// Number of ledger entries.
pub(crate) const N_LEDGER: usize = 12;
/// Number of states.
pub(crate) const N: usize = LEDGER + N_LEDGER;

/// State of the clutch between EM1 and the transmission.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Clutch {
    /// Open: no torque to the transmission.
    Open,
    /// Slipping: transmits the commanded (signed) clutch torque.
    Slipping,
    /// Locked: the shaft drives the half shafts through the gear ratio.
    Locked,
}

/// What the ECU commands over one tick (zero-order hold).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Command {
    /// The engine is fuelled (running).
    pub fuel: bool,
    /// Requested engine brake torque (limited to `[-friction, full load]`), N·m.
    pub ice_nm: f64,
    /// Requested EM1 torque, N·m.
    pub em1_nm: f64,
    /// Requested EM2 torque at the machine, N·m.
    pub em2_nm: f64,
    /// Requested friction brake force magnitude, N.
    pub brake_n: f64,
    /// Clutch state.
    pub clutch: Clutch,
    /// Clutch torque while slipping (positive: shaft drives the car), N·m.
    pub clutch_nm: f64,
    /// Engaged gear (0 = neutral).
    pub gear: u8,
    /// Starter torque on the crankshaft (stop/start conventional car, while
    /// cranking), N·m.
    pub starter_nm: f64,
    /// Electrical power the alternator delivers (conventional car: the aux
    /// load and the 12 V battery's recharge while the engine turns), W.
    pub alternator_w: f64,
}

impl Default for Command {
    fn default() -> Self {
        Command {
            fuel: false,
            ice_nm: 0.0,
            em1_nm: 0.0,
            em2_nm: 0.0,
            brake_n: 0.0,
            clutch: Clutch::Open,
            clutch_nm: 0.0,
            gear: 0,
            starter_nm: 0.0,
            alternator_w: 0.0,
        }
    }
}

/// Everything the right-hand side computes besides the derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Outputs {
    /// Fuel mass flow, kg/s.
    pub fuel_kg_s: f64,
    /// Wheel force front + rear + brakes, N.
    pub f_veh_n: f64,
    /// Front (transmission) wheel force, N.
    pub f_front_n: f64,
    /// EM2 wheel force, N.
    pub f_em2_n: f64,
    /// Friction brake force (≤ 0 when moving forward), N.
    pub f_brake_n: f64,
    /// Torque of the shaft between EM1 and the transmission, N·m.
    pub tau_s_nm: f64,
    /// Actual engine brake torque, N·m.
    pub ice_nm: f64,
    /// Actual EM1 torque, N·m.
    pub em1_nm: f64,
    /// Actual EM2 torque, N·m.
    pub em2_nm: f64,
    /// Engine friction torque magnitude, N·m.
    pub friction_nm: f64,
    /// Battery terminal power (positive discharging), W.
    pub p_batt_w: f64,
    /// Battery current (positive discharging), A.
    pub i_batt_a: f64,
    /// d soc/dt including the external rate, 1/s.
    pub dsoc: f64,
    /// d T/dt including the external rate, K/s.
    pub dtemp: f64,
}

/// The energy ledger: integrated powers since reset, J.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Ledger {
    /// Fuel chemical energy burnt.
    pub fuel_j: f64,
    /// Chemical energy taken from the traction battery (`∫ OCV·i_eff dt`);
    /// for a conventional car the 12 V battery's net energy (the aux load
    /// while the engine stands and the cranking, less the alternator's
    /// recharge).
    pub battery_chemical_j: f64,
    /// Engine losses (fuel power − brake power; friction when motored).
    pub engine_loss_j: f64,
    /// EM1 and EM2 electrical losses.
    pub machine_loss_j: f64,
    /// Battery ohmic, polarisation and coulombic losses.
    pub battery_loss_j: f64,
    /// Auxiliary electrical consumption.
    pub aux_j: f64,
    /// Transmission, half-shaft damping, clutch slip and clutch-opening losses.
    pub driveline_loss_j: f64,
    /// Friction brake work.
    pub brake_j: f64,
    /// Rolling-resistance and aerodynamic work.
    pub road_j: f64,
    /// Work against gravity (potential energy gained).
    pub grade_j: f64,
    /// Work against the external loads `F_load`, `tau_load`.
    pub external_load_j: f64,
    /// Energy added by the external soc rate (`soc_ext`) at OCV.
    pub external_soc_j: f64,
}

impl Ledger {
    pub(crate) fn from_state(x: &[f64; N]) -> Ledger {
        let l = &x[LEDGER..];
        Ledger {
            fuel_j: l[0],
            battery_chemical_j: l[1],
            engine_loss_j: l[2],
            machine_loss_j: l[3],
            battery_loss_j: l[4],
            aux_j: l[5],
            driveline_loss_j: l[6],
            brake_j: l[7],
            road_j: l[8],
            grade_j: l[9],
            external_load_j: l[10],
            external_soc_j: l[11],
        }
    }

    /// Energy that left the plant or was lost so far, J: engine, machine,
    /// battery and driveline losses, the auxiliaries, the brakes, the road
    /// and grade loads and the external load (the sinks of the energy
    /// balance `fuel + battery = stored + dissipated`).
    pub fn dissipated_j(&self) -> f64 {
        self.engine_loss_j
            + self.machine_loss_j
            + self.battery_loss_j
            + self.aux_j
            + self.driveline_loss_j
            + self.brake_j
            + self.road_j
            + self.grade_j
            + self.external_load_j
    }
}

/// Parameters pre-computed for the right-hand side.
#[derive(Clone, Debug)]
pub(crate) struct Model {
    /// The parameter file.
    pub p: PlantParams,
    /// The driveline (a series car's: no gears, the clutch never closes).
    pub dl: DrivelineParams,
    /// EM1 (a conventional car's: a machine without torque, never enabled).
    pub em1: MachineParams,
    /// The engine's operating line (series car only).
    pub line: Option<super::operating_line::OperatingLine>,
    /// Equivalent vehicle mass (body + wheels + EM2 rotor), kg.
    pub m_eq: f64,
    /// Engine + EM1 inertia, kg·m².
    pub j_shaft: f64,
    /// Battery polarisation resistance, Ω.
    pub r1: f64,
    /// Battery polarisation capacitance, F.
    pub c1: f64,
}

impl Model {
    pub(crate) fn new(p: PlantParams) -> Model {
        let r = p.vehicle.wheel_radius_m;
        let mut j_wheels = 4.0 * p.vehicle.wheel_inertia_kg_m2;
        if let Some(em2) = &p.em2 {
            j_wheels += em2.inertia_kg_m2 * em2.reduction_ratio * em2.reduction_ratio;
        }
        let m_eq = p.vehicle.mass_kg + j_wheels / (r * r);
        let em1 = p.em1.clone().unwrap_or_else(MachineParams::none);
        let dl = p.driveline.clone().unwrap_or_else(DrivelineParams::none);
        let j_shaft = p.engine.inertia_kg_m2 + em1.inertia_kg_m2;
        let (r1, c1) = p.battery.as_ref().map_or((1.0, 1.0), |b| {
            (
                b.polarization_resistance_ohm(),
                b.polarization_capacitance_f(),
            )
        });
        let line = super::operating_line::OperatingLine::new(&p);
        Model {
            p,
            dl,
            em1,
            line,
            m_eq,
            j_shaft,
            r1,
            c1,
        }
    }

    /// Overall ratio of gear `g` (0 for neutral).
    pub(crate) fn ratio(&self, g: u8) -> f64 {
        if g == 0 {
            0.0
        } else {
            self.dl.gear_ratios[usize::from(g) - 1]
        }
    }

    /// Number of forward gears.
    pub(crate) fn gears(&self) -> u8 {
        self.dl.gear_ratios.len() as u8
    }

    /// Kinetic and elastic energy stored in the mechanics, J.
    pub(crate) fn mechanical_energy_j(&self, x: &[f64; N]) -> f64 {
        0.5 * self.m_eq * x[V] * x[V]
            + 0.5 * self.j_shaft * x[W] * x[W]
            + 0.5 * self.dl.stiffness_nm_per_rad * x[PHI] * x[PHI]
    }

    /// Energy stored in the polarisation capacitance, J.
    pub(crate) fn polarization_energy_j(&self, x: &[f64; N]) -> f64 {
        0.5 * self.c1 * x[URC] * x[URC]
    }

    /// The engine at shaft speed `w` (rad/s) and coolant temperature `temp`
    /// (°C): Willans fuel model, viscosity-dependent friction.
    #[inline(always)]
    fn engine(&self, w: f64, temp: f64, cmd: &Command, inp: &PlantInputs) -> Engine {
        let p = &self.p;
        let friction_factor = p.engine.friction_factor(temp);
        let friction = p.engine.friction_with_factor_nm(w, friction_factor);
        let friction_signed = friction * w.signum();
        let fuelled = cmd.fuel
            && inp.enables.ice
            && w > p.engine.min_fuel_speed_rad_s * 0.5
            && w < p.engine.max_speed_rad_s;
        let (tau, p_fuel) = if fuelled {
            let tau = cmd.ice_nm.clamp(
                -friction,
                p.engine.max_brake_torque_with_factor_nm(w, friction_factor),
            );
            (tau, p.engine.fuel_power_w(tau, friction, w))
        } else {
            (-friction_signed, 0.0)
        };
        Engine {
            friction,
            tau,
            p_fuel,
        }
    }

    /// EM1 on the shaft (speed `w`, rad/s) and EM2 on the rear axle (wheel
    /// speed `ww`, rad/s).
    #[inline(always)]
    fn machines(&self, w: f64, ww: f64, cmd: &Command, inp: &PlantInputs) -> Machines {
        let p = &self.p;
        let en = inp.enables;
        let r = p.vehicle.wheel_radius_m;
        let tau1 = if en.em1 {
            cmd.em1_nm
                .clamp(-self.em1.max_regen_nm(w), self.em1.max_torque_nm(w))
        } else {
            0.0
        };
        let loss1 = if en.em1 {
            self.em1.loss_w(tau1, w)
        } else {
            0.0
        };
        let p1 = tau1 * w + loss1;
        let (tau2, loss2, f_em2, p2) = match &p.em2 {
            Some(m) if en.em2 => {
                let w2 = ww * m.reduction_ratio;
                let tau = cmd.em2_nm.clamp(-m.max_regen_nm(w2), m.max_torque_nm(w2));
                let loss = m.loss_w(tau, w2);
                (tau, loss, tau * m.reduction_ratio / r, tau * w2 + loss)
            }
            _ => (0.0, 0.0, 0.0, 0.0),
        };
        Machines {
            tau1,
            loss1,
            p1,
            tau2,
            loss2,
            f_em2,
            p2,
        }
    }

    /// The battery at state of charge `soc` (1) and polarisation voltage
    /// `urc` (V) delivering `p_batt` (W): R0 + one RC branch, coulombic
    /// efficiency when charging.
    #[inline(always)]
    fn battery(&self, soc: f64, urc: f64, p_batt: f64, inp: &PlantInputs) -> Battery {
        let Some(b) = &self.p.battery else {
            // No traction battery: the soc observation only integrates the
            // external rate (the contract's hold loops need it to move).
            return Battery {
                ocv: 0.0,
                r0: 0.0,
                i: 0.0,
                i_eff: 0.0,
                dsoc: inp.soc_ext_per_s,
                durc: 0.0,
            };
        };
        let ocv = b.ocv_v(soc);
        let r0 = b.resistance_ohm(soc, p_batt);
        let i = super::params::BatteryParams::current_a(ocv - urc, r0, p_batt);
        let i_eff = if i > 0.0 {
            i
        } else {
            b.coulombic_efficiency * i
        };
        let dsoc = -i_eff / b.capacity_c() + inp.soc_ext_per_s;
        let durc = i / self.c1 - urc / (self.r1 * self.c1);
        Battery {
            ocv,
            r0,
            i,
            i_eff,
            dsoc,
            durc,
        }
    }

    /// Driveline: clutch, gearbox (efficiency as a torque loss), half shafts,
    /// at shaft speed `w` and wheel speed `ww` (rad/s).
    #[inline(always)]
    fn driveline(&self, x: &[f64; N], w: f64, ww: f64, cmd: &Command) -> Driveline {
        let d = &self.dl;
        let r = self.p.vehicle.wheel_radius_m;
        let ig = self.ratio(cmd.gear);
        let eta_loss = 1.0 - d.efficiency;
        let (tau_in, f_front, dphi, p_drv) = match cmd.clutch {
            Clutch::Locked if cmd.gear > 0 => {
                let w_out = w / ig;
                let dphi = w_out - ww;
                let tau_sp = d.stiffness_nm_per_rad * x[PHI] + d.damping_nm_s_per_rad * dphi;
                let tau_loss = eta_loss * tau_sp.abs() * smooth_sign(w_out, 1.0);
                let tau_in = (tau_sp + tau_loss) / ig;
                (
                    tau_in,
                    tau_sp / r,
                    dphi,
                    tau_loss * w_out + d.damping_nm_s_per_rad * dphi * dphi,
                )
            }
            Clutch::Slipping if cmd.gear > 0 => {
                let tau_c = cmd.clutch_nm;
                let tau_out = ig * tau_c;
                let tau_loss = eta_loss * tau_out.abs() * smooth_sign(ww, 1.0);
                let w_t = ig * ww;
                (
                    tau_c,
                    (tau_out - tau_loss) / r,
                    0.0,
                    tau_loss * ww + tau_c * (w - w_t),
                )
            }
            _ => (0.0, 0.0, 0.0, 0.0),
        };
        Driveline {
            tau_in,
            f_front,
            dphi,
            p_drv,
        }
    }

    /// Evaluates the right-hand side: derivatives into `dx`, outputs returned.
    pub(crate) fn rhs(
        &self,
        x: &[f64; N],
        cmd: &Command,
        inp: &PlantInputs,
        dx: &mut [f64; N],
    ) -> Outputs {
        let p = &self.p;
        let en = inp.enables;
        let r = p.vehicle.wheel_radius_m;
        let v = x[V];
        let w = x[W];
        let soc = x[SOC];
        let temp = x[TEMP];
        let urc = x[URC];
        let ww = v / r;

        let e = self.engine(w, temp, cmd, inp);
        let m = self.machines(w, ww, cmd, inp);
        let aux = p.aux_power_w();
        let lv = self.low_voltage(w, cmd, aux);
        let p_batt = if p.battery.is_some() {
            m.p1 + m.p2 + aux
        } else {
            0.0
        };
        let bt = self.battery(soc, urc, p_batt, inp);
        let d = self.driveline(x, w, ww, cmd);
        let dw = (e.tau + m.tau1 + cmd.starter_nm - lv.tau_alt - inp.tau_load_nm - d.tau_in)
            / self.j_shaft;

        // Friction brakes and road load.
        let f_brake = if en.brake {
            -cmd.brake_n * smooth_sign(v, 3.0 * p.vehicle.standstill_speed_m_per_s)
        } else {
            0.0
        };
        let f_roll = p.vehicle.rolling_n(v, inp.slope_rad);
        let f_aero = p.vehicle.aero_n(v);
        let f_grade = p.vehicle.grade_n(inp.slope_rad);
        let f_veh = d.f_front + m.f_em2 + f_brake;
        let dv = (f_veh - f_roll - f_aero - f_grade - inp.f_load_n) / self.m_eq;
        let dtemp = self.coolant_rate(temp, w, &e, inp);

        dx[V] = dv;
        dx[W] = dw;
        dx[PHI] = d.dphi;
        dx[SOC] = bt.dsoc;
        dx[TEMP] = dtemp;
        dx[URC] = bt.durc;
        let (ocv, i, i_eff) = (bt.ocv, bt.i, bt.i_eff);
        let l = &mut dx[LEDGER..];
        l[0] = e.p_fuel;
        l[1] = ocv * i_eff + lv.p_12v;
        l[2] = e.p_fuel - e.tau * w;
        l[3] = m.loss1 + m.loss2 + lv.loss;
        l[4] = bt.r0 * i * i + urc * urc / self.r1 + ocv * (i_eff - i);
        l[5] = aux;
        l[6] = d.p_drv;
        l[7] = -f_brake * v;
        l[8] = (f_roll + f_aero) * v;
        l[9] = f_grade * v;
        l[10] = inp.f_load_n * v + inp.tau_load_nm * w;
        l[11] = p
            .battery
            .as_ref()
            .map_or(0.0, |b| ocv * b.capacity_c() * inp.soc_ext_per_s);

        Outputs {
            fuel_kg_s: e.p_fuel / p.engine.fuel_lhv_j_per_kg,
            f_veh_n: f_veh,
            f_front_n: d.f_front,
            f_em2_n: m.f_em2,
            f_brake_n: f_brake,
            tau_s_nm: d.tau_in + inp.tau_load_nm,
            ice_nm: e.tau,
            em1_nm: m.tau1,
            em2_nm: m.tau2,
            friction_nm: e.friction,
            p_batt_w: p_batt,
            i_batt_a: i,
            dsoc: bt.dsoc,
            dtemp,
        }
    }

    /// The 12 V side of a conventional car at shaft speed `w` (rad/s): the
    /// alternator's torque on the shaft for the commanded electrical power
    /// (less when the shaft turns too slowly), the starter's electrical draw,
    /// and the net power the 12 V battery gives (`aux` W of load). Nothing for
    /// a hybrid, whose aux load is on the traction battery.
    #[inline(always)]
    fn low_voltage(&self, w: f64, cmd: &Command, aux: f64) -> LowVoltage {
        let Some(alt) = &self.p.alternator else {
            return LowVoltage::default();
        };
        let w_min = 0.5 * self.p.engine.min_fuel_speed_rad_s;
        let tau_alt = if w > 0.0 {
            cmd.alternator_w / (alt.efficiency * w.max(w_min))
        } else {
            0.0
        };
        let p_mech = tau_alt * w;
        let p_el = p_mech * alt.efficiency;
        let crank_w = match &self.p.starter {
            Some(s) if cmd.starter_nm > 0.0 => s.crank_power_w,
            _ => 0.0,
        };
        LowVoltage {
            tau_alt,
            p_12v: aux + crank_w - p_el,
            loss: p_mech - p_el + crank_w - cmd.starter_nm * w,
        }
    }

    /// The coolant temperature's rate at `temp` (°C) and shaft speed `w`
    /// (rad/s), K/s: a share of the fuel power (friction heat when motored),
    /// the radiator through the thermostat with the crank-driven pump,
    /// convection, and the external rate.
    #[inline(always)]
    fn coolant_rate(&self, temp: f64, w: f64, e: &Engine, inp: &PlantInputs) -> f64 {
        let p = &self.p;
        let t = &p.thermal;
        let q_in = if e.p_fuel > 0.0 {
            t.coolant_heat_fraction * e.p_fuel
        } else {
            e.friction * w.abs()
        };
        let pump = w.abs() / p.engine.idle_speed_rad_s;
        (q_in - t.conductance_w_per_k(temp, pump) * (temp - t.ambient_temp_c)) / t.capacity_j_per_k
            + inp.coolant_ext_k_per_s
    }
}

/// The engine's part of the right-hand side.
struct Engine {
    /// Friction torque (magnitude), N·m.
    friction: f64,
    /// Brake torque, N·m.
    tau: f64,
    /// Fuel power, W.
    p_fuel: f64,
}

/// The electric machines' part of the right-hand side.
struct Machines {
    /// EM1 torque, N·m.
    tau1: f64,
    /// EM1 loss, W.
    loss1: f64,
    /// EM1 electrical power, W.
    p1: f64,
    /// EM2 torque at the machine, N·m.
    tau2: f64,
    /// EM2 loss, W.
    loss2: f64,
    /// EM2 wheel force, N.
    f_em2: f64,
    /// EM2 electrical power, W.
    p2: f64,
}

/// The 12 V side of a conventional car (alternator, starter, 12 V battery).
#[derive(Default)]
struct LowVoltage {
    /// Alternator torque on the shaft, N·m.
    tau_alt: f64,
    /// Net power the 12 V battery gives (aux and cranking less the
    /// alternator's output), W.
    p_12v: f64,
    /// Alternator and starter losses, W.
    loss: f64,
}

/// The battery's part of the right-hand side.
struct Battery {
    /// Open-circuit voltage, V.
    ocv: f64,
    /// Series resistance, Ω.
    r0: f64,
    /// Current (positive discharging), A.
    i: f64,
    /// Current that changes the charge (coulombic efficiency when charging), A.
    i_eff: f64,
    /// Rate of the state of charge, 1/s.
    dsoc: f64,
    /// Rate of the polarisation voltage, V/s.
    durc: f64,
}

/// The driveline's part of the right-hand side.
struct Driveline {
    /// Torque the clutch takes from the shaft, N·m.
    tau_in: f64,
    /// Front wheel force, N.
    f_front: f64,
    /// Rate of the half-shaft twist, rad/s.
    dphi: f64,
    /// Driveline loss, W.
    p_drv: f64,
}
