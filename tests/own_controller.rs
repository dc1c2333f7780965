//! The DP optimum is never worse than the plant's own rule-based controller
//! evaluated on the same QS model (issue 6 acceptance).
//!
//! The reference plant drives NEDC with its own ECU; its choices per sample
//! (gear, engine on, engine torque, EM2 force, shaft speed — read from the
//! plant's internals, which the black-box contract does not expose) are
//! replayed through the QS model with [`HevProblem::evaluate`], costed with
//! the study's criterion. The DP then solves the same problem, ending at the
//! soc the rule ended at, and must cost no more.

use capsimo::hev::HevProblem;
use capsimo::plant::{Cycle, InitialState, Plant, PlantInputs, ReferencePlant};
use capsimo::qsmodel::{NoObserver, PowertrainMaps, QsControl};
use capsimo::{
    FileResolver, MapCache, PlantResolver, QuietRun, RunOptions, Study, run_study, simulate_demand,
};

const T0_C: f64 = 90.0;

/// The rule's choices per interval of `cycle` (1 s samples, 0.1 s sub-steps).
fn rule_controls(plant_file: &std::path::Path, cycle: &Cycle) -> Vec<QsControl> {
    let mut p = ReferencePlant::from_file(plant_file).unwrap();
    p.reset(&InitialState {
        soc: 0.5,
        coolant_temp_c: T0_C,
        v_veh_mps: 0.0,
    })
    .unwrap();
    let t = cycle.time_s();
    let mut out = Vec::new();
    for k in 0..t.len() - 1 {
        let subs = 10_u32;
        let h = (t[k + 1] - t[k]) / f64::from(subs);
        let (mut fuelled, mut closed, mut tau, mut f2, mut w, mut gears) =
            (0_u32, 0_u32, 0.0, 0.0, 0.0, [0usize; 16]);
        for j in 1..=subs {
            let (v_dem, grade) = cycle.at(t[k] + f64::from(j) * h);
            p.set_inputs(&PlantInputs {
                v_dem_mps: v_dem,
                slope_rad: grade.atan(),
                ..PlantInputs::default()
            })
            .unwrap();
            p.advance(h).unwrap();
            let (o, i) = (p.observe(), p.internals());
            if i.engine_fuelled {
                fuelled += 1;
                tau += i.ice_nm;
            }
            closed += u32::from(i.clutch_closed);
            f2 += i.em2_n;
            w += o.omega_s_rad_s;
            gears[usize::from(o.gear).min(15)] += 1;
        }
        let gear = (0..16).max_by_key(|&g| gears[g]).unwrap() as u8;
        let engine_on = 2 * fuelled > subs;
        out.push(QsControl {
            // A clutch open for most of the interval (electric or series
            // driving) is neutral in the QS model; a shift's short opening is not.
            gear: if 2 * closed > subs { gear } else { 0 },
            engine_on,
            tau_ice_nm: if fuelled > 0 {
                tau / f64::from(fuelled)
            } else {
                0.0
            },
            // An idle EM2 (beyond its speed range at 120 km/h) is exactly 0.
            f_em2_n: if (f2 / f64::from(subs)).abs() < 1e-6 {
                0.0
            } else {
                f2 / f64::from(subs)
            },
            omega_s_rad_s: w / f64::from(subs),
        });
    }
    out
}

