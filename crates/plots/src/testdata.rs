//! Test fixtures: synthetic, plausible data for every figure (an NEDC-like
//! drive, a Willans-like engine, point clouds, map slices) and the checks
//! the figure tests share.

use std::fs;
use std::path::{Path, PathBuf};

use crate::{CaseTrajectory, Heatmap, IceEfficiency, OperatingPoints, PlotError};

// ---------------------------------------------------------------------------
// Synthetic data
// ---------------------------------------------------------------------------
/// An NEDC-like speed trace \[m/s\] at 1 Hz: four ECE-15 blocks and an EUDC.
fn nedc_like() -> (Vec<f64>, Vec<f64>) {
    // (duration [s], speed at the end [km/h]) segments, linear in between.
    let ece = [
        (11.0, 0.0),
        (4.0, 15.0),
        (8.0, 15.0),
        (5.0, 0.0),
        (21.0, 0.0),
        (12.0, 32.0),
        (24.0, 32.0),
        (11.0, 0.0),
        (21.0, 0.0),
        (26.0, 50.0),
        (12.0, 50.0),
        (8.0, 35.0),
        (13.0, 35.0),
        (12.0, 0.0),
        (7.0, 0.0),
    ];
    let eudc = [
        (20.0, 0.0),
        (41.0, 70.0),
        (50.0, 70.0),
        (8.0, 50.0),
        (69.0, 50.0),
        (13.0, 70.0),
        (50.0, 70.0),
        (35.0, 100.0),
        (30.0, 100.0),
        (20.0, 120.0),
        (10.0, 120.0),
        (34.0, 0.0),
        (20.0, 0.0),
    ];
    let mut knots = vec![(0.0, 0.0)];
    for (d, v) in ece.iter().cycle().take(4 * ece.len()).chain(eudc.iter()) {
        let t0 = knots.last().unwrap().0;
        knots.push((t0 + d, *v));
    }
    let t_end = knots.last().unwrap().0;
    let t: Vec<f64> = (0..=t_end as usize).map(|k| k as f64).collect();
    let v = t
        .iter()
        .map(|&t| {
            let k = knots
                .windows(2)
                .position(|w| t <= w[1].0)
                .unwrap_or(knots.len() - 2);
            let (a, b) = (knots[k], knots[k + 1]);
            let f = if b.0 > a.0 {
                (t - a.0) / (b.0 - a.0)
            } else {
                1.0
            };
            (a.1 + f * (b.1 - a.1)) / 3.6
        })
        .collect();
    (t, v)
}

/// The series of one synthetic trajectory (see [`CaseTrajectory`] for units).
pub(crate) struct Traj {
    pub(crate) t: Vec<f64>,
    pub(crate) v: Vec<f64>,
    pub(crate) soc: Vec<f64>,
    pub(crate) temp: Vec<f64>,
    pub(crate) gear: Vec<u8>,
    pub(crate) on: Vec<bool>,
}

/// A plausible optimal trajectory: ICE on in bursts, soc oscillating.
pub(crate) fn trajectory(t0_c: f64, burst_s: usize, mild: bool) -> Traj {
    let (t, v) = nedc_like();
    let n = t.len();
    let (mut soc, mut temp, mut gear, mut on) =
        (vec![0.5; n], vec![t0_c; n], vec![0u8; n], vec![false; n]);
    let mut engine = false;
    let mut timer = 0;
    for k in 0..n {
        let kmh = v[k] * 3.6;
        gear[k] = match kmh {
            x if x < 1.0 => 0,
            x if x < 15.0 => 1,
            x if x < 30.0 => 2,
            x if x < 50.0 => 3,
            x if x < 70.0 => 4,
            x if x < 95.0 => 5,
            _ => 6,
        };
        timer += 1;
        if k > 0 {
            let s = soc[k - 1];
            // Switch after a burst, or when soc nears the window's edge.
            if timer > burst_s || (engine && s > 0.59) || (!engine && s < 0.41) {
                engine = !engine;
                timer = 0;
            }
            if mild && kmh > 90.0 {
                engine = true;
            }
            let d = if engine {
                0.0009
            } else {
                -0.0006 * (0.3 + kmh / 60.0)
            };
            soc[k] = (s + d).clamp(0.4, 0.6);
            let heat = if engine { 0.25 } else { 0.0 };
            let tk = temp[k - 1];
            let cool = if tk > 90.0 {
                0.08 * (tk - 90.0)
            } else {
                0.002 * (tk - 20.0)
            };
            temp[k] = tk + heat - cool;
        }
        on[k] = engine;
    }
    Traj {
        t,
        v,
        soc,
        temp,
        gear,
        on,
    }
}

/// A [`CaseTrajectory`] of `plant` and `case` over `d`.
pub(crate) fn case<'a>(plant: &'a str, case: &'a str, d: &'a Traj) -> CaseTrajectory<'a> {
    CaseTrajectory {
        plant,
        case,
        t_s: &d.t,
        v_mps: &d.v,
        soc: &d.soc,
        coolant_temp_c: &d.temp,
        gear: &d.gear,
        engine_on: &d.on,
    }
}

