//! Hostile sizes of FMU archives and model descriptions: each is refused with
//! the limit named, within bounded memory and time.

use std::io::Write;
use std::path::Path;

use capsimo_fmu::md::{
    MAX_MODEL_DESCRIPTION_BYTES, MAX_VARIABLES, MAX_XML_NODES, ModelDescription,
};
use capsimo_fmu::unzip::{Limits, MAX_ENTRIES, MAX_ENTRY_BYTES, unpack, unpack_with};
use zip::write::SimpleFileOptions;

const MD: &str = r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{1}">
  <CoSimulation modelIdentifier="m"/>
  <ModelVariables>
    <ScalarVariable name="x" valueReference="0" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>"#;

fn binary() -> String {
    let (platform, suffix) = capsimo_fmu::unzip::PLATFORM;
    format!("binaries/{platform}/m{suffix}")
}

/// Writes an FMU with `MD`, a dummy binary and `extra` (name, bytes) entries.
fn write_fmu(path: &Path, md: &[u8], extra: &[(String, Vec<u8>)]) {
    let mut zip = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    let deflated =
        SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
    zip.start_file("modelDescription.xml", deflated).unwrap();
    zip.write_all(md).unwrap();
    zip.start_file(binary(), deflated).unwrap();
    zip.write_all(b"not a library").unwrap();
    for (name, bytes) in extra {
        zip.start_file(name.as_str(), deflated).unwrap();
        zip.write_all(bytes).unwrap();
    }
    zip.finish().unwrap();
}

/// Rewrites every declared uncompressed size of `entry` (local header and
/// central directory) to 1 byte: the archive lies about its size.
fn lie_about_size(path: &Path, entry: &str) {
    let mut bytes = std::fs::read(path).unwrap();
    let name = entry.as_bytes();
    for (signature, name_at, size_at) in [(b"PK\x03\x04", 30, 22), (b"PK\x01\x02", 46, 24)] {
        let starts: Vec<usize> = bytes
            .windows(4)
            .enumerate()
            .filter(|(_, w)| w == signature)
            .map(|(i, _)| i)
            .collect();
        for at in starts {
            if bytes.get(at + name_at..at + name_at + name.len()) == Some(name) {
                bytes[at + size_at..at + size_at + 4].copy_from_slice(&1_u32.to_le_bytes());
            }
        }
    }
    std::fs::write(path, bytes).unwrap();
}

#[test]
fn a_zip_bomb_entry_is_refused_by_its_declared_size() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = dir.path().join("bomb.fmu");
    // 600 MiB of zeros deflate to about 600 kB; the declared size is refused
    // before anything is written.
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&fmu).unwrap());
    let opts = SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .large_file(true);
    zip.start_file("modelDescription.xml", opts).unwrap();
    zip.write_all(MD.as_bytes()).unwrap();
    zip.start_file(binary(), opts).unwrap();
    zip.write_all(b"x").unwrap();
    zip.start_file("resources/bomb.bin", opts).unwrap();
    let zeros = vec![0_u8; 1 << 20];
    for _ in 0..600 {
        zip.write_all(&zeros).unwrap();
    }
    zip.finish().unwrap();
    assert!(std::fs::metadata(&fmu).unwrap().len() < 4 << 20);
    let into = dir.path().join("out");
    std::fs::create_dir(&into).unwrap();
    let err = unpack(&fmu, &into).unwrap_err().to_string();
    assert!(
        err.contains(&format!(
            "`resources/bomb.bin` goes over the limit of {MAX_ENTRY_BYTES} bytes per entry"
        )),
        "{err}"
    );
    assert!(!into.join("resources/bomb.bin").exists());
}

#[test]
fn an_entry_that_lies_about_its_size_is_stopped_at_the_limit() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = dir.path().join("liar.fmu");
    write_fmu(
        &fmu,
        MD.as_bytes(),
        &[("resources/big.bin".into(), vec![7; 1 << 20])],
    );
    lie_about_size(&fmu, "resources/big.bin");
    let into = dir.path().join("out");
    std::fs::create_dir(&into).unwrap();
    let limits = Limits {
        entry_bytes: 64 << 10,
        ..Limits::DEFAULT
    };
    let err = unpack_with(&fmu, &into, &limits).unwrap_err().to_string();
    assert!(
        err.contains("`resources/big.bin` goes over the limit of 65536 bytes per entry"),
        "{err}"
    );
    // At most the limit (+1 byte) was written.
    let written = std::fs::metadata(into.join("resources/big.bin"))
        .unwrap()
        .len();
    assert!(written <= 65537, "{written} bytes written");
}

#[test]
fn the_total_of_all_entries_is_limited() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = dir.path().join("many.fmu");
    let parts: Vec<(String, Vec<u8>)> = (0..3)
        .map(|i| (format!("resources/part{i}.bin"), vec![1; 40 << 10]))
        .collect();
    write_fmu(&fmu, MD.as_bytes(), &parts);
    let into = dir.path().join("out");
    std::fs::create_dir(&into).unwrap();
    let limits = Limits {
        entry_bytes: 64 << 10,
        total_bytes: 100 << 10,
        ..Limits::DEFAULT
    };
    let err = unpack_with(&fmu, &into, &limits).unwrap_err().to_string();
    assert!(
        err.contains("`resources/part2.bin` goes over the limit of 102400 bytes in total"),
        "{err}"
    );
    // The same archive within the default limits unpacks.
    let ok = dir.path().join("ok");
    std::fs::create_dir(&ok).unwrap();
    assert_eq!(unpack(&fmu, &ok).unwrap().binary, binary());
    assert_eq!(
        std::fs::metadata(ok.join("resources/part2.bin"))
            .unwrap()
            .len(),
        40 << 10
    );
}

