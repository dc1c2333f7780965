//! FMU plants end to end: export the reference plant as an FMU, drive it
//! through [`FmuPlantFactory`] and compare with the built-in plant; every
//! broken-FMU case is a clear error.

use std::io::{Read, Write};
use std::path::{Path, PathBuf};

use capsimo_fmu::{FmuError, FmuPlantFactory, export};
use capsimo_plant::{
    Enables, InitialState, Plant, PlantError, PlantFactory, PlantInputs, ReferencePlantFactory,
    SplitCommand,
};

fn plant_params(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../plants")
        .join(format!("{name}.toml"))
}

/// Exports `plants/<name>.toml` into `dir`; returns the FMU plant file.
fn exported(dir: &Path, name: &str) -> PathBuf {
    let slave = export::find_slave_library(None).expect("slave library (built with capsimo-fmu)");
    let fmu = dir.join(format!("{name}.fmu"));
    let done = export::export_fmu(&plant_params(name), &fmu, &slave).unwrap();
    let params = capsimo_plant::PlantParams::load(&plant_params(name)).unwrap();
    let file = dir.join(format!("{name}-fmu.toml"));
    std::fs::write(
        &file,
        export::plant_file_toml(&params, &format!("{name}.fmu"), &done.guid),
    )
    .unwrap();
    file
}

/// Copies a zip, transforming (or dropping) entries.
fn rezip(src: &Path, dst: &Path, mut f: impl FnMut(&str, Vec<u8>) -> Option<(String, Vec<u8>)>) {
    let mut archive = zip::ZipArchive::new(std::fs::File::open(src).unwrap()).unwrap();
    let mut out = zip::ZipWriter::new(std::fs::File::create(dst).unwrap());
    for i in 0..archive.len() {
        let mut entry = archive.by_index(i).unwrap();
        let name = entry.name().to_string();
        let mut bytes = Vec::new();
        entry.read_to_end(&mut bytes).unwrap();
        if let Some((name, bytes)) = f(&name, bytes) {
            out.start_file(name, zip::write::SimpleFileOptions::default())
                .unwrap();
            out.write_all(&bytes).unwrap();
        }
    }
    out.finish().unwrap();
}

/// Copies the FMU `src` to `dst` with its model description edited by `edit`.
fn edit_model_description(src: &Path, dst: &Path, edit: impl Fn(String) -> String) {
    rezip(src, dst, |n, b| {
        let b = if n == "modelDescription.xml" {
            edit(String::from_utf8(b).unwrap()).into_bytes()
        } else {
            b
        };
        Some((n.to_string(), b))
    });
}

/// Input scenarios that touch every mapped input: (inputs, steps, dt).
fn scenarios(has_em2: bool) -> Vec<(PlantInputs, usize, f64)> {
    let base = PlantInputs {
        v_dem_mps: 15.0,
        ..Default::default()
    };
    vec![
        (base, 20, 0.5),
        (
            PlantInputs {
                v_dem_mps: 25.0,
                slope_rad: 0.03,
                f_load_n: 300.0,
                ..base
            },
            10,
            1.0,
        ),
        (
            PlantInputs {
                gear_hold: Some(3),
                tau_load_nm: 20.0,
                soc_ext_per_s: 1e-4,
                coolant_ext_k_per_s: 0.2,
                ..base
            },
            15,
            0.2,
        ),
        (
            PlantInputs {
                enables: Enables::ICE_MAP,
                ..base
            },
            5,
            2.0,
        ),
        (
            PlantInputs {
                enables: Enables::EM2_MAP,
                v_dem_mps: 10.0,
                ..base
            },
            5,
            1.0,
        ),
        (
            PlantInputs {
                split: SplitCommand {
                    ice_torque_nm: Some(60.0),
                    em2_force_n: has_em2.then_some(-200.0),
                    engine_on: Some(true),
                    ..Default::default()
                },
                ..base
            },
            10,
            0.5,
        ),
        (
            PlantInputs {
                gear_hold: Some(0),
                split: SplitCommand {
                    shaft_speed_rad_s: Some(200.0),
                    ..Default::default()
                },
                ..base
            },
            10,
            0.5,
        ),
        (
            PlantInputs {
                split: SplitCommand {
                    engine_on: Some(false),
                    ..Default::default()
                },
                v_dem_mps: 0.0,
                ..base
            },
            10,
            1.0,
        ),
    ]
}

