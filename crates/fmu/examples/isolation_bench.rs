//! Plant steps per second of one FMU in this process and in an FMU host:
//!
//! ```text
//! capsimo export-fmu plants/compact-combined.toml -o /tmp/cc.fmu --plant-file /tmp/cc.toml
//! cargo run --release -p capsimo-fmu --example isolation_bench -- /tmp/cc.toml [steps] [rounds]
//! ```
//!
//! A step is `set_inputs` + `advance(0.1 s)` + `observe`, the calls map
//! generation makes. Runs alternate between the two (to even out machine
//! noise); the median of each is printed. The host is found as
//! [`capsimo_fmu::host::host_command`] says (e.g. `$CAPSIMO_FMU_HOST`, or
//! `target/release/capsimo` one folder up from this example).

use std::path::{Path, PathBuf};
use std::time::Instant;

use capsimo_fmu::FmuPlantFactory;
use capsimo_plant::{InitialState, Plant, PlantInputs};

fn steps_per_s(factory: &FmuPlantFactory, steps: usize) -> Result<f64, Box<dyn std::error::Error>> {
    let mut plant = factory.create_fmu()?;
    plant.reset(&InitialState {
        soc: 0.5,
        coolant_temp_c: 90.0,
        v_veh_mps: 10.0,
    })?;
    let start = Instant::now();
    let mut sum = 0.0;
    for k in 0..steps {
        let inputs = PlantInputs {
            v_dem_mps: 10.0 + 5.0 * ((k % 100) as f64 / 100.0),
            ..Default::default()
        };
        plant.set_inputs(&inputs)?;
        plant.advance(0.1)?;
        sum += plant.observe().fuel_flow_kg_s;
    }
    let rate = steps as f64 / start.elapsed().as_secs_f64();
    std::hint::black_box(sum);
    Ok(rate)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let file = PathBuf::from(
        args.next()
            .ok_or("usage: isolation_bench PLANT.toml [steps] [rounds]")?,
    );
    let steps: usize = args.next().map_or(Ok(20_000), |s| s.parse())?;
    let rounds: usize = args.next().map_or(Ok(5), |s| s.parse())?;
    let text = std::fs::read_to_string(&file)?;
    let with = |isolation: &str| -> Result<FmuPlantFactory, Box<dyn std::error::Error>> {
        let dir = file.parent().unwrap_or(Path::new("."));
        let path = dir.join(format!(".isolation-bench-{isolation}.toml"));
        let text = text.replacen("[info]", &format!("isolation = \"{isolation}\"\n[info]"), 1);
        std::fs::write(&path, text)?;
        let factory = FmuPlantFactory::from_file(&path);
        std::fs::remove_file(&path)?;
        Ok(factory?)
    };
    let (local, hosted) = (with("none")?, with("process")?);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for _ in 0..rounds {
        a.push(steps_per_s(&local, steps)?);
        b.push(steps_per_s(&hosted, steps)?);
    }
    let (a, b) = (median(a), median(b));
    println!(
        "{steps} steps x {rounds} rounds: in-process {a:.0} steps/s, isolated {b:.0} steps/s, ratio {:.2}x ({:.1} us more per step)",
        a / b,
        1e6 / b - 1e6 / a
    );
    Ok(())
}
