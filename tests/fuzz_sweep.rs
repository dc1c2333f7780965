//! The `study_file` fuzz target reaches the sweep expansion: a shipped sweep
//! study (one of its seeds) is expanded in full, a sweep over the variant
//! limit is refused from its list lengths before anything is built, and a
//! fuzzed plant path is never read.

#[path = "../fuzz/targets.rs"]
mod targets;

use std::path::Path;

use capsimo::Study;

fn parse(text: &str) -> Study {
    Study::parse(text, Path::new("fuzz-study.toml")).unwrap()
}

#[test]
fn the_study_target_expands_a_shipped_sweep() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/sizing.toml");
    let text = std::fs::read_to_string(path).unwrap();
    assert_eq!(
        targets::study_sweep(parse(&text)),
        Some(9),
        "3 x 3 variants"
    );
    // As the fuzzer calls it, from bytes.
    targets::study_file(text.as_bytes());
}

#[test]
fn the_study_target_refuses_a_grid_over_the_limit_before_building() {
    // Five keys of 100 values (10^10 variants), its plant at a path that
    // must not be read.
    let list = format!(
        "[{}]",
        (1..=100)
            .map(|i| format!("{i}.0"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let sweep: String = (1..=5)
        .map(|k| {
            let key = [
                "c1_fuel_per_kg",
                "c2_soc_window",
                "c3_engine_switch",
                "c4_gear_shift",
                "c5_terminal_soc",
            ][k - 1];
            format!("criterion.{key} = {list}\n")
        })
        .collect();
    let text = format!(
        "name = \"s\"\ncycle = \"nedc\"\n[[plant]]\nname = \"p\"\nfile = \"/dev/zero\"\n[[case]]\nname = \"c\"\nt0_c = 30.0\n[sweep]\n{sweep}"
    );
    let start = std::time::Instant::now();
    assert_eq!(targets::study_sweep(parse(&text)), None);
    assert!(
        start.elapsed().as_secs_f64() < 1.0,
        "refused before building"
    );
    // Within the limit and small: expanded, the plant read from the
    // target's own copy, not /dev/zero.
    let small = text
        .replacen(&list, "[1.0, 2.0]", 2)
        .replace(&list, "[1.0]");
    assert_eq!(targets::study_sweep(parse(&small)), Some(4));
}
