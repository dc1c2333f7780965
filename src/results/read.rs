//! Reading a results file written by [`super::write_hdf5`] (the layout is in
//! the [module docs](super)) back into the [`StudyResults`] a run produces.

use std::path::{Path, PathBuf};

use capsimo_files::checksum::ChecksumError;
use capsimo_files::h5::{OpenError, Verify, open_checked, read_attr, read_series, read_str_attr};
use capsimo_hev::{Demand, PowertrainTrajectory};
use capsimo_plant::{Cycle, PlantInfo};
use capsimo_qsmodel::MapSet;

use super::{
    CaseResult, DemandRun, FORMAT, FORMAT_VERSION, Failure, Metrics, PlantResults, Replay,
    ReplayTrace, StudyResults,
};
use crate::Error;
use crate::study::Study;

/// An attribute that older results files lack: NaN when missing.
fn f_or_nan(loc: &hdf5::Location, name: &str) -> f64 {
    read_attr(loc, name).unwrap_or(f64::NAN)
}

fn flag(loc: &hdf5::Location, name: &str) -> hdf5::Result<bool> {
    Ok(read_attr::<u64>(loc, name)? != 0)
}

fn v(g: &hdf5::Group, name: &str) -> hdf5::Result<Vec<f64>> {
    read_series(g, name)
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

/// Reads a results file. Fields a results file does not store (a Python
/// plant's file, facts of older files) are empty, NaN or false.
///
/// The file's checksum is checked first: a damaged file, or one without a
/// checksum, is refused before libhdf5 opens it ([`Error::Damaged`]). See
/// [`read_hdf5_with`] to skip the check.
pub fn read_hdf5(path: &Path) -> Result<StudyResults, Error> {
    read_hdf5_with(path, Verify::Checksum)
}

/// [`read_hdf5`], with the checksum check skipped when `verify` is
/// [`Verify::Skip`] (a file edited on purpose, e.g. with h5py).
pub fn read_hdf5_with(path: &Path, verify: Verify) -> Result<StudyResults, Error> {
    let file = open_checked(path, verify).map_err(|e| match e {
        // Unreadable is not damaged: no hint to skip the check.
        OpenError::Checksum(ChecksumError::Io { source, .. }) => {
            Error::output(path, format!("cannot read the file: {source}"))
        }
        OpenError::Checksum(source) => Error::Damaged(Box::new(source)),
        OpenError::Hdf5 { message, .. } => Error::output(path, message),
        other => Error::output(path, other.to_string()),
    })?;
    read(&file).map_err(|e| Error::output(path, e))
}

fn read(file: &hdf5::File) -> Result<StudyResults, String> {
    let path = Path::new(file.filename().as_str()).to_path_buf();
    let format: String = read_str_attr(file, "format").unwrap_or_default();
    let version: u64 = read_attr(file, "format_version").unwrap_or(0);
    if format != FORMAT || !(1..=u64::from(FORMAT_VERSION)).contains(&version) {
        return Err(format!(
            "not a capsimo results file (format `{format}` version {version}; expected `{FORMAT}` version 1 to {FORMAT_VERSION})"
        ));
    }
    let study_toml = read_str_attr(file, "study_toml").map_err(|e| e.to_string())?;
    // The study as it was run; its plant files need not exist here.
    let study = Study::parse(&study_toml, &path)
        .map_err(|e| format!("the stored study is invalid: {}", e.problem))?;
    read_contents(file, study, version).map_err(|e| e.to_string())
}

/// A cycle group's samples.
fn read_cycle(g: &hdf5::Group) -> hdf5::Result<Cycle> {
    Cycle::new(
        &read_str_attr(g, "name")?,
        v(g, "t")?,
        v(g, "v_dem")?,
        v(g, "grade")?,
    )
    .map_err(|e| hdf5::Error::from(e.to_string()))
}

/// The cycles in order and each case's cycle name (in study order): from
/// `/cycles` (version 2), or the one `/cycle` of every case (version 1).
fn read_cycles(
    file: &hdf5::File,
    study: &Study,
    version: u64,
) -> hdf5::Result<(Vec<Cycle>, Vec<String>)> {
    let cases = &study.file.cases;
    if version < 2 {
        let cycle = read_cycle(&file.group("cycle")?)?;
        let names = vec![cycle.name().to_string(); cases.len()];
        return Ok((vec![cycle], names));
    }
    let group = file.group("cycles")?;
    let mut cycles = Vec::new();
    let mut case_cycles = vec![String::new(); cases.len()];
    for name in group.member_names()? {
        let g = group.group(&name)?;
        let order: u64 = read_attr(&g, "order")?;
        for case in read_str_attr(&g, "cases")?.lines() {
            if let Some(k) = cases.iter().position(|c| c.name == case) {
                case_cycles[k].clone_from(&name);
            }
        }
        cycles.push((order, read_cycle(&g)?));
    }
    cycles.sort_by_key(|(order, _)| *order);
    if cycles.is_empty() {
        return Err(hdf5::Error::from(
            "the file has no cycle (/cycles is empty)",
        ));
    }
    Ok((cycles.into_iter().map(|(_, c)| c).collect(), case_cycles))
}

fn read_contents(file: &hdf5::File, study: Study, version: u64) -> hdf5::Result<StudyResults> {
    let (cycles, case_cycles) = read_cycles(file, &study, version)?;
    let h_s = study.file.step_s;
    let plant_order: Vec<String> = study.file.plants.iter().map(|p| p.name.clone()).collect();
    let case_order: Vec<String> = study.file.cases.iter().map(|c| c.name.clone()).collect();
    let plants_group = file.group("plants")?;
    let mut plants = Vec::new();
    for name in ordered(plants_group.member_names()?, &plant_order) {
        let g = plants_group.group(&name)?;
        let demands = if version < 2 {
            vec![read_demand(&g.group("demand")?, &g, cycles[0].name(), h_s)?]
        } else {
            let d = g.group("demand")?;
            let mut names = d.member_names()?;
            let order = |n: &String| cycles.iter().position(|c| c.name() == n);
            names.sort_by_key(order);
            let read = |n: &String| read_demand(&d.group(n)?, &d.group(n)?, n, h_s);
            names.iter().map(read).collect::<hdf5::Result<_>>()?
        };
        plants.push(read_plant(&g, name, demands)?);
    }
    let cases_group = file.group("cases")?;
    let plant_names: Vec<String> = plants.iter().map(|p| p.name.clone()).collect();
    let mut cases = Vec::new();
    for plant in ordered(cases_group.member_names()?, &plant_names) {
        let pg = cases_group.group(&plant)?;
        for case in ordered(pg.member_names()?, &case_order) {
            let g = pg.group(&case)?;
            // Version 1: every case on the one cycle.
            let cycle = read_str_attr(&g, "cycle").unwrap_or_else(|_| cycles[0].name().to_string());
            cases.push(read_case(&g, &plant, case, cycle)?);
        }
    }
    let (mut assessments, cost_basis) = super::assessment::h5::read(file)?;
    // HDF5 lists groups by name: back to study order.
    let order = |plant: &str| study.file.plants.iter().position(|p| p.name == plant);
    assessments.sort_by_key(|a| order(&a.plant));
    Ok(StudyResults {
        assessments,
        cost_basis,
        capsimo_version: read_str_attr(file, "capsimo_version")?,
        wall_s: read_attr(file, "wall_s")?,
        study,
        cycles,
        case_cycles,
        plants,
        cases,
        failures: read_failures(file)?,
    })
}

/// The `/failures/<i>` groups (none in a file of a run where all succeeded).
fn read_failures(file: &hdf5::File) -> hdf5::Result<Vec<Failure>> {
    let Ok(group) = file.group("failures") else {
        return Ok(Vec::new());
    };
    let mut names = group.member_names()?;
    names.sort_by_key(|n| n.parse::<usize>().unwrap_or(usize::MAX));
    names
        .iter()
        .map(|n| {
            let g = group.group(n)?;
            let case = read_str_attr(&g, "case")?;
            Ok(Failure {
                plant: read_str_attr(&g, "plant")?,
                case: (!case.is_empty()).then_some(case),
                stage: read_str_attr(&g, "stage")?,
                message: read_str_attr(&g, "message")?,
            })
        })
        .collect()
}

/// One demand run: its series in `d`, its attributes on `attrs` (the plant
/// group in version 1, where they were `own_controller_fuel_g` and
/// `demand_max_speed_error_kmh`; the demand's own group since).
fn read_demand(
    d: &hdf5::Group,
    attrs: &hdf5::Group,
    cycle: &str,
    h_s: f64,
) -> hdf5::Result<DemandRun> {
    Ok(DemandRun {
        cycle: cycle.to_string(),
        demand: Demand {
            v_mps: v(d, "v_interval")?,
            f_n: v(d, "f_interval")?,
            h_s,
        },
        v_samples_mps: v(d, "v_veh")?,
        f_samples_n: v(d, "f_veh")?,
        own_controller_fuel_g: read_attr(attrs, "own_controller_fuel_g")?,
        max_speed_error_kmh: read_attr(attrs, "max_speed_error_kmh")
            .unwrap_or_else(|_| f_or_nan(attrs, "demand_max_speed_error_kmh")),
    })
}

fn read_plant(
    g: &hdf5::Group,
    name: String,
    demands: Vec<DemandRun>,
) -> hdf5::Result<PlantResults> {
    let maps =
        MapSet::read_from_group(&g.group("maps")?).map_err(|e| hdf5::Error::from(e.to_string()))?;
    let gears: u64 = read_attr(g, "gears")?;
    Ok(PlantResults {
        file: PathBuf::from(read_str_attr(g, "file")?),
        info: PlantInfo {
            name: maps.info.plant_name.clone(),
            gears: u8::try_from(gears).map_err(|e| hdf5::Error::from(e.to_string()))?,
            // Files before the parts were recorded hold only has_em2 (and
            // every plant had EM1, a battery and stop/start).
            parts: capsimo_plant::Parts {
                em1: flag(g, "has_em1").unwrap_or(true),
                em2: flag(g, "has_em2")?,
                battery: flag(g, "has_battery").unwrap_or(true),
                stop_start: flag(g, "stop_start").unwrap_or(true),
            },
            split_commands: flag(g, "split_commands").unwrap_or(false),
            mass_kg: read_attr(g, "mass_kg")?,
            fuel_lhv_j_per_kg: f_or_nan(g, "fuel_lhv"),
            fuel_density_kg_per_m3: read_attr(g, "fuel_density")?,
            battery: match (
                read_attr::<f64>(g, "battery_capacity_ah"),
                read_attr::<f64>(g, "battery_nominal_voltage_v"),
            ) {
                (Ok(capacity_ah), Ok(nominal_voltage_v)) => Some(capsimo_plant::BatteryFacts {
                    capacity_ah,
                    nominal_voltage_v,
                }),
                _ => None,
            },
            emissions: maps.info.emissions.clone(),
            ratings: {
                let mut ratings = capsimo_plant::Ratings::default();
                for key in capsimo_plant::Ratings::KEYS {
                    if let Ok(v) = read_attr::<f64>(g, key) {
                        ratings.set(key, v);
                    }
                }
                ratings
            },
            plug_in: flag(g, "plug_in").unwrap_or(false),
            // Older files: no plant reported its battery power.
            reports_battery_power: flag(g, "reports_battery_power").unwrap_or(false),
        },
        demands,
        maps,
        maps_file: PathBuf::from(read_str_attr(g, "maps_file")?),
        maps_cached: flag(g, "maps_cached")?,
        maps_wall_s: read_attr(g, "maps_wall_s")?,
        name,
    })
}

fn read_trajectory(g: &hdf5::Group) -> hdf5::Result<PowertrainTrajectory> {
    let mut t = PowertrainTrajectory {
        gear: read_series(g, "gear")?,
        engine_on: read_series::<u8>(g, "engine_on")?
            .into_iter()
            .map(|b| b != 0)
            .collect(),
        ..PowertrainTrajectory::default()
    };
    for (name, series) in t.real_series_mut() {
        *series = v(g, name)?;
    }
    Ok(t)
}

fn read_case(
    g: &hdf5::Group,
    plant: &str,
    case: String,
    cycle: String,
) -> hdf5::Result<CaseResult> {
    let soc_final: f64 = read_attr(g, "soc_final")?;
    let verify_soc_final: f64 = read_attr(g, "verify_soc_final")?;
    let verify_metrics =
        Metrics::from_entries(|k| read_attr(g, &format!("verify_metric_{k}")).ok());
    let mut trace = ReplayTrace::default();
    if let Ok(t) = g.group("verify") {
        for (name, series) in trace.series_mut() {
            *series = v(&t, name)?;
        }
    }
    Ok(CaseResult {
        plant: plant.to_string(),
        cycle,
        t0_c: read_attr(g, "t0_c")?,
        fuel_g: read_attr(g, "fuel_g")?,
        fuel_l_per_100km: read_attr(g, "fuel_l_per_100km")?,
        normalized: read_attr(g, "normalized")?,
        soc_final,
        engine_starts: read_attr::<u64>(g, "engine_starts")? as usize,
        gear_shifts: read_attr::<u64>(g, "gear_shifts")? as usize,
        cost: read_attr(g, "cost")?,
        soc_value_g: f_or_nan(g, "soc_value_g"),
        metrics: Metrics::from_entries(|k| read_attr(g, &format!("metric_{k}")).ok()),
        verify: Replay {
            fuel_g: read_attr(g, "verify_fuel_g")?,
            engine_out_g: verify_metrics.engine_out_g.map(|m| m.unwrap_or(0.0)),
            soc_final: verify_soc_final,
            discrepancy_pct: read_attr(g, "verify_discrepancy_pct")?,
            soc_difference: verify_soc_final - soc_final,
            fuel_soc_corrected_g: f_or_nan(g, "verify_fuel_soc_corrected_g"),
            corrected_discrepancy_pct: f_or_nan(g, "verify_corrected_discrepancy_pct"),
            max_speed_error_kmh: f_or_nan(g, "verify_max_speed_error_kmh"),
            split_forced: flag(g, "verify_split_forced")?,
            metrics: verify_metrics,
            trace,
        },
        dp_wall_s: read_attr(g, "dp_wall_s")?,
        dp_backward_from: read_str_attr(g, "dp_backward_from").ok(),
        dp_memory_bytes: read_attr(g, "dp_memory_bytes")?,
        dp_evaluations_per_s: f_or_nan(g, "dp_evaluations_per_s"),
        trajectory: read_trajectory(g)?,
        case,
    })
}