#[test]
fn too_many_entries_are_refused_before_unpacking() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = dir.path().join("entries.fmu");
    let parts: Vec<(String, Vec<u8>)> = (0..MAX_ENTRIES)
        .map(|i| (format!("resources/{i}"), Vec::new()))
        .collect();
    write_fmu(&fmu, MD.as_bytes(), &parts);
    let into = dir.path().join("out");
    std::fs::create_dir(&into).unwrap();
    let err = unpack(&fmu, &into).unwrap_err().to_string();
    assert!(
        err.contains(&format!("over the limit of {MAX_ENTRIES} entries")),
        "{err}"
    );
    assert_eq!(std::fs::read_dir(&into).unwrap().count(), 0);
}

#[test]
fn entries_outside_the_folder_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = dir.path().join("escape.fmu");
    write_fmu(
        &fmu,
        MD.as_bytes(),
        &[("../escaped.txt".into(), b"x".to_vec())],
    );
    let into = dir.path().join("out");
    std::fs::create_dir(&into).unwrap();
    let err = unpack(&fmu, &into).unwrap_err().to_string();
    assert!(
        err.contains("`../escaped.txt` would be unpacked outside"),
        "{err}"
    );
    assert!(!dir.path().join("escaped.txt").exists());
}

/// `n` variables, `<ScalarVariable name="vI" valueReference="I"><Real/></ScalarVariable>`.
fn md_with_variables(n: usize) -> String {
    let mut xml = String::from(
        r#"<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{1}"><CoSimulation modelIdentifier="m"/><ModelVariables>"#,
    );
    for i in 0..n {
        xml.push_str(&format!(
            r#"<ScalarVariable name="v{i}" valueReference="{i}"><Real/></ScalarVariable>"#
        ));
    }
    xml + "</ModelVariables></fmiModelDescription>"
}

#[test]
fn a_million_variables_are_refused_by_size() {
    let xml = md_with_variables(1_000_000);
    assert!(xml.len() as u64 > MAX_MODEL_DESCRIPTION_BYTES);
    let err = ModelDescription::parse(&xml, Path::new("big.fmu"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains(&format!(
            "over the limit of {MAX_MODEL_DESCRIPTION_BYTES} bytes of modelDescription.xml"
        )),
        "{err}"
    );
    // In an archive it is refused while being read (at most the limit + 1 byte in memory).
    let dir = tempfile::tempdir().unwrap();
    let fmu = dir.path().join("big.fmu");
    write_fmu(&fmu, xml.as_bytes(), &[]);
    let into = dir.path().join("out");
    std::fs::create_dir(&into).unwrap();
    let err = unpack(&fmu, &into).unwrap_err().to_string();
    assert!(err.contains("bytes of modelDescription.xml"), "{err}");
}

#[test]
fn more_variables_than_the_limit_are_refused_before_parsing() {
    let xml = md_with_variables(MAX_VARIABLES + 1);
    assert!((xml.len() as u64) < MAX_MODEL_DESCRIPTION_BYTES);
    let err = ModelDescription::parse(&xml, Path::new("many.fmu"))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains(&format!("over the limit of {MAX_VARIABLES} variables")),
        "{err}"
    );
    // At the limit it parses.
    let md =
        ModelDescription::parse(&md_with_variables(MAX_VARIABLES), Path::new("ok.fmu")).unwrap();
    assert_eq!(md.variables.len(), MAX_VARIABLES);
}

/// A valid model description with `n` empty `<a/>` elements in its
/// `<VendorAnnotations>`: `n` plus 7 XML nodes (the document, the root, and
/// `CoSimulation`, `ModelVariables`, one variable, its `<Real/>` and
/// `VendorAnnotations` elements), 4 bytes each.
fn md_with_nodes(n: usize) -> String {
    let head = r#"<fmiModelDescription fmiVersion="2.0" modelName="m" guid="{1}"><CoSimulation modelIdentifier="m"/><ModelVariables><ScalarVariable name="x" valueReference="0" causality="output"><Real/></ScalarVariable></ModelVariables><VendorAnnotations>"#;
    let mut xml = String::with_capacity(head.len() + 4 * n + 64);
    xml.push_str(head);
    for _ in 0..n {
        xml.push_str("<a/>");
    }
    xml + "</VendorAnnotations></fmiModelDescription>"
}

#[test]
fn more_xml_nodes_than_the_limit_are_refused() {
    let limit = MAX_XML_NODES as usize;
    // Over the node limit, under the byte and variable limits.
    let xml = md_with_nodes(limit - 7 + 1);
    assert!((xml.len() as u64) < MAX_MODEL_DESCRIPTION_BYTES);
    let err = ModelDescription::parse(&xml, Path::new("nodes.fmu"))
        .unwrap_err()
        .to_string();
    assert_eq!(
        err,
        format!(
            "FMU nodes.fmu: refused: `modelDescription.xml` goes over the limit of {MAX_XML_NODES} XML nodes"
        ),
    );
    // At the limit it parses.
    let md = ModelDescription::parse(&md_with_nodes(limit - 7), Path::new("ok.fmu")).unwrap();
    assert_eq!(md.variables.len(), 1);
}
