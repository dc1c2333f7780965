//! The runner's shared backward pass (cases of a plant that differ only in
//! their start share one value function) gives, bit for bit, what each
//! case gives solved alone in a study of its own.
//!
//! Two plants (one plant file; the second starts at another soc, its own
//! `criterion`), four cases: cold and hot (t0 only), and both again with
//! another engine-switch weight. So each plant has two groups of two, and
//! a case handed another group's or another plant's value function shows.

mod support;
use support::solved;

use std::path::{Path, PathBuf};

use capsimo::{QuietRun, RunOptions, Study, run_study};

/// Coarse map grids (their own cache entries) and a coarse DP: this test
/// is about which value function a case gets, not the optimum.
const SETTINGS: &str = concat!(
    r#"
[criterion]
c1_fuel_per_kg = 1000.0
c2_soc_window = 1.0e4
c3_engine_switch = 1.0
c4_gear_shift = 0.2
c5_terminal_soc = 1.0e5
soc_min = 0.4
soc_max = 0.6
soc0 = 0.5
final_soc_tolerance = 0.005

"#,
    include_str!("data/small-dp-maps.toml")
);

/// The plants: the mild reference plant twice, the second starting at
/// soc 0.54 (a node of the soc grid), so its passes are its own.
fn plants(mild: &Path) -> [String; 2] {
    let file = mild.display();
    [
        format!("[[plant]]\nname = \"mild\"\nfile = \"{file}\"\n"),
        format!(
            "[[plant]]\nname = \"mild-high\"\nfile = \"{file}\"\ncriterion = {{ soc0 = 0.54 }}\n"
        ),
    ]
}

/// The cases: (name, t0 °C, own keys).
const CASES: [(&str, f64, &str); 4] = [
    ("cold", 30.0, ""),
    ("hot", 90.0, ""),
    ("cold-free", 30.0, "c3_engine_switch = 0.0\n"),
    ("hot-free", 90.0, "c3_engine_switch = 0.0\n"),
];

/// A study of `plants` and `cases` on the first 240 s of JP 10-15, in
/// `dir` as `name.toml`.
fn study(dir: &Path, name: &str, plants: &[&String], cases: &[(&str, f64, &str)]) -> Study {
    let mut text = format!("name = \"{name}\"\ncycle = \"short.csv\"\nstep_s = 1.0\n");
    for p in plants {
        text.push_str(p);
    }
    text.push_str(SETTINGS);
    for (case, t0, keys) in cases {
        text.push_str(&format!(
            "\n[[case]]\nname = \"{case}\"\nt0_c = {t0:?}\n{keys}"
        ));
    }
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    Study::load(&path).unwrap()
}

#[test]
fn cases_sharing_a_backward_pass_equal_their_separate_solves_bit_for_bit() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let jp = std::fs::read_to_string(root.join("cycles/jp_10_15.csv")).unwrap();
    let short: Vec<&str> = jp.lines().take(241).collect();
    std::fs::write(dir.path().join("short.csv"), short.join("\n") + "\n").unwrap();
    let plants = plants(&root.join("plants/compact-mild.toml"));
    let options = RunOptions {
        // The map cache shared by the test suite (keyed like the real cache).
        cache_dir: Some(PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("map-cache")),
        // Every case solved, or an error: the cases' indices stay the study's.
        strict: true,
        ..Default::default()
    };
    let all: Vec<&String> = plants.iter().collect();
    let shared = run_study(
        &study(dir.path(), "shared", &all, &CASES),
        &options,
        &QuietRun,
    )
    .unwrap();
    for (p, plant) in plants.iter().enumerate() {
        for (c, case) in CASES.iter().enumerate() {
            let name = format!("alone-{p}-{c}");
            let alone = study(dir.path(), &name, &[plant], &[*case]);
            let alone = run_study(&alone, &options, &QuietRun).unwrap();
            let (a, b) = (&shared.cases[p * CASES.len() + c], &alone.cases[0]);
            assert_eq!((&a.plant, &a.case), (&b.plant, &b.case));
            assert!(b.dp_backward_from.is_none());
            assert!(
                solved(a) == solved(b),
                "{}/{}: the shared pass gives another result than a solve of its own (fuel {} g against {} g, cost {} against {})",
                a.plant,
                a.case,
                a.fuel_g,
                b.fuel_g,
                a.cost,
                b.cost
            );
        }
    }
    // And the passes were shared: the second case of each group names the
    // first (so the equality above is not that of separate solves).
    let labels: Vec<(&str, &str, Option<&str>)> = shared
        .cases
        .iter()
        .map(|c| {
            (
                c.plant.as_str(),
                c.case.as_str(),
                c.dp_backward_from.as_deref(),
            )
        })
        .collect();
    let mut expected = Vec::new();
    for plant in ["mild", "mild-high"] {
        expected.extend([
            (plant, "cold", None),
            (plant, "hot", Some("cold")),
            (plant, "cold-free", None),
            (plant, "hot-free", Some("cold-free")),
        ]);
    }
    assert_eq!(labels, expected);
    // The groups differ: a case given another group's value function would
    // change (the test can tell).
    let fuel = |p: usize, c: usize| shared.cases[p * CASES.len() + c].fuel_g;
    assert_ne!(
        fuel(0, 0).to_bits(),
        fuel(0, 2).to_bits(),
        "cold against cold-free"
    );
    assert_ne!(
        fuel(0, 1).to_bits(),
        fuel(0, 3).to_bits(),
        "hot against hot-free"
    );
    assert_ne!(
        fuel(0, 1).to_bits(),
        fuel(1, 1).to_bits(),
        "mild against mild-high"
    );
}
