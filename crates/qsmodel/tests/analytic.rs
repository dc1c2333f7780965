//! The generator against the analytic plant, whose maps are closed-form.

use std::sync::OnceLock;

use capsimo_qsmodel::testing::{AnalyticFactory, AnalyticParams};
use capsimo_qsmodel::{
    GenerationReport, GeneratorOptions, Map3, MapGenerator, MapGrids, MapSet, Mode, NoObserver,
    PointStatus, QsControl, QsModel, QsState, SampleDemand,
};

fn generated() -> &'static (MapSet, GenerationReport) {
    static CELL: OnceLock<(MapSet, GenerationReport)> = OnceLock::new();
    CELL.get_or_init(|| {
        let factory = AnalyticFactory::default();
        let g =
            MapGenerator::new(&factory, MapGrids::default(), GeneratorOptions::default()).unwrap();
        let r = g.generate(&NoObserver).unwrap();
        for k in capsimo_qsmodel::MapKind::ALL {
            eprintln!("{}: {:?}", k.name(), r.1.stats(k));
        }
        r
    })
}

/// `|a − b| ≤ 0.5 % · |b|`, with a floor of 0.5 % of the map's largest value
/// (relative error is meaningless where the closed form crosses zero).
fn close(a: f64, b: f64, scale: f64) -> bool {
    (a - b).abs() <= 0.005 * b.abs().max(0.01 * scale) + 1e-15
}

/// Checks every feasible node of `map` against `expected(x, y, z)`.
fn check_map<const N: usize>(
    name: &str,
    map: &Map3<N>,
    expected: impl Fn(f64, f64, f64) -> [f64; N],
) -> usize {
    let [ax, ay, az] = *map.axes();
    let mut scale = [0.0f64; N];
    for ix in 0..ax.len() {
        for iy in 0..ay.len() {
            for iz in 0..az.len() {
                let e = expected(ax.node(ix), ay.node(iy), az.node(iz));
                for o in 0..N {
                    scale[o] = scale[o].max(e[o].abs());
                }
            }
        }
    }
    let mut checked = 0;
    for ix in 0..ax.len() {
        for iy in 0..ay.len() {
            for iz in 0..az.len() {
                let k = map.index(ix, iy, iz);
                if !map.feasible()[k] {
                    continue;
                }
                let (x, y, z) = (ax.node(ix), ay.node(iy), az.node(iz));
                let e = expected(x, y, z);
                for o in 0..N {
                    let v = map.values()[k][o];
                    assert!(
                        close(v, e[o], scale[o]),
                        "{name} output {o} at ({x}, {y}, {z}): {v} vs {}",
                        e[o]
                    );
                }
                checked += 1;
            }
        }
    }
    checked
}

#[test]
fn maps_match_the_closed_form_within_half_a_percent() {
    let (maps, report) = generated();
    let p = AnalyticParams::default();
    let grids = MapGrids::default();
    let soc_hold = grids.hold.soc;
    assert!(report.unsettled.is_empty(), "{:?}", report.unsettled);
    let n = check_map("ice", maps.ice.map(), |w, t, tau| {
        p.expected_ice(w, tau, t, soc_hold)
    });
    assert!(n > 300, "only {n} feasible ICE nodes");
    let n = check_map("em1", maps.em1.as_ref().expect("EM1").map(), |w, s, tau| {
        p.expected_em1(w, tau, s)
    });
    assert!(n > 300, "only {n} feasible EM1 nodes");
    let n = check_map(
        "trn",
        maps.trn.as_ref().expect("a gearbox").map(),
        |g, v, f| p.expected_trn(g as u8, v, f),
    );
    assert!(n > 500, "only {n} feasible trn nodes");
    let n = check_map("em2", maps.em2.as_ref().unwrap().map(), |v, s, f| {
        p.expected_em2(v, f, s)
    });
    assert!(n > 200, "only {n} feasible EM2 nodes");
    // f_bat of the lossless battery: linear in the power, so exact.
    let bat = maps
        .battery
        .as_ref()
        .expect("the analytic plant reports its battery power");
    for soc in [0.3, 0.5, 0.62] {
        for p_w in [-30e3, -1e3, 0.0, 2.5e3, 40e3, 90e3] {
            let (got, want) = (bat.soc_rate(p_w, soc), p.expected_battery(p_w, soc));
            assert!(
                close(got, want, 1e-5),
                "f_bat at {p_w} W, soc {soc}: {got} vs {want}"
            );
        }
    }
    let off = &maps.engine_off;
    for t in off.cooling.axis().nodes() {
        let e = p.expected_engine_off(t, soc_hold);
        assert!(close(off.dtemp_k_per_s(t), e[0], 0.2), "cooling at {t}");
        assert!(close(off.dsoc_aux_per_s(t), e[1], e[1].abs()), "aux at {t}");
    }
}

