//! The shipped driving cycles against their published statistics
//! (../shared/cycles/README.md and the regulations they come from).

use capsimo::plant::Cycle;

fn kmh(v_mps: f64) -> f64 {
    v_mps * 3.6
}

/// (name, samples, duration s, distance km, tolerance km, max speed km/h)
const PUBLISHED: &[(&str, usize, f64, f64, f64, f64)] = &[
    ("nedc", 1181, 1180.0, 11.007, 0.05, 120.0),
    ("wltc_3b", 1801, 1800.0, 23.266, 0.005, 131.3),
    ("udds", 1370, 1369.0, 11.99, 0.01, 91.25),
    ("hwfet", 766, 765.0, 16.507, 0.005, 96.4),
    ("us06", 601, 600.0, 12.888, 0.005, 129.2),
    ("jp_10_15", 661, 660.0, 4.1636, 0.0005, 70.0),
];

#[test]
fn shipped_cycles_match_published_statistics() {
    for &(name, samples, duration, distance_km, tol_km, vmax_kmh) in PUBLISHED {
        let c = Cycle::shipped(name).unwrap();
        assert_eq!(c.len(), samples, "{name} samples");
        assert_eq!(c.duration_s(), duration, "{name} duration");
        let d = c.distance_m() / 1000.0;
        assert!(
            (d - distance_km).abs() <= tol_km,
            "{name}: {d} km vs {distance_km}"
        );
        assert!(
            (kmh(c.max_speed_mps()) - vmax_kmh).abs() < 0.06,
            "{name}: {} km/h",
            kmh(c.max_speed_mps())
        );
        assert!(c.grade().iter().all(|&g| g == 0.0), "{name} is flat");
    }
    let names: Vec<_> = Cycle::shipped_names().collect();
    assert_eq!(
        names,
        [
            "nedc", "wltc_3b", "udds", "ftp75", "hwfet", "us06", "jp_10_15"
        ]
    );
}

#[test]
fn nedc_mean_speed_is_33_6_kmh() {
    let c = Cycle::shipped("nedc").unwrap();
    assert!((kmh(c.mean_speed_mps()) - 33.6).abs() < 0.05);
}

#[test]
fn wltc_3b_phases_match_the_regulation() {
    // Phase boundaries (s) and published distance (km) / peak speed (km/h).
    let phases = [
        (0.0, 589.0, 3.095, 56.5),
        (589.0, 1022.0, 4.756, 76.6),
        (1022.0, 1477.0, 7.162, 97.4),
        (1477.0, 1800.0, 8.254, 131.3),
    ];
    let c = Cycle::shipped("wltc_3b").unwrap();
    for (start, end, distance_km, peak_kmh) in phases {
        let mut d = 0.0;
        let mut peak: f64 = 0.0;
        for i in 1..c.len() {
            let (t0, t1) = (c.time_s()[i - 1], c.time_s()[i]);
            if t0 >= start && t1 <= end {
                d += 0.5 * (c.speed_mps()[i - 1] + c.speed_mps()[i]) * (t1 - t0);
                peak = peak.max(c.speed_mps()[i]);
            }
        }
        assert!(
            (d / 1000.0 - distance_km).abs() < 0.01,
            "phase {start}-{end}: {} km",
            d / 1000.0
        );
        assert!(
            (kmh(peak) - peak_kmh).abs() < 0.1,
            "phase {start}-{end}: {} km/h",
            kmh(peak)
        );
    }
}

#[test]
fn ftp75_is_udds_plus_the_first_505_s() {
    let udds = Cycle::shipped("udds").unwrap();
    let ftp = Cycle::shipped("ftp75").unwrap();
    assert_eq!(ftp.duration_s(), udds.duration_s() + 505.0);
    for i in 0..udds.len() {
        assert_eq!(ftp.speed_mps()[i], udds.speed_mps()[i]);
    }
    for i in 0..=505 {
        assert_eq!(
            ftp.speed_mps()[udds.len() - 1 + i],
            udds.speed_mps()[i],
            "repeat sample {i}"
        );
    }
    // Published FTP-75 distance: 17.77 km (11.04 mi).
    assert!((ftp.distance_m() / 1000.0 - 17.77).abs() < 0.01);
}