/// Resets both plants to the comparisons' initial state (soc 0.55, 40 °C,
/// 12 m/s).
fn reset_both(a: &mut dyn Plant, b: &mut dyn Plant) {
    let init = InitialState {
        soc: 0.55,
        coolant_temp_c: 40.0,
        v_veh_mps: 12.0,
    };
    a.reset(&init).unwrap();
    b.reset(&init).unwrap();
}

fn max_deviation(a: &mut dyn Plant, b: &mut dyn Plant) -> f64 {
    reset_both(a, b);
    let mut worst: f64 = 0.0;
    let mut compare = |a: &dyn Plant, b: &dyn Plant| {
        let (oa, ob) = (a.observe(), b.observe());
        for (x, y) in oa.values().into_iter().zip(ob.values()) {
            worst = worst.max((x - y).abs() / (1.0 + y.abs()));
        }
        // The optional engine-out flows (kg/s) too, relative to 1 g/s.
        for (x, y) in oa.engine_out_kg_s.into_iter().zip(ob.engine_out_kg_s) {
            worst = worst.max((x - y).abs() / (1e-3 + y.abs()));
        }
        // The optional battery power (W), relative to 1 W.
        let (x, y) = (oa.battery_power_w, ob.battery_power_w);
        worst = worst.max((x - y).abs() / (1.0 + y.abs()));
    };
    compare(a, b);
    for (inputs, steps, dt) in scenarios(a.info().parts.em2) {
        a.set_inputs(&inputs).unwrap();
        b.set_inputs(&inputs).unwrap();
        compare(a, b);
        for _ in 0..steps {
            a.advance(dt).unwrap();
            b.advance(dt).unwrap();
            compare(a, b);
        }
    }
    worst
}

#[test]
fn the_exported_fmu_behaves_exactly_like_the_built_in_plant() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["compact-combined", "compact-mild"] {
        let fmu = FmuPlantFactory::from_file(&exported(dir.path(), name)).unwrap();
        let reference = ReferencePlantFactory::from_file(&plant_params(name)).unwrap();
        assert_eq!(
            fmu.max_instances(),
            None,
            "the export can be instantiated many times"
        );
        let (mut a, mut b) = (fmu.create().unwrap(), reference.create().unwrap());
        let info = a.info();
        assert!(
            info.split_commands
                && info.gears == 6
                && info.parts.em2 == (name == "compact-combined")
        );
        // The optional engine-out outputs are mapped: the FMU reports them as the plant does.
        assert_eq!(info.emissions, b.info().emissions);
        assert_eq!(info.emissions.len(), 3);
        // So is the battery power (the reference plants have a battery).
        assert!(info.reports_battery_power && b.info().reports_battery_power);
        // The exported plant file declares the reference plant's ratings.
        assert_eq!(info.ratings, b.info().ratings);
        assert_eq!(info.plug_in, b.info().plug_in);
        let worst = max_deviation(a.as_mut(), b.as_mut());
        println!("{name}: max relative deviation FMU vs built-in {worst:e}");
        assert!(worst <= 1e-12, "{name}: {worst}");
        // A second reset (fmi2Reset path) gives the same run again.
        assert!(max_deviation(a.as_mut(), b.as_mut()) <= 1e-12);
    }
}

