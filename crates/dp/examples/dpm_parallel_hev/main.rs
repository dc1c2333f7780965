//! Solves the DPM parallel-HEV benchmark (`benchmarks/dpm-parallel-hev/PROBLEM.md`)
//! with capsimo-dp and prints fuel, final soc and solve time.
//!
//! ```text
//! cargo run --release -p capsimo-dp --example dpm_parallel_hev -- --nx 61 --nu 21 --boundary levelset [--json]
//! ```

mod model;

use std::process::ExitCode;
use std::time::Instant;

use capsimo_dp::{Boundary, ForwardMode, Point, Solver};
use clap::{Parser, ValueEnum};
use model::{CYCLE_CSV, Cycle, DpmHev};

#[derive(Debug, Clone, Copy, ValueEnum)]
enum BoundaryArg {
    /// Big penalty 1000 interpolated like a cost (DPM 'none').
    None,
    /// Boundary lines (DPM 'Line', fixed grid).
    Line,
    /// Level-set method.
    Levelset,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum ForwardArg {
    /// Re-optimise the control at the actual soc each stage.
    Reoptimize,
    /// Apply the stored policy of the nearest grid point.
    Policy,
}

/// The DPM parallel-HEV benchmark (JN1015 cycle).
#[derive(Debug, Parser)]
struct Args {
    /// Number of soc grid points on [0.4, 0.7].
    #[arg(long, default_value_t = 61)]
    nx: usize,
    /// Number of torque-split values on [-1, 1].
    #[arg(long, default_value_t = 21)]
    nu: usize,
    /// Final-state / infeasibility treatment.
    #[arg(long, value_enum, default_value_t = BoundaryArg::Levelset)]
    boundary: BoundaryArg,
    /// Forward-pass mode.
    #[arg(long, value_enum, default_value_t = ForwardArg::Reoptimize)]
    forward: ForwardArg,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Print one JSON object instead of text.
    #[arg(long)]
    json: bool,
}

fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let cycle = Cycle::parse(CYCLE_CSV)?;
    let dist = cycle.distance_m();
    let problem = DpmHev::new(cycle, args.nx, args.nu)?;
    let (boundary, name) = match args.boundary {
        BoundaryArg::None => (Boundary::Penalty { big: 1000.0 }, "none"),
        BoundaryArg::Line => (Boundary::Line, "line"),
        BoundaryArg::Levelset => (Boundary::LevelSet, "levelset"),
    };
    let forward = match args.forward {
        ForwardArg::Reoptimize => ForwardMode::Reoptimize,
        ForwardArg::Policy => ForwardMode::Policy,
    };
    let mut b = Solver::builder().boundary(boundary).forward(forward);
    if let Some(n) = args.threads {
        b = b.threads(n);
    }
    let solver = b.build()?;
    let t0 = Instant::now();
    let value = solver.backward(&problem)?;
    let traj = value.forward(&problem, &Point::new(vec![DpmHev::SOC0], vec![]))?;
    let solve_s = t0.elapsed().as_secs_f64();
    let fuel_kg: f64 = traj.stage_costs.iter().sum();
    let l_per_100km = fuel_kg / 750.0 * 1000.0 / (dist / 1000.0 / 100.0);
    let soc_final = traj.states.last().map_or(f64::NAN, |p| p.continuous[0]);
    let stats = value.stats();
    if args.json {
        let obj = serde_json::json!({
            "fuel_g": fuel_kg * 1000.0,
            "l_per_100km": l_per_100km,
            "soc_final": soc_final,
            "solve_s": solve_s,
            "backward_s": stats.seconds,
            "evaluations": stats.evaluations,
            "evals_per_s": stats.evaluations_per_second(),
            "nx": args.nx,
            "nu": args.nu,
            "boundary": name,
            "final_window_met": traj.final_violations.is_empty(),
        });
        println!("{obj}");
    } else {
        println!(
            "DPM parallel HEV, JN1015, {} x {}, boundary {name}",
            args.nx, args.nu
        );
        println!(
            "fuel        {:.3} g  ({l_per_100km:.4} L/100 km)",
            fuel_kg * 1000.0
        );
        println!(
            "final soc   {soc_final:.6}  (window [0.55, 0.56]{})",
            if traj.final_violations.is_empty() {
                ", met"
            } else {
                ", MISSED"
            }
        );
        println!(
            "solve time  {solve_s:.3} s  (backward {:.3} s, {:.1} M evaluations/s)",
            stats.seconds,
            stats.evaluations_per_second() / 1e6
        );
    }
    Ok(())
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
