//! Criterion benches of the backward recursion, reported as state-control
//! evaluations per second ("elements/s" = transitions pushed by the problem).
//!
//! ```text
//! cargo bench -p capsimo-dp --features bench --bench recursion -- --warm-up-time 1 --measurement-time 3
//! ```

use capsimo_dp::{Boundary, Problem, Solver};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};

mod support;
use support::hev4d::Hev4d;
#[path = "../examples/dpm_parallel_hev/model.rs"]
mod model;

fn bench_problem<P: Problem>(c: &mut Criterion, group: &str, name: &str, p: &P, samples: usize) {
    let mut g = c.benchmark_group(group);
    g.sample_size(samples);
    for (label, threads) in [("1 thread", 1), ("2 threads", 2)] {
        let solver = Solver::builder()
            .boundary(Boundary::LevelSet)
            .threads(threads)
            .build()
            .expect("settings");
        let evals = solver.backward(p).expect("solvable").stats().evaluations;
        g.throughput(Throughput::Elements(evals));
        g.bench_function(format!("{name}/{label}"), |b| {
            b.iter(|| solver.backward(p).expect("solvable"))
        });
    }
    g.finish();
}

fn dpm(c: &mut Criterion) {
    for (nx, nu, samples) in [(61, 21, 20), (201, 51, 10), (801, 201, 10)] {
        let cycle = model::Cycle::parse(model::CYCLE_CSV).expect("cycle");
        let p = model::DpmHev::new(cycle, nx, nu).expect("grid");
        bench_problem(c, "dpm_parallel_hev", &format!("{nx}x{nu}"), &p, samples);
    }
}

fn hev4d(c: &mut Criterion) {
    // soc 41 x T 8 x gear 7 x on 2 = 4592 states, 3*9*28*36 = 27216 nominal
    // controls of which ~5000 are admissible per state, 2 stages.
    let p = Hev4d::new(8, 41, 28, 36, 2).expect("grid");
    bench_problem(
        c,
        "synthetic_hev4d",
        &format!("{}states", p.state_space().num_states().unwrap_or(0)),
        &p,
        10,
    );
}

criterion_group!(benches, dpm, hev4d);
criterion_main!(benches);
