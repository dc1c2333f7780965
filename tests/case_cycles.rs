//! Cases on several cycles: a case names its own cycle, each plant's maps
//! are made once and its demand once per cycle, each case runs on its own
//! cycle (bit for bit as in a study of that cycle alone), backward passes
//! are shared only on one cycle, and normalisation is per cycle.
//!
//! Two plants (the mild reference plant, the second starting at another
//! soc), two cycles (the first 240 s of JP 10-15, the study's, and the first
//! 200 s of HWFET), coarse maps and a coarse DP.

mod support;
use support::solved;

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use capsimo::results::{CaseResult, StudyResults, report};
use capsimo::{RunObserver, RunOptions, Study, run_study};

/// Coarse map grids (the cache entries of tests/shared_pass.rs) and DP.
const SETTINGS: &str = concat!(
    r#"
[criterion]
c3_engine_switch = 1.0
c4_gear_shift = 0.2
soc_min = 0.4
soc_max = 0.6
final_soc_tolerance = 0.005

"#,
    include_str!("data/small-dp-maps.toml")
);

/// The cases: study cycle for `a-cold`; HWFET for the others, `b-hot`
/// differing from `b-cold` only in its start, `b-own` with a criterion and
/// baseline of its own.
const CASES: &str = r#"
[[case]]
name = "a-cold"
t0_c = 30.0

[[case]]
name = "b-cold"
t0_c = 30.0
cycle = "hwfet-start.csv"

[[case]]
name = "b-hot"
t0_c = 90.0
cycle = "hwfet-start.csv"

[[case]]
name = "b-own"
t0_c = 30.0
cycle = "hwfet-start.csv"
baseline = "mild-high/b-cold"
c3_engine_switch = 0.0
"#;

/// Records every stage the run reports.
#[derive(Default)]
struct Stages(Mutex<Vec<(String, String)>>);

impl RunObserver for Stages {
    fn stage(&self, stage: &str, what: &str) {
        self.0
            .lock()
            .unwrap()
            .push((stage.to_string(), what.to_string()));
    }
}

impl Stages {
    fn count(&self, stage: &str, what: &str) -> usize {
        let seen = self.0.lock().unwrap();
        seen.iter().filter(|(s, w)| s == stage && w == what).count()
    }
}

/// The first `seconds` s of shipped cycle `name` as `file` in `dir`.
fn cut(root: &Path, dir: &Path, name: &str, seconds: usize, file: &str) {
    let text = std::fs::read_to_string(root.join(format!("cycles/{name}.csv"))).unwrap();
    let lines: Vec<&str> = text.lines().take(seconds + 2).collect();
    std::fs::write(dir.join(file), lines.join("\n") + "\n").unwrap();
}

/// A study `name` in `dir` of the two plants on `cycle` with `cases`.
fn study_text(mild: &Path, name: &str, cycle: &str, cases: &str) -> String {
    let file = mild.display();
    format!(
        "name = \"{name}\"\ncycle = \"{cycle}\"\nstep_s = 1.0\nbaseline = \"mild/a-cold\"\n\
         [[plant]]\nname = \"mild\"\nfile = \"{file}\"\n\
         [[plant]]\nname = \"mild-high\"\nfile = \"{file}\"\ncriterion = {{ soc0 = 0.54 }}\n\
         {SETTINGS}{cases}"
    )
}

fn load(dir: &Path, name: &str, text: &str) -> Study {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    Study::load(&path).unwrap()
}

fn options() -> RunOptions {
    RunOptions {
        // The map cache shared by the test suite (keyed like the real cache).
        cache_dir: Some(PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("map-cache")),
        strict: true,
        ..Default::default()
    }
}

fn case<'a>(r: &'a StudyResults, plant: &str, case: &str) -> &'a CaseResult {
    r.case(plant, case)
        .unwrap_or_else(|| panic!("no {plant}/{case}"))
}

