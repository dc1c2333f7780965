//! Component scalings that keep a swept variant physical: the changed plant
//! is an ordinary plant file (a reference plant, `kind = "combined"` or
//! `"mild"`), and the vehicle mass follows every component.
//!
//! - `engine.power_scale = s`: ADVISOR's torque scaling of a fuel converter
//!   (`fc_trq_scale`): full-load and drag (friction) torque × s, the
//!   emission maps' torque axis × s, displacement, inertia and the thermal
//!   capacity of the block × s; mass (s − 1) × 2.6 kg/kW × peak power
//!   (FC_SI95: `fc_base_mass = 1.8*fc_max_pwr`, `fc_acc_mass = 0.8*fc_max_pwr`
//!   scale with the engine; the fuel system's 0.6 kg/kW does not).
//! - `em1.power_scale = s`, `em2.power_scale = s`: ADVISOR's `mc_trq_scale`:
//!   the torque curves × s, the losses scaled so that the efficiency at the
//!   scaled torque is unchanged (loss'(ω, s·τ) = s·loss(ω, τ): copper
//!   coefficient / s, iron, windage and constant losses × s), inertia × s;
//!   mass (s − 1) × kg/kW × peak power, 1.78 kg/kW for EM1 (MC_PM25: 45 kg,
//!   25.3 kW continuous) and 1.225 kg/kW for EM2 (MC_PM49: 60 kg, 49 kW).
//! - the battery through `battery.cells_in_series` and `battery.capacity_ah`
//!   (plain keys of the plant file): mass 0.0538 kg per cell and A·h
//!   (ESS_LI7: `ess_module_mass = 0.37824*3` kg for 3 cells of 7.035 A·h at
//!   25 °C; ADVISOR's `ess_mass_scale_fun` is linear in cells × capacity),
//!   and the current limits × the capacity ratio (same C-rate).
//!
//! Sources: ADVISOR data files FC_SI95, MC_PM25, MC_PM49 and ESS_LI7_temp
//! (NREL, public). The constants are per component type, not per plant:
//! a plant with other components keeps their mass ratios only as far as
//! these types stand for them.

use toml::{Table, Value};

/// Engine mass per kW of peak power that scales with it, kg/kW (FC_SI95).
pub const ENGINE_KG_PER_KW: f64 = 1.8 + 0.8;
/// EM1 mass per kW of peak power, kg/kW (MC_PM25: 45 kg for 25.3 kW).
pub const EM1_KG_PER_KW: f64 = 45.0 / 25.3;
/// EM2 mass per kW of peak power, kg/kW (MC_PM49: 60 kg for 49 kW).
pub const EM2_KG_PER_KW: f64 = 60.0 / 49.0;
/// Battery mass per cell and A·h of capacity, kg/(A·h) (ESS_LI7: 0.37824 kg
/// per cell of 7.035 A·h).
pub const BATTERY_KG_PER_CELL_AH: f64 = 0.37824 / 7.035;

/// The scaling keys of a plant file's sections: (section, key).
pub const SCALINGS: [(&str, &str); 3] = [
    ("engine", "power_scale"),
    ("em1", "power_scale"),
    ("em2", "power_scale"),
];

/// Why a scaling cannot be applied; the caller names the sweep key.
#[derive(Debug, Clone, PartialEq)]
pub enum ScaleProblem {
    /// The factor is not a finite number > 0.
    Factor(String),
    /// The plant file lacks a key the scaling needs (an FMU plant, or a
    /// plant without that component).
    Missing(String),
}

impl std::fmt::Display for ScaleProblem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ScaleProblem::Factor(v) => write!(f, "{v}: expected a scale factor, a number > 0"),
            ScaleProblem::Missing(k) => write!(
                f,
                "the plant file has no {k}: component scalings need a reference plant (kind = \"combined\" or \"mild\") with that component"
            ),
        }
    }
}

/// The number at `section.key` of `plant`.
fn number(plant: &Table, section: &str, key: &str) -> Result<f64, ScaleProblem> {
    plant
        .get(section)
        .and_then(|s| s.get(key))
        .and_then(as_f64)
        .ok_or_else(|| ScaleProblem::Missing(format!("{section}.{key}")))
}

