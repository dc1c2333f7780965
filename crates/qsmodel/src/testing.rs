//! An analytic test plant whose steady states are closed-form for every
//! enable pattern, for tests and examples.
//!
//! Always compiled (it is small): a cargo feature that only tests enable
//! would give test builds and normal builds of every crate above this one
//! different feature sets, so the CLI and the Python module could not reuse
//! the crates `cargo test --release` built.
//!
//! A car on a flat road with road load `F_road = f0 + f2·v²`, a transmission
//! `ω_s = v·i_γ/r` with efficiency `η`, an ICE with constant maximum torque and
//! friction `fric(ω, T)`, two electric machines with quadratic losses, a
//! battery with `OCV(soc)` and a constant auxiliary load. Its controller
//! holds `v_dem` with a first-order response (time constant
//! [`AnalyticParams::tau_v_s`]) as long as the enabled sources can; the extra
//! loads reach the powertrain through a first-order lag
//! ([`AnalyticParams::tau_load_s`]), so after a load step every observed
//! signal approaches its steady state as `e^{−t/τ_load}`. The
//! `expected_*` functions give the exact maps.

use capsimo_plant::{
    Enables, InitialState, Observation, Plant, PlantError, PlantFactory, PlantInfo, PlantInputs,
};

/// Parameters of the analytic plant (SI units, temperature in °C).
#[derive(Clone, Debug, PartialEq)]
pub struct AnalyticParams {
    /// Vehicle mass, kg.
    pub mass_kg: f64,
    /// Wheel radius, m.
    pub wheel_radius_m: f64,
    /// Overall ratios (gearbox × final drive) of gears 1..
    pub ratios: Vec<f64>,
    /// Transmission efficiency.
    pub eta_trn: f64,
    /// Constant road load, N.
    pub f0_n: f64,
    /// Aerodynamic road load coefficient, N/(m/s)².
    pub f2_n_per_mps2: f64,
    /// Speed response time constant, s.
    pub tau_v_s: f64,
    /// Load lag time constant, s.
    pub tau_load_s: f64,
    /// ICE maximum torque, N·m.
    pub ice_tau_max_nm: f64,
    /// Highest shaft speed the sources can drive, rad/s.
    pub omega_max_rad_s: f64,
    /// ICE indicated efficiency (fuel power to indicated power).
    pub eta_ice: f64,
    /// EM1 torque limit, N·m.
    pub em1_tau_max_nm: f64,
    /// EM2 force limit, N.
    pub em2_f_max_n: f64,
    /// Auxiliary electrical load, W.
    pub aux_w: f64,
    /// Battery charge, C.
    pub capacity_c: f64,
    /// Coolant thermal capacity, J/K.
    pub heat_capacity_j_per_k: f64,
}

impl Default for AnalyticParams {
    fn default() -> Self {
        AnalyticParams {
            mass_kg: 1500.0,
            wheel_radius_m: 0.3,
            ratios: vec![14.0, 8.5, 5.8, 4.4, 3.5, 2.9],
            eta_trn: 0.95,
            f0_n: 150.0,
            f2_n_per_mps2: 0.4,
            tau_v_s: 1.5,
            tau_load_s: 0.6,
            ice_tau_max_nm: 150.0,
            omega_max_rad_s: 650.0,
            eta_ice: 0.38,
            em1_tau_max_nm: 80.0,
            em2_f_max_n: 2500.0,
            aux_w: 300.0,
            capacity_c: 5.0 * 3600.0,
            heat_capacity_j_per_k: 20_000.0,
        }
    }
}

/// Fuel lower heating value, J/kg.
pub const LHV_J_PER_KG: f64 = 43.0e6;
/// The analytic engine's NOx index, g per kg fuel: its only engine-out
/// output (HC and CO are not reported), NOx flow = index × fuel flow.
pub const NOX_G_PER_KG_FUEL: f64 = 12.0;

