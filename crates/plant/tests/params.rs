//! Parameter files: the shipped ones load; bad ones give errors naming the key.

use capsimo_plant::{PlantError, PlantKind, PlantParams, ReferencePlantFactory};
use std::path::Path;

fn text(kind: &str) -> String {
    std::fs::read_to_string(format!(
        "{}/../../plants/compact-{kind}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

fn error(text: &str) -> String {
    match PlantParams::from_toml_str(text, Path::new("concept.toml")) {
        Err(PlantError::Parameters { path, problem }) => {
            assert_eq!(path, Path::new("concept.toml"));
            problem.to_string()
        }
        Err(e) => panic!("wrong error kind: {e}"),
        Ok(_) => panic!("accepted a bad file"),
    }
}

#[test]
fn shipped_files_load_with_their_kind() {
    let c = PlantParams::from_toml_str(&text("combined"), Path::new("c")).unwrap();
    assert_eq!(c.kind, PlantKind::Combined);
    assert!(c.em2.is_some());
    let m = PlantParams::from_toml_str(&text("mild"), Path::new("m")).unwrap();
    assert_eq!(m.kind, PlantKind::Mild);
    assert!(m.em2.is_none());
    let path = format!(
        "{}/../../plants/compact-combined.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    assert!(ReferencePlantFactory::from_file(path.as_ref()).is_ok());
}

#[test]
fn every_value_names_its_source() {
    for kind in [
        "combined",
        "mild",
        "conventional",
        "conventional-stop-start",
        "series",
    ] {
        let file = text(kind);
        let lines: Vec<&str> = file.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            let l = line.trim();
            if l.contains('=') && !l.starts_with('#') && !l.starts_with("name") {
                let above = i > 0 && lines[i - 1].trim_start().starts_with('#')
                    || i > 1 && lines[i - 2].trim_start().starts_with('#');
                assert!(
                    l.contains('#') || above,
                    "{kind}:{}: value without a source comment: {l}",
                    i + 1
                );
            }
        }
    }
}

#[test]
fn unknown_key_is_named_with_its_line() {
    let t = text("combined").replace("mass_kg = 1530.0", "mass_kg = 1530.0\nmas_kg = 1.0");
    let e = error(&t);
    assert!(e.contains("mas_kg") && e.contains("line"), "{e}");
}

#[test]
fn missing_key_is_named() {
    let t: String = text("mild")
        .lines()
        .filter(|l| !l.starts_with("displacement_l"))
        .map(|l| format!("{l}\n"))
        .collect();
    let e = error(&t);
    assert!(e.contains("displacement_l"), "{e}");
}

#[test]
fn out_of_range_values_are_named() {
    let cases = [
        (
            "displacement_l = 1.9",
            "displacement_l = -1",
            "engine.displacement_l = -1",
        ),
        (
            "efficiency = 0.95",
            "efficiency = 1.5",
            "driveline.efficiency = 1.5",
        ),
        (
            "capacity_ah = 7.0",
            "capacity_ah = 0.0",
            "battery.capacity_ah = 0",
        ),
        ("tick_s = 0.05", "tick_s = 0.5", "controller.tick_s = 0.5"),
    ];
    for (from, to, expect) in cases {
        let t = text("combined").replace(from, to);
        let e = error(&t);
        assert!(e.contains(expect), "{to}: {e}");
    }
    // Tables: a wrong length names the key.
    let t = text("combined").replace("cell_ocv_v = [3.124, ", "cell_ocv_v = [");
    assert!(error(&t).contains("battery.cell_ocv_v"));
    // Gear ratios must decrease.
    let t = text("combined").replace("[17.0, 9.6, 6.3", "[17.0, 19.6, 6.3");
    assert!(error(&t).contains("driveline.gear_ratios[1]"));
}

#[test]
fn kind_and_em2_table_must_agree() {
    let t = text("combined").replace("kind = \"combined\"", "kind = \"mild\"");
    assert!(error(&t).contains("em2"));
    let t = text("mild").replace("kind = \"mild\"", "kind = \"combined\"");
    assert!(error(&t).contains("em2"));
    let t = text("mild").replace("kind = \"mild\"", "kind = \"series\"");
    assert!(error(&t).contains("kind") || error(&t).contains("series"));
}

#[test]
fn a_new_concept_is_a_copied_file() {
    // A 25 % downsized engine: scale the full-load curve; it still loads and drives.
    let mut p = PlantParams::from_toml_str(&text("combined"), Path::new("c")).unwrap();
    for t in &mut p.engine.full_load_torque_nm {
        *t *= 0.75;
    }
    p.engine.displacement_l *= 0.75;
    let factory = ReferencePlantFactory::new(p).unwrap();
    let mut plant = factory.create_reference().unwrap();
    let cycle = capsimo_plant::Cycle::shipped("nedc").unwrap();
    let run =
        capsimo_plant::simulate_cycle(&mut plant, &cycle, &Default::default(), &Default::default())
            .unwrap();
    assert!(run.max_speed_error_mps < 2.0 / 3.6);
}

fn problem(text: &str) -> capsimo_plant::FileProblem {
    match PlantParams::from_toml_str(text, Path::new("concept.toml")) {
        Err(PlantError::Parameters { problem, .. }) => *problem,
        Err(e) => panic!("wrong error kind: {e}"),
        Ok(_) => panic!("accepted a bad file"),
    }
}

#[test]
fn errors_carry_the_key_value_and_place_as_fields() {
    use capsimo_plant::FileProblem;
    let t = text("combined").replace("efficiency = 0.95", "efficiency = 1.5");
    match problem(&t) {
        FileProblem::Invalid {
            key,
            value,
            expected,
        } => {
            assert_eq!(
                (key.as_str(), value.as_str()),
                ("driveline.efficiency", "1.5")
            );
            assert_eq!(expected, "0.5..=1");
        }
        other => panic!("{other:?}"),
    }
    let t = text("combined").replace("mass_kg = 1530.0", "mass_kg = 1530.0\nmas_kg = 1.0");
    let line = t
        .lines()
        .position(|l| l.starts_with("mas_kg = 1.0"))
        .unwrap()
        + 1;
    match problem(&t) {
        FileProblem::Toml(p) => {
            assert_eq!(p.line, Some(line));
            assert_eq!(p.key_path().as_deref(), Some("vehicle.mas_kg"));
            assert!(
                p.message.contains("unknown field `mas_kg`"),
                "{}",
                p.message
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn bad_emission_tables_are_named_with_their_nested_key() {
    let t = text("combined");
    for (from, to, key) in [
        (
            "hc_g_per_kg_fuel = 8.3",
            "hc_g_per_kg_fuel = -1.0",
            "engine.emissions.hc_g_per_kg_fuel = -1",
        ),
        (
            "    [0.0, 4.1, 9.8, 13.1, 15.9, 17.9, 19.3, 19.6],\n",
            "",
            "engine.emissions.nox_g_per_kg_fuel = 10 rows",
        ),
        (
            "    [0.0, 0.7, 9.8, 14.2, 17.7, 19.8, 21.4, 18.4],",
            "    [0.0, 0.7, 9.8, 14.2, 17.7, 19.8, 21.4],",
            "engine.emissions.nox_g_per_kg_fuel[1] = 7 values",
        ),
        (
            "hot_temp_c = 85.0",
            "hot_temp_c = 10.0",
            "engine.emissions.hot_temp_c = 10",
        ),
    ] {
        assert!(t.contains(from), "{from}");
        let e = error(&t.replacen(from, to, 1));
        assert!(e.contains(key), "expected `{key}` in: {e}");
    }
}

fn file(name: &str) -> String {
    std::fs::read_to_string(format!(
        "{}/../../plants/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// The text of a file with the table `[name]` (up to the next table) removed.
fn without_table(text: &str, name: &str) -> String {
    let start = text.find(&format!("\n[{name}]\n")).unwrap();
    let end = text[start + 2..]
        .find("\n[")
        .map_or(text.len(), |e| start + 2 + e);
    format!("{}{}", &text[..start], &text[end..])
}

/// The table `[name]` of a file (up to the next table).
fn table(text: &str, name: &str) -> String {
    let start = text.find(&format!("\n[{name}]\n")).unwrap();
    let end = text[start + 2..]
        .find("\n[")
        .map_or(text.len(), |e| start + 2 + e);
    text[start..end].to_string()
}

#[test]
fn the_new_kinds_load_with_their_parts() {
    use capsimo_plant::Parts;
    let conv = PlantParams::from_toml_str(&file("compact-conventional"), Path::new("c")).unwrap();
    assert_eq!(conv.kind, PlantKind::Conventional);
    assert_eq!(conv.parts(), Parts::conventional(false));
    let ss = file("compact-conventional-stop-start");
    let ss = PlantParams::from_toml_str(&ss, Path::new("s")).unwrap();
    assert_eq!(ss.parts(), Parts::conventional(true));
    let series = PlantParams::from_toml_str(&file("compact-series"), Path::new("s")).unwrap();
    assert_eq!(series.kind, PlantKind::Series);
    assert_eq!(series.parts(), Parts::HYBRID);
    assert!(series.driveline.is_none());
    for name in [
        "compact-conventional",
        "compact-conventional-stop-start",
        "compact-series",
    ] {
        let path = format!("{}/../../plants/{name}.toml", env!("CARGO_MANIFEST_DIR"));
        let f = ReferencePlantFactory::from_file(path.as_ref()).unwrap();
        let info = capsimo_plant::PlantFactory::create(&f).unwrap().info();
        assert!(info.topology().is_ok(), "{name}");
        if name == "compact-series" {
            assert_eq!(info.gears, 0);
            assert!(info.battery.is_some() && info.ratings.em2_kw.is_some());
        } else {
            assert_eq!(info.gears, 6);
            assert!(info.battery.is_none(), "{name}: no traction battery");
            assert_eq!((info.ratings.em1_kw, info.ratings.em2_kw), (None, None));
            assert!(info.ratings.engine_kw.is_some());
        }
    }
}

#[test]
fn a_kind_with_a_table_it_must_not_have_or_lacks_names_the_table() {
    let conv = file("compact-conventional");
    let mild = text("mild");
    // A conventional car with the mild car's EM1 or battery.
    let e = error(&format!("{conv}{}", table(&mild, "em1")));
    assert!(
        e.contains("em1") && e.contains("a conventional plant has") && e.contains("remove [em1]"),
        "{e}"
    );
    let e = error(&format!("{conv}{}", table(&mild, "battery")));
    assert!(e.contains("remove [battery]"), "{e}");
    let e = error(&without_table(&conv, "alternator"));
    assert!(e.contains("alternator") && e.contains("needs one"), "{e}");
    // A hybrid with a starter, a series car with a gearbox or without EM1.
    let ss = file("compact-conventional-stop-start");
    let e = error(&format!("{mild}{}", table(&ss, "starter")));
    assert!(e.contains("remove [starter]"), "{e}");
    let series = file("compact-series");
    let e = error(&format!("{series}{}", table(&conv, "driveline")));
    assert!(e.contains("remove [driveline]"), "{e}");
    let e = error(&without_table(&series, "em1"));
    assert!(e.contains("em1") && e.contains("needs one"), "{e}");
}

#[test]
fn controller_keys_follow_the_kind_and_bad_new_values_name_the_key() {
    let conv = file("compact-conventional");
    // A hybrid's energy-management key in a conventional file.
    let e = error(&conv.replace("[controller]\n", "[controller]\nsoc_target = 0.5\n"));
    assert!(
        e.contains("controller.soc_target") && e.contains("remove it"),
        "{e}"
    );
    // A key the kind needs.
    let series = file("compact-series");
    let no_on = series
        .lines()
        .filter(|l| !l.starts_with("thermostat_soc_on"))
        .collect::<Vec<_>>()
        .join("\n");
    let e = error(&no_on);
    assert!(
        e.contains("controller.thermostat_soc_on") && e.contains("needs it"),
        "{e}"
    );
    let e = error(&series.replace("thermostat_soc_off = 0.6", "thermostat_soc_off = 0.4"));
    assert!(e.contains("controller.thermostat_soc_off = 0.4"), "{e}");
    let e = error(&conv.replace("efficiency = 0.6 ", "efficiency = 1.5 "));
    assert!(e.contains("alternator.efficiency = 1.5"), "{e}");
    let ss = file("compact-conventional-stop-start");
    let e = error(&ss.replace("stop_delay_s = 1.0", "stop_delay_s = -1.0"));
    assert!(e.contains("starter.stop_delay_s = -1"), "{e}");
    // The combined file still needs its shift schedule.
    let no_shift = text("combined")
        .lines()
        .filter(|l| !l.starts_with("shift_min_dwell_s"))
        .collect::<Vec<_>>()
        .join("\n");
    let e = error(&no_shift);
    assert!(e.contains("controller.shift_min_dwell_s"), "{e}");
}
