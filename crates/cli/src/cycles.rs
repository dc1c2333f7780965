//! `capsimo cycles`: the shipped driving cycles.

use capsimo_plant::Cycle;
use serde::Serialize;

/// Arguments of `capsimo cycles`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print a JSON array of objects with `name`, `samples`, `duration_s`,
    /// `distance_km`, `max_speed_kmh`.
    #[arg(long)]
    json: bool,
}

/// One row of the listing.
#[derive(Serialize)]
struct CycleSummary {
    name: String,
    samples: usize,
    duration_s: f64,
    distance_km: f64,
    max_speed_kmh: f64,
    mean_speed_kmh: f64,
    description: &'static str,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let mut rows = Vec::new();
    for name in Cycle::shipped_names() {
        let cycle = Cycle::shipped(name)?;
        rows.push(CycleSummary {
            name: name.to_string(),
            samples: cycle.len(),
            duration_s: cycle.duration_s(),
            distance_km: cycle.distance_m() / 1000.0,
            max_speed_kmh: cycle.max_speed_mps() * 3.6,
            mean_speed_kmh: cycle.mean_speed_mps() * 3.6,
            description: Cycle::shipped_description(name).unwrap_or(""),
        });
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    println!(
        "{:<10} {:>7} {:>10} {:>13} {:>13} {:>14}  description",
        "name", "samples", "duration s", "distance km", "max km/h", "mean km/h"
    );
    for r in &rows {
        println!(
            "{:<10} {:>7} {:>10.0} {:>13.3} {:>13.1} {:>14.1}  {}",
            r.name,
            r.samples,
            r.duration_s,
            r.distance_km,
            r.max_speed_kmh,
            r.mean_speed_kmh,
            r.description
        );
    }
    println!(
        "\nUser cycles: a CSV file with columns time (s), speed (m/s) and optional grade (rise/run)."
    );
    Ok(())
}
