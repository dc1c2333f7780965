//! Component sizing of the reference plants: typed operations on
//! [`PlantParams`] that keep a resized variant physical, with the vehicle
//! mass following every component. Design studies (sweeps, optimisation)
//! name the operation and the factor; the parameters it touches are known
//! here only.
//!
//! - [`Component::Engine`] × s: ADVISOR's torque scaling of a fuel
//!   converter (`fc_trq_scale`): full-load and drag (friction) torque × s,
//!   the emission maps' torque axis × s, displacement, inertia and the
//!   thermal capacity of the block × s; mass (s − 1) × 2.6 kg/kW × peak
//!   power (FC_SI95: `fc_base_mass = 1.8*fc_max_pwr`, `fc_acc_mass =
//!   0.8*fc_max_pwr` scale with the engine; the fuel system's 0.6 kg/kW
//!   does not).
//! - [`Component::Em1`], [`Component::Em2`] × s: ADVISOR's `mc_trq_scale`:
//!   the torque curves × s, the losses scaled so that the efficiency at the
//!   scaled torque is unchanged (loss'(ω, s·τ) = s·loss(ω, τ): copper
//!   coefficient / s, iron, windage and constant losses × s), inertia × s;
//!   mass (s − 1) × kg/kW × peak power, 1.78 kg/kW for EM1 (MC_PM25: 45 kg,
//!   25.3 kW continuous) and 1.225 kg/kW for EM2 (MC_PM49: 60 kg, 49 kW).
//! - the battery ([`PlantParams::follow_battery`]) after its cells or
//!   capacity changed: mass 0.0538 kg per cell and A·h (ESS_LI7:
//!   `ess_module_mass = 0.37824*3` kg for 3 cells of 7.035 A·h at 25 °C;
//!   ADVISOR's `ess_mass_scale_fun` is linear in cells × capacity), and the
//!   current limits × the capacity ratio (same C-rate).
//!
//! Sources: ADVISOR data files FC_SI95, MC_PM25, MC_PM49 and ESS_LI7_temp
//! (NREL, public). The constants are per component type, not per plant: a
//! plant with other components keeps their mass ratios only as far as these
//! types stand for them.

use serde::Deserialize;

use super::params::{MachineParams, PlantParams};

/// Engine mass per kW of peak power that scales with it, kg/kW (FC_SI95).
pub const ENGINE_KG_PER_KW: f64 = 1.8 + 0.8;
/// EM1 mass per kW of peak power, kg/kW (MC_PM25: 45 kg for 25.3 kW).
pub const EM1_KG_PER_KW: f64 = 45.0 / 25.3;
/// EM2 mass per kW of peak power, kg/kW (MC_PM49: 60 kg for 49 kW).
pub const EM2_KG_PER_KW: f64 = 60.0 / 49.0;
/// Battery mass per cell and A·h of capacity, kg/(A·h) (ESS_LI7: 0.37824 kg
/// per cell of 7.035 A·h).
pub const BATTERY_KG_PER_CELL_AH: f64 = 0.37824 / 7.035;

/// A component whose power a design study scales.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Component {
    /// The engine (`engine.power_scale`).
    Engine,
    /// The starter-generator on the engine shaft (`em1.power_scale`).
    Em1,
    /// The rear-axle machine (`em2.power_scale`).
    Em2,
}

impl Component {
    /// Every scalable component.
    pub const ALL: [Component; 3] = [Component::Engine, Component::Em1, Component::Em2];

    /// The plant file's section of the component (`engine`, `em1`, `em2`).
    pub fn section(self) -> &'static str {
        match self {
            Component::Engine => "engine",
            Component::Em1 => "em1",
            Component::Em2 => "em2",
        }
    }

    /// The component of a plant-file section, if it scales.
    pub fn of_section(section: &str) -> Option<Component> {
        Component::ALL.into_iter().find(|c| c.section() == section)
    }

    /// Mass per kW of peak power that scales with the component, kg/kW.
    pub fn kg_per_kw(self) -> f64 {
        match self {
            Component::Engine => ENGINE_KG_PER_KW,
            Component::Em1 => EM1_KG_PER_KW,
            Component::Em2 => EM2_KG_PER_KW,
        }
    }
}

