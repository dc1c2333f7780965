//! One NEDC simulation of each reference plant with its own controller.
use capsimo_plant::{Cycle, InitialState, ReferencePlant, SimulateOptions, simulate_cycle};
use criterion::{Criterion, criterion_group, criterion_main};

fn nedc(c: &mut Criterion) {
    let cycle = Cycle::shipped("nedc").expect("shipped cycle");
    let mut group = c.benchmark_group("nedc");
    group.sample_size(20);
    for kind in ["combined", "mild"] {
        let path = format!(
            "{}/../../plants/compact-{kind}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let mut plant = ReferencePlant::from_file(path.as_ref()).expect("plant file");
        let init = InitialState {
            soc: 0.5,
            coolant_temp_c: 30.0,
            v_veh_mps: 0.0,
        };
        group.bench_function(kind, |b| {
            b.iter(|| {
                simulate_cycle(&mut plant, &cycle, &init, &SimulateOptions::default())
                    .expect("simulation")
            })
        });
    }
    group.finish();
}

criterion_group!(benches, nedc);
criterion_main!(benches);
