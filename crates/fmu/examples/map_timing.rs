//! Figure: map-generation wall time of the built-in plant against the same
//! plant exported as an FMU (and the raw cost of one `advance`).
//!
//! ```text
//! cargo run --release -p capsimo-fmu --example map_timing [-- plants/compact-combined.toml]
//! ```
//! Needs the slave library: cargo builds it with this example (in `deps/`).

use std::path::{Path, PathBuf};
use std::time::Instant;

use capsimo_fmu::{FmuPlantFactory, export};
use capsimo_plant::{InitialState, PlantFactory, PlantInputs, PlantParams, ReferencePlantFactory};
use capsimo_qsmodel::{GeneratorOptions, MapGenerator, MapGrids, NoObserver};

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let plant: PathBuf = std::env::args().nth(1).map_or_else(
        || Path::new(env!("CARGO_MANIFEST_DIR")).join("../../plants/compact-combined.toml"),
        PathBuf::from,
    );
    let dir = tempfile::tempdir()?;
    let fmu = dir.path().join("plant.fmu");
    let done = export::export_fmu(&plant, &fmu, &export::find_slave_library(None)?)?;
    let plant_file = dir.path().join("plant-fmu.toml");
    std::fs::write(
        &plant_file,
        export::plant_file_toml(&PlantParams::load(&plant)?, "plant.fmu", &done.guid),
    )?;
    let builtin = ReferencePlantFactory::from_file(&plant)?;
    let fmu = FmuPlantFactory::from_file(&plant_file)?;
    let factories: [(&str, &dyn PlantFactory); 2] = [("built-in", &builtin), ("FMU", &fmu)];
    println!(
        "{:<10}{:>16}{:>18}",
        "plant", "advance(0.1 s)", "maps wall time"
    );
    for (name, factory) in factories {
        let mut p = factory.create()?;
        p.reset(&InitialState {
            soc: 0.5,
            coolant_temp_c: 90.0,
            v_veh_mps: 15.0,
        })?;
        p.set_inputs(&PlantInputs {
            v_dem_mps: 15.0,
            ..Default::default()
        })?;
        let start = Instant::now();
        for _ in 0..2000 {
            p.advance(0.1)?;
        }
        let per_step_us = start.elapsed().as_secs_f64() / 2000.0 * 1e6;
        let generator =
            MapGenerator::new(factory, MapGrids::default(), GeneratorOptions::default())?;
        let (_, report) = generator.generate(&NoObserver)?;
        println!("{name:<10}{per_step_us:>13.1} us{:>16.2} s", report.wall_s);
    }
    Ok(())
}

fn main() {
    if let Err(e) = run() {
        eprintln!("error: {e}");
        std::process::exit(1);
    }
}
