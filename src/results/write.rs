//! Writing a results file (layout in the [module docs](super)).

use std::path::Path;

use capsimo_files::h5::{write_attr, write_series, write_str_attr};
use capsimo_plant::Rating;

use super::{CaseResult, FORMAT, FORMAT_VERSION, PlantResults, StudyResults, assessment};
use crate::error::Error;

/// Checks, before a long run, that `path` can be written: its folder exists
/// and is writable. Nothing is left behind.
pub fn check_output(path: &Path) -> Result<(), Error> {
    capsimo_files::check_writable(path).map_err(|e| Error::output(path, e.to_string()))
}

/// Writes the results to `path` atomically (see the [module docs](super) for
/// the layout).
pub fn write_hdf5(results: &StudyResults, path: &Path) -> Result<(), Error> {
    check_output(path)?;
    capsimo_files::h5::create_checked(path, |file| write_all(file, results))
        .map_err(|e| Error::of_write(path, e))
}

fn write_all(file: &hdf5::File, r: &StudyResults) -> hdf5::Result<()> {
    write_str_attr(file, "format", FORMAT)?;
    write_attr(file, "format_version", u64::from(FORMAT_VERSION))?;
    write_str_attr(file, "capsimo_version", &r.capsimo_version)?;
    write_str_attr(file, "study_name", &r.study.file.name)?;
    write_str_attr(file, "study_toml", &r.study.text)?;
    write_attr(file, "wall_s", r.wall_s)?;
    write_cycles(file, r)?;
    let plants = file.create_group("plants")?;
    for p in &r.plants {
        write_plant(&plants.create_group(&p.name)?, p, r)?;
    }
    let cases = file.create_group("cases")?;
    for c in &r.cases {
        let pg = match cases.group(&c.plant) {
            Ok(g) => g,
            Err(_) => cases.create_group(&c.plant)?,
        };
        let g = pg.create_group(&c.case)?;
        write_str_attr(&g, "cycle", &c.cycle)?;
        write_case(&g, c)?;
        if let Some(tco) = r.tco(c) {
            assessment::h5::write_tco(&g, &tco)?;
        }
    }
    assessment::h5::write(file, &r.assessments, r.cost_basis.as_ref())?;
    if !r.failures.is_empty() {
        let failures = file.create_group("failures")?;
        for (i, f) in r.failures.iter().enumerate() {
            let g = failures.create_group(&i.to_string())?;
            write_str_attr(&g, "plant", &f.plant)?;
            write_str_attr(&g, "case", f.case.as_deref().unwrap_or(""))?;
            write_str_attr(&g, "stage", &f.stage)?;
            write_str_attr(&g, "message", &f.message)?;
        }
    }
    Ok(())
}

/// `/cycles/<name>`: every cycle, its place (`order`, 0 the study's) and
/// the cases on it.
fn write_cycles(file: &hdf5::File, r: &StudyResults) -> hdf5::Result<()> {
    let cycles = file.create_group("cycles")?;
    for (order, cycle) in r.cycles.iter().enumerate() {
        let g = cycles.create_group(cycle.name())?;
        write_str_attr(&g, "name", cycle.name())?;
        write_attr(&g, "order", order as u64)?;
        let cases: Vec<&str> = r
            .study
            .file
            .cases
            .iter()
            .zip(&r.case_cycles)
            .filter(|(_, on)| *on == cycle.name())
            .map(|(c, _)| c.name.as_str())
            .collect();
        write_str_attr(&g, "cases", &cases.join("\n"))?;
        write_series(&g, "t", "s", cycle.time_s())?;
        write_series(&g, "v_dem", "m/s", cycle.speed_mps())?;
        write_series(&g, "grade", "1", cycle.grade())?;
    }
    Ok(())
}

