//! A study with ten thousand cases (or plants) is refused when it is parsed,
//! naming the limit, before anything runs.

use std::path::Path;

use capsimo::Study;
use capsimo::study::{MAX_CASES, MAX_PLANTS};

fn study_text(plants: usize, cases: usize) -> String {
    let mut text = String::from("name = \"big\"\ncycle = \"nedc\"\n");
    for p in 0..plants {
        text.push_str(&format!("[[plant]]\nname = \"p{p}\"\nfile = \"p.toml\"\n"));
    }
    for c in 0..cases {
        text.push_str(&format!("[[case]]\nname = \"c{c}\"\nt0_c = 20.0\n"));
    }
    text
}

#[test]
fn ten_thousand_cases_are_refused_when_parsed() {
    let start = std::time::Instant::now();
    let err = Study::parse(&study_text(1, 10_000), Path::new("big.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("big.toml")
            && err.contains("10000 [[case]] tables")
            && err.contains(&format!(
                "at most {MAX_CASES} cases (the limit on cases per study)"
            )),
        "{err}"
    );
    assert!(
        start.elapsed().as_secs_f64() < 10.0,
        "took {:?}",
        start.elapsed()
    );
    // At the limit the study is valid.
    Study::parse(&study_text(1, MAX_CASES), Path::new("big.toml")).unwrap();
}

#[test]
fn more_plants_than_the_limit_are_refused_when_parsed() {
    let err = Study::parse(&study_text(MAX_PLANTS + 1, 1), Path::new("wide.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains(&format!("{} [[plant]] tables", MAX_PLANTS + 1))
            && err.contains(&format!("at most {MAX_PLANTS} plants")),
        "{err}"
    );
}
