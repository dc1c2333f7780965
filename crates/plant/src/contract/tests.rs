//! Tests of the contract's checks and of a minimal plant behind it.

use super::*;

fn info() -> PlantInfo {
    PlantInfo {
        reports_battery_power: false,
        name: "test".into(),
        gears: 6,
        parts: crate::Parts::MILD,
        split_commands: false,
        mass_kg: 1000.0,
        fuel_lhv_j_per_kg: 42.5e6,
        fuel_density_kg_per_m3: 745.0,
        battery: None,
        emissions: vec![],
        ratings: crate::Ratings::default(),
        plug_in: false,
    }
}

fn rejected_field(inputs: &PlantInputs, info: &PlantInfo) -> &'static str {
    match check_inputs(inputs, info) {
        Err(PlantError::InvalidInput { name, .. }) => name,
        other => panic!("expected InvalidInput, got {other:?}"),
    }
}

#[test]
fn default_inputs_are_valid_and_enable_everything() {
    let inputs = PlantInputs::default();
    assert_eq!(inputs.enables, Enables::ALL);
    assert!(check_inputs(&inputs, &info()).is_ok());
    assert!(check_initial_state(&InitialState::default()).is_ok());
}

#[test]
fn map_enable_patterns_match_the_spec_table() {
    let bits = |e: Enables| [e.ice, e.em1, e.em2, e.brake].map(u8::from);
    assert_eq!(bits(Enables::ICE_MAP), [1, 0, 0, 1]);
    assert_eq!(bits(Enables::EM1_MAP), [0, 1, 0, 1]);
    assert_eq!(bits(Enables::TRN_MAP), [1, 1, 0, 1]);
    assert_eq!(bits(Enables::EM2_MAP), [0, 0, 1, 0]);
}

#[test]
fn every_bad_input_is_named() {
    let info = info();
    let base = PlantInputs::default();
    let cases: [(PlantInputs, &str); 9] = [
        (
            PlantInputs {
                f_load_n: f64::NAN,
                ..base
            },
            "f_load_n",
        ),
        (
            PlantInputs {
                tau_load_nm: f64::INFINITY,
                ..base
            },
            "tau_load_nm",
        ),
        (
            PlantInputs {
                soc_ext_per_s: f64::NAN,
                ..base
            },
            "soc_ext_per_s",
        ),
        (
            PlantInputs {
                coolant_ext_k_per_s: f64::NEG_INFINITY,
                ..base
            },
            "coolant_ext_k_per_s",
        ),
        (
            PlantInputs {
                v_dem_mps: -1.0,
                ..base
            },
            "v_dem_mps",
        ),
        (
            PlantInputs {
                slope_rad: 1.0,
                ..base
            },
            "slope_rad",
        ),
        (
            PlantInputs {
                gear_hold: Some(7),
                ..base
            },
            "gear_hold",
        ),
        (
            PlantInputs {
                split: SplitCommand {
                    ice_torque_nm: Some(10.0),
                    ..Default::default()
                },
                ..base
            },
            "split.ice_torque_nm",
        ),
        (
            PlantInputs {
                split: SplitCommand {
                    engine_on: Some(true),
                    ..Default::default()
                },
                ..base
            },
            "split.engine_on",
        ),
    ];
    for (inputs, field) in cases {
        assert_eq!(rejected_field(&inputs, &info), field);
    }
}

#[test]
fn held_gears_and_supported_split_commands_pass_when_finite() {
    let info = info();
    let base = PlantInputs::default();
    // Gear 6 and neutral are fine on a 6-speed.
    assert!(
        check_inputs(
            &PlantInputs {
                gear_hold: Some(6),
                ..base
            },
            &info
        )
        .is_ok()
    );
    assert!(
        check_inputs(
            &PlantInputs {
                gear_hold: Some(0),
                ..base
            },
            &info
        )
        .is_ok()
    );
    // Split commands are accepted when the plant supports them, but must be finite.
    let supporting = PlantInfo {
        split_commands: true,
        parts: crate::Parts::HYBRID,
        ..info
    };
    let split = SplitCommand {
        ice_torque_nm: Some(50.0),
        em2_force_n: Some(-300.0),
        ..Default::default()
    };
    assert!(check_inputs(&PlantInputs { split, ..base }, &supporting).is_ok());
    let split = SplitCommand {
        shaft_speed_rad_s: Some(f64::NAN),
        ..Default::default()
    };
    assert_eq!(
        rejected_field(&PlantInputs { split, ..base }, &supporting),
        "split.shaft_speed_rad_s"
    );
}