#[test]
fn cases_on_two_cycles_share_maps_run_on_their_cycle_and_normalise_per_cycle() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    cut(root, dir.path(), "jp_10_15", 240, "jp-start.csv");
    cut(root, dir.path(), "hwfet", 200, "hwfet-start.csv");
    let mild = root.join("plants/compact-mild.toml");
    let text = study_text(&mild, "two", "jp-start.csv", CASES);
    let stages = Stages::default();
    let r = run_study(&load(dir.path(), "two", &text), &options(), &stages).unwrap();

    // Each cycle once, and each case on its own.
    let names: Vec<&str> = r.cycles.iter().map(|c| c.name()).collect();
    assert_eq!(names, ["jp-start", "hwfet-start"]);
    assert_eq!(
        r.case_cycles,
        ["jp-start", "hwfet-start", "hwfet-start", "hwfet-start"]
    );
    for c in &r.cases {
        let on = if c.case == "a-cold" {
            "jp-start"
        } else {
            "hwfet-start"
        };
        assert_eq!(c.cycle, on, "{}/{}", c.plant, c.case);
        assert_eq!(c.trajectory.len() + 1, r.cycle_named(on).unwrap().len());
    }
    // Per plant: the maps once, a demand per cycle.
    for plant in ["mild", "mild-high"] {
        assert_eq!(stages.count("maps", plant), 1, "{plant}: maps once");
        for cycle in ["jp-start", "hwfet-start"] {
            let what = format!("{plant} / {cycle}");
            assert_eq!(stages.count("demand", &what), 1, "{what}: one demand");
        }
        let p = r.plant(plant).unwrap();
        let on: Vec<&str> = p.demands.iter().map(|d| d.cycle.as_str()).collect();
        assert_eq!(on, ["jp-start", "hwfet-start"]);
        assert_eq!(p.demands[1].demand.len(), 200);
    }
    // Backward passes are shared on one cycle only.
    let from = |p: &str, c: &str| case(&r, p, c).dp_backward_from.as_deref();
    for plant in ["mild", "mild-high"] {
        assert_eq!(from(plant, "a-cold"), None);
        assert_eq!(from(plant, "b-cold"), None, "same criterion, other cycle");
        assert_eq!(from(plant, "b-hot"), Some("b-cold"));
        assert_eq!(from(plant, "b-own"), None);
    }
    // Normalised per cycle: to the baseline plant's first case on the
    // case's cycle; `b-own` to its own baseline.
    let fuel = |p: &str, c: &str| case(&r, p, c).fuel_g;
    let norm = |p: &str, c: &str| case(&r, p, c).normalized;
    assert_eq!(norm("mild", "a-cold"), 1.0);
    assert_eq!(
        norm("mild-high", "a-cold"),
        fuel("mild-high", "a-cold") / fuel("mild", "a-cold")
    );
    for c in ["b-cold", "b-hot"] {
        let expected = fuel("mild-high", c) / fuel("mild", "b-cold");
        assert_eq!(norm("mild-high", c).to_bits(), expected.to_bits(), "{c}");
        let across = fuel("mild-high", c) / fuel("mild", "a-cold");
        assert_ne!(norm("mild-high", c).to_bits(), across.to_bits(), "{c}");
    }
    assert_eq!(norm("mild", "b-cold"), 1.0);
    for p in ["mild", "mild-high"] {
        let expected = fuel(p, "b-own") / fuel("mild-high", "b-cold");
        assert_eq!(norm(p, "b-own").to_bits(), expected.to_bits(), "{p}/b-own");
    }

    // A case on HWFET gives what a study of HWFET alone gives.
    let alone_cases = "\n[[case]]\nname = \"b-cold\"\nt0_c = 30.0\n";
    let alone = study_text(&mild, "alone", "hwfet-start.csv", alone_cases)
        .replace("mild/a-cold", "mild/b-cold");
    let alone = run_study(
        &load(dir.path(), "alone", &alone),
        &options(),
        &Stages::default(),
    )
    .unwrap();
    for plant in ["mild", "mild-high"] {
        assert!(
            solved(case(&r, plant, "b-cold")) == solved(case(&alone, plant, "b-cold")),
            "{plant}/b-cold differs from its study alone on its cycle"
        );
    }
    assert_ne!(
        fuel("mild", "a-cold").to_bits(),
        fuel("mild", "b-cold").to_bits()
    );

    written_and_reported(dir.path(), &r);
    // Had the baseline plant's case on HWFET failed, the report names it
    // for the cases normalised to it, and only those.
    let mut failed = r.clone();
    failed
        .cases
        .retain(|c| (c.plant.as_str(), c.case.as_str()) != ("mild", "b-cold"));
    failed.failures.push(capsimo::results::Failure {
        plant: "mild".into(),
        case: Some("b-cold".into()),
        stage: "dp".into(),
        message: "infeasible".into(),
    });
    let table = report::table1(&failed);
    assert!(
        table.contains(
            "(not normalised: the baseline mild / b-cold failed, for cases b-cold, b-hot)\n"
        ),
        "{table}"
    );
    assert_eq!(table.matches("not normalised").count(), 1, "{table}");
}