impl AnalyticParams {
    /// Road load at `v`, N.
    pub fn road_n(&self, v: f64) -> f64 {
        self.f0_n + self.f2_n_per_mps2 * v * v
    }
    /// ICE friction (positive), N·m; the drag torque is its negative.
    pub fn fric_nm(&self, omega: f64, coolant_temp_c: f64) -> f64 {
        8.0 + 0.02 * omega + 0.1 * (100.0 - coolant_temp_c)
    }
    /// Open-circuit voltage, V.
    pub fn ocv_v(&self, soc: f64) -> f64 {
        300.0 + 50.0 * soc
    }
    /// EM1 electrical power at `tau` (its own torque), W.
    pub fn em1_power_w(&self, omega: f64, tau: f64) -> f64 {
        tau * omega + 0.5 * tau * tau + 0.01 * omega * omega
    }
    /// EM2 electrical power at wheel force `f`, W.
    pub fn em2_power_w(&self, v: f64, f: f64) -> f64 {
        f * v + 1e-4 * f * f + 20.0
    }
    /// Shaft torque the transmission needs for output force `f` in `gear`, N·m.
    pub fn trn_tau_nm(&self, gear: u8, f: f64) -> f64 {
        let i = self.ratios[usize::from(gear) - 1];
        if f >= 0.0 {
            f * self.wheel_radius_m / (i * self.eta_trn)
        } else {
            f * self.wheel_radius_m * self.eta_trn / i
        }
    }
    /// Inverse of [`AnalyticParams::trn_tau_nm`].
    fn trn_force_n(&self, gear: u8, tau: f64) -> f64 {
        let i = self.ratios[usize::from(gear) - 1];
        if tau >= 0.0 {
            tau * i * self.eta_trn / self.wheel_radius_m
        } else {
            tau * i / (self.wheel_radius_m * self.eta_trn)
        }
    }
    fn fuel(&self, omega: f64, tau_ice: f64, coolant_temp_c: f64) -> f64 {
        ((tau_ice + self.fric_nm(omega, coolant_temp_c)) * omega / (self.eta_ice * LHV_J_PER_KG))
            .max(0.0)
    }
    fn dtemp_natural(&self, fuel: f64, coolant_temp_c: f64) -> f64 {
        (0.3 * fuel * LHV_J_PER_KG - 40.0 * (coolant_temp_c - 20.0)) / self.heat_capacity_j_per_k
    }
    fn dsoc(&self, power_w: f64, soc: f64) -> f64 {
        -power_w / (self.ocv_v(soc) * self.capacity_c)
    }

    /// Exact `f_ICE`: `[fuel kg/s, dT/dt K/s, d soc_aux/dt 1/s, NOx, HC, CO
    /// kg/s, auxiliary power W]` at the held soc (HC and CO: not reported, 0).
    pub fn expected_ice(
        &self,
        omega: f64,
        tau: f64,
        coolant_temp_c: f64,
        soc_hold: f64,
    ) -> [f64; 7] {
        let fuel = self.fuel(omega, tau, coolant_temp_c);
        [
            fuel,
            self.dtemp_natural(fuel, coolant_temp_c),
            self.dsoc(self.aux_w, soc_hold),
            NOX_G_PER_KG_FUEL * 1e-3 * fuel,
            0.0,
            0.0,
            self.aux_w,
        ]
    }
    /// Exact ICE torque range `(drag, max)`, N·m.
    pub fn expected_ice_bounds(&self, omega: f64, coolant_temp_c: f64) -> (f64, f64) {
        (-self.fric_nm(omega, coolant_temp_c), self.ice_tau_max_nm)
    }
    /// Exact `f_EM1` (without the auxiliary load): `[soc rate 1/s,
    /// electrical power W]`.
    pub fn expected_em1(&self, omega: f64, tau_em1: f64, soc: f64) -> [f64; 2] {
        let p = self.em1_power_w(omega, tau_em1);
        [self.dsoc(p, soc), p]
    }
    /// Exact `f_trn`: `[ω_s rad/s, τ_s N·m]`.
    pub fn expected_trn(&self, gear: u8, v: f64, f: f64) -> [f64; 2] {
        [
            v * self.ratios[usize::from(gear) - 1] / self.wheel_radius_m,
            self.trn_tau_nm(gear, f),
        ]
    }
    /// Exact `f_EM2` (without the auxiliary load): `[soc rate 1/s,
    /// electrical power W]`.
    pub fn expected_em2(&self, v: f64, f: f64, soc: f64) -> [f64; 2] {
        let p = self.em2_power_w(v, f);
        [self.dsoc(p, soc), p]
    }

    /// Exact `f_bat`: the soc rate (1/s) at terminal power `p_w` (W) and
    /// `soc` (a lossless battery: linear in the power).
    pub fn expected_battery(&self, p_w: f64, soc: f64) -> f64 {
        self.dsoc(p_w, soc)
    }
    /// Exact engine-off curves: `[dT/dt K/s, d soc_aux/dt 1/s]`.
    pub fn expected_engine_off(&self, coolant_temp_c: f64, soc: f64) -> [f64; 2] {
        [
            self.dtemp_natural(0.0, coolant_temp_c),
            self.dsoc(self.aux_w, soc),
        ]
    }
}

/// The analytic plant (see the [module docs](self)).
#[derive(Clone, Debug)]
pub struct AnalyticPlant {
    p: AnalyticParams,
    has_em2: bool,
    inputs: PlantInputs,
    ready: bool,
    t: f64,
    /// States: v, lagged F_load, lagged tau_load, T, soc.
    x: [f64; 5],
    obs: Observation,
}

