//! `capsimo export-fmu`: write a reference plant as an FMI 2.0 co-simulation FMU.

use std::path::{Path, PathBuf};

use anyhow::Context;
use capsimo::fmu::export;

/// Arguments of `capsimo export-fmu`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Reference plant parameter file (e.g. plants/compact-combined.toml).
    plant: PathBuf,
    /// The FMU to write (atomically).
    #[arg(short, long)]
    output: PathBuf,
    /// Also write an FMU plant file (`kind = "fmu"`) that maps this FMU, so that
    /// `capsimo run`/`maps` can use it as a plant.
    #[arg(long, value_name = "TOML")]
    plant_file: Option<PathBuf>,
    /// The slave library to pack (default: $CAPSIMO_FMU_SLAVE, else
    /// libcapsimo_fmu_slave beside this executable).
    #[arg(long, value_name = "LIBRARY")]
    slave: Option<PathBuf>,
}

/// `fmu` relative to the folder of `plant_file` when possible, else absolute.
fn relative_to(fmu: &Path, plant_file: &Path) -> String {
    let absolute = |p: &Path| std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
    let fmu = absolute(fmu);
    let dir = absolute(plant_file)
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default();
    fmu.strip_prefix(&dir)
        .unwrap_or(&fmu)
        .to_string_lossy()
        .replace('\\', "/")
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let slave = export::find_slave_library(args.slave.as_deref())?;
    let done = export::export_fmu(&args.plant, &args.output, &slave)?;
    println!(
        "{} -> {} (FMI 2.0 co-simulation, guid {})",
        args.plant.display(),
        done.fmu.display(),
        done.guid
    );
    if let Some(path) = &args.plant_file {
        let params = capsimo::plant::PlantParams::load(&args.plant)?;
        let text = export::plant_file_toml(&params, &relative_to(&args.output, path), &done.guid);
        capsimo_files::write_atomically(path, |tmp| std::fs::write(tmp, &text))
            .with_context(|| format!("cannot write {}", path.display()))?;
        println!("plant file {}", path.display());
    }
    Ok(())
}
