//! Reading a results file written by `capsimo::results::write_hdf5` (the
//! layout is documented there) back into Rust values.

use std::path::{Path, PathBuf};

use hdf5::types::VarLenUnicode;

use crate::Error;
use crate::pipeline::{CaseResult, Trajectory};
use crate::study::StudyFile;
use crate::verify::{Replay, ReplayTrace};
use capsimo_qsmodel::MapSet;

/// One plant of a results file (`/plants/<plant>`).
pub struct LoadedPlant {
    /// Name in the study.
    pub name: String,
    /// The plant's parameter file, as written.
    pub file: String,
    /// Forward gears.
    pub gears: u64,
    /// Whether the plant has an EM2.
    pub has_em2: bool,
    /// Vehicle mass, kg.
    pub mass_kg: f64,
    /// Fuel density, kg/m³.
    pub fuel_density_kg_per_m3: f64,
    /// Fuel of the plant's own controller on the cycle, g.
    pub own_controller_fuel_g: f64,
    /// Map generation wall time, s (0 when cached).
    pub maps_wall_s: f64,
    /// Whether the maps came from the cache.
    pub maps_cached: bool,
    /// The map cache file.
    pub maps_file: String,
    /// Demand: t (s), v_veh (m/s), f_veh (N) per sample; v_interval (m/s),
    /// f_interval (N) per interval.
    pub demand: [Vec<f64>; 5],
    /// The QS maps.
    pub maps: MapSet,
}

/// A results file read back ([`read_hdf5`]).
pub struct LoadedResults {
    /// The file read.
    pub path: PathBuf,
    /// The study's name.
    pub study_name: String,
    /// The study file's text.
    pub study_toml: String,
    /// Version of the capsimo that wrote the file.
    pub capsimo_version: String,
    /// Wall time of the run, s.
    pub wall_s: f64,
    /// The cycle's name.
    pub cycle_name: String,
    /// The cycle: t (s), v_dem (m/s), grade (1).
    pub cycle: [Vec<f64>; 3],
    /// Per plant, in study order.
    pub plants: Vec<LoadedPlant>,
    /// Per (plant, case), plant-major in study order. Fields a results file
    /// does not store (the replay's speed error, the DP's evaluation rate)
    /// are NaN.
    pub cases: Vec<CaseResult>,
}

fn s(loc: &hdf5::Location, name: &str) -> hdf5::Result<String> {
    let v: VarLenUnicode = loc.attr(name)?.read_scalar()?;
    Ok(v.as_str().to_string())
}

fn f(loc: &hdf5::Location, name: &str) -> hdf5::Result<f64> {
    loc.attr(name)?.read_scalar()
}

/// An attribute that older results files lack: NaN when missing.
fn f_or_nan(loc: &hdf5::Location, name: &str) -> f64 {
    f(loc, name).unwrap_or(f64::NAN)
}

fn u(loc: &hdf5::Location, name: &str) -> hdf5::Result<u64> {
    loc.attr(name)?.read_scalar()
}

fn v(g: &hdf5::Group, name: &str) -> hdf5::Result<Vec<f64>> {
    g.dataset(name)?.read_raw()
}

/// Member names in the study's order (names missing from the study last).
fn ordered(members: Vec<String>, order: &[String]) -> Vec<String> {
    let mut out: Vec<String> = order
        .iter()
        .filter(|n| members.contains(n))
        .cloned()
        .collect();
    out.extend(members.into_iter().filter(|n| !order.contains(n)));
    out
}

/// Reads a results file.
pub fn read_hdf5(path: &Path) -> Result<LoadedResults, Error> {
    let fail = |message: String| Error::Output {
        path: path.to_path_buf(),
        message,
    };
    read(path).map_err(|e| fail(e.to_string()))
}

