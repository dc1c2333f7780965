//! The conventional car's optimum replayed in its dynamic plant agrees with
//! the QS model's prediction within 3 % (issue 27 acceptance), on
//! `studies/concepts.toml`'s own settings and maps: NEDC, whose idling,
//! lugging and warm-up made it the worst of the four cycles.

use capsimo::{QuietRun, RunOptions, Study, run_study};

#[test]
fn the_conventional_cars_replay_their_nedc_optimum_within_3_percent() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut study = Study::load(&root.join("studies/concepts.toml")).unwrap();
    let f = &mut study.file;
    f.plants.retain(|p| p.name.starts_with("conventional"));
    f.cases.retain(|c| c.name == "nedc");
    f.requirements = None;
    f.performance = None;
    f.cost = None;
    f.tco = None;
    let dir = tempfile::tempdir().unwrap();
    let options = RunOptions {
        cache_dir: Some(dir.path().to_path_buf()),
        no_cache: true,
        ..Default::default()
    };
    let r = run_study(&study, &options, &QuietRun).unwrap();
    assert_eq!(r.cases.len(), 2);
    for c in &r.cases {
        let d = c.verify.corrected_discrepancy_pct;
        eprintln!(
            "{} / {}: optimum {:.1} g, replay {:.1} g, {d:+.2} %",
            c.plant, c.case, c.fuel_g, c.verify.fuel_g
        );
        assert!(d.abs() < 3.0, "{} / {}: replay {d:+.2} %", c.plant, c.case);
    }
}