#[test]
fn bad_initial_states_are_named() {
    let name = |init: InitialState| match check_initial_state(&init) {
        Err(PlantError::InvalidInput { name, .. }) => name,
        other => panic!("expected InvalidInput, got {other:?}"),
    };
    let base = InitialState::default();
    assert_eq!(name(InitialState { soc: 1.2, ..base }), "soc");
    assert_eq!(
        name(InitialState {
            soc: f64::NAN,
            ..base
        }),
        "soc"
    );
    assert_eq!(
        name(InitialState {
            coolant_temp_c: 400.0,
            ..base
        }),
        "coolant_temp_c"
    );
    assert_eq!(
        name(InitialState {
            v_veh_mps: -3.0,
            ..base
        }),
        "v_veh_mps"
    );
}

#[test]
fn observations_must_be_finite_with_gear_in_range() {
    let info = info();
    let good = Observation {
        t_s: 1.0,
        soc: 0.5,
        gear: 3,
        ..Default::default()
    };
    assert!(check_observation(&good, &info).is_ok());
    let err = check_observation(
        &Observation {
            fuel_flow_kg_s: f64::NAN,
            ..good
        },
        &info,
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            PlantError::BadObservation {
                field: "fuel_flow",
                ..
            }
        ),
        "{err}"
    );
    let err = check_observation(&Observation { gear: 9, ..good }, &info).unwrap_err();
    assert!(
        matches!(err, PlantError::BadObservation { field: "gear", .. }),
        "{err}"
    );
    assert!(err.to_string().contains("t = 1.000 s"), "{err}");
}

#[test]
fn reported_emission_flows_must_be_finite_and_not_negative() {
    let reporting = PlantInfo {
        emissions: vec![Species::Nox, Species::Co],
        ratings: crate::Ratings::default(),
        plug_in: false,
        ..info()
    };
    let good = Observation {
        t_s: 2.0,
        engine_out_kg_s: [1e-6, f64::NAN, 0.0],
        ..Default::default()
    };
    // HC is not reported: its slot is not read.
    assert!(check_observation(&good, &reporting).is_ok());
    for (flows, field) in [
        ([-1e-6, 0.0, 0.0], "nox_flow"),
        ([0.0, 0.0, f64::INFINITY], "co_flow"),
    ] {
        let err = check_observation(
            &Observation {
                engine_out_kg_s: flows,
                ..good
            },
            &reporting,
        )
        .unwrap_err();
        assert!(
            matches!(err, PlantError::BadObservation { field: f, .. } if f == field),
            "{err}"
        );
    }
    for s in Species::ALL {
        assert_eq!(Species::from_key(s.key()), Some(s));
        assert_eq!(ENGINE_OUT_FIELDS[s.index()], format!("{}_flow", s.key()));
    }
    assert_eq!(Species::from_key("pm"), None);
}

#[test]
fn a_reported_battery_power_must_be_finite_and_an_unreported_one_is_not_read() {
    let reporting = PlantInfo {
        reports_battery_power: true,
        ..info()
    };
    // Either sign is a power: > 0 discharging, < 0 charging.
    for p_w in [12.5e3, -8.0e3, 0.0] {
        let obs = Observation {
            battery_power_w: p_w,
            ..Default::default()
        };
        assert!(check_observation(&obs, &reporting).is_ok(), "{p_w} W");
    }
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let obs = Observation {
            t_s: 3.0,
            battery_power_w: bad,
            ..Default::default()
        };
        let err = check_observation(&obs, &reporting).unwrap_err();
        assert!(
            matches!(
                err,
                PlantError::BadObservation {
                    field: BATTERY_POWER_FIELD,
                    ..
                }
            ),
            "{err}"
        );
        assert!(err.to_string().contains("battery_power"), "{err}");
        // Not reported: the slot is not read.
        assert!(check_observation(&obs, &info()).is_ok(), "{bad}");
    }
}