/// The key of a component's scaling inside its section (`engine.power_scale`).
pub const POWER_SCALE_KEY: &str = "power_scale";

/// Why a resizing cannot be applied; the caller names its key.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SizingError {
    /// The factor is not a finite number > 0.
    #[error("{factor}: expected a scale factor, a number > 0")]
    Factor {
        /// The factor given, 1.
        factor: f64,
    },
    /// The plant has no such component (e.g. EM2 of a mild plant).
    #[error(
        "the plant has no {section}: component scalings need a reference plant (kind = \"combined\" or \"mild\") with that component"
    )]
    Missing {
        /// The missing component's section.
        section: &'static str,
    },
    /// The plant file is not a reference plant file.
    #[error(
        "component scalings need a reference plant (kind = \"combined\" or \"mild\"), and this plant file is not one: {cause}"
    )]
    NotReference {
        /// Why it did not read as one.
        cause: String,
    },
}

/// A battery's size: cells in series and cell capacity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BatterySize {
    /// Cells in series, 1.
    pub cells_in_series: u32,
    /// Cell capacity, A·h.
    pub capacity_ah: f64,
}

/// Peak power of a torque curve over its speeds, kW.
fn peak_kw(speeds: &[f64], torques: &[f64]) -> f64 {
    speeds
        .iter()
        .zip(torques)
        .map(|(w, t)| w * t)
        .fold(0.0, f64::max)
        / 1000.0
}

/// Multiplies every value of `values` by `s`.
fn scale_all(values: &mut [f64], s: f64) {
    for v in values {
        *v *= s;
    }
}

impl MachineParams {
    /// Scales this machine's power by `s` ([`Component::Em1`]'s and
    /// [`Component::Em2`]'s rule); returns its peak power before, kW.
    fn scale_power(&mut self, s: f64) -> f64 {
        let kw = peak_kw(&self.max_torque_speed_rad_s, &self.max_torque_nm);
        scale_all(&mut self.max_torque_nm, s);
        self.max_regen_torque_nm *= s;
        self.inertia_kg_m2 *= s;
        self.loss_copper_w_per_nm2 *= 1.0 / s;
        self.loss_iron_w_s_per_rad *= s;
        self.loss_windage_w_s3_per_rad3 *= s;
        self.loss_constant_w *= s;
        kw
    }
}

impl PlantParams {
    /// The parameters of a reference plant file's table (`kind =
    /// "combined"` or `"mild"`), unchecked; an error for any other file.
    pub fn from_table(table: &toml::Table) -> Result<PlantParams, SizingError> {
        PlantParams::deserialize(toml::Value::Table(table.clone())).map_err(|e| {
            SizingError::NotReference {
                cause: e.message().to_string(),
            }
        })
    }

    /// The parameters as a plant file's table (every key written).
    pub fn to_table(&self) -> Result<toml::Table, toml::ser::Error> {
        toml::Table::try_from(self)
    }

    /// The peak power of `component`, kW (`None` where the plant has none).
    pub fn peak_power_kw(&self, component: Component) -> Option<f64> {
        match component {
            Component::Engine => Some(peak_kw(
                &self.engine.full_load_speed_rad_s,
                &self.engine.full_load_torque_nm,
            )),
            Component::Em1 => self
                .em1
                .as_ref()
                .map(|m| peak_kw(&m.max_torque_speed_rad_s, &m.max_torque_nm)),
            Component::Em2 => self
                .em2
                .as_ref()
                .map(|m| peak_kw(&m.max_torque_speed_rad_s, &m.max_torque_nm)),
        }
    }

    /// Scales `component`'s power by `s` (see the module docs); returns the
    /// mass it adds, kg (negative for a smaller component). The vehicle
    /// mass is left to [`PlantParams::add_mass`].
    pub fn scale_power(&mut self, component: Component, s: f64) -> Result<f64, SizingError> {
        if !(s.is_finite() && s > 0.0) {
            return Err(SizingError::Factor { factor: s });
        }
        let kw = match component {
            Component::Engine => {
                let e = &mut self.engine;
                let kw = peak_kw(&e.full_load_speed_rad_s, &e.full_load_torque_nm);
                scale_all(&mut e.full_load_torque_nm, s);
                scale_all(&mut e.friction_torque_hot_nm, s);
                e.displacement_l *= s;
                e.inertia_kg_m2 *= s;
                if let Some(em) = &mut e.emissions {
                    scale_all(&mut em.torque_nm, s);
                }
                self.thermal.capacity_j_per_k *= s;
                kw
            }
            Component::Em1 => self
                .em1
                .as_mut()
                .ok_or(SizingError::Missing { section: "em1" })?
                .scale_power(s),
            Component::Em2 => self
                .em2
                .as_mut()
                .ok_or(SizingError::Missing { section: "em2" })?
                .scale_power(s),
        };
        Ok((s - 1.0) * component.kg_per_kw() * kw)
    }

