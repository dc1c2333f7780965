//! `capsimo simulate`: a plant over a cycle with its own controller.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use capsimo_plant::{Cycle, InitialState, SimulateOptions, simulate_cycle};
use serde::Serialize;

use crate::trajectory;

/// Arguments of `capsimo simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Plant parameter file (TOML), e.g. plants/compact-combined.toml.
    #[arg(long)]
    plant: PathBuf,
    /// Shipped cycle name (see `capsimo cycles`) or a CSV file.
    #[arg(long)]
    cycle: String,
    /// Initial coolant temperature, °C.
    #[arg(long = "t0", default_value_t = 20.0, allow_negative_numbers = true)]
    t0_c: f64,
    /// Initial state of charge, 0..1.
    #[arg(long, default_value_t = 0.5)]
    soc0: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Save the demand trajectory (t, v_veh, F_veh and the other observations)
    /// to a .csv or .h5/.hdf5 file, written atomically.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Largest speed error |v − v_dem| accepted, km/h: a plant that cannot
    /// follow the cycle closer is reported and the exit code is non-zero
    /// (the default is a study's `max_speed_error_kmh`).
    #[arg(
        long,
        value_name = "KMH",
        default_value_t = 3.0,
        allow_negative_numbers = true
    )]
    allow_speed_error: f64,
}

/// The `--json` summary.
#[derive(Serialize)]
struct Summary {
    plant: String,
    cycle: String,
    fuel_g: f64,
    fuel_l_per_100km: f64,
    distance_km: f64,
    soc_final: f64,
    max_speed_error_kmh: f64,
    max_speed_error_t_s: f64,
    t0_c: f64,
    soc0: f64,
    wall_s: f64,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    if !(args.allow_speed_error.is_finite() && args.allow_speed_error >= 0.0) {
        anyhow::bail!(
            "--allow-speed-error {}: expected a speed error in km/h, a finite number >= 0",
            args.allow_speed_error
        );
    }
    let factory = capsimo::guarded_plant_factory(&args.plant, &crate::interrupt::stop())?;
    let cycle = Cycle::load(&args.cycle)?;
    if let Some(out) = &args.out {
        trajectory::check_extension(out)?;
    }
    let init = InitialState {
        soc: args.soc0,
        coolant_temp_c: args.t0_c,
        v_veh_mps: 0.0,
    };
    let mut plant = factory.create()?;
    let start = Instant::now();
    let run = simulate_cycle(plant.as_mut(), &cycle, &init, &SimulateOptions::default())
        .with_context(|| {
            format!(
                "simulating `{}` over `{}`",
                args.plant.display(),
                cycle.name()
            )
        })?;
    let wall_s = start.elapsed().as_secs_f64();
    if let Some(out) = &args.out {
        // The error names the file already ("writing PATH").
        trajectory::write(out, &run, &plant.info().name)?;
    }
    let summary = Summary {
        plant: plant.info().name,
        cycle: cycle.name().to_string(),
        fuel_g: run.fuel_kg * 1000.0,
        fuel_l_per_100km: run.fuel_l_per_100km(),
        distance_km: run.distance_m / 1000.0,
        soc_final: run.soc_final(),
        max_speed_error_kmh: run.max_speed_error_mps * 3.6,
        max_speed_error_t_s: run.max_speed_error_t_s,
        t0_c: args.t0_c,
        soc0: args.soc0,
        wall_s,
    };
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        print_table(&summary);
    }
    if summary.max_speed_error_kmh > args.allow_speed_error {
        anyhow::bail!(
            "plant `{}` cannot follow cycle `{}`: |v - v_dem| reaches {:.1} km/h at t = {:.1} s, more than the {} km/h allowed (--allow-speed-error KMH){}",
            summary.plant,
            summary.cycle,
            summary.max_speed_error_kmh,
            summary.max_speed_error_t_s,
            args.allow_speed_error,
            args.out
                .as_ref()
                .map(|o| format!("; the trajectory is in {}", o.display()))
                .unwrap_or_default()
        );
    }
    Ok(())
}

/// The summary as a table.
fn print_table(summary: &Summary) {
    println!("plant               {}", summary.plant);
    println!("cycle               {}", summary.cycle);
    println!(
        "fuel                {:.1} g  ({:.2} L/100 km)",
        summary.fuel_g, summary.fuel_l_per_100km
    );
    println!("distance            {:.3} km", summary.distance_km);
    println!(
        "soc                 {:.3} -> {:.3}",
        summary.soc0, summary.soc_final
    );
    println!("coolant start       {:.1} degC", summary.t0_c);
    println!(
        "max |v - v_dem|     {:.2} km/h at t = {:.0} s",
        summary.max_speed_error_kmh, summary.max_speed_error_t_s
    );
    println!("wall time           {:.3} s", summary.wall_s);
}