/// A TOML number as f64 (integers too).
pub(crate) fn as_f64(v: &Value) -> Option<f64> {
    match v {
        Value::Float(x) => Some(*x),
        Value::Integer(i) => Some(*i as f64),
        _ => None,
    }
}

/// The numbers at `section.key` (a list) of `plant`.
fn numbers(plant: &Table, section: &str, key: &str) -> Result<Vec<f64>, ScaleProblem> {
    let missing = || ScaleProblem::Missing(format!("{section}.{key}"));
    let list = plant
        .get(section)
        .and_then(|s| s.get(key))
        .and_then(Value::as_array)
        .ok_or_else(missing)?;
    list.iter().map(|v| as_f64(v).ok_or_else(missing)).collect()
}

/// Multiplies the number or every number of a list at `path` by `s`, when
/// present (`required`: an error when absent).
fn scale_at(plant: &mut Table, path: &[&str], s: f64, required: bool) -> Result<(), ScaleProblem> {
    let missing = || ScaleProblem::Missing(path.join("."));
    let mut t = &mut *plant;
    for p in &path[..path.len() - 1] {
        match t.get_mut(*p).and_then(Value::as_table_mut) {
            Some(next) => t = next,
            None if required => return Err(missing()),
            None => return Ok(()),
        }
    }
    let key = path[path.len() - 1];
    let Some(v) = t.get_mut(key) else {
        return if required { Err(missing()) } else { Ok(()) };
    };
    let scaled = |x: &Value| as_f64(x).map(|x| Value::Float(x * s));
    *v = match &*v {
        Value::Array(list) => Value::Array(
            list.iter()
                .map(|x| scaled(x).ok_or_else(missing))
                .collect::<Result<_, _>>()?,
        ),
        other => scaled(other).ok_or_else(missing)?,
    };
    Ok(())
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

/// Applies component scaling `section.power_scale = s` to `plant`; returns
/// the mass it adds, kg (negative for a smaller component).
pub fn apply(plant: &mut Table, section: &str, s: f64) -> Result<f64, ScaleProblem> {
    if !(s.is_finite() && s > 0.0) {
        return Err(ScaleProblem::Factor(s.to_string()));
    }
    match section {
        "engine" => {
            let kw = peak_kw(
                &numbers(plant, "engine", "full_load_speed_rad_s")?,
                &numbers(plant, "engine", "full_load_torque_nm")?,
            );
            for key in [
                "full_load_torque_nm",
                "friction_torque_hot_nm",
                "displacement_l",
                "inertia_kg_m2",
            ] {
                scale_at(plant, &["engine", key], s, true)?;
            }
            scale_at(plant, &["engine", "emissions", "torque_nm"], s, false)?;
            scale_at(plant, &["thermal", "capacity_j_per_k"], s, false)?;
            Ok((s - 1.0) * ENGINE_KG_PER_KW * kw)
        }
        "em1" | "em2" => {
            let kw = peak_kw(
                &numbers(plant, section, "max_torque_speed_rad_s")?,
                &numbers(plant, section, "max_torque_nm")?,
            );
            for key in ["max_torque_nm", "max_regen_torque_nm", "inertia_kg_m2"] {
                scale_at(plant, &[section, key], s, true)?;
            }
            scale_at(plant, &[section, "loss_copper_w_per_nm2"], 1.0 / s, true)?;
            for key in [
                "loss_iron_w_s_per_rad",
                "loss_windage_w_s3_per_rad3",
                "loss_constant_w",
            ] {
                scale_at(plant, &[section, key], s, true)?;
            }
            let per_kw = if section == "em1" {
                EM1_KG_PER_KW
            } else {
                EM2_KG_PER_KW
            };
            Ok((s - 1.0) * per_kw * kw)
        }
        other => Err(ScaleProblem::Missing(format!(
            "{other}.power_scale (no such scaling)"
        ))),
    }
}

/// The battery's size changed from `before` (cells, A·h) to what `plant`
/// holds now: scales the current limits by the capacity ratio; returns
/// the mass added, kg.
pub fn follow_battery(plant: &mut Table, before: (f64, f64)) -> Result<f64, ScaleProblem> {
    let cells = number(plant, "battery", "cells_in_series")?;
    let ah = number(plant, "battery", "capacity_ah")?;
    let ratio = ah / before.1;
    if ratio != 1.0 {
        for key in ["max_discharge_current_a", "max_charge_current_a"] {
            scale_at(plant, &["battery", key], ratio, false)?;
        }
    }
    Ok((cells * ah - before.0 * before.1) * BATTERY_KG_PER_CELL_AH)
}

/// The battery's size (cells, A·h) of `plant`, `None` without a battery.
pub fn battery_size(plant: &Table) -> Option<(f64, f64)> {
    Some((
        number(plant, "battery", "cells_in_series").ok()?,
        number(plant, "battery", "capacity_ah").ok()?,
    ))
}

/// Adds `kg` to the vehicle mass of `plant`.
pub fn add_mass(plant: &mut Table, kg: f64) -> Result<(), ScaleProblem> {
    let m = number(plant, "vehicle", "mass_kg")?;
    if let Some(v) = plant.get_mut("vehicle").and_then(Value::as_table_mut) {
        v.insert("mass_kg".into(), Value::Float(m + kg));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plant() -> Table {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/plants/compact-combined.toml"
        ))
        .unwrap();
        text.parse().unwrap()
    }

    #[test]
    fn an_em_scaled_by_s_has_s_times_the_torque_and_the_same_efficiency_at_s_times_the_torque() {
        let mut p = plant();
        let before = p.clone();
        let kg = apply(&mut p, "em2", 1.5).unwrap();
        let get = |t: &Table, k: &str| number(t, "em2", k).unwrap();
        assert_eq!(
            get(&p, "max_regen_torque_nm"),
            1.5 * get(&before, "max_regen_torque_nm")
        );
        // Loss at (ω, 1.5 τ) of the scaled machine = 1.5 × loss at (ω, τ).
        let loss = |t: &Table, w: f64, tau: f64| {
            get(t, "loss_copper_w_per_nm2") * tau * tau
                + get(t, "loss_iron_w_s_per_rad") * w
                + get(t, "loss_windage_w_s3_per_rad3") * w.powi(3)
                + get(t, "loss_constant_w")
        };
        let (w, tau) = (300.0, 80.0);
        let (a, b) = (loss(&p, w, 1.5 * tau), 1.5 * loss(&before, w, tau));
        assert!((a - b).abs() < 1e-9 * b, "{a} vs {b}");
        // Peak 55 N·m at 890 rad/s = 49 kW (MC_PM49's rating); half again
        // at 1.225 kg/kW.
        let kw = 55.0 * 890.0 / 1000.0;
        assert!((kg - 0.5 * EM2_KG_PER_KW * kw).abs() < 1e-9, "{kg}");
    }

    #[test]
    fn the_engine_and_battery_follow_with_their_mass() {
        let mut p = plant();
        let before = p.clone();
        let kg = apply(&mut p, "engine", 0.75).unwrap();
        assert!(
            kg < 0.0 && kg > -80.0,
            "a quarter of ~95 kW at 2.6 kg/kW: {kg}"
        );
        let torque = |t: &Table| numbers(t, "engine", "full_load_torque_nm").unwrap();
        assert_eq!(torque(&p)[4], 0.75 * torque(&before)[4]);
        let size = battery_size(&p).unwrap();
        p["battery"]["capacity_ah"] = Value::Float(14.0);
        let kg = follow_battery(&mut p, size).unwrap();
        assert!(
            (kg - 75.0 * 7.0 * BATTERY_KG_PER_CELL_AH).abs() < 1e-9,
            "{kg}"
        );
        assert_eq!(
            number(&p, "battery", "max_charge_current_a").unwrap(),
            250.0
        );
        add_mass(&mut p, 10.0).unwrap();
        assert_eq!(number(&p, "vehicle", "mass_kg").unwrap(), 1540.0);
        assert!(matches!(
            apply(&mut p, "em2", 0.0),
            Err(ScaleProblem::Factor(_))
        ));
        let mut mild: Table = "kind = \"mild\"\n[vehicle]\nmass_kg = 1.0\n"
            .parse()
            .unwrap();
        assert!(
            matches!(apply(&mut mild, "em2", 2.0), Err(ScaleProblem::Missing(k)) if k == "em2.max_torque_speed_rad_s")
        );
    }
}