#[test]
fn the_exported_battery_power_is_the_reference_plants_and_absent_without_a_battery() {
    let dir = tempfile::tempdir().unwrap();
    let fmu = FmuPlantFactory::from_file(&exported(dir.path(), "compact-combined")).unwrap();
    let reference = ReferencePlantFactory::from_file(&plant_params("compact-combined")).unwrap();
    let (mut a, mut b) = (fmu.create().unwrap(), reference.create().unwrap());
    reset_both(a.as_mut(), b.as_mut());
    // Discharging, then charging: the sign is the plant's (> 0 discharging).
    let mut seen = [false; 2];
    for (inputs, steps, dt) in scenarios(true) {
        a.set_inputs(&inputs).unwrap();
        b.set_inputs(&inputs).unwrap();
        for _ in 0..steps {
            a.advance(dt).unwrap();
            b.advance(dt).unwrap();
            let (pa, pb) = (a.observe().battery_power_w, b.observe().battery_power_w);
            assert!(
                (pa - pb).abs() <= 1e-12 * (1.0 + pb.abs()),
                "{pa} W vs {pb} W"
            );
            seen[usize::from(pb < 0.0)] |= pb.abs() > 100.0;
        }
    }
    assert_eq!(seen, [true, true], "the scenarios discharge and charge");
    // A car without a traction battery: the export maps no battery power.
    let text = std::fs::read_to_string(exported(dir.path(), "compact-conventional")).unwrap();
    assert!(!text.contains("battery_power"), "{text}");
    let conventional =
        FmuPlantFactory::from_file(&dir.path().join("compact-conventional-fmu.toml"));
    assert!(!conventional.unwrap().info().reports_battery_power);
}