fn write_plant(g: &hdf5::Group, p: &PlantResults, results: &StudyResults) -> hdf5::Result<()> {
    write_str_attr(g, "file", &p.file.display().to_string())?;
    write_attr(g, "gears", u64::from(p.info.gears))?;
    for (key, flag) in capsimo_plant::Parts::KEYS.iter().zip(p.info.parts.flags()) {
        write_attr(g, key, u64::from(flag))?;
    }
    write_attr(g, "split_commands", u64::from(p.info.split_commands))?;
    write_attr(g, "mass_kg", p.info.mass_kg)?;
    write_attr(g, "fuel_density", p.info.fuel_density_kg_per_m3)?;
    write_attr(g, "fuel_lhv", p.info.fuel_lhv_j_per_kg)?;
    if let Some(b) = p.info.battery {
        write_attr(g, "battery_capacity_ah", b.capacity_ah)?;
        write_attr(g, "battery_nominal_voltage_v", b.nominal_voltage_v)?;
    }
    let r = &p.info.ratings;
    for (rating, value) in [
        (Rating::EngineKw, r.engine_kw),
        (Rating::EngineDisplacementL, r.engine_displacement_l),
        (Rating::Em1Kw, r.em1_kw),
        (Rating::Em2Kw, r.em2_kw),
    ] {
        if let Some(v) = value {
            write_attr(g, rating.key(), v)?;
        }
    }
    write_attr(g, "plug_in", u64::from(p.info.plug_in))?;
    write_attr(
        g,
        "reports_battery_power",
        u64::from(p.info.reports_battery_power),
    )?;
    write_attr(g, "maps_wall_s", p.maps_wall_s)?;
    write_attr(g, "maps_cached", u64::from(p.maps_cached))?;
    write_str_attr(g, "maps_file", &p.maps_file.display().to_string())?;
    let demands = g.create_group("demand")?;
    for demand in &p.demands {
        let d = demands.create_group(&demand.cycle)?;
        write_attr(&d, "own_controller_fuel_g", demand.own_controller_fuel_g)?;
        write_attr(&d, "max_speed_error_kmh", demand.max_speed_error_kmh)?;
        let t = results
            .cycle_named(&demand.cycle)
            .map_or(&[][..], |c| c.time_s());
        write_series(&d, "t", "s", t)?;
        write_series(&d, "v_veh", "m/s", &demand.v_samples_mps)?;
        write_series(&d, "f_veh", "N", &demand.f_samples_n)?;
        write_series(&d, "v_interval", "m/s", &demand.demand.v_mps)?;
        write_series(&d, "f_interval", "N", &demand.demand.f_n)?;
    }
    let maps = g.create_group("maps")?;
    p.maps
        .write_to_group(&maps, None)
        .map_err(|e| hdf5::Error::from(e.to_string()))
}

fn write_case(g: &hdf5::Group, c: &CaseResult) -> hdf5::Result<()> {
    for (name, value) in [
        ("t0_c", c.t0_c),
        ("fuel_g", c.fuel_g),
        ("fuel_l_per_100km", c.fuel_l_per_100km),
        ("normalized", c.normalized),
        ("soc_final", c.soc_final),
        ("cost", c.cost),
        ("dp_wall_s", c.dp_wall_s),
        ("dp_evaluations_per_s", c.dp_evaluations_per_s),
        ("verify_fuel_g", c.verify.fuel_g),
        ("verify_discrepancy_pct", c.verify.discrepancy_pct),
        ("verify_soc_final", c.verify.soc_final),
        ("verify_max_speed_error_kmh", c.verify.max_speed_error_kmh),
        ("verify_fuel_soc_corrected_g", c.verify.fuel_soc_corrected_g),
        (
            "verify_corrected_discrepancy_pct",
            c.verify.corrected_discrepancy_pct,
        ),
        ("soc_value_g", c.soc_value_g),
    ] {
        write_attr(g, name, value)?;
    }
    // Every metric, of the optimum and of its replay; absent where the plant
    // lacks what it needs.
    for (prefix, metrics) in [
        ("metric_", &c.metrics),
        ("verify_metric_", &c.verify.metrics),
    ] {
        for (name, value) in metrics.entries() {
            if let Some(v) = value {
                write_attr(g, &format!("{prefix}{name}"), v)?;
            }
        }
    }
    write_attr(g, "engine_starts", c.engine_starts as u64)?;
    write_attr(g, "gear_shifts", c.gear_shifts as u64)?;
    write_attr(g, "dp_memory_bytes", c.dp_memory_bytes)?;
    write_attr(g, "verify_split_forced", u64::from(c.verify.split_forced))?;
    if let Some(from) = &c.dp_backward_from {
        write_str_attr(g, "dp_backward_from", from)?;
    }
    let t = &c.trajectory;
    for (name, units, data) in t.real_series() {
        write_series(g, name, units, data)?;
    }
    write_series(g, "gear", "1", &t.gear)?;
    let on: Vec<u8> = t.engine_on.iter().map(|&b| u8::from(b)).collect();
    write_series(g, "engine_on", "1", &on)?;
    let trace = &c.verify.trace;
    if !trace.soc.is_empty() {
        let v = g.create_group("verify")?;
        for (name, units, data) in trace.series() {
            write_series(&v, name, units, data)?;
        }
    }
    Ok(())
}
