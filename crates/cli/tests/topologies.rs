//! Every topology through the real `capsimo` binary: the conventional car
//! (with and without stop/start) and the series car beside the combined
//! one, on two cycles. Each plant gets maps only for the parts it has, its
//! optimum uses no part it lacks (the series car never a gear, the
//! conventional car no electric machine and no charge), the replay runs,
//! and each case is normalised to the conventional car on its own cycle.

mod common;

use common::{capsimo, ok, root};

/// A small DP (this is about what each topology may do, not the optimum) on
/// the default maps: coarser ones cannot tell the series car's generator's
/// region from none.
const DP: &str = "[dp]\nsoc_points = 121\ncoolant_points = 9\nice_torque_points = 7\nem2_force_points = 7\nseries_speed_points = 4\n";

#[test]
fn every_topology_is_optimised_and_replayed_with_only_the_parts_it_has() {
    let dir = tempfile::tempdir().unwrap();
    let mut text =
        String::from("name = \"t\"\ncycle = \"jp_10_15\"\nbaseline = \"conventional/city\"\n");
    for (name, file) in [
        ("conventional", "compact-conventional"),
        ("stop-start", "compact-conventional-stop-start"),
        ("series", "compact-series"),
        ("combined", "compact-combined"),
    ] {
        text += &format!(
            "[[plant]]\nname = \"{name}\"\nfile = \"{}\"\n",
            root().join(format!("plants/{file}.toml")).display()
        );
        if name == "series" {
            text += "maps = { em1.tau_em1_nm = { start = -200.0, stop = 200.0, n = 41 } }\n";
        }
    }
    text += "[criterion]\nfinal_soc_tolerance = 0.02\n";
    text += "[[case]]\nname = \"city\"\nt0_c = 100.0\n";
    text += "[[case]]\nname = \"highway\"\ncycle = \"hwfet\"\nt0_c = 100.0\n";
    let path = dir.path().join("t.toml");
    std::fs::write(&path, format!("{text}{DP}")).unwrap();
    let out_h5 = dir.path().join("t.h5");
    let out = capsimo()
        .args(["run", path.to_str().unwrap(), "--quiet", "-o"])
        .arg(&out_h5)
        .current_dir(dir.path())
        .output()
        .unwrap();
    ok(&out);
    let r = capsimo::results::read_hdf5(&out_h5).unwrap();
    assert!(r.failures.is_empty(), "{:?}", r.failures);
    let plant = |n: &str| r.plant(n).unwrap();
    // Maps for the parts present only.
    let conventional = &plant("conventional").maps;
    assert!(conventional.em1.is_none() && conventional.em2.is_none());
    assert!(conventional.trn.is_some());
    let series = &plant("series").maps;
    assert!(series.trn.is_none() && series.em1.is_some() && series.em2.is_some());
    assert_eq!(plant("series").info.gears, 0);
    // The series car reports its battery power: its QS model adds the
    // machines' powers through f_bat; the conventional car has no battery.
    assert!(series.battery.is_some() && plant("series").info.reports_battery_power);
    assert!(conventional.battery.is_none());
    for case in ["city", "highway"] {
        for name in ["conventional", "stop-start"] {
            let t = &r.case(name, case).unwrap().trajectory;
            assert!(
                t.soc.iter().all(|&s| s == t.soc[0]),
                "{name}/{case} charged"
            );
            assert!(t.tau_em1_nm.iter().all(|&x| x == 0.0), "{name}/{case}");
            assert!(t.f_em2_n.iter().all(|&x| x == 0.0), "{name}/{case}");
        }
        // Without stop/start the engine never stands still.
        let t = &r.case("conventional", case).unwrap().trajectory;
        assert!(
            t.engine_on
                .iter()
                .zip(&t.omega_s_rad_s)
                .all(|(&on, &w)| on || w > 0.0),
            "conventional/{case}: the engine stopped"
        );
        let s = r.case("series", case).unwrap();
        assert!(s.trajectory.gear.iter().all(|&g| g == 0), "series/{case}");
        assert!(
            s.trajectory.f_trn_n.iter().all(|&f| f == 0.0),
            "series/{case}"
        );
        // Normalised to the conventional car on the same cycle.
        let base = r.case("conventional", case).unwrap();
        assert_eq!(base.normalized, 1.0, "{case}");
        assert_eq!(s.normalized, s.fuel_g / base.fuel_g, "{case}");
        assert!(s.verify.fuel_g > 0.0 && s.verify.discrepancy_pct.is_finite());
        // Its optimum holds in the dynamic plant: the replay, priced for its
        // soc difference, within 3 % (eq. 4's sum of soc rates, counting the
        // battery's loss once per machine, was 4-12 % off). The conventional
        // cars need finer f_ICE temperatures than these default maps
        // (tests/conventional_replay.rs).
        for name in ["series", "combined"] {
            let v = &r.case(name, case).unwrap().verify;
            assert!(
                v.corrected_discrepancy_pct.abs() <= 3.0,
                "{name}/{case}: replay {:+.2} % priced for soc",
                v.corrected_discrepancy_pct
            );
        }
    }
    // A stop/start engine stands on the city cycle's stops.
    let ss = &r.case("stop-start", "city").unwrap().trajectory;
    assert!(
        ss.engine_on
            .iter()
            .zip(&ss.omega_s_rad_s)
            .any(|(&on, &w)| !on && w == 0.0),
        "the stop/start engine never stopped"
    );
}
