//! Hostile cycle sizes: refused with the limit named, without reading it all.

use std::path::Path;

use capsimo_plant::Cycle;
use capsimo_plant::cycle::{MAX_CYCLE_FILE_BYTES, MAX_CYCLE_SAMPLES};

#[test]
fn a_gigabyte_cycle_file_is_refused_before_it_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("huge.csv");
    // A sparse file: 1 GiB long, nothing written (reading it would take seconds and a gigabyte).
    let file = std::fs::File::create(&path).unwrap();
    std::io::Write::write_all(&mut &file, b"time_s,speed_mps\n0,0\n1,1\n").unwrap();
    file.set_len(1 << 30).unwrap();
    let start = std::time::Instant::now();
    let err = Cycle::from_csv_file(&path).unwrap_err().to_string();
    assert!(
        err.contains(&format!(
            "1073741824 bytes, over the limit of {MAX_CYCLE_FILE_BYTES} bytes for a driving cycle"
        )),
        "{err}"
    );
    assert!(
        start.elapsed().as_secs_f64() < 1.0,
        "took {:?}",
        start.elapsed()
    );
}

#[test]
fn a_cycle_at_the_size_limit_is_read() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("padded.csv");
    // Comment padding up to exactly the limit: accepted (the limit is inclusive).
    let mut text = String::from("0,0\n1,1\n#");
    text.push_str(&"x".repeat(MAX_CYCLE_FILE_BYTES as usize - text.len()));
    std::fs::write(&path, &text).unwrap();
    assert_eq!(Cycle::from_csv_file(&path).unwrap().len(), 2);
    text.push('x');
    std::fs::write(&path, &text).unwrap();
    let err = Cycle::from_csv_file(&path).unwrap_err().to_string();
    assert!(
        err.contains("67108865 bytes, over the limit of 67108864 bytes"),
        "{err}"
    );
}

#[test]
fn more_samples_than_the_limit_are_refused_at_the_first_one_over() {
    let mut text = String::with_capacity(12 * MAX_CYCLE_SAMPLES);
    for i in 0..=MAX_CYCLE_SAMPLES {
        text.push_str(&format!("{i},1\n"));
    }
    let err = Cycle::from_csv_str(&text, Path::new("long.csv"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains(&format!(
            "more than {MAX_CYCLE_SAMPLES} samples (line {}), over the limit of {MAX_CYCLE_SAMPLES} samples",
            MAX_CYCLE_SAMPLES + 1
        )),
        "{err}"
    );
    // One sample fewer is a (long) cycle.
    let last = text.trim_end().rfind('\n').unwrap();
    assert_eq!(
        Cycle::from_csv_str(&text[..last], Path::new("long.csv"))
            .unwrap()
            .len(),
        MAX_CYCLE_SAMPLES
    );
}

#[test]
fn a_short_cycle_spanning_years_is_refused_when_resampled() {
    // Found by the cycle fuzzer: two lines, 3.4 years apart, resampled at 1 s.
    let cycle = Cycle::from_csv_str("0,0\n105856319,0\n", Path::new("long.csv")).unwrap();
    let err = cycle.resample(1.0).unwrap_err().to_string();
    assert!(
        err.contains("105856319 s resampled at h = 1 s would be 105856319 samples")
            && err.contains(&format!("over the limit of {MAX_CYCLE_SAMPLES} samples")),
        "{err}"
    );
    let far = Cycle::from_csv_str("0,0\n1e300,0\n", Path::new("far.csv")).unwrap();
    assert!(far.resample(1.0).is_err());
}