/// Everything the controller decides at one instant.
struct Split {
    accel: f64,
    gear: u8,
    omega: f64,
    tau_s: f64,
    f_veh: f64,
    fuel: f64,
    power_w: f64,
}

impl AnalyticPlant {
    /// A plant with the given parameters (with or without EM2).
    pub fn new(p: AnalyticParams, has_em2: bool) -> Self {
        AnalyticPlant {
            p,
            has_em2,
            inputs: PlantInputs::default(),
            ready: false,
            t: 0.0,
            x: [0.0; 5],
            obs: Observation::default(),
        }
    }

    fn gear(&self, v: f64) -> u8 {
        match self.inputs.gear_hold {
            Some(g) => g,
            None => {
                let p = &self.p;
                let n = p.ratios.len();
                (1..=n)
                    .find(|&g| v * p.ratios[g - 1] / p.wheel_radius_m < 300.0)
                    .unwrap_or(n) as u8
            }
        }
    }

    fn split(&self, x: &[f64; 5]) -> Split {
        let p = &self.p;
        let e: Enables = self.inputs.enables;
        let e = Enables {
            em2: e.em2 && self.has_em2,
            ..e
        };
        let [v, lf, lt, temp, _soc] = *x;
        let gear = self.gear(v);
        let omega = if gear == 0 {
            0.0
        } else {
            v * p.ratios[usize::from(gear) - 1] / p.wheel_radius_m
        };
        let fric = p.fric_nm(omega, temp);
        // Shaft source ranges.
        let (ice_lo, ice_hi) = match (gear, e.ice) {
            (0, _) => (0.0, 0.0),
            (_, true) => (-fric, p.ice_tau_max_nm),
            (_, false) => (-fric, -fric),
        };
        let (em1_lo, em1_hi) = if e.em1 && gear != 0 {
            (-p.em1_tau_max_nm, p.em1_tau_max_nm)
        } else {
            (0.0, 0.0)
        };
        let (em2_lo, em2_hi) = if e.em2 {
            (-p.em2_f_max_n, p.em2_f_max_n)
        } else {
            (0.0, 0.0)
        };
        let (trn_lo, trn_hi) = if gear == 0 {
            (0.0, 0.0)
        } else {
            (
                p.trn_force_n(gear, ice_lo + em1_lo - lt),
                p.trn_force_n(gear, ice_hi + em1_hi - lt),
            )
        };
        let brake_lo = if e.brake { f64::NEG_INFINITY } else { 0.0 };
        let road = if v > 0.0 { p.road_n(v) } else { 0.0 };
        // In gear the shaft speed limit caps the speed the controller aims at.
        let v_ref = if gear == 0 {
            self.inputs.v_dem_mps
        } else {
            self.inputs
                .v_dem_mps
                .min(p.omega_max_rad_s * p.wheel_radius_m / p.ratios[usize::from(gear) - 1])
        };
        let f_des = p.mass_kg * (v_ref - v) / p.tau_v_s + road + lf;
        let f_lo = em2_lo + trn_lo + brake_lo;
        let f_hi = em2_hi + trn_hi;
        let f_act = f_des.clamp(f_lo.min(f_hi), f_hi);
        let f_em2 = f_act.clamp(em2_lo, em2_hi);
        let f_trn = (f_act - f_em2).clamp(trn_lo, trn_hi);
        let tau_src = if gear == 0 {
            0.0
        } else {
            p.trn_tau_nm(gear, f_trn) + lt
        };
        let tau_ice = tau_src.clamp(ice_lo, ice_hi);
        let tau_em1 = (tau_src - tau_ice).clamp(em1_lo, em1_hi);
        let tau_s = tau_ice + tau_em1;
        let fuel = if e.ice && gear != 0 {
            p.fuel(omega, tau_ice, temp)
        } else {
            0.0
        };
        let mut power_w = p.aux_w;
        if e.em1 && gear != 0 {
            power_w += p.em1_power_w(omega, tau_em1);
        }
        if e.em2 {
            power_w += p.em2_power_w(v, f_em2);
        }
        let accel = (f_act - road - lf) / p.mass_kg;
        Split {
            accel,
            gear,
            omega,
            tau_s,
            f_veh: f_act,
            fuel,
            power_w,
        }
    }

