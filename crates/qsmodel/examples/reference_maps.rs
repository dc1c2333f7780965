//! Generates the default map set of a reference plant and prints the figures:
//! `cargo run --release -p capsimo-qsmodel --example reference_maps -- plants/compact-combined.toml [fixed_horizon_s]`.

use capsimo_plant::ReferencePlantFactory;
use capsimo_qsmodel::{GeneratorOptions, MapGenerator, MapGrids, MapKind, Mode, NoObserver, QsError};

fn main() -> Result<(), QsError> {
    let mut args = std::env::args().skip(1);
    let path = args.next().unwrap_or_else(|| "plants/compact-combined.toml".into());
    let mode = match args.next() {
        Some(h) => Mode::FixedHorizon { horizon_s: h.parse().map_err(|_| QsError::Config { key: "horizon".into(), message: h })? },
        None => Mode::Adaptive,
    };
    let factory = ReferencePlantFactory::from_file(std::path::Path::new(&path))?;
    let options = GeneratorOptions { mode, ..Default::default() };
    let (maps, report) = MapGenerator::new(&factory, MapGrids::default(), options)?.generate(&NoObserver)?;
    for k in MapKind::ALL {
        eprintln!("{:>10}: {:?}", k.name(), report.stats(k));
    }
    eprintln!("ratios {:?}", maps.info.ratios_rad_per_m);
    eprintln!("total simulated {:.0} s, wall {:.2} s, unsettled {}", report.simulated_s_total, report.wall_s, report.unsettled.len());
    for u in report.unsettled.iter() {
        eprintln!("  {} {} {}", u.map, u.signal, u.point);
    }
    let longest = report.points.iter().map(|p| p.duration_s).fold(0.0, f64::max);
    let settled = report.points.iter().filter(|p| p.status == capsimo_qsmodel::PointStatus::Settled);
    let longest_settled = settled.map(|p| p.duration_s).fold(0.0, f64::max);
    eprintln!("longest point {longest:.1} s, longest settled point {longest_settled:.1} s");
    maps.save(std::path::Path::new("/tmp/qs-ref-maps.h5"), Some(&report))?;
    Ok(())
}
