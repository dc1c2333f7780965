//! Cost of one QS-model evaluation (the DP inner loop) on analytic maps.

use capsimo_qsmodel::testing::AnalyticFactory;
use capsimo_qsmodel::{
    GeneratorOptions, MapGenerator, MapGrids, NoObserver, QsControl, QsModel, QsState, SampleDemand,
};
use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let factory = AnalyticFactory::default();
    let (maps, _) = MapGenerator::new(&factory, MapGrids::default(), GeneratorOptions::default())
        .and_then(|g| g.generate(&NoObserver))
        .expect("maps");
    let ice = maps.ice.clone();
    let qs = QsModel::new(&maps);
    c.bench_function("ice.eval", |b| {
        b.iter(|| ice.eval(black_box(233.0), black_box(61.0), black_box(71.0)))
    });
    let d = SampleDemand {
        v_mps: 13.7,
        f_veh_n: 900.0,
    };
    let x = QsState {
        coolant_temp_c: 63.0,
        soc: 0.47,
    };
    let u = QsControl {
        engine_on: true,
        gear: 3,
        tau_ice_nm: 40.0,
        f_em2_n: 120.0,
        ..Default::default()
    };
    c.bench_function("QsModel::evaluate", |b| {
        b.iter(|| qs.evaluate(black_box(&d), black_box(&x), black_box(&u)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
