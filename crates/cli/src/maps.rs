//! `capsimo maps`: generate and save the quasi-static maps of a plant.

use std::path::{Path, PathBuf};

use anyhow::Context;
use capsimo_qsmodel::{
    GenerationReport, GeneratorOptions, MapGenerator, MapGrids, MapKind, MapStats, Mode,
};
use serde::Serialize;

/// Arguments of `capsimo maps`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Plant parameter file (e.g. plants/compact-combined.toml), or a study file
    /// with `plant = "path"` and an optional `[maps]` table of grids.
    input: PathBuf,
    /// The HDF5 file to write (atomically).
    #[arg(short, long, default_value = "maps.h5")]
    output: PathBuf,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Baseline mode: simulate every grid point from a reset for this many
    /// seconds (no equilibrium detection, no warm start, no skipping).
    #[arg(long, value_name = "SECONDS")]
    fixed_horizon: Option<f64>,
    /// Fail on the first point that does not settle instead of reporting it.
    #[arg(long)]
    strict: bool,
}

/// The `--json` summary.
#[derive(Serialize)]
struct Summary<'a> {
    plant: String,
    output: &'a Path,
    mode: &'a Mode,
    maps: std::collections::BTreeMap<&'static str, &'a MapStats>,
    unsettled: &'a [capsimo_qsmodel::UnsettledPoint],
    simulated_s_total: f64,
    wall_s: f64,
}

/// The plant file and map grids named by the input file.
fn resolve(input: &Path) -> anyhow::Result<(PathBuf, MapGrids)> {
    let text = std::fs::read_to_string(input)
        .with_context(|| format!("cannot read {}", input.display()))?;
    let table: toml::Table =
        toml::from_str(&text).with_context(|| format!("{} is not valid TOML", input.display()))?;
    if !table.contains_key("maps") && !table.contains_key("plant") {
        return Ok((input.to_path_buf(), MapGrids::default()));
    }
    let plant = table
        .get("plant")
        .and_then(|p| p.as_str())
        .with_context(|| {
            format!(
                "{}: a study file needs `plant = \"path/to/plant.toml\"`",
                input.display()
            )
        })?;
    let plant = input.parent().unwrap_or(Path::new(".")).join(plant);
    let grids = match table.get("maps") {
        Some(maps) => {
            let text = toml::to_string(maps)?;
            MapGrids::from_toml_str(&text)
                .with_context(|| format!("{}: [maps]", input.display()))?
        }
        None => MapGrids::default(),
    };
    Ok((plant, grids))
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    let (plant_path, grids) = resolve(&args.input)?;
    let factory = capsimo::guarded_plant_factory(&plant_path, &crate::interrupt::stop())?;
    let mode = match args.fixed_horizon {
        Some(horizon_s) => Mode::FixedHorizon { horizon_s },
        None => Mode::Adaptive,
    };
    let options = GeneratorOptions {
        mode,
        threads: args.threads,
        fail_on_unsettled: args.strict,
    };
    let generator = MapGenerator::new(factory.as_ref(), grids, options)?;
    let plant = generator.plant_info().name.clone();
    let multi = crate::progress::terminal_bars(args.quiet);
    let observer = crate::progress::MapBar::new(multi.as_ref(), &format!("maps {plant}"));
    let generated = generator.generate(&observer);
    observer.finish();
    let (maps, report) = generated?;
    maps.save(&args.output, Some(&report))?;
    if args.json {
        let mut per_map = std::collections::BTreeMap::new();
        for kind in MapKind::ALL {
            if kind != MapKind::EngineOff && (kind != MapKind::Em2 || maps.em2.is_some()) {
                per_map.insert(kind.name(), report.stats(kind));
            }
        }
        let summary = Summary {
            plant,
            output: &args.output,
            mode: &mode,
            maps: per_map,
            unsettled: &report.unsettled,
            simulated_s_total: report.simulated_s_total,
            wall_s: report.wall_s,
        };
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print_table(&plant, &args.output, &report, &maps);
    }
    Ok(())
}

fn print_table(
    plant: &str,
    output: &Path,
    report: &GenerationReport,
    maps: &capsimo_qsmodel::MapSet,
) {
    println!("maps of {plant} -> {}", output.display());
    println!(
        "{:<11}{:>8}{:>9}{:>11}{:>12}{:>18}{:>13}{:>9}",
        "map",
        "points",
        "settled",
        "infeasible",
        "edge probes",
        "unsettled inside",
        "simulated s",
        "wall s"
    );
    for kind in MapKind::ALL {
        let absent = match kind {
            MapKind::Em1 if maps.em1.is_none() => Some("- (no EM1)"),
            MapKind::Trn if maps.trn.is_none() => Some("- (no gearbox)"),
            MapKind::Em2 if maps.em2.is_none() => Some("- (no EM2)"),
            _ => None,
        };
        if let Some(why) = absent {
            println!("{:<11}{:>8}", kind.name(), why);
            continue;
        }
        let s = report.stats(kind);
        println!(
            "{:<11}{:>8}{:>9}{:>11}{:>12}{:>18}{:>13.0}{:>9.2}",
            kind.name(),
            s.points,
            s.settled,
            s.infeasible,
            s.edge_probes,
            s.unsettled,
            s.simulated_s,
            s.wall_s
        );
    }
    println!(
        "total simulated {:.0} s, wall {:.2} s",
        report.simulated_s_total, report.wall_s
    );
    for u in &report.unsettled {
        println!(
            "unsettled inside the operating region: {} at {} (`{}` kept moving)",
            u.map, u.point, u.signal
        );
    }
}