/// The results file of `r` holds each case's cycle, every cycle and
/// demand; `--json` and the text report carry them.
fn written_and_reported(dir: &Path, r: &StudyResults) {
    // The results file holds each case's cycle, every cycle and demand.
    let path = dir.join("two.h5");
    capsimo::results::write_hdf5(r, &path).unwrap();
    let back = capsimo::results::read_hdf5(&path).unwrap();
    assert_eq!(back.cycles, r.cycles);
    assert_eq!(back.case_cycles, r.case_cycles);
    for (a, b) in r.plants.iter().zip(&back.plants) {
        assert_eq!(a.demands, b.demands);
    }
    let cycles: Vec<&str> = back.cases.iter().map(|c| c.cycle.as_str()).collect();
    let written: Vec<&str> = r.cases.iter().map(|c| c.cycle.as_str()).collect();
    assert_eq!(cycles, written);
    assert_eq!(report::summary_json(&back), report::summary_json(r));
    assert_eq!(report::table1(&back), report::table1(r));
    // --json: each case's cycle, the list of cycles.
    let json = report::summary_json(r);
    assert_eq!(json["cycle"], "jp-start");
    assert_eq!(
        json["cycles"],
        serde_json::json!(["jp-start", "hwfet-start"])
    );
    assert_eq!(json["cases"][1]["cycle"], "hwfet-start");
    assert_eq!(json["plants"][0]["demands"][1]["cycle"], "hwfet-start");
    // The text report shows each case's cycle.
    let table = report::table1(r);
    assert!(
        table.lines().nth(1).is_some_and(|l| l.starts_with("cycle")
            && l.contains("jp-start")
            && l.contains("hwfet-start")),
        "{table}"
    );
}

#[test]
fn the_memory_check_sizes_the_dp_for_the_longest_cycle_before_any_simulation() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    cut(root, dir.path(), "jp_10_15", 240, "jp-start.csv");
    let mild = root.join("plants/compact-mild.toml");
    let cases = "\n[[case]]\nname = \"a-cold\"\nt0_c = 30.0\n\
                 [[case]]\nname = \"long\"\nt0_c = 30.0\ncycle = \"wltc_3b\"\n";
    let text = study_text(&mild, "long", "jp-start.csv", cases);
    let study = load(dir.path(), "long", &text);
    let bytes = |samples| {
        capsimo::check_memory(&study, samples, 6, true)
            .unwrap()
            .memory
            .bytes
    };
    // A limit between the short cycle's DP and the long one's.
    let limit_gib = (bytes(240) + bytes(1800)) as f64 / 2.0 / f64::from(1u32 << 30);
    let text = text.replace(
        "[dp]\n",
        &format!("[dp]\nmemory_limit_gib = {limit_gib:?}\n"),
    );
    let study = load(dir.path(), "long", &text);
    let stages = Stages::default();
    let e = run_study(&study, &options(), &stages).unwrap_err();
    assert!(
        matches!(
            e,
            capsimo::Error::Dp(capsimo::dp::DpError::MemoryLimit { .. })
        ),
        "{e}"
    );
    assert!(stages.0.lock().unwrap().is_empty(), "nothing ran");
}
