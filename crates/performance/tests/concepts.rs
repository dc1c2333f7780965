//! The performance tests on the conventional and series reference plants
//! (issue 27): they run for a car without EM1 or battery and for one without
//! a gearbox (gears = 0), and the series car, its EM2 sized for it, meets the
//! combined car's acceleration, top speed and grade at 100 km/h.

use capsimo_performance::{PerformanceSpec, run_performance};
use capsimo_plant::reference::ReferencePlantFactory;

fn figures(file: &str) -> capsimo_performance::Performance {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../plants")
        .join(file);
    let f = ReferencePlantFactory::from_file(&path).unwrap();
    run_performance(&f, &PerformanceSpec::default(), 0.5).unwrap()
}

#[test]
fn the_series_car_meets_the_combined_cars_figures_and_the_conventional_car_runs() {
    let combined = figures("compact-combined.toml");
    let series = figures("compact-series.toml");
    let conventional = figures("compact-conventional.toml");
    let get = |p: &capsimo_performance::Performance, key: &str| p.value(key).unwrap();
    for key in ["accel_0_100_s", "accel_80_120_s"] {
        let (c, s) = (get(&combined, key), get(&series, key));
        eprintln!(
            "{key}: combined {c:.2}, series {s:.2}, conventional {:.2}",
            get(&conventional, key)
        );
        assert!(s <= c, "{key}: series {s:.2} s vs combined {c:.2} s");
    }
    for key in ["top_speed_kmh", "grade_pct_at_100kmh"] {
        let (c, s) = (get(&combined, key), get(&series, key));
        eprintln!(
            "{key}: combined {c:.2}, series {s:.2}, conventional {:.2}",
            get(&conventional, key)
        );
        assert!(s >= c, "{key}: series {s:.2} vs combined {c:.2}");
    }
    let key = "grade_pct_at_50kmh";
    eprintln!(
        "{key}: combined {:.2}, series {:.2}, conventional {:.2}",
        get(&combined, key),
        get(&series, key),
        get(&conventional, key)
    );
    // The conventional car: the engine alone, slower than the hybrids.
    assert!(get(&conventional, "accel_0_100_s") > get(&combined, "accel_0_100_s"));
    assert!(get(&conventional, "top_speed_kmh") > 150.0);
}