/// The rule's cost on the QS model (the DP's stage costs) and its final soc;
/// samples where the QS model rejects the rule's exact choice take the
/// nearest one it accepts (counted).
fn rule_cost<M: PowertrainMaps>(
    p: &HevProblem<'_, M>,
    controls: &[QsControl],
) -> (f64, f64, usize) {
    let c = *p.criterion();
    let h = p.demand().h_s;
    let (mut temp, mut soc) = (T0_C, c.soc0);
    let (mut gear, mut on) = (0_u8, false);
    let (mut cost, mut substituted) = (0.0, 0);
    for (k, u) in controls.iter().enumerate() {
        // Without EM1 a running engine in gear gives exactly the shaft
        // torque (the QS model's, which the rule's mean torque only nears).
        // (A sample fuelled for less than half its sub-steps counts as off;
        // without EM1 the engine alone is the other way to do it.)
        // Decoupled (standing, or in neutral) it idles: no shaft torque.
        let alone = p.demand().sample(k).and_then(|d| {
            if p.qs().maps().parts().em1 {
                return None;
            }
            let idle = p.qs().maps().ice_speed_range().0;
            let (tau_ice_nm, omega_s_rad_s) = if u.gear > 0 && !d.standstill() {
                (p.qs().in_gear(u.gear, &d, 0.0)?.1.tau_s_nm, u.omega_s_rad_s)
            } else {
                // Its idle governor holds the idle speed within a little.
                (0.0, u.omega_s_rad_s.max(idle))
            };
            Some(QsControl {
                tau_ice_nm,
                omega_s_rad_s,
                engine_on: true,
                ..*u
            })
        });
        let mut u = match alone {
            Some(a) if u.engine_on => a,
            _ => *u,
        };
        // A series car's line never asks for less than the idle speed (its
        // lowest point): a mean below it is the spin-up of a start, which the
        // QS model (no start transient) takes at idle.
        if p.gears() == 0 && u.engine_on {
            u.omega_s_rad_s = u.omega_s_rad_s.max(p.qs().maps().ice_speed_range().0);
        }
        let u = &u;
        cost += (c.c3_engine_switch * f64::from(u8::from(u.engine_on != on))
            + c.c4_gear_shift * f64::from(u8::from(u.gear != gear)))
            * h;
        let scaled = |f: f64| QsControl {
            tau_ice_nm: u.tau_ice_nm * f,
            ..*u
        };
        let tries = [
            *u,
            scaled(0.98),
            scaled(1.02),
            scaled(0.95),
            scaled(1.05),
            scaled(0.9),
            scaled(1.1),
            scaled(0.8),
            scaled(1.2),
            QsControl {
                engine_on: false,
                ..*u
            },
            // EM2 near the end of its map's speed range (the map's bounds
            // interpolate to nothing there): the brakes or the front take it.
            QsControl { f_em2_n: 0.0, ..*u },
            QsControl {
                f_em2_n: 0.0,
                engine_on: false,
                ..*u
            },
            alone.unwrap_or(*u),
            // A launch on a slipping clutch the rule revved less than the
            // QS model's full-load torque needs.
            alone.map_or(*u, |a| QsControl {
                omega_s_rad_s: a.omega_s_rad_s * 1.5,
                ..a
            }),
            alone.map_or(*u, |a| QsControl {
                omega_s_rad_s: a.omega_s_rad_s * 2.0,
                ..a
            }),
        ];
        let (i, flow) = tries
            .iter()
            .enumerate()
            .find_map(|(i, t)| p.evaluate(k, temp, soc, t).map(|f| (i, f)))
            .unwrap_or_else(|| {
                panic!(
                    "sample {k}: no variant of the rule's choice {u:?} is feasible on the QS model"
                )
            });
        // Without EM1 the engine alone in the rule's gear is the rule's own
        // choice where its fuel cut came and went within the interval (the
        // QS model cannot blend the two): not a substitute.
        substituted += usize::from(i > 0 && !(i == tries.len() - 3 && alone.is_some()));
        gear = u.gear;
        on = tries[i].engine_on;
        cost += c.c1_fuel_per_kg * flow.fuel_kg_s * h + c.soc_window_penalty(soc) * h;
        soc += flow.soc_rate_per_s * h;
        temp = (temp + flow.coolant_rate_k_s * h).clamp(20.0, 100.0);
    }
    (cost, soc, substituted)
}

fn study_text(plant: &str, soc_final: Option<f64>) -> String {
    let plants = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("plants");
    let end = soc_final.map_or(String::new(), |s| format!("soc_final = {s}\n"));
    // A soc grid with the final soc on its middle node (a final window
    // narrower than the grid step can be out of reach of every node).
    let grid = soc_final.map_or(String::new(), |s| {
        format!("soc_min = {}\nsoc_max = {}\n", s - 0.2, s + 0.2)
    });
    // The series car's DP finds no path on a 41-point soc grid (a known
    // limitation of coarse grids with it: docs/studies.md); 161 points do.
    let soc_points = if plant.contains("series") { 161 } else { 41 };
    // The series car's generator takes more torque than the default grid
    // spans, and its line, near full load, a finer engine speed axis (at
    // 40 rad/s steps the full-load curve, concave at low speed, interpolates
    // up to 5 % below the plant's).
    let maps = if plant.contains("series") {
        "maps = { em1.tau_em1_nm = { start = -200.0, stop = 200.0, n = 41 }, ice.omega_s_rad_s = { start = 80.0, stop = 600.0, n = 27 } }\n"
    } else {
        ""
    };
    format!(
        r#"name = "own-controller"
cycle = "nedc"
step_s = 1.0
baseline = "p/hot"
[[plant]]
name = "p"
file = "{}/{plant}"
{maps}[criterion]
c1_fuel_per_kg = 1000.0
c2_soc_window = 1.0e4
soc_min = 0.3
soc_max = 0.7
c3_engine_switch = 1.0
c4_gear_shift = 0.2
c5_terminal_soc = 0.0
final_soc_tolerance = 0.002
{end}[dp]
{grid}soc_points = {soc_points}
coolant_points = 9
[[case]]
name = "hot"
t0_c = {T0_C}
"#,
        plants.display()
    )
}

