use super::*;
use capsimo_plant::{Plant, ReferencePlant};
use std::path::PathBuf;

fn plant_info(file: &str) -> PlantInfo {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../plants")
        .join(file);
    ReferencePlant::from_file(&path).unwrap().info()
}

fn spec(preset: &str) -> CostSpec {
    CostSpec {
        preset: preset.into(),
        ..CostSpec::default()
    }
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * b.abs().max(1.0)
}

#[test]
fn the_reference_ratings_are_the_hand_computed_sizes() {
    let s = ComponentSizes::of(&plant_info("compact-combined.toml")).unwrap();
    // Peaks of the plant file's torque curves: 151 N·m × 628.3 rad/s,
    // 70 N·m × 350 rad/s, 55 N·m × 890 rad/s.
    assert!(close(s.engine_kw, 94.8733, 1e-12), "{s:?}");
    assert!(close(s.em1_kw.unwrap(), 24.5, 1e-12), "{s:?}");
    assert!(close(s.em2_kw.unwrap(), 48.95, 1e-12), "{s:?}");
    // 75 cells × 7 A·h × the cell OCV at soc 0.5 (between 3.518 V at 0.4
    // and 3.616 V at 0.6: 3.567 V) = 1.872675 kWh.
    assert!(
        close(s.battery_kwh.unwrap(), 75.0 * 7.0 * 3.567 / 1000.0, 1e-12),
        "{s:?}"
    );
    let mild = ComponentSizes::of(&plant_info("compact-mild.toml")).unwrap();
    assert_eq!(mild.em2_kw, None);
}

#[test]
fn every_preset_reproduces_the_hand_computed_cost_of_the_combined_car() {
    let info = plant_info("compact-combined.toml");
    let (m1, m2, b) = (24.5, 48.95, 1.872675);
    // By hand from the quoted source rows (see presets.rs), markup 1.5:
    let hand = [
        (
            "epa-omega-2019",
            // 4 cylinders × (726.27 − 4 × 28.814) + 400 $/L × 1.9 L
            1.5 * (4.0 * (726.27 - 4.0 * 28.814) + 400.0 * 1.9),
            1.5 * ((6.91 + 2.4) * m1 - 8.64 + 231.0),
            1.5 * ((6.91 + 2.4) * m2 - 8.64 + 231.0),
            1.5 * (33.4410 * b + 1096.233),
        ),
        (
            "epa-omega-2022",
            1.5 * (324.71 * 1.9 + 632.34),
            1.5 * (1.1097 * m1 + 323.22 + 1.26 * m1 + 559.0),
            1.5 * (1.1097 * m2 + 323.22 + 1.26 * m2 + 559.0),
            1.5 * (146.1935 * b + 612.069),
        ),
    ];
    assert_eq!(hand.len(), presets().len(), "a preset without a hand check");
    for (name, engine, em1, em2, battery) in hand {
        let c = spec(name).resolve().unwrap().component_cost(&info).unwrap();
        assert!(
            close(c.engine_usd, engine, 1e-9),
            "{name}: {c:?} vs {engine}"
        );
        assert!(close(c.em1_usd, em1, 1e-9), "{name}: {c:?}");
        assert!(close(c.em2_usd, em2, 1e-9), "{name}: {c:?}");
        assert!(close(c.battery_usd, battery, 1e-9), "{name}: {c:?}");
        assert!(
            close(c.total_usd, engine + em1 + em2 + battery, 1e-12),
            "{name}"
        );
    }
}

#[test]
fn a_mild_car_has_no_em2_cost_and_the_plug_in_pays_for_its_larger_pack() {
    let pricing = spec("epa-omega-2019").resolve().unwrap();
    let mild = pricing
        .component_cost(&plant_info("compact-mild.toml"))
        .unwrap();
    assert_eq!(mild.em2_usd, 0.0);
    assert_eq!(
        mild.total_usd,
        mild.engine_usd + mild.em1_usd + mild.battery_usd
    );
    let hev = pricing
        .component_cost(&plant_info("compact-combined.toml"))
        .unwrap();
    let phev = pricing
        .component_cost(&plant_info("compact-combined-plugin.toml"))
        .unwrap();
    // 35 A·h instead of 7: 4 × 1.872675 kWh more at 33.441 $/kWh × 1.5.
    let more = 1.5 * 33.4410 * 4.0 * 1.872675;
    assert!(
        close(phev.battery_usd - hev.battery_usd, more, 1e-9),
        "{phev:?} {hev:?}"
    );
    assert_eq!(phev.engine_usd, hev.engine_usd);
}