/// A point mass driven by a first-order speed controller: the smallest
/// honest plant, to show the trait is object-safe and factory-built.
struct PointMass {
    obs: Observation,
    inputs: PlantInputs,
    ready: bool,
}

impl Plant for PointMass {
    fn info(&self) -> PlantInfo {
        info()
    }
    fn reset(&mut self, init: &InitialState) -> Result<(), PlantError> {
        check_initial_state(init)?;
        self.obs = Observation {
            soc: init.soc,
            coolant_temp_c: init.coolant_temp_c,
            v_veh_mps: init.v_veh_mps,
            ..Default::default()
        };
        self.inputs = PlantInputs {
            v_dem_mps: init.v_veh_mps,
            ..Default::default()
        };
        self.ready = true;
        Ok(())
    }
    fn set_inputs(&mut self, inputs: &PlantInputs) -> Result<(), PlantError> {
        check_inputs(inputs, &self.info())?;
        self.inputs = *inputs;
        Ok(())
    }
    fn advance(&mut self, dt_s: f64) -> Result<(), PlantError> {
        if !self.ready {
            return Err(PlantError::NotReset);
        }
        let driven = self.inputs.enables.ice || self.inputs.enables.em1;
        let target = if driven { self.inputs.v_dem_mps } else { 0.0 };
        let decay = (-dt_s / 2.0).exp();
        self.obs.v_veh_mps = target + (self.obs.v_veh_mps - target) * decay;
        self.obs.soc += self.inputs.soc_ext_per_s * dt_s;
        self.obs.dsoc_dt_per_s = self.inputs.soc_ext_per_s;
        self.obs.t_s += dt_s;
        Ok(())
    }
    fn observe(&self) -> Observation {
        self.obs
    }
}

struct PointMassFactory;

impl PlantFactory for PointMassFactory {
    fn create(&self) -> Result<Box<dyn Plant>, PlantError> {
        Ok(Box::new(PointMass {
            obs: Observation::default(),
            inputs: PlantInputs::default(),
            ready: false,
        }))
    }
}

#[test]
fn boxed_plants_from_a_factory_run_in_parallel_workers() {
    let factory: &dyn PlantFactory = &PointMassFactory;
    assert_eq!(factory.max_instances(), None);
    let speeds: Vec<f64> = std::thread::scope(|scope| {
        let handles: Vec<_> = (1..=4)
            .map(|k| {
                scope.spawn(move || {
                    let mut plant = factory.create().unwrap();
                    assert!(matches!(plant.advance(0.1), Err(PlantError::NotReset)));
                    plant.reset(&InitialState::default()).unwrap();
                    plant
                        .set_inputs(&PlantInputs {
                            v_dem_mps: f64::from(k),
                            ..Default::default()
                        })
                        .unwrap();
                    for _ in 0..400 {
                        plant.advance(0.1).unwrap();
                    }
                    let obs = plant.observe();
                    assert!((obs.t_s - 40.0).abs() < 1e-9);
                    obs.v_veh_mps
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    for (k, v) in speeds.iter().enumerate() {
        assert!((v - (k as f64 + 1.0)).abs() < 1e-6, "worker {k}: {v}");
    }
}

#[test]
fn observation_fields_and_values_agree() {
    let obs = Observation {
        t_s: 1.0,
        gear: 2,
        omega_s_rad_s: 7.0,
        ..Default::default()
    };
    let values = obs.values();
    assert_eq!(values.len(), Observation::FIELDS.len());
    assert_eq!(values[0], 1.0);
    assert_eq!(values[5], 2.0);
    assert_eq!(values[10], 7.0);
    assert_eq!(Observation::FIELDS[10], ("omega_s", "rad/s"));
}
