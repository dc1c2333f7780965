//! `capsimo sweep`: every variant of a study's `[sweep]`, resumable.

use std::path::PathBuf;
use std::process::ExitCode;

use capsimo_sweep::{Sweep, SweepObserver, SweepOptions, Variant, run_sweep};

/// Arguments of `capsimo sweep`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Study file with a [sweep] table, e.g. studies/sizing.toml.
    study: PathBuf,
    /// Output folder: sweep.csv, sweep.h5, plots/ and variants/ID/ (each variant's
    /// study, plant files, result.json and results.h5).
    #[arg(short, long, required_unless_present = "emit")]
    output: Option<PathBuf>,
    /// Variants run at once (default 1; each variant's DP uses every core).
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Redo every variant, also those a previous run finished.
    #[arg(long)]
    fresh: bool,
    /// Only write each variant's study and plant files into this folder
    /// (variants/ID/) and list them; run nothing.
    #[arg(long)]
    emit: Option<PathBuf>,
    /// Print one JSON object: {"variants": [{"id", "parameters", "cases", "error", …}], "skipped", "failed", "wall_s"}.
    #[arg(long)]
    json: bool,
    /// Map cache folder (default: .capsimo-cache beside the study file).
    #[arg(long)]
    cache_dir: Option<PathBuf>,
    /// No progress on stderr.
    #[arg(short, long)]
    quiet: bool,
}

/// Progress: one line per finished variant.
struct Progress {
    quiet: bool,
}

impl SweepObserver for Progress {
    fn variant_done(&self, v: &Variant, error: Option<&str>, done: usize, total: usize) {
        if self.quiet {
            return;
        }
        let values: Vec<String> = v
            .parameters
            .iter()
            .map(|(k, x)| format!("{k} = {x}"))
            .collect();
        match error {
            None => eprintln!(
                "[{done}/{total}] variant {} done: {}",
                v.id,
                values.join(", ")
            ),
            Some(e) => eprintln!(
                "[{done}/{total}] variant {} FAILED ({}): {e}",
                v.id,
                values.join(", ")
            ),
        }
    }
}

pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let stop = crate::interrupt::stop();
    if let Some(dir) = &args.emit {
        let sweep = Sweep::load_with_stop(&args.study, dir, &stop)?;
        for v in &sweep.variants {
            if stop.is_raised() {
                // The folders are written (complete); only the list is cut.
                return Err(capsimo::Error::Interrupted {
                    stage: "sweep listing",
                }
                .into());
            }
            let values: Vec<String> = v
                .parameters
                .iter()
                .map(|(k, x)| format!("{k} = {x}"))
                .collect();
            println!("{}\t{}", sweep.dir_of(v).display(), values.join(", "));
        }
        return Ok(ExitCode::SUCCESS);
    }
    let out = args
        .output
        .as_ref()
        .expect("clap requires --output without --emit");
    let sweep = Sweep::load_with_stop(&args.study, out, &stop)?;
    let options = SweepOptions {
        jobs: args.jobs,
        fresh: args.fresh,
        cache_dir: args.cache_dir.clone(),
        write_h5: true,
        stop,
    };
    let outcome = run_sweep(&sweep, &options, &Progress { quiet: args.quiet })?;
    // The table is written: a figure that cannot be drawn is a warning.
    let plots = capsimo_plots::write_sweep_plots(&sweep, &outcome.records, &out.join("plots"))
        .unwrap_or_else(|e| {
            eprintln!("warning: the sweep's plots: {e}");
            vec![]
        });
    if args.json {
        let summary = serde_json::json!({
            "variants": outcome.records,
            "skipped": outcome.skipped,
            "failed": outcome.failed,
            "wall_s": outcome.wall_s,
        });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "{} variants ({} run, {} skipped as finished, {} failed) in {:.1} s: {}",
            outcome.records.len(),
            outcome.records.len() - outcome.skipped,
            outcome.skipped,
            outcome.failed,
            outcome.wall_s,
            out.join("sweep.csv").display()
        );
        if !args.quiet {
            for p in plots {
                eprintln!("plot: {}", p.display());
            }
        }
    }
    Ok(if outcome.failed > 0 {
        eprintln!(
            "{} of {} variants failed: their errors are in result.json and the table's error column",
            outcome.failed,
            outcome.records.len()
        );
        ExitCode::from(crate::SOME_FAILED)
    } else {
        ExitCode::SUCCESS
    })
}
