//! Sweeps: keys and values checked by name, variants as plant files of their
//! own, stable ids. (Running sweeps end to end: tests/python/test_sweep.py.)

use std::path::{Path, PathBuf};

use capsimo_sweep::{Sweep, Target};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A study of the combined (and mild) reference plant with `sweep` appended,
/// in `dir`.
fn study(dir: &Path, sweep: &str) -> PathBuf {
    let plants = root().join("plants");
    let text = format!(
        "name = \"t\"\ncycle = \"jp_10_15\"\n[[plant]]\nname = \"combined\"\nfile = \"{0}/compact-combined.toml\"\n[[plant]]\nname = \"mild\"\nfile = \"{0}/compact-mild.toml\"\n[[case]]\nname = \"cold\"\nt0_c = 30.0\n{sweep}",
        plants.display()
    );
    let path = dir.join("sweep.toml");
    std::fs::write(&path, text).unwrap();
    path
}

fn error(sweep: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let path = study(dir.path(), sweep);
    let e = Sweep::load(&path, &dir.path().join("out"))
        .unwrap_err()
        .to_string();
    // A refused sweep leaves no variant behind.
    let variants = dir.path().join("out").join("variants");
    let left = std::fs::read_dir(&variants).map(|d| d.count()).unwrap_or(0);
    assert_eq!(left, 0, "{e}: variants left in {}", variants.display());
    e
}

#[test]
fn bad_sweep_keys_and_values_name_the_key() {
    let e = error("[sweep]\n\"combined.batery.capacity_ah\" = [5.0]\n");
    assert!(
        e.contains("sweep.\"combined.batery.capacity_ah\"")
            && e.contains("no section [batery]")
            && e.contains("battery"),
        "{e}"
    );
    let e = error("[sweep]\n\"combined.battery.capacity\" = [5.0]\n");
    assert!(
        e.contains("sweep.\"combined.battery.capacity\"")
            && e.contains("no key capacity")
            && e.contains("capacity_ah"),
        "{e}"
    );
    let e = error("[sweep]\n\"combined.battery.cells_in_series\" = [\"many\"]\n");
    assert!(
        e.contains("sweep.\"combined.battery.cells_in_series\"")
            && e.contains("\"many\"")
            && e.contains("the kind"),
        "{e}"
    );
    // The plant file's own message, behind the sweep key and the value.
    let e = error("[sweep]\n\"combined.battery.capacity_ah\" = [7.0, -7.0]\n");
    assert!(
        e.contains("sweep.\"combined.battery.capacity_ah\" = -7.0")
            && e.contains("battery.capacity_ah"),
        "{e}"
    );
    // The study's own message for a criterion value.
    let e = error("[sweep]\n\"criterion.c1_fuel_per_kg\" = [-1.0]\n");
    assert!(
        e.contains("sweep.\"criterion.c1_fuel_per_kg\" = -1.0") && e.contains("c1_fuel_per_kg"),
        "{e}"
    );
    // A scaling of a component the plant does not have, and a bad factor.
    let e = error("[sweep]\n\"mild.em2.power_scale\" = [1.5]\n");
    assert!(
        e.contains("sweep.\"mild.em2.power_scale\"") && e.contains("the plant has no em2"),
        "{e}"
    );
    let e = error("[sweep]\n\"combined.em1.power_scale\" = [0.0]\n");
    assert!(
        e.contains("sweep.\"combined.em1.power_scale\"") && e.contains("a number > 0"),
        "{e}"
    );
    let e = error("[sweep]\ncycle = [\"nedc\", 3]\n");
    assert!(
        e.contains("sweep.\"cycle\"") && e.contains("a string"),
        "{e}"
    );
}

