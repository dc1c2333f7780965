//! Results files (HDF5) and plots of a study.
//!
//! # HDF5 layout
//! Every dataset has a `units` attribute; the file is written to a temporary
//! file beside the target and renamed into place, so an error never leaves a
//! partial file.
//! ```text
//! /                          attrs format = "capsimo-results", format_version = 1,
//!                                  capsimo_version, study_name, study_toml, wall_s [s]
//! /cycle                     t [s], v_dem [m/s], grade [1]        (resampled at step_s)
//! /plants/<plant>            attrs file, gears, has_em2, mass_kg [kg], fuel_density [kg/m^3],
//!                                  own_controller_fuel_g [g], maps_wall_s [s], maps_cached
//!   demand/                  t [s], v_veh [m/s], f_veh [N]     (forward simulation, per sample)
//!                            v_interval [m/s], f_interval [N]  (the QS demand, per interval)
//!   maps/                    the map set (layout of capsimo-qsmodel's map files)
//! /cases/<plant>/<case>      attrs t0_c [degC], fuel_g [g], fuel_l_per_100km [L/100km],
//!                                  normalized [1], soc_final [1], engine_starts, gear_shifts,
//!                                  cost, dp_wall_s [s], dp_memory_bytes [B],
//!                                  verify_fuel_g [g], verify_discrepancy_pct [%],
//!                                  verify_soc_final [1], verify_split_forced,
//!                                  verify_fuel_soc_corrected_g [g], verify_corrected_discrepancy_pct [%],
//!                                  soc_value_g [g] (marginal fuel value of one unit of soc)
//!                            t [s], v_veh [m/s], f_veh [N], soc [1] (N+1), coolant_temp [degC] (N+1),
//!                            gear [1], engine_on [1], tau_ice [N*m], tau_em1 [N*m], tau_s [N*m],
//!                            omega_s [rad/s], f_em2 [N], f_trn [N], f_brk [N], fuel_flow [kg/s]
//!     verify/                the dynamic replay at each sample time (N+1):
//!                            soc [1], coolant_temp [degC], fuel [g] (cumulative), v_veh [m/s]
//! ```

use std::path::{Path, PathBuf};
use std::str::FromStr;

use hdf5::types::VarLenUnicode;
use ndarray::Array1;

mod read;

pub use read::{LoadedPlant, LoadedResults, read_hdf5};

use crate::error::Error;
use crate::pipeline::StudyResults;

/// Value of the root `format` attribute.
pub const FORMAT: &str = "capsimo-results";
/// Value of the root `format_version` attribute.
pub const FORMAT_VERSION: u32 = 1;

fn str_attr(loc: &hdf5::Location, name: &str, value: &str) -> hdf5::Result<()> {
    let v = VarLenUnicode::from_str(value).map_err(|e| hdf5::Error::from(e.to_string()))?;
    loc.new_attr::<VarLenUnicode>()
        .shape(())
        .create(name)?
        .write_scalar(&v)
}

fn f64_attr(loc: &hdf5::Location, name: &str, value: f64) -> hdf5::Result<()> {
    loc.new_attr::<f64>()
        .shape(())
        .create(name)?
        .write_scalar(&value)
}

fn u64_attr(loc: &hdf5::Location, name: &str, value: u64) -> hdf5::Result<()> {
    loc.new_attr::<u64>()
        .shape(())
        .create(name)?
        .write_scalar(&value)
}

fn dataset<T: hdf5::H5Type + Clone>(
    group: &hdf5::Group,
    name: &str,
    units: &str,
    data: &[T],
) -> hdf5::Result<()> {
    let ds = group
        .new_dataset_builder()
        .with_data(&Array1::from(data.to_vec()))
        .create(name)?;
    str_attr(&ds, "units", units)
}

use capsimo_qsmodel::io::temp_path;