#[test]
fn each_override_replaces_exactly_its_coefficient() {
    let base = spec("epa-omega-2022").resolve().unwrap();
    let keys = base.coefficients();
    for (i, (key, _, value)) in keys.iter().enumerate() {
        let new = value + 1.25;
        let mut s = spec("epa-omega-2022");
        let slot = match *key {
            "markup" => &mut s.markup,
            "engine_usd_per_kw" => &mut s.engine_usd_per_kw,
            "engine_usd" => &mut s.engine_usd,
            "em_usd_per_kw" => &mut s.em_usd_per_kw,
            "em_usd" => &mut s.em_usd,
            "battery_usd_per_kwh" => &mut s.battery_usd_per_kwh,
            "battery_usd" => &mut s.battery_usd,
            other => panic!("coefficient {other} has no override"),
        };
        *slot = Some(new);
        let got = s.resolve().unwrap().coefficients();
        for (j, ((k0, u0, v0), (k1, u1, v1))) in keys.iter().zip(&got).enumerate() {
            assert_eq!((k0, u0), (k1, u1));
            let want = if i == j { new } else { *v0 };
            assert_eq!(*v1, want, "override of {key} changed {k1}");
        }
    }
    assert_eq!(keys.len(), 7);
}

#[test]
fn the_coefficients_name_the_dollar_year_and_recompute_the_cost() {
    let p = spec("epa-omega-2019").resolve().unwrap();
    let units: Vec<_> = p.coefficients().iter().map(|c| c.1).collect();
    assert_eq!(
        units,
        [
            "1",
            "USD2019/kW",
            "USD2019",
            "USD2019/kW",
            "USD2019",
            "USD2019/kWh",
            "USD2019"
        ]
    );
    assert_eq!(p.dollar_year, 2019);
    assert!(p.source.contains("powertrain_cost.csv"));
    // A reader recomputes a cost from the reported coefficients alone.
    let c: std::collections::HashMap<_, _> = p
        .coefficients()
        .into_iter()
        .map(|(k, _, v)| (k, v))
        .collect();
    let sizes = ComponentSizes {
        engine_kw: 60.0,
        em1_kw: Some(15.0),
        em2_kw: None,
        battery_kwh: Some(1.2),
    };
    let cost = p.cost_of(&sizes);
    let by_hand = c["markup"]
        * (c["engine_usd_per_kw"] * 60.0
            + c["engine_usd"]
            + c["em_usd_per_kw"] * 15.0
            + c["em_usd"]
            + c["battery_usd_per_kwh"] * 1.2
            + c["battery_usd"]);
    assert!(close(cost.total_usd, by_hand, 1e-12));
    let keys: Vec<_> = cost.entries().iter().map(|e| e.0).collect();
    assert_eq!(
        keys,
        [
            "engine_usd",
            "em1_usd",
            "em2_usd",
            "battery_usd",
            "total_usd"
        ]
    );
}

#[test]
fn an_unknown_preset_lists_the_presets() {
    let err = spec("omega").resolve().unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, CostError::UnknownPreset { .. }));
    assert!(msg.contains("\"omega\""), "{msg}");
    for p in presets() {
        assert!(msg.contains(p.name), "{msg}");
    }
}

#[test]
fn a_negative_or_nan_price_is_named() {
    for (value, key) in [
        (-1.0, "em_usd"),
        (f64::NAN, "battery_usd_per_kwh"),
        (0.0, "markup"),
    ] {
        let mut s = spec("epa-omega-2019");
        match key {
            "em_usd" => s.em_usd = Some(value),
            "battery_usd_per_kwh" => s.battery_usd_per_kwh = Some(value),
            _ => s.markup = Some(value),
        }
        let err = s.resolve().unwrap_err();
        assert!(
            matches!(err, CostError::BadCoefficient { key: k, .. } if k == key),
            "{err}"
        );
        assert!(
            err.to_string().contains(&format!("[cost] {key} = ")),
            "{err}"
        );
    }
    // A zero price is a price.
    let mut s = spec("epa-omega-2019");
    s.engine_usd = Some(0.0);
    assert_eq!(s.resolve().unwrap().engine.fixed, 0.0);
}