/// The map cache shared by the test suite (keyed like the real cache).
fn shared_cache() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("map-cache")
}

#[test]
fn dp_is_never_worse_than_the_plants_own_controller_on_the_same_qs_model() {
    let dir = tempfile::tempdir().unwrap();
    let cache = RunOptions {
        cache_dir: Some(shared_cache()),
        no_cache: false,
        ..Default::default()
    };
    for plant in [
        "compact-conventional.toml",
        "compact-series.toml",
        "compact-mild.toml",
        "compact-combined.toml",
        "compact-conventional-stop-start.toml",
    ] {
        let path = dir.path().join("study.toml");
        std::fs::write(&path, study_text(plant, None)).unwrap();
        let study = Study::load(&path).unwrap();
        // The QS problem the study's DP solves: the plant's demand and maps.
        let entry = &study.file.plants[0];
        let source = FileResolver.resolve(&study, entry).unwrap();
        let cycle = Cycle::load(&study.cycle_arg())
            .unwrap()
            .resample(study.file.step_s)
            .unwrap();
        let (_, demand) = simulate_demand(
            source.factory.as_ref(),
            &cycle,
            study.file.plant_criterion(0).soc0,
            study.file.max_speed_error_kmh,
            &entry.name,
        )
        .unwrap();
        let maps = MapCache {
            dir: shared_cache(),
            refresh: false,
        }
        .maps(
            &entry.name,
            &source,
            &study.file.maps_of(0).unwrap(),
            &NoObserver,
        )
        .unwrap()
        .maps;
        let criterion = study.file.criterion_of(0, 0);
        let problem = HevProblem::new(&maps, demand.demand, criterion, study.file.dp).unwrap();
        let plant_file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("plants")
            .join(plant);
        let controls = rule_controls(&plant_file, &cycle);
        let (rule, rule_soc, substituted) = rule_cost(&problem, &controls);
        // Without EM1 every choice of the rule is on the maps: the engine
        // gives the shaft torque in gear and idles decoupled. (The
        // conventional car's overrun in gear at 100 rad/s fell below f_ICE's
        // drag bound while its 80 rad/s lines ran slipping: 18 samples.)
        let allowed = if plant.contains("conventional") {
            0
        } else {
            controls.len() / 50
        };
        assert!(
            substituted <= allowed,
            "{plant}: {substituted} of {} samples substituted",
            controls.len()
        );
        // The DP over the same QS model, ending where the rule ended.
        let end = (rule_soc * 1e4).round() / 1e4;
        std::fs::write(&path, study_text(plant, Some(end))).unwrap();
        let study = Study::load(&path).unwrap();
        let dp = run_study(&study, &cache, &QuietRun).unwrap();
        assert!(dp.plants[0].maps_cached, "the same maps as the rule's");
        let case = &dp.cases[0];
        assert!(
            (case.soc_final - end).abs() <= 0.002 + 1e-9,
            "{plant}: DP ends at {}",
            case.soc_final
        );
        eprintln!(
            "{plant}: rule on the QS model {rule:.1} (final soc {rule_soc:.4}, {substituted} samples substituted), DP {:.1} ({:.1} g fuel)",
            case.cost, case.fuel_g
        );
        // The rule's end soc is rounded to 1e-4 for the study file; that much
        // soc is worth well under 1 g (soc_value_g ~ 400-600 g per unit).
        assert!(
            case.cost <= rule + 0.1,
            "{plant}: DP {} is worse than the rule {rule}",
            case.cost
        );
    }
}