/// Checks, before a long run, that `path` can be written: its folder exists
/// and is writable. Nothing is left behind.
pub fn check_output(path: &Path) -> Result<(), Error> {
    let bad = |message: String| Error::Output {
        path: path.to_path_buf(),
        message,
    };
    if path.is_dir() {
        return Err(bad(
            "is a folder: expected a file name, e.g. results.h5".into()
        ));
    }
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    if !dir.is_dir() {
        return Err(bad(format!(
            "the folder {} does not exist: expected an existing folder",
            dir.display()
        )));
    }
    let probe = temp_path(path);
    std::fs::write(&probe, b"")
        .map_err(|e| bad(format!("cannot write in {}: {e}", dir.display())))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Writes the results to `path` atomically (see the module docs for the layout).
pub fn write_hdf5(results: &StudyResults, path: &Path) -> Result<(), Error> {
    check_output(path)?;
    let tmp = temp_path(path);
    let outcome = (|| {
        let file = hdf5::File::create(&tmp)?;
        write_all(&file, results)?;
        file.close()
    })();
    let fail = |message: String| {
        let _ = std::fs::remove_file(&tmp);
        Error::Output {
            path: path.to_path_buf(),
            message,
        }
    };
    outcome.map_err(|e| fail(e.to_string()))?;
    std::fs::rename(&tmp, path)
        .map_err(|e| fail(format!("cannot move the finished file into place: {e}")))
}

fn write_all(file: &hdf5::File, r: &StudyResults) -> hdf5::Result<()> {
    str_attr(file, "format", FORMAT)?;
    u64_attr(file, "format_version", u64::from(FORMAT_VERSION))?;
    str_attr(file, "capsimo_version", env!("CARGO_PKG_VERSION"))?;
    str_attr(file, "study_name", &r.study.file.name)?;
    str_attr(file, "study_toml", &r.study.text)?;
    f64_attr(file, "wall_s", r.wall_s)?;
    let cycle = file.create_group("cycle")?;
    str_attr(&cycle, "name", r.cycle.name())?;
    dataset(&cycle, "t", "s", r.cycle.time_s())?;
    dataset(&cycle, "v_dem", "m/s", r.cycle.speed_mps())?;
    dataset(&cycle, "grade", "1", r.cycle.grade())?;
    let plants = file.create_group("plants")?;
    for p in &r.plants {
        let g = plants.create_group(&p.name)?;
        str_attr(&g, "file", &p.file.display().to_string())?;
        u64_attr(&g, "gears", u64::from(p.info.gears))?;
        u64_attr(&g, "has_em2", u64::from(p.info.has_em2))?;
        f64_attr(&g, "mass_kg", p.info.mass_kg)?;
        f64_attr(&g, "fuel_density", p.info.fuel_density_kg_per_m3)?;
        f64_attr(&g, "own_controller_fuel_g", p.demand.own_controller_fuel_g)?;
        f64_attr(&g, "maps_wall_s", p.maps_wall_s)?;
        u64_attr(&g, "maps_cached", u64::from(p.maps_cached))?;
        let d = g.create_group("demand")?;
        dataset(&d, "t", "s", r.cycle.time_s())?;
        dataset(&d, "v_veh", "m/s", &p.demand.v_samples_mps)?;
        dataset(&d, "f_veh", "N", &p.demand.f_samples_n)?;
        dataset(&d, "v_interval", "m/s", &p.demand.demand.v_mps)?;
        dataset(&d, "f_interval", "N", &p.demand.demand.f_n)?;
        str_attr(&g, "maps_file", &p.maps_file.display().to_string())?;
        let maps = g.create_group("maps")?;
        p.maps
            .write_to_group(&maps, None)
            .map_err(|e| hdf5::Error::from(e.to_string()))?;
    }
    let cases = file.create_group("cases")?;
    for c in &r.cases {
        let pg = match cases.group(&c.plant) {
            Ok(g) => g,
            Err(_) => cases.create_group(&c.plant)?,
        };
        let g = pg.create_group(&c.case)?;
        for (name, value) in [
            ("t0_c", c.t0_c),
            ("fuel_g", c.fuel_g),
            ("fuel_l_per_100km", c.fuel_l_per_100km),
            ("normalized", c.normalized),
            ("soc_final", c.soc_final),
            ("cost", c.cost),
            ("dp_wall_s", c.dp_wall_s),
            ("verify_fuel_g", c.verify.fuel_g),
            ("verify_discrepancy_pct", c.verify.discrepancy_pct),
            ("verify_soc_final", c.verify.soc_final),
            ("verify_fuel_soc_corrected_g", c.verify.fuel_soc_corrected_g),
            (
                "verify_corrected_discrepancy_pct",
                c.verify.corrected_discrepancy_pct,
            ),
            ("soc_value_g", c.soc_value_g),
        ] {
            f64_attr(&g, name, value)?;
        }
        u64_attr(&g, "engine_starts", c.engine_starts as u64)?;
        u64_attr(&g, "gear_shifts", c.gear_shifts as u64)?;
        u64_attr(&g, "dp_memory_bytes", c.dp_memory_bytes)?;
        u64_attr(&g, "verify_split_forced", u64::from(c.verify.split_forced))?;
        let t = &c.trajectory;
        dataset(&g, "t", "s", &t.t_s)?;
        dataset(&g, "v_veh", "m/s", &t.v_mps)?;
        dataset(&g, "f_veh", "N", &t.f_veh_n)?;
        dataset(&g, "soc", "1", &t.soc)?;
        dataset(&g, "coolant_temp", "degC", &t.coolant_c)?;
        dataset(&g, "gear", "1", &t.gear)?;
        dataset(
            &g,
            "engine_on",
            "1",
            &t.engine_on.iter().map(|&b| u8::from(b)).collect::<Vec<_>>(),
        )?;
        dataset(&g, "tau_ice", "N*m", &t.tau_ice_nm)?;
        dataset(&g, "tau_em1", "N*m", &t.tau_em1_nm)?;
        dataset(&g, "tau_s", "N*m", &t.tau_s_nm)?;
        dataset(&g, "omega_s", "rad/s", &t.omega_s_rad_s)?;
        dataset(&g, "f_em2", "N", &t.f_em2_n)?;
        dataset(&g, "f_trn", "N", &t.f_trn_n)?;
        dataset(&g, "f_brk", "N", &t.f_brk_n)?;
        dataset(&g, "fuel_flow", "kg/s", &t.fuel_kg_s)?;
        let trace = &c.verify.trace;
        if !trace.soc.is_empty() {
            let v = g.create_group("verify")?;
            dataset(&v, "soc", "1", &trace.soc)?;
            dataset(&v, "coolant_temp", "degC", &trace.coolant_temp_c)?;
            dataset(&v, "fuel", "g", &trace.fuel_g)?;
            dataset(&v, "v_veh", "m/s", &trace.v_veh_mps)?;
        }
    }
    Ok(())
}

/// Writes the study's plots into `dir` (created if missing); returns the files:
/// `trajectories` (paper Fig. 3), `ice_operating_points_<plant>` (Fig. 4, for
/// the last case of each plant — the paper shows cold start without switching
/// penalties), and `maps_<plant>` (slices of the generated maps).
pub fn write_plots(results: &StudyResults, dir: &Path) -> Result<Vec<PathBuf>, Error> {
    let out = |e: crate::plots::PlotError| Error::Output {
        path: dir.to_path_buf(),
        message: e.to_string(),
    };
    let mut files = Vec::new();
    let cases: Vec<plots::CaseTrajectory<'_>> = results
        .cases
        .iter()
        .map(|c| {
            let t = &c.trajectory;
            let n = t.t_s.len();
            plots::CaseTrajectory {
                plant: &c.plant,
                case: &c.case,
                t_s: &t.t_s,
                v_mps: &t.v_mps,
                soc: &t.soc[..n],
                coolant_c: &t.coolant_c[..n],
                gear: &t.gear,
                engine_on: &t.engine_on,
            }
        })
        .collect();
    files.extend(plots::plot_trajectories(dir, "trajectories", &cases).map_err(out)?);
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
            sets.push(plots::OperatingPoints {
                label,
                omega_rad_s: w,
                torque_nm: tq,
            });
        }
        let stem = format!("ice_operating_points_{}", plant.name);
        files.extend(plots::plot_ice_operating_points(dir, &stem, &ice, &sets).map_err(out)?);
        files.extend(
            plots::plot_heatmaps(
                dir,
                &format!("maps_{}", plant.name),
                &map_slices(&plant.maps),
            )
            .map_err(out)?,
        );
    }
    Ok(files)
}