    /// The traction battery's size (`None` for a car without one).
    pub fn battery_size(&self) -> Option<BatterySize> {
        self.battery.as_ref().map(|b| BatterySize {
            cells_in_series: b.cells_in_series,
            capacity_ah: b.capacity_ah,
        })
    }

    /// The battery's size changed from `before` to what `self` holds now:
    /// scales the current limits by the capacity ratio (same C-rate);
    /// returns the mass added, kg (0 without a battery before and now).
    pub fn follow_battery(&mut self, before: Option<BatterySize>) -> f64 {
        let (Some(b), Some(before)) = (&mut self.battery, before) else {
            return 0.0;
        };
        let ratio = b.capacity_ah / before.capacity_ah;
        if ratio != 1.0 {
            b.max_discharge_current_a *= ratio;
            b.max_charge_current_a *= ratio;
        }
        (f64::from(b.cells_in_series) * b.capacity_ah
            - f64::from(before.cells_in_series) * before.capacity_ah)
            * BATTERY_KG_PER_CELL_AH
    }

    /// Adds `kg` to the vehicle's test mass.
    pub fn add_mass(&mut self, kg: f64) {
        self.vehicle.mass_kg += kg;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plant(file: &str) -> PlantParams {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../plants")
            .join(file);
        PlantParams::load(&path).unwrap()
    }

    #[test]
    fn an_em_scaled_by_s_has_s_times_the_torque_and_the_same_efficiency_at_s_times_the_torque() {
        let mut p = plant("compact-combined.toml");
        let before = p.clone();
        let kg = p.scale_power(Component::Em2, 1.5).unwrap();
        let (m, b) = (p.em2.as_ref().unwrap(), before.em2.as_ref().unwrap());
        assert_eq!(m.max_regen_torque_nm, 1.5 * b.max_regen_torque_nm);
        // Loss at (ω, 1.5 τ) of the scaled machine = 1.5 × loss at (ω, τ).
        let loss = |m: &MachineParams, w: f64, tau: f64| {
            m.loss_copper_w_per_nm2 * tau * tau
                + m.loss_iron_w_s_per_rad * w
                + m.loss_windage_w_s3_per_rad3 * w.powi(3)
                + m.loss_constant_w
        };
        let (w, tau) = (300.0, 80.0);
        let (a, b) = (loss(m, w, 1.5 * tau), 1.5 * loss(b, w, tau));
        assert!((a - b).abs() < 1e-9 * b, "{a} vs {b}");
        // MC_PM49: 49 kW at 1.225 kg/kW (60 kg); the reference EM2 peaks at
        // 55 N·m × 890 rad/s = 48.95 kW, so half again adds 0.5 × 60/49 ×
        // 48.95 = 29.969… kg.
        assert_eq!(
            before.peak_power_kw(Component::Em2),
            Some(55.0 * 890.0 / 1000.0)
        );
        assert!((kg - 0.5 * (60.0 / 49.0) * 48.95).abs() < 1e-9, "{kg}");
    }

    #[test]
    fn the_engine_and_battery_follow_with_their_mass() {
        let mut p = plant("compact-combined.toml");
        let before = p.clone();
        let kw = before.peak_power_kw(Component::Engine).unwrap();
        let kg = p.scale_power(Component::Engine, 0.75).unwrap();
        // FC_SI95: 1.8 + 0.8 kg per kW scale with the engine.
        assert_eq!(kg, (0.75 - 1.0) * 2.6 * kw, "{kg}");
        assert_eq!(
            p.engine.full_load_torque_nm[4],
            0.75 * before.engine.full_load_torque_nm[4]
        );
        assert_eq!(
            p.thermal.capacity_j_per_k,
            0.75 * before.thermal.capacity_j_per_k
        );
        let size = p.battery_size();
        p.battery.as_mut().unwrap().capacity_ah = 14.0;
        let kg = p.follow_battery(size);
        // ESS_LI7: 0.37824 kg per cell of 7.035 A·h; 75 cells gain 7 A·h each.
        assert!((kg - 75.0 * 7.0 * 0.37824 / 7.035).abs() < 1e-9, "{kg}");
        assert_eq!(p.battery.as_ref().unwrap().max_charge_current_a, 250.0);
        p.add_mass(10.0);
        assert_eq!(p.vehicle.mass_kg, before.vehicle.mass_kg + 10.0);
        assert_eq!(
            p.scale_power(Component::Em2, 0.0),
            Err(SizingError::Factor { factor: 0.0 })
        );
        let mut mild = plant("compact-mild.toml");
        assert_eq!(
            mild.scale_power(Component::Em2, 2.0),
            Err(SizingError::Missing { section: "em2" })
        );
    }

    #[test]
    fn the_plant_reports_the_ratings_of_its_scaled_components() {
        use crate::{Plant, Rating};
        let mut p = plant("compact-combined.toml");
        let info = super::super::ReferencePlant::new(p.clone()).unwrap().info();
        // FC_SI95 peaks at 151 N·m × 628.3 rad/s; MC_PM25 at 70 N·m × 350
        // rad/s; MC_PM49 at 55 N·m × 890 rad/s; 75 cells × 7 A·h at the
        // open-circuit voltage of half charge (3.567 V).
        let close = |r: Rating, want: f64| {
            let got = info.rating(r).unwrap();
            assert!(
                (got - want).abs() < 1e-9 * want,
                "{}: {got} vs {want}",
                r.key()
            );
        };
        close(Rating::EngineKw, 151.0 * 628.3 / 1000.0);
        close(Rating::EngineDisplacementL, 1.9);
        close(Rating::Em1Kw, 70.0 * 350.0 / 1000.0);
        close(Rating::Em2Kw, 55.0 * 890.0 / 1000.0);
        close(Rating::BatteryAh, 7.0);
        close(Rating::MassKg, 1530.0);
        let kwh = info.rating(Rating::BatteryKwh).unwrap();
        assert!((kwh - 7.0 * 75.0 * 3.567 / 1000.0).abs() < 0.01, "{kwh}");
        assert!(!info.plug_in);
        let kg = p.scale_power(Component::Engine, 0.6).unwrap();
        p.add_mass(kg);
        p.scale_power(Component::Em2, 1.5).unwrap();
        let size = p.battery_size();
        p.battery.as_mut().unwrap().capacity_ah = 14.0;
        p.follow_battery(size);
        let scaled = super::super::ReferencePlant::new(p.clone()).unwrap().info();
        let ratio = |r: Rating| scaled.rating(r).unwrap() / info.rating(r).unwrap();
        assert!((ratio(Rating::EngineKw) - 0.6).abs() < 1e-12);
        assert!((ratio(Rating::EngineDisplacementL) - 0.6).abs() < 1e-12);
        assert!((ratio(Rating::Em2Kw) - 1.5).abs() < 1e-12);
        assert!((ratio(Rating::BatteryKwh) - 2.0).abs() < 1e-12);
        assert!((ratio(Rating::Em1Kw) - 1.0).abs() < 1e-12);
        assert_eq!(scaled.mass_kg, p.vehicle.mass_kg);
        let plugin = plant("compact-combined-plugin.toml");
        assert!(
            super::super::ReferencePlant::new(plugin)
                .unwrap()
                .info()
                .plug_in
        );
    }

    #[test]
    fn a_plant_file_round_trips_through_its_table() {
        let p = plant("compact-combined.toml");
        let back = PlantParams::from_table(&p.to_table().unwrap()).unwrap();
        assert_eq!(format!("{back:?}"), format!("{p:?}"));
        let fmu: toml::Table = "kind = \"fmu\"\nfmu = \"x.fmu\"\n".parse().unwrap();
        assert!(matches!(
            PlantParams::from_table(&fmu),
            Err(SizingError::NotReference { .. })
        ));
    }
}