/// A Willans-like ICE: P_fuel = (P_mech + ω·τ_friction(ω) + P_0) / e.
pub(crate) fn willans(n_omega: usize, n_torque: usize) -> IceEfficiency {
    let omega: Vec<f64> = (0..n_omega)
        .map(|i| 80.0 + 520.0 * i as f64 / (n_omega - 1) as f64)
        .collect();
    let torque: Vec<f64> = (0..n_torque)
        .map(|j| 180.0 * j as f64 / (n_torque - 1) as f64)
        .collect();
    let full = |w: f64| (165.0 - 0.0007 * (w - 330.0).powi(2)).max(60.0);
    let mut eff = Vec::with_capacity(n_omega * n_torque);
    for &w in &omega {
        for &tq in &torque {
            let friction = 9.0 + 0.00004 * w * w;
            let p = w * tq;
            let fuel = (p + w * friction + 1500.0) / 0.42;
            eff.push(if tq > full(w) { f64::NAN } else { p / fuel });
        }
    }
    let full_load = (0..=60)
        .map(|k| 80.0 + 520.0 * k as f64 / 60.0)
        .map(|w| (w, full(w)))
        .collect();
    IceEfficiency {
        omega_rad_s: omega,
        torque_nm: torque,
        efficiency: eff,
        full_load,
        coolant_temp_c: 100.0,
    }
}

/// Deterministic pseudo-random numbers in [0, 1).
pub(crate) fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*seed >> 11) as f64 / (1u64 << 53) as f64
}

/// `n` engine operating points (ω \[rad/s\], τ \[N·m\]) scattered around `centre`.
pub(crate) fn point_cloud(
    n: usize,
    centre: (f64, f64),
    spread: (f64, f64),
    seed: u64,
) -> (Vec<f64>, Vec<f64>) {
    let mut s = seed;
    (0..n)
        .map(|_| {
            let a = lcg(&mut s) + lcg(&mut s) + lcg(&mut s) - 1.5;
            let b = lcg(&mut s) + lcg(&mut s) + lcg(&mut s) - 1.5;
            (centre.0 + spread.0 * a, (centre.1 + spread.1 * b).max(0.0))
        })
        .unzip()
}

/// An `nx` × `ny` map slice over ω × τ_EM, infeasible (NaN) above a
/// tent-shaped limit when the grid reaches that high (`ny` > 14).
pub(crate) fn heatmap(title: &str, nx: usize, ny: usize) -> Heatmap {
    let x: Vec<f64> = (0..nx).map(|i| 100.0 + 50.0 * i as f64).collect();
    let y: Vec<f64> = (0..ny).map(|j| -50.0 + 10.0 * j as f64).collect();
    let mut values = Vec::new();
    for &xi in &x {
        for &yj in &y {
            values.push(if yj > 120.0 - 0.05 * (xi - 300.0).abs() {
                f64::NAN
            } else {
                xi * yj / 1000.0 + 5.0
            });
        }
    }
    Heatmap {
        title: title.into(),
        x_label: "ω [rad/s]".into(),
        y_label: "τ_EM [N·m]".into(),
        value_label: "P_el [kW]".into(),
        x,
        y,
        values,
    }
}

// ---------------------------------------------------------------------------
// Checks
// ---------------------------------------------------------------------------

/// The width and height \[px\] in a PNG's header.
pub(crate) fn png_size(path: &Path) -> (u32, u32) {
    let bytes = fs::read(path).unwrap();
    assert_eq!(
        &bytes[..8],
        b"\x89PNG\r\n\x1a\n",
        "{} is not a PNG",
        path.display()
    );
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    (be(&bytes[16..20]), be(&bytes[20..24]))
}

/// Both files exist, are non-empty, the PNG has the figure's size, the SVG
/// holds every expected text and no temporary file is left behind.
pub(crate) fn check_outputs(
    dir: &Path,
    stem: &str,
    files: &[PathBuf],
    size: (u32, u32),
    texts: &[&str],
) {
    assert_eq!(
        files,
        [
            dir.join(format!("{stem}.png")),
            dir.join(format!("{stem}.svg"))
        ]
    );
    for f in files {
        assert!(
            fs::metadata(f).unwrap().len() > 1000,
            "{} is (nearly) empty",
            f.display()
        );
    }
    assert_eq!(png_size(&files[0]), size);
    let svg = fs::read_to_string(&files[1]).unwrap();
    for text in texts {
        assert!(svg.contains(text), "SVG lacks {text:?}");
    }
    let leftovers: Vec<_> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

/// `result` is [`PlotError::BadData`] and its message holds `needle`.
pub(crate) fn expect_bad(result: Result<Vec<PathBuf>, PlotError>, needle: &str) {
    match result {
        Err(PlotError::BadData { what }) => {
            assert!(what.contains(needle), "{what:?} lacks {needle:?}")
        }
        other => panic!("expected BadData mentioning {needle:?}, got {other:?}"),
    }
}

/// The names in `dir`, sorted.
pub(crate) fn entries(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// One grid node, constant efficiency, no full-load curve.
pub(crate) fn tiny_ice() -> IceEfficiency {
    IceEfficiency {
        omega_rad_s: vec![100.0],
        torque_nm: vec![50.0],
        efficiency: vec![0.3],
        full_load: vec![],
        coolant_temp_c: 87.5,
    }
}

/// One set of one point and one empty set.
pub(crate) fn tiny_points() -> [OperatingPoints<'static>; 2] {
    [
        OperatingPoints {
            label: "one",
            omega_rad_s: &[100.0],
            torque_nm: &[50.0],
        },
        OperatingPoints {
            label: "none",
            omega_rad_s: &[],
            torque_nm: &[],
        },
    ]
}