#[test]
fn bounds_match_the_plant_limits() {
    let (maps, _) = generated();
    let p = AnalyticParams::default();
    let ice = &maps.ice;
    let [aw, at, atau] = *ice.map().axes();
    for w in aw.nodes() {
        for t in at.nodes() {
            let (lo, hi) = ice.torque_bounds(w, t);
            let (elo, ehi) = p.expected_ice_bounds(w, t);
            // The drag is found where the brakes take over: within a fraction of a step.
            assert!(
                (lo - elo).abs() < 0.05 * atau.step(),
                "ICE drag at {w}, {t}: {lo} vs {elo}"
            );
            // The upper bound is bisected to within a quarter of a step.
            assert!(
                hi <= ehi + 1e-6 && hi >= ehi - 0.3 * atau.step(),
                "ICE max at {w}, {t}: {hi} vs {ehi}"
            );
        }
    }
    // The mask agrees with the bounds.
    let m = ice.map();
    for iw in 0..aw.len() {
        for it in 0..at.len() {
            let (lo, hi) = ice.torque_bounds(aw.node(iw), at.node(it));
            for k in 0..atau.len() {
                let z = atau.node(k);
                assert_eq!(
                    m.feasible()[m.index(iw, it, k)],
                    z >= lo - 1e-6 && z <= hi + 1e-6
                );
            }
        }
    }
}

#[test]
fn detection_stops_soon_after_the_true_settling_time() {
    // After a load step every signal of the analytic plant moves as e^{-t/tau_load};
    // signal i settles (band range_tol/2 and slope deriv_tol, in its scale) at
    // t_i = tau·ln(|ΔY_i| / min(range_tol·σ_i/2, tau·deriv_tol·σ_i)).
    let (_, report) = generated();
    let p = AnalyticParams::default();
    let g = MapGrids::default();
    let d = g.detector;
    let scales = g.scales.as_array();
    let step = g.trn.f_trn_n.axis("f").unwrap().step();
    let mut checked = 0;
    let pts = &report.points;
    for w in pts.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        if a.map != "trn"
            || a.line != b.line
            || a.status != PointStatus::Settled
            || b.status != PointStatus::Settled
        {
            continue;
        }
        // Within one regime (positive force: the ICE alone drives, no limit active),
        // so that the response is a pure exponential.
        if !(a.key > 1.0 && b.key > a.key && b.key - a.key < 1.01 * step) {
            continue;
        }
        let mut t_true: f64 = 0.0;
        // The first seven signals: those with a scale.
        for ((&sb, &sa), &scale) in b.signals.iter().zip(&a.signals).zip(&scales) {
            let dy = (sb - sa).abs();
            let band = (d.range_tol * scale / 2.0).min(p.tau_load_s * d.deriv_tol_per_s * scale);
            if dy > band {
                t_true = t_true.max(p.tau_load_s * (dy / band).ln());
            }
        }
        let bound = t_true.max(d.min_time_s) + d.window_s + 2.0 * d.dt_s;
        assert!(
            b.duration_s <= bound,
            "line {}: detected after {} s, bound {bound} s\n{a:?}\n{b:?}",
            b.line,
            b.duration_s
        );
        checked += 1;
    }
    assert!(checked > 100, "{checked}");
}

/// The default grids with fewer lines: a third of the speeds (ICE, EM1,
/// transmission, EM2) and the two ends of the held temperature and soc. Each
/// line keeps its points (the map's last axis), so the warm starts and the
/// settling detection along it are those of the default grids.
fn fewer_lines() -> MapGrids {
    let mut g = MapGrids::default();
    g.ice.omega_s_rad_s.n = 5;
    g.ice.temp_c.n = 2;
    g.em1.omega_s_rad_s.n = 5;
    g.em1.soc.n = 2;
    g.trn.v_veh_mps.n = 4;
    g.em2.v_veh_mps.n = 4;
    g.em2.soc.n = 2;
    g
}

#[test]
fn warm_start_and_detection_need_five_times_fewer_simulated_seconds() {
    // On a quarter of the default grids' lines: the fixed-horizon run
    // simulates every point for the whole horizon (on the default grids
    // 13× the adaptive run's simulated time, 14× here, same 145 s horizon),
    // so the comparison is made on fewer lines.
    let factory = AnalyticFactory::default();
    let (_, adaptive) = MapGenerator::new(&factory, fewer_lines(), GeneratorOptions::default())
        .unwrap()
        .generate(&NoObserver)
        .unwrap();
    // The longest time any adaptive point needed (from a reset or a jump) sets a fair fixed horizon.
    let longest = adaptive
        .points
        .iter()
        .map(|p| p.duration_s)
        .fold(0.0, f64::max);
    let horizon_s = (1.2 * longest).ceil();
    let options = GeneratorOptions {
        mode: Mode::FixedHorizon { horizon_s },
        ..Default::default()
    };
    let (_, fixed) = MapGenerator::new(&factory, fewer_lines(), options)
        .unwrap()
        .generate(&NoObserver)
        .unwrap();
    let ratio = fixed.simulated_s_total / adaptive.simulated_s_total;
    eprintln!(
        "adaptive {:.0} s, fixed horizon {horizon_s} s: {:.0} s, ratio {ratio:.1}",
        adaptive.simulated_s_total, fixed.simulated_s_total
    );
    assert!(ratio >= 5.0, "ratio {ratio}");
}

