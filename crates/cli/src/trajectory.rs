//! Writing a simulated demand trajectory to CSV or HDF5, atomically: the data
//! go to a temporary file in the target's folder, which is renamed over the
//! target only when complete.

use std::io::Write;
use std::path::Path;

use anyhow::{Context, bail};
use capsimo_plant::{CycleRun, Observation};

/// The output formats, chosen by extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Format {
    Csv,
    Hdf5,
}

fn format_of(path: &Path) -> anyhow::Result<Format> {
    match path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .as_deref()
    {
        Some("csv") => Ok(Format::Csv),
        Some("h5" | "hdf5") => Ok(Format::Hdf5),
        _ => bail!(
            "{}: unknown output format: expected a .csv, .h5 or .hdf5 file",
            path.display()
        ),
    }
}

/// Fails early (before simulating) for an unknown extension.
pub fn check_extension(path: &Path) -> anyhow::Result<()> {
    format_of(path).map(|_| ())
}

/// Column names with units: the observations plus the demanded speed.
fn columns() -> Vec<(&'static str, &'static str)> {
    let mut cols: Vec<_> = Observation::FIELDS.to_vec();
    cols.insert(1, ("v_dem", "m/s"));
    cols
}

fn rows(run: &CycleRun) -> impl Iterator<Item = Vec<f64>> + '_ {
    run.samples.iter().zip(&run.v_dem_mps).map(|(o, &vd)| {
        let mut row = o.values().to_vec();
        row.insert(1, vd);
        row
    })
}

/// Writes the trajectory of `run` to `path` (.csv or .h5/.hdf5), atomically.
pub fn write(path: &Path, run: &CycleRun, plant: &str) -> anyhow::Result<()> {
    let format = format_of(path)?;
    capsimo_files::write_atomically(path, |tmp| match format {
        Format::Csv => write_csv(tmp, run, plant),
        Format::Hdf5 => write_hdf5(tmp, run, plant),
    })
    .with_context(|| format!("writing {}", path.display()))
}

fn write_csv(path: &Path, run: &CycleRun, plant: &str) -> anyhow::Result<()> {
    let file =
        std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = std::io::BufWriter::new(file);
    writeln!(
        w,
        "# capsimo simulate: plant {plant}, cycle {}, soc0 {}, T0 {} degC",
        run.cycle, run.init.soc, run.init.coolant_temp_c
    )?;
    let header: Vec<String> = columns()
        .iter()
        .map(|(n, u)| format!("{n} [{u}]"))
        .collect();
    writeln!(w, "{}", header.join(","))?;
    for row in rows(run) {
        let cells: Vec<String> = row.iter().map(|v| format!("{v}")).collect();
        writeln!(w, "{}", cells.join(","))?;
    }
    w.flush()?;
    w.get_ref().sync_all()?;
    Ok(())
}

fn write_hdf5(path: &Path, run: &CycleRun, plant: &str) -> anyhow::Result<()> {
    capsimo_files::h5::write_checked_at(path, |file| write_demand(file, run, plant))
        .with_context(|| format!("creating {}", path.display()))
}

fn write_demand(file: &hdf5::File, run: &CycleRun, plant: &str) -> hdf5::Result<()> {
    use capsimo_files::h5::{write_attr, write_series, write_str_attr};
    write_str_attr(file, "plant", plant)?;
    write_str_attr(file, "cycle", &run.cycle)?;
    write_attr(file, "soc0", run.init.soc)?;
    write_attr(file, "t0_degC", run.init.coolant_temp_c)?;
    write_attr(file, "fuel_kg", run.fuel_kg)?;
    write_attr(file, "distance_m", run.distance_m)?;
    let group = file.create_group("demand")?;
    let data: Vec<Vec<f64>> = rows(run).collect();
    for (j, (name, unit)) in columns().iter().enumerate() {
        let column: Vec<f64> = data.iter().map(|r| r[j]).collect();
        write_series(&group, name, unit, &column)?;
    }
    Ok(())
}
