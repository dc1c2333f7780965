//! Generates the default map set of a reference plant and prints the figures:
//! `cargo run --release -p capsimo-qsmodel --example reference_maps -- plants/compact-combined.toml [fixed_horizon_s]`.

use capsimo_plant::ReferencePlantFactory;
use capsimo_qsmodel::{
    GeneratorOptions, MapGenerator, MapGrids, MapKind, Mode, NoObserver, QsError,
};

fn main() -> Result<(), QsError> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .unwrap_or_else(|| "plants/compact-combined.toml".into());
    let mode = match args.next() {
        Some(h) => Mode::FixedHorizon {
            horizon_s: h.parse().map_err(|_| QsError::Config {
                key: "horizon".into(),
                message: h,
            })?,
        },
        None => Mode::Adaptive,
    };
    let factory = ReferencePlantFactory::from_file(std::path::Path::new(&path))?;
    let options = GeneratorOptions {
        mode,
        ..Default::default()
    };
    let (maps, report) =
        MapGenerator::new(&factory, MapGrids::default(), options)?.generate(&NoObserver)?;
    for k in MapKind::ALL {
        eprintln!("{:>10}: {:?}", k.name(), report.stats(k));
    }
    eprintln!("ratios {:?}", maps.info.ratios_rad_per_m);
    eprintln!(
        "total simulated {:.0} s, wall {:.2} s, unsettled {}",
        report.simulated_s_total,
        report.wall_s,
        report.unsettled.len()
    );
    for u in report.unsettled.iter() {
        eprintln!("  {} {} {}", u.map, u.signal, u.point);
    }
    let longest = report
        .points
        .iter()
        .map(|p| p.duration_s)
        .fold(0.0, f64::max);
    let settled = report
        .points
        .iter()
        .filter(|p| p.status == capsimo_qsmodel::PointStatus::Settled);
    let mut d: Vec<f64> = settled.map(|p| p.duration_s).collect();
    d.sort_by(f64::total_cmp);
    let q = |f: f64| {
        d.get(((d.len() as f64 - 1.0) * f) as usize)
            .copied()
            .unwrap_or(0.0)
    };
    eprintln!(
        "longest point {longest:.1} s; settled points: median {:.1} s, 95 % {:.1} s, 99 % {:.1} s",
        q(0.5),
        q(0.95),
        q(0.99)
    );
    maps.save(std::path::Path::new("/tmp/qs-ref-maps.h5"), Some(&report))?;
    Ok(())
}