use crate::plots;
use capsimo_qsmodel::{Map3, MapSet};

/// Index of the node of `axis` nearest to `x`.
fn nearest(axis: &capsimo_qsmodel::Axis, x: f64) -> usize {
    (((x - axis.start()) / axis.step()).round().max(0.0) as usize).min(axis.len() - 1)
}

/// ICE brake efficiency `τ·ω / (ṁ_f·H_l)` on the map's (ω, τ) grid at the
/// map temperature nearest `temp_c`, NaN where infeasible or not fuelled.
fn ice_efficiency(maps: &MapSet, lhv_j_per_kg: f64, temp_c: f64) -> plots::IceEfficiency {
    let m = maps.ice.map();
    let [wa, ta, qa] = m.axes();
    let it = nearest(ta, temp_c);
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
    plots::IceEfficiency {
        omega_rad_s: omega,
        torque_nm: torque,
        efficiency,
        full_load,
        coolant_c: ta.node(it),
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
) -> plots::Heatmap {
    let [xa, ya, za] = m.axes();
    let (ny, nz) = (ya.len(), za.len());
    // The free axis and the flat (ix·ny + iy) line index of its i-th node.
    let (free, line): (&capsimo_qsmodel::Axis, Box<dyn Fn(usize) -> usize>) = match fixed {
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
    plots::Heatmap {
        title,
        x_label: labels[0].to_string(),
        y_label: labels[1].to_string(),
        value_label: labels[2].to_string(),
        x: free.nodes(),
        y: za.nodes(),
        values,
    }
}

/// The maps as heat maps: fuel flow of f_ICE (hot), the soc rates of f_EM1
/// and f_EM2 (at soc 0.5), the shaft torque of f_trn (3rd gear).
fn map_slices(maps: &MapSet) -> Vec<plots::Heatmap> {
    let hot = maps.ice.map().axes()[1].stop().min(90.0);
    let mut out = vec![
        slice(
            maps.ice.map(),
            Fixed::Y(hot),
            0,
            1000.0,
            format!("f_ICE fuel flow at T = {hot:.0} °C"),
            ["ω_s [rad/s]", "τ_ICE [N·m]", "ṁ_f [g/s]"],
        ),
        slice(
            maps.em1.map(),
            Fixed::Y(0.5),
            0,
            100.0,
            "f_EM1 soc rate at soc = 0.5".into(),
            ["ω_s [rad/s]", "τ_EM1 [N·m]", "d soc/dt [%/s]"],
        ),
        slice(
            maps.trn.map(),
            Fixed::X(3.0),
            1,
            1.0,
            "f_trn shaft torque in gear 3".into(),
            ["v_veh [m/s]", "F_trn [N]", "τ_s [N·m]"],
        ),
    ];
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
