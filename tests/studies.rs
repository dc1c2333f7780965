//! Every shipped study file is valid.

use capsimo::Study;

#[test]
fn shipped_studies_load_and_validate() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let study = Study::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            assert!(!study.file.cases.is_empty());
            study.baseline().unwrap();
            n += 1;
        }
    }
    assert!(n >= 3, "table1, wltc, downsized");
}