    fn deriv(&self, x: &[f64; 5]) -> ([f64; 5], Split) {
        let p = &self.p;
        let s = self.split(x);
        let mut accel = s.accel;
        if x[0] <= 0.0 && accel < 0.0 {
            accel = 0.0;
        }
        let dsoc = p.dsoc(s.power_w, x[4]) + self.inputs.soc_ext_per_s;
        let dt = p.dtemp_natural(s.fuel, x[3]) + self.inputs.coolant_ext_k_per_s;
        let d = [
            accel,
            (self.inputs.f_load_n - x[1]) / p.tau_load_s,
            (self.inputs.tau_load_nm - x[2]) / p.tau_load_s,
            dt,
            dsoc,
        ];
        (d, s)
    }

    fn update_obs(&mut self) {
        let (d, s) = self.deriv(&self.x);
        self.obs = Observation {
            battery_power_w: s.power_w,
            t_s: self.t,
            soc: self.x[4],
            dsoc_dt_per_s: d[4],
            coolant_temp_c: self.x[3],
            dcoolant_dt_k_per_s: d[3],
            gear: s.gear,
            fuel_flow_kg_s: s.fuel,
            v_veh_mps: self.x[0],
            f_veh_n: s.f_veh,
            tau_s_nm: s.tau_s,
            omega_s_rad_s: s.omega,
            engine_out_kg_s: [NOX_G_PER_KG_FUEL * 1e-3 * s.fuel, 0.0, 0.0],
        };
    }
}

impl Plant for AnalyticPlant {
    fn info(&self) -> PlantInfo {
        PlantInfo {
            reports_battery_power: true,
            name: if self.has_em2 {
                "analytic-combined".into()
            } else {
                "analytic-mild".into()
            },
            gears: self.p.ratios.len() as u8,
            parts: capsimo_plant::Parts {
                em2: self.has_em2,
                ..capsimo_plant::Parts::HYBRID
            },
            split_commands: false,
            mass_kg: self.p.mass_kg,
            fuel_lhv_j_per_kg: LHV_J_PER_KG,
            fuel_density_kg_per_m3: 745.0,
            battery: Some(capsimo_plant::BatteryFacts {
                capacity_ah: 6.5,
                nominal_voltage_v: 200.0,
            }),
            ratings: capsimo_plant::Ratings::default(),
            plug_in: false,
            emissions: vec![capsimo_plant::Species::Nox],
        }
    }

    fn reset(&mut self, init: &InitialState) -> Result<(), PlantError> {
        capsimo_plant::check_initial_state(init)?;
        self.inputs = PlantInputs {
            v_dem_mps: init.v_veh_mps,
            ..PlantInputs::default()
        };
        self.t = 0.0;
        self.x = [init.v_veh_mps, 0.0, 0.0, init.coolant_temp_c, init.soc];
        self.ready = true;
        self.update_obs();
        Ok(())
    }

    fn set_inputs(&mut self, inputs: &PlantInputs) -> Result<(), PlantError> {
        capsimo_plant::check_inputs(inputs, &self.info())?;
        self.inputs = *inputs;
        if self.ready {
            self.update_obs();
        }
        Ok(())
    }

    fn advance(&mut self, dt_s: f64) -> Result<(), PlantError> {
        if !self.ready {
            return Err(PlantError::NotReset);
        }
        if !(dt_s > 0.0) {
            return Err(PlantError::invalid_input("dt_s", dt_s, "a step > 0 s"));
        }
        let n = (dt_s / 0.01).ceil().max(1.0) as usize;
        let h = dt_s / n as f64;
        for _ in 0..n {
            let x = self.x;
            let add = |a: &[f64; 5], k: &[f64; 5], c: f64| {
                std::array::from_fn::<f64, 5, _>(|i| a[i] + c * k[i])
            };
            let (k1, _) = self.deriv(&x);
            let (k2, _) = self.deriv(&add(&x, &k1, h / 2.0));
            let (k3, _) = self.deriv(&add(&x, &k2, h / 2.0));
            let (k4, _) = self.deriv(&add(&x, &k3, h));
            self.x = std::array::from_fn(|i| {
                x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
            });
            self.x[0] = self.x[0].max(0.0);
        }
        self.t += dt_s;
        self.update_obs();
        Ok(())
    }

    fn observe(&self) -> Observation {
        self.obs
    }
}

/// Factory of [`AnalyticPlant`]s.
#[derive(Clone, Debug, Default)]
pub struct AnalyticFactory {
    /// Parameters of every plant.
    pub params: AnalyticParams,
    /// Whether the plants have an EM2 (combined) or not (mild).
    pub without_em2: bool,
}

impl PlantFactory for AnalyticFactory {
    fn create(&self) -> Result<Box<dyn Plant>, PlantError> {
        Ok(Box::new(AnalyticPlant::new(
            self.params.clone(),
            !self.without_em2,
        )))
    }
}

mod maps;
pub use maps::{ANALYTIC_RATIOS, ANALYTIC_WHEEL_RADIUS_M, AnalyticMaps, AnalyticTopology};
