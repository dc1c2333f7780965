//! A worker: one plant instance and its detector, simulating one point at a
//! time until equilibrium, infeasibility or the cap.

use capsimo_plant::{InitialState, Observation, Plant, PlantInputs};

use super::lines::{LineSpec, Load};
use super::options::Mode;
use super::report::PointStatus;
use super::signals::{self, F_VEH, N_SIGNALS, OMEGA_S, Signals, TAU_S, V_VEH};
use crate::config::MapGrids;
use crate::detector::{EquilibriumDetector, Verdict};
use crate::error::QsError;
use crate::maps::MapKind;

/// A simulated equilibrium (or failure).
#[derive(Clone, Copy, Debug)]
pub(super) struct Point {
    pub load: f64,
    pub key: f64,
    pub status: PointStatus,
    /// Index of the first watched signal still moving at the cap.
    pub signal: usize,
    pub duration_s: f64,
    pub signals: Signals,
    /// An unsettled point beyond the line's last equilibrium, probing for
    /// the operating region's edge (unsettled by design), as opposed to
    /// one inside the region that failed to settle.
    pub edge_probe: bool,
}

impl Point {
    /// The point of a line that is not run.
    pub fn skipped() -> Self {
        Point {
            load: 0.0,
            key: f64::NAN,
            status: PointStatus::Infeasible,
            signal: 0,
            duration_s: 0.0,
            signals: [f64::NAN; N_SIGNALS],
            edge_probe: false,
        }
    }
}

/// A worker: one plant instance and its detector.
pub(super) struct Worker<'g> {
    plant: Box<dyn Plant>,
    /// The plant's name, for errors.
    plant_name: String,
    /// Whether the plant reports its battery power (recorded, else 0).
    reports_battery_power: bool,
    pub grids: &'g MapGrids,
    pub mode: Mode,
    detector: EquilibriumDetector,
    inputs: PlantInputs,
    pub obs: Observation,
    /// Simulated time of every point this worker ran, s.
    pub simulated_s: f64,
}

/// The speed tests of one point (see
/// [`FeasibilityConfig`](crate::config::FeasibilityConfig)): on the vehicle
/// speed (m/s), or for a shaft-held line on the shaft speed (rad/s), with
/// the tolerances of a vehicle line at the preferred speed
/// `shaft_speed.v_pref_mps` taken relative to the held speed.
struct SpeedCheck {
    /// Demanded speed, m/s (rad/s for a shaft-held line).
    v_dem: f64,
    /// Speed error beyond which a growing error means infeasible, m/s (rad/s).
    tol: f64,
    /// Largest speed error of a settled point, m/s (rad/s).
    settled_tol: f64,
    /// The watched speed signal (`V_VEH` or `OMEGA_S`).
    signal: usize,
    /// Samples over which the growth of the speed error is judged (1 s).
    lag: usize,
}

impl SpeedCheck {
    fn new(grids: &MapGrids, spec: &LineSpec) -> Self {
        let f = &grids.feasibility;
        let lag = ((1.0 / grids.detector.dt_s).round() as usize).max(1);
        if let Some(w) = spec.hold.shaft_rad_s {
            let v_ref = grids.shaft_speed.v_pref_mps;
            return SpeedCheck {
                v_dem: w,
                tol: (f.speed_tol_mps / v_ref + f.speed_tol_rel) * w,
                settled_tol: f.settled_speed_tol_mps / v_ref * w,
                signal: OMEGA_S,
                lag,
            };
        }
        let v_dem = spec.hold.v_dem;
        SpeedCheck {
            v_dem,
            tol: f.speed_tol_mps + f.speed_tol_rel * v_dem,
            settled_tol: f.settled_speed_tol_mps,
            signal: V_VEH,
            lag,
        }
    }

    /// Settled when the speed is within the settled tolerance, else infeasible.
    fn settled_if_held(&self, err: f64) -> PointStatus {
        if err <= self.settled_tol {
            PointStatus::Settled
        } else {
            PointStatus::Infeasible
        }
    }
}

impl<'g> Worker<'g> {
    pub fn new(plant: Box<dyn Plant>, grids: &'g MapGrids, mode: Mode, map: MapKind) -> Self {
        let watched = signals::watched(map);
        let scales: Vec<f64> = grids
            .scales
            .as_array()
            .iter()
            .chain(std::iter::repeat(&f64::INFINITY))
            .zip(watched)
            .map(|(&s, w)| if w { s } else { f64::INFINITY })
            .collect();
        let detector = EquilibriumDetector::new(grids.detector, &scales);
        let info = plant.info();
        Worker {
            plant_name: info.name,
            reports_battery_power: info.reports_battery_power,
            plant,
            grids,
            mode,
            detector,
            inputs: PlantInputs::default(),
            obs: Observation::default(),
            simulated_s: 0.0,
        }
    }