#[test]
fn the_mild_plant_has_no_em2_map() {
    let factory = AnalyticFactory {
        without_em2: true,
        ..Default::default()
    };
    let mut grids = MapGrids::default();
    grids.ice.temp_c.n = 2;
    grids.ice.omega_s_rad_s.n = 4;
    grids.em1.omega_s_rad_s.n = 4;
    grids.trn.v_veh_mps.n = 4;
    let (maps, report) = MapGenerator::new(&factory, grids, GeneratorOptions::default())
        .unwrap()
        .generate(&NoObserver)
        .unwrap();
    assert!(maps.em2.is_none());
    assert_eq!(report.em2.points, 0);
}

#[test]
fn qs_model_reproduces_steady_states_off_grid() {
    let (maps, _) = generated();
    let p = AnalyticParams::default();
    let qs = QsModel::new(maps);
    // The QS model at the demand (v_mps, f_veh_n) in the state (coolant_temp_c, soc).
    let evaluate = |v_mps, f_veh_n, coolant_temp_c, soc, u: &QsControl| {
        qs.evaluate(
            &SampleDemand { v_mps, f_veh_n },
            &QsState {
                coolant_temp_c,
                soc,
            },
            u,
        )
    };
    // ICE-only driving in 3rd gear at an off-grid speed and torque.
    let (v, gear, temp, soc) = (13.7, 3u8, 63.0, 0.47);
    let f_veh = 850.0;
    let [omega, tau_s] = p.expected_trn(gear, v, f_veh);
    let tau_em1 = 7.3;
    let tau_ice = tau_s - tau_em1;
    let u = QsControl {
        engine_on: true,
        gear,
        tau_ice_nm: tau_ice,
        f_em2_n: 120.0,
        ..Default::default()
    };
    let r = evaluate(v, f_veh + 120.0, temp, soc, &u).expect("feasible");
    assert!(
        (r.omega_s_rad_s - omega).abs() < 1e-6 * omega,
        "{} vs {omega}",
        r.omega_s_rad_s
    );
    assert!((r.tau_em1_nm - tau_em1).abs() < 0.01, "{}", r.tau_em1_nm);
    let ice = p.expected_ice(omega, tau_ice, temp, 0.5);
    assert!(
        (r.fuel_kg_s - ice[0]).abs() < 0.01 * ice[0],
        "fuel {} vs {}",
        r.fuel_kg_s,
        ice[0]
    );
    assert!(
        (r.coolant_rate_k_s - ice[1]).abs() < 0.02 * ice[1].abs().max(0.05),
        "dT {} vs {}",
        r.coolant_rate_k_s,
        ice[1]
    );
    let dsoc = ice[2] + p.expected_em1(omega, tau_em1, soc)[0] + p.expected_em2(v, 120.0, soc)[0];
    assert!(
        (r.soc_rate_per_s - dsoc).abs() < 0.01 * dsoc.abs(),
        "dsoc {} vs {dsoc}",
        r.soc_rate_per_s
    );
    // Series mode in neutral: EM2 drives, the engine charges through EM1.
    let u = QsControl {
        engine_on: true,
        gear: 0,
        omega_s_rad_s: 250.0,
        tau_ice_nm: 70.0,
        f_em2_n: 500.0,
    };
    let r = evaluate(11.0, 500.0, 90.0, 0.5, &u).expect("feasible");
    let expect = p.expected_ice(250.0, 70.0, 90.0, 0.5)[2]
        + p.expected_em1(250.0, -70.0, 0.5)[0]
        + p.expected_em2(11.0, 500.0, 0.5)[0];
    assert!(
        (r.soc_rate_per_s - expect).abs() < 0.01 * expect.abs(),
        "{} vs {expect}",
        r.soc_rate_per_s
    );
    // Beyond the engine's torque: infeasible.
    let u = QsControl {
        engine_on: true,
        gear: 3,
        tau_ice_nm: 175.0,
        ..Default::default()
    };
    assert!(evaluate(13.7, 2000.0, 90.0, 0.5, &u).is_none());
}