#[test]
fn instances_of_one_fmu_run_in_parallel_threads() {
    let dir = tempfile::tempdir().unwrap();
    let factory = FmuPlantFactory::from_file(&exported(dir.path(), "compact-mild")).unwrap();
    let speeds: Vec<f64> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..3)
            .map(|k| {
                let factory = &factory;
                s.spawn(move || {
                    let mut p = factory.create().unwrap();
                    p.reset(&InitialState {
                        soc: 0.5,
                        coolant_temp_c: 90.0,
                        v_veh_mps: 5.0,
                    })
                    .unwrap();
                    p.set_inputs(&PlantInputs {
                        v_dem_mps: 5.0 + 5.0 * f64::from(k),
                        ..Default::default()
                    })
                    .unwrap();
                    for _ in 0..40 {
                        p.advance(0.5).unwrap();
                    }
                    p.observe().v_veh_mps
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (k, v) in speeds.iter().enumerate() {
        assert!(
            (v - (5.0 + 5.0 * k as f64)).abs() < 0.3,
            "instance {k}: {v} m/s"
        );
    }
}

#[test]
fn a_failing_do_step_is_an_error_naming_the_fmu_and_the_plant_recovers_after_reset() {
    let dir = tempfile::tempdir().unwrap();
    let factory = FmuPlantFactory::from_file(&exported(dir.path(), "compact-mild")).unwrap();
    let mut p = factory.create().unwrap();
    let init = InitialState {
        soc: 0.5,
        coolant_temp_c: 90.0,
        v_veh_mps: 0.0,
    };
    p.reset(&init).unwrap();
    p.set_inputs(&PlantInputs {
        soc_ext_per_s: 0.5,
        ..Default::default()
    })
    .unwrap();
    let err = p.advance(5.0).unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, PlantError::StepFailed { .. }), "{err}");
    assert!(
        text.contains("compact-mild.fmu") && text.contains("fmi2DoStep returned fmi2Error"),
        "{text}"
    );
    assert!(
        text.contains("state of charge"),
        "the slave's own message is passed on: {text}"
    );
    assert!(matches!(p.advance(1.0), Err(PlantError::NotReset)));
    p.reset(&init).unwrap();
    p.advance(1.0).unwrap();
    assert!((p.observe().soc - 0.5).abs() < 0.01);
}

fn load_error(plant_file: &Path) -> FmuError {
    FmuPlantFactory::from_file(plant_file).expect_err("the FMU plant should not load")
}

/// Writes `text` as the plant file `<dir>/<name>.toml` and loads it, expecting an error.
fn load_error_of(dir: &Path, name: &str, text: String) -> FmuError {
    let file = dir.join(format!("{name}.toml"));
    std::fs::write(&file, text).unwrap();
    load_error(&file)
}

#[test]
fn broken_fmus_are_named_errors() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let plant_file = exported(d, "compact-mild");
    let good = d.join("compact-mild.fmu");
    let text = std::fs::read_to_string(&plant_file).unwrap();
    // Each case: a variant of the FMU under the name the plant file uses.
    let with_fmu = |name: &str| {
        let file = d.join(format!("{name}.toml"));
        std::fs::write(
            &file,
            text.replace(
                "fmu = \"compact-mild.fmu\"",
                &format!("fmu = \"{name}.fmu\""),
            ),
        )
        .unwrap();
        (file, d.join(format!("{name}.fmu")))
    };

    let (file, fmu) = with_fmu("not-a-zip");
    std::fs::write(&fmu, "hello").unwrap();
    let e = load_error(&file);
    assert!(
        matches!(e, FmuError::NotZip { .. })
            && e.to_string().contains("not-a-zip.fmu: not a zip archive"),
        "{e}"
    );

    let (file, fmu) = with_fmu("no-md");
    rezip(&good, &fmu, |n, b| {
        (n != "modelDescription.xml").then(|| (n.to_string(), b))
    });
    let e = load_error(&file);
    assert!(
        matches!(e, FmuError::NoModelDescription { .. })
            && e.to_string().contains("no-md.fmu: no modelDescription.xml"),
        "{e}"
    );

    let edit_md = |name: &str, from: &str, to: &str| {
        let (file, fmu) = with_fmu(name);
        edit_model_description(&good, &fmu, |md| md.replacen(from, to, 1));
        file
    };
    let e = load_error(&edit_md("fmi3", "fmiVersion=\"2.0\"", "fmiVersion=\"3.0\""));
    assert!(
        matches!(e, FmuError::Version { .. })
            && e.to_string().contains("fmi3.fmu: fmiVersion \"3.0\""),
        "{e}"
    );

    let (file, fmu) = with_fmu("no-binary");
    rezip(&good, &fmu, |n, b| {
        (!n.starts_with("binaries/")).then(|| (n.to_string(), b))
    });
    let e = load_error(&file);
    assert!(matches!(e, FmuError::NoBinary { .. }), "{e}");
    assert!(e.to_string().contains("no-binary.fmu: no binary for this platform: binaries/linux64/capsimo_fmu_slave.so is missing"), "{e}");

    // The binary checks the GUID against its resources: a tampered model description fails to instantiate.
    let tampered = edit_md("tampered", "guid=\"{", "guid=\"{0");
    let unpinned = std::fs::read_to_string(&tampered)
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("guid"))
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&tampered, unpinned).unwrap();
    let e = load_error(&tampered);
    assert!(
        matches!(
            e,
            FmuError::Call {
                function: "fmi2Instantiate",
                ..
            }
        ),
        "{e}"
    );
    assert!(
        e.to_string().contains("tampered.fmu") && e.to_string().contains("GUID mismatch"),
        "{e}"
    );
    plant_file_mismatches_are_named_errors(d, &text);
}