#[test]
fn values_that_make_the_same_variant_twice_are_refused_before_anything_runs() {
    // Written twice, or once as an integer and once as a number: one plant
    // file, one id, one folder and record for two variants.
    let e = error("[sweep]\n\"combined.battery.capacity_ah\" = [5, 6.0, 5.0]\n");
    assert!(
        e.contains("variant 2 (combined.battery.capacity_ah = 5.0) is variant 0 (combined.battery.capacity_ah = 5) again")
            && e.contains("give each value once"),
        "{e}"
    );
    let e = error("[sweep]\ncriterion.c4_gear_shift = [0.5, 0.5]\n");
    assert!(
        e.contains("variant 1 (criterion.c4_gear_shift = 0.5) is variant 0"),
        "{e}"
    );
}

#[test]
fn variants_are_plant_files_of_their_own_with_the_mass_following() {
    let dir = tempfile::tempdir().unwrap();
    let path = study(
        dir.path(),
        "[sweep]\n\"combined.em2.power_scale\" = [0.5, 1.5]\n\"combined.battery.capacity_ah\" = [3.5, 7]\ncycle = [\"jp_10_15\", \"nedc\"]\n",
    );
    let out = dir.path().join("out");
    let sweep = Sweep::load(&path, &out).unwrap();
    assert_eq!(sweep.variants.len(), 8);
    assert!(
        sweep.spec.axes.iter().any(
            |a| matches!(&a.target, Target::Plant(0, path) if path == &["em2", "power_scale"])
        )
    );
    let mut ids: Vec<&str> = sweep.variants.iter().map(|v| v.id.as_str()).collect();
    ids.sort();
    ids.dedup();
    assert_eq!(ids.len(), 8, "every variant has its own id");
    // Loading again gives the same ids (the resume key).
    let again = Sweep::load(&path, &out).unwrap();
    assert!(
        sweep
            .variants
            .iter()
            .zip(&again.variants)
            .all(|(a, b)| a.id == b.id)
    );
    let original: toml::Table =
        std::fs::read_to_string(root().join("plants/compact-combined.toml"))
            .unwrap()
            .parse()
            .unwrap();
    let mass0 = original["vehicle"]["mass_kg"].as_float().unwrap();
    let regen0 = original["em2"]["max_regen_torque_nm"].as_float().unwrap();
    for v in &sweep.variants {
        let folder = capsimo_sweep::variant_dir(&out, &v.id);
        let plant_file = folder.join("plants/combined.toml");
        // An ordinary plant file: it loads and runs alone.
        capsimo::plant_factory(&plant_file).unwrap();
        capsimo::Study::load(&folder.join("study.toml")).unwrap();
        let p: toml::Table = std::fs::read_to_string(&plant_file)
            .unwrap()
            .parse()
            .unwrap();
        let value = |key: &str| {
            let (_, x) = v.parameters.iter().find(|(k, _)| k == key).unwrap();
            x.as_integer().map(|i| i as f64).or(x.as_float()).unwrap()
        };
        let (scale, ah) = (
            value("combined.em2.power_scale"),
            value("combined.battery.capacity_ah"),
        );
        assert_eq!(
            p["em2"]["max_regen_torque_nm"].as_float().unwrap(),
            regen0 * scale
        );
        assert_eq!(p["battery"]["capacity_ah"].as_float().unwrap(), ah);
        let mass = p["vehicle"]["mass_kg"].as_float().unwrap();
        assert!((mass - mass0 - v.added_mass_kg).abs() < 1e-9);
        // EM2 at half or one and a half its 60 kg (MC_PM49: 60 kg for 49 kW;
        // the reference EM2 peaks at 48.95 kW), the battery at half or the
        // same (ESS_LI7: 0.37824 kg per cell of 7.035 A·h; 75 cells).
        let expected =
            (scale - 1.0) * (60.0 / 49.0) * 48.95 + (ah - 7.0) * 75.0 * (0.37824 / 7.035);
        assert!(
            (v.added_mass_kg - expected).abs() < 1e-6,
            "{} vs {expected}",
            v.added_mass_kg
        );
        // The unchanged mild plant is the original file.
        let s = capsimo::Study::load(&folder.join("study.toml")).unwrap();
        assert_eq!(
            s.plant_path(&s.file.plants[1]).unwrap(),
            root().join("plants").join("compact-mild.toml")
        );
    }
}