#[test]
fn a_missing_rating_names_the_plant_and_the_rating() {
    let mut info = plant_info("compact-combined.toml");
    info.ratings.em2_kw = None;
    let pricing = spec("epa-omega-2019").resolve().unwrap();
    let err = pricing.component_cost(&info).unwrap_err();
    let msg = err.to_string();
    assert!(
        matches!(
            err,
            CostError::MissingRating {
                rating: "em2_kw",
                ..
            }
        ),
        "{err:?}"
    );
    assert!(
        msg.contains("compact-combined") && msg.contains("em2_kw"),
        "{msg}"
    );
    assert!(msg.contains("[cost]"), "{msg}");
    // Without EM2 the same missing rating is an absent machine.
    info.parts.em2 = false;
    assert_eq!(pricing.component_cost(&info).unwrap().em2_usd, 0.0);
    info.battery = None;
    let msg = pricing.component_cost(&info).unwrap_err().to_string();
    assert!(msg.contains("battery_kwh"), "{msg}");
}

#[test]
fn a_negative_rating_is_named() {
    let mut info = plant_info("compact-mild.toml");
    info.ratings.engine_kw = Some(-3.0);
    let err = spec("epa-omega-2022")
        .resolve()
        .unwrap()
        .component_cost(&info)
        .unwrap_err();
    assert!(
        matches!(&err, CostError::BadRating { rating: "engine_kw", value, .. } if *value == -3.0),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains("compact-mild") && msg.contains("engine_kw"),
        "{msg}"
    );
}

#[test]
fn the_specs_read_from_toml_and_refuse_unknown_keys() {
    let s: CostSpec = toml::from_str("preset = \"epa-omega-2019\"\nem_usd = 100.0").unwrap();
    assert_eq!(s.em_usd, Some(100.0));
    let err = toml::from_str::<CostSpec>("preset = \"x\"\nmotor_usd = 1.0").unwrap_err();
    assert!(err.to_string().contains("motor_usd"), "{err}");
    let t: TcoSpec =
        toml::from_str("years = 10\nkm_per_year = 15000\ndiscount_rate = 0.03").unwrap();
    assert_eq!(t.years, 10.0);
    assert!(
        toml::from_str::<TcoSpec>("years = 1\nkm_per_year = 1\ndiscount_rate = 0\nrate = 1")
            .is_err()
    );
}

fn tco_spec(years: f64, rate: f64) -> TcoSpec {
    TcoSpec {
        years,
        km_per_year: 15_000.0,
        discount_rate: rate,
    }
}

#[test]
fn tco_matches_the_annuity_closed_form_and_a_year_by_year_sum() {
    let (component, per_km) = (6_000.0, 0.08);
    let e = 15_000.0 * per_km;
    for (n, r) in [(10.0, 0.05), (1.0, 0.03), (7.0, 0.2), (12.0, 1e-9)] {
        let t = tco(component, per_km, &tco_spec(n, r));
        let annuity = e * (1.0 - (1.0 + r).powf(-n)) / r;
        assert!(
            close(t.energy_discounted, annuity, 1e-7),
            "n {n} r {r}: {t:?} vs {annuity}"
        );
        let brute: f64 = (1..=n as i32).map(|k| e / (1.0 + r).powi(k)).sum();
        assert!(
            close(t.energy_discounted, brute, 1e-12),
            "n {n} r {r}: {t:?} vs {brute}"
        );
        assert!(close(t.total, component + brute, 1e-12));
        assert!(close(t.cost_per_km, t.total / (n * 15_000.0), 1e-15));
    }
}