    /// Resets the plant for a line.
    pub fn reset(&mut self, spec: &LineSpec) -> Result<(), QsError> {
        let h = &spec.hold;
        let init = InitialState {
            soc: h.soc,
            coolant_temp_c: h.temp_c,
            v_veh_mps: h.v_dem,
        };
        self.plant.reset(&init).map_err(|source| QsError::PlantAt {
            plant: self.plant_name.clone(),
            map: spec.map.name(),
            point: spec.label.clone(),
            source: Box::new(source),
        })?;
        self.inputs = PlantInputs {
            enables: spec.enables,
            gear_hold: Some(h.gear),
            v_dem_mps: h.v_dem,
            ..PlantInputs::default()
        };
        if let Some(w) = h.shaft_rad_s {
            // No gear ties the shaft to the wheels: the plant holds it at
            // the commanded speed, with the engine running for f_ICE.
            self.inputs.split.shaft_speed_rad_s = Some(w);
            self.inputs.split.engine_on = Some(spec.enables.ice);
        }
        self.obs = self.plant.observe();
        Ok(())
    }

    /// Applies `load` and simulates until equilibrium, infeasibility or the cap
    /// (or for `horizon` seconds in fixed-horizon mode).
    pub fn run_point(
        &mut self,
        spec: &LineSpec,
        load: f64,
        horizon: Option<f64>,
    ) -> Result<Point, QsError> {
        match spec.load {
            Load::Shaft => self.inputs.tau_load_nm = load,
            Load::Wheel => self.inputs.f_load_n = load,
        }
        let check = SpeedCheck::new(self.grids, spec);
        self.detector.restart(self.obs.t_s);
        let (signals, status, signal) = loop {
            let signals = self.step(spec, load)?;
            let verdict = self.detector.push(self.obs.t_s, &signals);
            if let Some((status, signal)) = self.outcome(verdict, horizon, &check) {
                break (signals, status, signal);
            }
        };
        let key = match spec.load {
            Load::Shaft => signals[TAU_S] - spec.key_offset,
            Load::Wheel => signals[F_VEH],
        };
        Ok(Point {
            load,
            key,
            status,
            signal,
            duration_s: self.detector.elapsed_s(),
            signals,
            edge_probe: false,
        })
    }

    /// One time step at the held states; the watched signals after it.
    fn step(&mut self, spec: &LineSpec, load: f64) -> Result<Signals, QsError> {
        // Hold soc and temperature: cancel the natural rate, pull back to target.
        let k = self.grids.hold.gain_per_s;
        let nat_soc = self.obs.dsoc_dt_per_s - self.inputs.soc_ext_per_s;
        let nat_t = self.obs.dcoolant_dt_k_per_s - self.inputs.coolant_ext_k_per_s;
        self.inputs.soc_ext_per_s = -nat_soc - k * (self.obs.soc - spec.hold.soc);
        self.inputs.coolant_ext_k_per_s = -nat_t - k * (self.obs.coolant_temp_c - spec.hold.temp_c);
        let plant = &self.plant_name;
        let at = |source| QsError::PlantAt {
            plant: plant.clone(),
            map: spec.map.name(),
            point: spec.point_label(load),
            source: Box::new(source),
        };
        let dt = self.grids.detector.dt_s;
        self.plant.set_inputs(&self.inputs).map_err(at)?;
        self.plant.advance(dt).map_err(at)?;
        self.simulated_s += dt;
        self.obs = self.plant.observe();
        Ok(signals::measure(
            &self.obs,
            &self.inputs,
            self.reports_battery_power,
        ))
    }

    /// The point's outcome and the signal still moving at the cap, once the
    /// point is over; `None` while it goes on.
    fn outcome(
        &self,
        verdict: Verdict,
        horizon: Option<f64>,
        check: &SpeedCheck,
    ) -> Option<(PointStatus, usize)> {
        let measured = if check.signal == OMEGA_S {
            self.obs.omega_s_rad_s
        } else {
            self.obs.v_veh_mps
        };
        let err = (measured - check.v_dem).abs();
        if let Some(h) = horizon {
            return (self.detector.elapsed_s() >= h - 1e-9)
                .then(|| (check.settled_if_held(err), 0));
        }
        // Speed error beyond the tolerance and still growing: the plant cannot hold it.
        let growing = self
            .detector
            .past(check.signal, check.lag)
            .is_some_and(|v| err > (v - check.v_dem).abs() + 1e-3 * check.tol);
        if err > check.tol && growing {
            return Some((PointStatus::Infeasible, 0));
        }
        match verdict {
            Verdict::Settled => Some((check.settled_if_held(err), 0)),
            // Still off the demanded speed at the cap: the plant cannot hold it.
            Verdict::Capped(i) if err > check.settled_tol => Some((PointStatus::Infeasible, i)),
            Verdict::Capped(i) => Some((PointStatus::Unsettled, i)),
            Verdict::Moving(_) => None,
        }
    }
}
