//! The figures of a study's results: what `capsimo run --plots DIR` draws.

use std::path::{Path, PathBuf};

use capsimo::StudyResults;
use capsimo::qsmodel::{Axis, Map3, MapSet};

use crate::PlotError;

/// Writes the study's plots into `dir` (created if missing); returns the files:
/// `trajectories` (paper Fig. 3), `ice_operating_points_<plant>` (Fig. 4, for
/// the last case of each plant — the paper shows cold start without switching
/// penalties), `maps_<plant>` (slices of the generated maps), and, when the
/// study weighs NOx, `fuel_nox`: fuel \[L/100 km\] against engine-out NOx
/// \[g/km\] with one curve per plant whose cases use at least two distinct
/// NOx weights `c_nox_per_g` \[1/g\] (and that reports NOx), one point per
/// case labelled by its weight, in order of rising weight.
pub fn write_study_plots(results: &StudyResults, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let mut files = Vec::new();
    let cases: Vec<crate::CaseTrajectory<'_>> = results
        .cases
        .iter()
        .map(|c| {
            let t = &c.trajectory;
            let n = t.t_s.len();
            crate::CaseTrajectory {
                plant: &c.plant,
                case: &c.case,
                t_s: &t.t_s,
                v_mps: &t.v_mps,
                soc: &t.soc[..n],
                coolant_temp_c: &t.coolant_temp_c[..n],
                gear: &t.gear,
                engine_on: &t.engine_on,
            }
        })
        .collect();
    files.extend(crate::plot_trajectories(dir, "trajectories", &cases)?);
    for plant in &results.plants {
        let ice = ice_efficiency(&plant.maps, plant.info.fuel_lhv_j_per_kg, 100.0);
        let mut sets = Vec::new();
        let mut points: Vec<(String, Vec<f64>, Vec<f64>)> = Vec::new();
        if let Some(case) = results.cases.iter().rev().find(|c| c.plant == plant.name) {
            let t = &case.trajectory;
            let (w, tq): (Vec<f64>, Vec<f64>) = (0..t.gear.len())
                .filter(|&k| t.engine_on[k] && t.fuel_kg_s[k] > 0.0)
                .map(|k| (t.omega_s_rad_s[k], t.tau_ice_nm[k]))
                .unzip();
            points.push((format!("{} — {}", plant.name, case.case), w, tq));
        }
        for (label, w, tq) in &points {
            sets.push(crate::OperatingPoints {
                label,
                omega_rad_s: w,
                torque_nm: tq,
            });
        }
        let stem = format!("ice_operating_points_{}", plant.name);
        files.extend(crate::plot_ice_operating_points(dir, &stem, &ice, &sets)?);
        files.extend(crate::plot_heatmaps(
            dir,
            &format!("maps_{}", plant.name),
            &map_slices(&plant.maps),
        )?);
    }
    files.extend(plot_fuel_nox(results, dir)?);
    Ok(files)
}

/// A plant's fuel–NOx curve: its name and (label, NOx \[g/km\], fuel
/// \[L/100 km\]) per case, in order of rising NOx weight.
type FuelNoxCurve = (String, Vec<(String, f64, f64)>);

/// Draws `fuel_nox` (see [`write_study_plots`]); no file when no plant
/// varies its NOx weight.
fn plot_fuel_nox(results: &StudyResults, dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    let curves: Vec<FuelNoxCurve> = results
        .plants
        .iter()
        .filter_map(|plant| fuel_nox_curve(results, &plant.name))
        .collect();
    if curves.is_empty() {
        return Ok(vec![]);
    }
    let t = crate::Tradeoff {
        title: "Fuel against engine-out NOx as the NOx weight rises",
        x_label: "engine-out NOx [g/km]",
        y_label: "fuel [L/100 km]",
        curves: curves
            .iter()
            .map(|(name, points)| crate::TradeoffCurve {
                name,
                points: points
                    .iter()
                    .map(|(label, x, y)| crate::TradeoffPoint {
                        label,
                        x: *x,
                        y: *y,
                    })
                    .collect(),
                style: crate::CurveStyle::Line,
            })
            .collect(),
    };
    crate::plot_tradeoff(dir, "fuel_nox", &t)
}

/// The fuel–NOx curve of plant `name`, or `None` when its cases use fewer
/// than two distinct NOx weights (nothing traded off) or a case lacks NOx.
fn fuel_nox_curve(results: &StudyResults, name: &str) -> Option<FuelNoxCurve> {
    let file = &results.study.file;
    // Weights come from the study file, by index; results name plant and case.
    let p = file.plants.iter().position(|sp| sp.name == name)?;
    let mut points = Vec::new();
    for case in results.cases.iter().filter(|c| c.plant == name) {
        let c = file.cases.iter().position(|fc| fc.name == case.case)?;
        let weight = file.criterion_of(p, c).c_nox_per_g;
        let nox = case.metrics.engine_out_g_per_km[0]?;
        points.push((weight, nox, case.metrics.fuel_l_per_100km));
    }
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut weights: Vec<f64> = points.iter().map(|p| p.0).collect();
    weights.dedup();
    if weights.len() < 2 {
        return None;
    }
    let points = points
        .into_iter()
        .map(|(w, nox, fuel)| (format!("c_nox {w}"), nox, fuel))
        .collect();
    Some((name.to_string(), points))
}