/// The plant file `text` of a good FMU in `d`, changed to disagree with the
/// FMU: a pinned GUID, a mapped variable the FMU lacks, an output mapped as
/// an input.
fn plant_file_mismatches_are_named_errors(d: &Path, text: &str) {
    // The plant file pins a GUID.
    let wrong = text
        .lines()
        .map(|l| {
            if l.starts_with("guid") {
                "guid = \"{wrong}\""
            } else {
                l
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let e = load_error_of(d, "pinned", wrong);
    assert!(
        matches!(e, FmuError::Guid { .. })
            && e.to_string()
                .contains("GUID mismatch: the plant file expects {wrong}"),
        "{e}"
    );

    // A mapped variable the FMU lacks.
    let e = load_error_of(
        d,
        "missing",
        text.replace("soc = \"soc\"", "soc = \"SOC_battery\""),
    );
    assert!(
        matches!(&e, FmuError::Variable { key, .. } if key == "outputs.soc"),
        "{e}"
    );
    assert!(
        e.to_string()
            .contains("`outputs.soc` maps to variable \"SOC_battery\": no such variable"),
        "{e}"
    );

    // An output mapped as an input.
    let e = load_error_of(
        d,
        "causality",
        text.replace("v_dem = \"v_dem\"", "v_dem = \"v_veh\""),
    );
    assert!(
        e.to_string().contains(
            "`inputs.v_dem` maps to variable \"v_veh\": causality \"output\", expected input"
        ),
        "{e}"
    );

    // The battery-power output mapped to a missing, an input and an Integer variable.
    let mapped = "battery_power = \"battery_power\"";
    assert!(text.contains(mapped), "{text}");
    for (k, (variable, problem)) in [
        ("P_batt", "no such variable"),
        ("v_dem", "causality \"input\", expected output or local"),
        ("gear", "type Integer, expected [Real]"),
    ]
    .into_iter()
    .enumerate()
    {
        let e = load_error_of(
            d,
            &format!("battery{k}"),
            text.replace(mapped, &format!("battery_power = \"{variable}\"")),
        );
        assert!(
            matches!(&e, FmuError::Variable { key, .. } if key == "outputs.battery_power"),
            "{e}"
        );
        let expected =
            format!("`outputs.battery_power` maps to variable \"{variable}\": {problem}");
        assert!(e.to_string().contains(&expected), "{e}");
    }
}

#[test]
fn plant_file_mistakes_name_the_key_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(exported(dir.path(), "compact-mild")).unwrap();
    let cases = [
        (
            text.replace("[info]\n", "[info]\ncolour = 3\n"),
            "unknown field `colour`",
        ),
        (text.replace("gears = 6", "gears = \"six\""), "line 8"),
        (
            text.replace("soc = \"soc\"", "soc = { name = \"soc\", scale = 0.0 }"),
            "outputs.soc: scale = 0",
        ),
        (
            text.replace("kind = \"fmu\"", "kind = \"fmi\""),
            "kind = \"fmi\": expected \"fmu\"",
        ),
        (
            text.replace("v_dem = \"v_dem\"\n", ""),
            "missing field `v_dem`",
        ),
        (
            text.replace("has_battery = true", "has_battery = false"),
            "outputs.battery_power: a battery-power output needs a traction battery",
        ),
        (
            text.replace(
                "battery_power = \"battery_power\"",
                "battery_power = { name = \"battery_power\", scale = 0.0 }",
            ),
            "outputs.battery_power: scale = 0",
        ),
    ];
    for (k, (bad, expected)) in cases.into_iter().enumerate() {
        let e = load_error_of(dir.path(), &format!("bad{k}"), bad);
        assert!(matches!(e, FmuError::PlantFile { .. }), "{e}");
        assert!(
            e.to_string().contains(&format!("bad{k}.toml")) && e.to_string().contains(expected),
            "case {k}: {e}"
        );
    }
}

#[test]
fn scale_and_offset_convert_units_both_ways() {
    // Pretend the FMU speaks km/h and K: contract = scale * FMU + offset.
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(exported(dir.path(), "compact-mild")).unwrap();
    let scaled = text
        .replace(
            "v_veh = \"v_veh\"",
            "v_veh = { name = \"v_veh\", scale = 3.6 }",
        )
        .replace(
            "coolant_temp = \"T\"",
            "coolant_temp = { name = \"T\", offset = 273.15 }",
        )
        .replace(
            "v_dem = \"v_dem\"",
            "v_dem = { name = \"v_dem\", scale = 2.0 }",
        );
    let file = dir.path().join("scaled.toml");
    std::fs::write(&file, scaled).unwrap();
    let mut p = FmuPlantFactory::from_file(&file).unwrap().create().unwrap();
    p.reset(&InitialState {
        soc: 0.5,
        coolant_temp_c: 60.0,
        v_veh_mps: 5.0,
    })
    .unwrap();
    let o = p.observe();
    assert!(
        (o.coolant_temp_c - 333.15).abs() < 1e-9 && (o.v_veh_mps - 18.0).abs() < 1e-9,
        "{o:?}"
    );
    // v_dem = 16 is written as 8 m/s; the speed is read back as 3.6 * 8.
    p.set_inputs(&PlantInputs {
        v_dem_mps: 16.0,
        ..Default::default()
    })
    .unwrap();
    for _ in 0..30 {
        p.advance(1.0).unwrap();
    }
    assert!(
        (p.observe().v_veh_mps - 28.8).abs() < 0.5,
        "{}",
        p.observe().v_veh_mps
    );
}

#[test]
fn the_example_plant_file_maps_an_exported_fmu() {
    let dir = tempfile::tempdir().unwrap();
    exported(dir.path(), "compact-combined");
    std::fs::rename(
        dir.path().join("compact-combined.fmu"),
        dir.path().join("combined.fmu"),
    )
    .unwrap();
    let example = dir.path().join("example-fmu.toml");
    std::fs::copy(plant_params("example-fmu"), &example).unwrap();
    let factory = FmuPlantFactory::from_file(&example).unwrap();
    let info = factory.info();
    assert_eq!(
        (
            info.name.as_str(),
            info.gears,
            info.parts.em2,
            info.split_commands
        ),
        ("compact-combined-fmu", 6, true, true)
    );
}

#[test]
fn an_fmu_instantiable_once_per_process_gets_one_worker_and_still_makes_maps() {
    let dir = tempfile::tempdir().unwrap();
    let file = exported(dir.path(), "compact-mild");
    let good = dir.path().join("compact-mild.fmu");
    let once = dir.path().join("once.fmu");
    edit_model_description(&good, &once, |md| {
        md.replace(
            "canBeInstantiatedOnlyOncePerProcess=\"false\"",
            "canBeInstantiatedOnlyOncePerProcess=\"true\"",
        )
    });
    let text = std::fs::read_to_string(&file)
        .unwrap()
        .replace("compact-mild.fmu", "once.fmu");
    let once_file = dir.path().join("once.toml");
    std::fs::write(&once_file, text).unwrap();
    let factory = FmuPlantFactory::from_file(&once_file).unwrap();
    assert_eq!(factory.max_instances(), Some(1));
    // Coarse grids: the point is that the generator runs with the single instance.
    let grids: capsimo_qsmodel::MapGrids = toml::from_str(
        "[ice]\nomega_s_rad_s = { start = 150.0, stop = 450.0, n = 3 }\ntemp_c = { start = 90.0, stop = 90.0, n = 1 }\n\
         tau_s_nm = { start = 0.0, stop = 120.0, n = 4 }\n\
         [em1]\nomega_s_rad_s = { start = 150.0, stop = 450.0, n = 3 }\nsoc = { start = 0.5, stop = 0.5, n = 1 }\n\
         tau_em1_nm = { start = -40.0, stop = 40.0, n = 3 }\n\
         [trn]\nv_veh_mps = { start = 5.0, stop = 25.0, n = 3 }\nf_trn_n = { start = -1000.0, stop = 2000.0, n = 4 }\n",
    )
    .unwrap();
    let generator =
        capsimo_qsmodel::MapGenerator::new(&factory, grids, Default::default()).unwrap();
    let (maps, report) = generator.generate(&capsimo_qsmodel::NoObserver).unwrap();
    assert!(maps.em2.is_none() && report.simulated_s_total > 0.0);
}