#[test]
fn a_fractional_year_pays_its_part_at_its_end() {
    let e = 15_000.0 * 0.1;
    let (n, r) = (8.4, 0.04);
    let t = tco(0.0, 0.1, &tco_spec(n, r));
    let brute: f64 =
        (1..=8).map(|k| e / 1.04f64.powi(k)).sum::<f64>() + 0.4 * e / 1.04f64.powf(8.4);
    assert!(close(t.energy_discounted, brute, 1e-12), "{t:?} vs {brute}");
    // Half a year alone: half the energy, discounted half a year.
    let half = tco(0.0, 0.1, &tco_spec(0.5, r));
    assert!(
        close(half.energy_discounted, 0.5 * e / 1.04f64.sqrt(), 1e-12),
        "{half:?}"
    );
}

#[test]
fn rate_zero_is_the_plain_sum_exactly() {
    for n in [1.0, 10.0, 8.4, 0.25] {
        let t = tco(1_000.0, 0.07, &tco_spec(n, 0.0));
        assert_eq!(t.energy_discounted, 15_000.0 * 0.07 * n, "{n}");
    }
    // and the small-rate limit joins it
    let tiny = tco(0.0, 0.07, &tco_spec(10.0, 1e-12)).energy_discounted;
    assert!(close(tiny, 15_000.0 * 0.07 * 10.0, 1e-10), "{tiny}");
}

#[test]
fn bad_tco_values_are_named() {
    let ok = tco_spec(10.0, 0.05);
    assert_eq!(ok.validate(), Ok(()));
    for (s, key) in [
        (TcoSpec { years: 0.0, ..ok }, "years"),
        (
            TcoSpec {
                years: f64::INFINITY,
                ..ok
            },
            "years",
        ),
        (
            TcoSpec {
                km_per_year: -1.0,
                ..ok
            },
            "km_per_year",
        ),
        (
            TcoSpec {
                discount_rate: f64::NAN,
                ..ok
            },
            "discount_rate",
        ),
        (
            TcoSpec {
                discount_rate: -0.01,
                ..ok
            },
            "discount_rate",
        ),
    ] {
        let err = s.validate().unwrap_err();
        assert!(
            matches!(err, CostError::BadTco { key: k, .. } if k == key),
            "{err}"
        );
        assert!(
            err.to_string().starts_with(&format!("[tco] {key} = ")),
            "{err}"
        );
    }
}

#[test]
fn the_reference_plants_cost_what_docs_cost_md_reports() {
    // docs/cost.md, "The reference plants' figures" (USD, rounded).
    let table = [
        (
            "compact-combined.toml",
            "epa-omega-2019",
            [4806.0, 676.0, 1017.0, 1738.0, 8237.0],
        ),
        (
            "compact-mild.toml",
            "epa-omega-2019",
            [4806.0, 676.0, 0.0, 1738.0, 7220.0],
        ),
        (
            "compact-combined-plugin.toml",
            "epa-omega-2019",
            [4806.0, 676.0, 1017.0, 2114.0, 8613.0],
        ),
        (
            "compact-combined.toml",
            "epa-omega-2022",
            [1874.0, 1410.0, 1497.0, 1329.0, 6110.0],
        ),
        (
            "compact-mild.toml",
            "epa-omega-2022",
            [1874.0, 1410.0, 0.0, 1329.0, 4613.0],
        ),
        (
            "compact-combined-plugin.toml",
            "epa-omega-2022",
            [1874.0, 1410.0, 1497.0, 2971.0, 7753.0],
        ),
    ];
    for (file, preset, want) in table {
        let c = spec(preset)
            .resolve()
            .unwrap()
            .component_cost(&plant_info(file))
            .unwrap();
        for ((key, got), want) in c.entries().into_iter().zip(want) {
            assert!(
                (got - want).abs() <= 0.5,
                "{file} {preset} {key}: {got} vs {want}"
            );
        }
    }
    let c = spec("epa-omega-2019").resolve().unwrap();
    let total = c
        .component_cost(&plant_info("compact-combined.toml"))
        .unwrap()
        .total_usd;
    let t = tco(total, 0.08, &tco_spec(10.0, 0.05));
    assert!(
        (t.energy_discounted - 9266.0).abs() <= 0.5 && (t.total - 17503.0).abs() <= 0.5,
        "{t:?}"
    );
    assert!((t.cost_per_km - 0.117).abs() <= 0.0005, "{t:?}");
}