/// Index of the node of `axis` nearest to `x`.
fn nearest(axis: &Axis, x: f64) -> usize {
    (((x - axis.start()) / axis.step()).round().max(0.0) as usize).min(axis.len() - 1)
}

/// ICE brake efficiency `τ·ω / (ṁ_f·H_l)` on the map's (ω, τ) grid at the
/// map temperature nearest `coolant_temp_c`, NaN where infeasible or not fuelled.
fn ice_efficiency(maps: &MapSet, lhv_j_per_kg: f64, coolant_temp_c: f64) -> crate::IceEfficiency {
    let m = maps.ice.map();
    let [wa, ta, qa] = m.axes();
    let it = nearest(ta, coolant_temp_c);
    let omega = wa.nodes();
    let torque: Vec<f64> = qa.nodes().into_iter().filter(|&q| q >= 0.0).collect();
    let mut efficiency = Vec::with_capacity(omega.len() * torque.len());
    for &w in &omega {
        for &q in &torque {
            let eta = maps.ice.eval(w, q, ta.node(it)).map_or(f64::NAN, |o| {
                if o.fuel_kg_s > 0.0 && q > 0.0 {
                    (q * w / (o.fuel_kg_s * lhv_j_per_kg)).clamp(0.0, 1.0)
                } else {
                    f64::NAN
                }
            });
            efficiency.push(eta);
        }
    }
    let full_load = omega
        .iter()
        .map(|&w| (w, m.bounds(w, ta.node(it)).1))
        .filter(|p| p.1.is_finite())
        .collect();
    crate::IceEfficiency {
        omega_rad_s: omega,
        torque_nm: torque,
        efficiency,
        full_load,
        coolant_temp_c: ta.node(it),
    }
}

/// Which map axis a slice holds fixed.
#[derive(Clone, Copy)]
enum Fixed {
    /// The first axis (e.g. the gear of `f_trn`).
    X(f64),
    /// The second axis (temperature or soc).
    Y(f64),
}

/// A 2-D slice of a map against its load axis `z`, at the node nearest the
/// fixed value of one of the other two axes; output `o` scaled by `scale`,
/// NaN where infeasible.
fn slice<const N: usize>(
    m: &Map3<N>,
    fixed: Fixed,
    o: usize,
    scale: f64,
    title: String,
    labels: [&str; 3],
) -> crate::Heatmap {
    let [xa, ya, za] = m.axes();
    let (ny, nz) = (ya.len(), za.len());
    // The free axis and the flat (ix·ny + iy) line index of its i-th node.
    let (free, line): (&Axis, Box<dyn Fn(usize) -> usize>) = match fixed {
        Fixed::Y(y) => {
            let iy = nearest(ya, y);
            (xa, Box::new(move |ix| ix * ny + iy))
        }
        Fixed::X(x) => {
            let ix = nearest(xa, x);
            (ya, Box::new(move |iy| ix * ny + iy))
        }
    };
    let mut values = Vec::with_capacity(free.len() * nz);
    for k in 0..free.len() {
        for iz in 0..nz {
            let i = line(k) * nz + iz;
            values.push(if m.feasible()[i] {
                m.values()[i][o] * scale
            } else {
                f64::NAN
            });
        }
    }
    crate::Heatmap {
        title,
        x_label: labels[0].to_string(),
        y_label: labels[1].to_string(),
        value_label: labels[2].to_string(),
        x: free.nodes(),
        y: za.nodes(),
        values,
    }
}

/// The maps the plant has as heat maps: fuel flow of f_ICE (hot), the soc
/// rates of f_EM1 and f_EM2 (at soc 0.5), the shaft torque of f_trn (3rd
/// gear, or the highest below it).
fn map_slices(maps: &MapSet) -> Vec<crate::Heatmap> {
    let hot = maps.ice.map().axes()[1].stop().min(90.0);
    let mut out = vec![slice(
        maps.ice.map(),
        Fixed::Y(hot),
        0,
        1000.0,
        format!("f_ICE fuel flow at T = {hot:.0} °C"),
        ["ω_s [rad/s]", "τ_ICE [N·m]", "ṁ_f [g/s]"],
    )];
    if let Some(em1) = &maps.em1 {
        out.push(slice(
            em1.map(),
            Fixed::Y(0.5),
            0,
            100.0,
            "f_EM1 soc rate at soc = 0.5".into(),
            ["ω_s [rad/s]", "τ_EM1 [N·m]", "d soc/dt [%/s]"],
        ));
    }
    if let Some(trn) = &maps.trn {
        let gear = maps.info.gears.min(3);
        out.push(slice(
            trn.map(),
            Fixed::X(f64::from(gear)),
            1,
            1.0,
            format!("f_trn shaft torque in gear {gear}"),
            ["v_veh [m/s]", "F_trn [N]", "τ_s [N·m]"],
        ));
    }
    if let Some(em2) = &maps.em2 {
        out.push(slice(
            em2.map(),
            Fixed::Y(0.5),
            0,
            100.0,
            "f_EM2 soc rate at soc = 0.5".into(),
            ["v_veh [m/s]", "F_EM2 [N]", "d soc/dt [%/s]"],
        ));
    }
    out
}