fn read(path: &Path) -> hdf5::Result<LoadedResults> {
    let file = hdf5::File::open(path)?;
    let format = s(&file, "format").unwrap_or_default();
    let version = u(&file, "format_version").unwrap_or(0);
    if format != super::FORMAT || version != u64::from(super::FORMAT_VERSION) {
        return Err(format!(
            "not a capsimo results file (format `{format}` version {version}; expected `{}` version {})",
            super::FORMAT,
            super::FORMAT_VERSION
        )
        .into());
    }
    let study_toml = s(&file, "study_toml")?;
    let study: Option<StudyFile> = toml::from_str(&study_toml).ok();
    let plant_order: Vec<String> = study
        .as_ref()
        .map(|s| s.plants.iter().map(|p| p.name.clone()).collect())
        .unwrap_or_default();
    let case_order: Vec<String> = study
        .as_ref()
        .map(|s| s.cases.iter().map(|c| c.name.clone()).collect())
        .unwrap_or_default();
    let cycle = file.group("cycle")?;
    let mut out = LoadedResults {
        path: path.to_path_buf(),
        study_name: s(&file, "study_name")?,
        study_toml,
        capsimo_version: s(&file, "capsimo_version")?,
        wall_s: f(&file, "wall_s")?,
        cycle_name: s(&cycle, "name")?,
        cycle: [v(&cycle, "t")?, v(&cycle, "v_dem")?, v(&cycle, "grade")?],
        plants: Vec::new(),
        cases: Vec::new(),
    };
    let plants = file.group("plants")?;
    for name in ordered(plants.member_names()?, &plant_order) {
        let g = plants.group(&name)?;
        let d = g.group("demand")?;
        let maps = MapSet::read_from_group(&g.group("maps")?)
            .map_err(|e| hdf5::Error::from(e.to_string()))?;
        out.plants.push(LoadedPlant {
            file: s(&g, "file")?,
            gears: u(&g, "gears")?,
            has_em2: u(&g, "has_em2")? != 0,
            mass_kg: f(&g, "mass_kg")?,
            fuel_density_kg_per_m3: f(&g, "fuel_density")?,
            own_controller_fuel_g: f(&g, "own_controller_fuel_g")?,
            maps_wall_s: f(&g, "maps_wall_s")?,
            maps_cached: u(&g, "maps_cached")? != 0,
            maps_file: s(&g, "maps_file")?,
            demand: [
                v(&d, "t")?,
                v(&d, "v_veh")?,
                v(&d, "f_veh")?,
                v(&d, "v_interval")?,
                v(&d, "f_interval")?,
            ],
            maps,
            name,
        });
    }
    let cases = file.group("cases")?;
    let plant_names: Vec<String> = out.plants.iter().map(|p| p.name.clone()).collect();
    for plant in ordered(cases.member_names()?, &plant_names) {
        let pg = cases.group(&plant)?;
        for case in ordered(pg.member_names()?, &case_order) {
            let g = pg.group(&case)?;
            let trajectory = Trajectory {
                t_s: v(&g, "t")?,
                v_mps: v(&g, "v_veh")?,
                f_veh_n: v(&g, "f_veh")?,
                soc: v(&g, "soc")?,
                coolant_c: v(&g, "coolant_temp")?,
                gear: g.dataset("gear")?.read_raw()?,
                engine_on: g
                    .dataset("engine_on")?
                    .read_raw::<u8>()?
                    .into_iter()
                    .map(|b| b != 0)
                    .collect(),
                tau_ice_nm: v(&g, "tau_ice")?,
                tau_em1_nm: v(&g, "tau_em1")?,
                tau_s_nm: v(&g, "tau_s")?,
                omega_s_rad_s: v(&g, "omega_s")?,
                f_em2_n: v(&g, "f_em2")?,
                f_trn_n: v(&g, "f_trn")?,
                f_brk_n: v(&g, "f_brk")?,
                fuel_kg_s: v(&g, "fuel_flow")?,
            };
            let soc_final = f(&g, "soc_final")?;
            let verify_soc_final = f(&g, "verify_soc_final")?;
            out.cases.push(CaseResult {
                plant: plant.clone(),
                case: case.clone(),
                t0_c: f(&g, "t0_c")?,
                fuel_g: f(&g, "fuel_g")?,
                fuel_l_per_100km: f(&g, "fuel_l_per_100km")?,
                normalized: f(&g, "normalized")?,
                soc_final,
                engine_starts: u(&g, "engine_starts")? as usize,
                gear_shifts: u(&g, "gear_shifts")? as usize,
                cost: f(&g, "cost")?,
                soc_value_g: f_or_nan(&g, "soc_value_g"),
                verify: Replay {
                    fuel_g: f(&g, "verify_fuel_g")?,
                    soc_final: verify_soc_final,
                    discrepancy_pct: f(&g, "verify_discrepancy_pct")?,
                    soc_difference: verify_soc_final - soc_final,
                    fuel_soc_corrected_g: f_or_nan(&g, "verify_fuel_soc_corrected_g"),
                    corrected_discrepancy_pct: f_or_nan(&g, "verify_corrected_discrepancy_pct"),
                    max_speed_error_kmh: f64::NAN,
                    split_forced: u(&g, "verify_split_forced")? != 0,
                    trace: match g.group("verify") {
                        Ok(t) => ReplayTrace {
                            soc: v(&t, "soc")?,
                            coolant_temp_c: v(&t, "coolant_temp")?,
                            fuel_g: v(&t, "fuel")?,
                            v_veh_mps: v(&t, "v_veh")?,
                        },
                        Err(_) => ReplayTrace::default(),
                    },
                },
                dp_wall_s: f(&g, "dp_wall_s")?,
                dp_memory_bytes: u(&g, "dp_memory_bytes")?,
                dp_evaluations_per_s: f64::NAN,
                trajectory,
            });
        }
    }
    Ok(out)
}
