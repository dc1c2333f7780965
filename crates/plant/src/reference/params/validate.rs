//! Validation of the parameter files: every range, and which tables and
//! keys each kind must and must not have, naming the key.

use super::*;

impl EmissionParams {
    fn check(&self, c: &mut Section) {
        let n = self.speed_rad_s.len();
        if self.nox_g_per_kg_fuel.len() != n {
            c.fail(
                "nox_g_per_kg_fuel",
                format!("{} rows", self.nox_g_per_kg_fuel.len()),
                &format!("{n} (one per `{}`)", c.key("speed_rad_s")),
            );
            return;
        }
        if !c.axis("speed_rad_s", &self.speed_rad_s) {
            return;
        }
        for (i, row) in self.nox_g_per_kg_fuel.iter().enumerate() {
            c.table(
                ("torque_nm", &self.torque_nm),
                (&format!("nox_g_per_kg_fuel[{i}]"), row),
                0.0,
                200.0,
            );
        }
        c.range("hc_g_per_kg_fuel", self.hc_g_per_kg_fuel, 0.0, 500.0);
        c.range("co_g_per_kg_fuel", self.co_g_per_kg_fuel, 0.0, 3000.0);
        c.range("cold_temp_c", self.cold_temp_c, -40.0, 60.0);
        c.range("hot_temp_c", self.hot_temp_c, self.cold_temp_c + 1.0, 130.0);
        for (key, f) in [
            ("nox_cold_factor", self.nox_cold_factor),
            ("hc_cold_factor", self.hc_cold_factor),
            ("co_cold_factor", self.co_cold_factor),
        ] {
            c.range(key, f, 0.0, 20.0);
        }
    }
}

impl VehicleParams {
    fn check(&self, c: &mut Section) {
        c.range("mass_kg", self.mass_kg, 300.0, 5000.0);
        c.range("drag_area_m2", self.drag_area_m2, 0.1, 3.0);
        c.range("rolling_coefficient", self.rolling_coefficient, 0.0, 0.05);
        c.range("wheel_radius_m", self.wheel_radius_m, 0.15, 0.6);
        c.range("wheel_inertia_kg_m2", self.wheel_inertia_kg_m2, 0.0, 5.0);
        c.range(
            "air_density_kg_per_m3",
            self.air_density_kg_per_m3,
            0.5,
            1.5,
        );
        c.range("gravity_m_per_s2", self.gravity_m_per_s2, 9.7, 9.9);
        c.range(
            "standstill_speed_m_per_s",
            self.standstill_speed_m_per_s,
            0.01,
            1.0,
        );
    }
}

impl DrivelineParams {
    fn check(&self, c: &mut Section) {
        let ratios = &self.gear_ratios;
        if ratios.is_empty() || ratios.len() > 12 {
            c.fail("gear_ratios", format!("{} ratios", ratios.len()), "1..=12");
        }
        for (i, &r) in ratios.iter().enumerate() {
            c.range(&format!("gear_ratios[{i}]"), r, 0.5, 40.0);
            if i > 0 && r >= ratios[i - 1] {
                c.fail(
                    &format!("gear_ratios[{i}]"),
                    r,
                    "below the ratio of the gear before",
                );
            }
        }
        c.range("efficiency", self.efficiency, 0.5, 1.0);
        c.positive("stiffness_nm_per_rad", self.stiffness_nm_per_rad);
        c.positive("damping_nm_s_per_rad", self.damping_nm_s_per_rad);
        c.positive("clutch_capacity_nm", self.clutch_capacity_nm);
        c.range("shift_time_s", self.shift_time_s, 0.0, 2.0);
        c.range("sync_timeout_s", self.sync_timeout_s, 0.05, 5.0);
        c.range("lock_slip_rad_s", self.lock_slip_rad_s, 0.1, 50.0);
    }
}

impl EngineParams {
    fn check(&self, c: &mut Section) {
        let idle = self.idle_speed_rad_s;
        c.range("displacement_l", self.displacement_l, 0.3, 8.0);
        c.positive("inertia_kg_m2", self.inertia_kg_m2);
        c.range("idle_speed_rad_s", idle, 40.0, 200.0);
        c.range(
            "min_fuel_speed_rad_s",
            self.min_fuel_speed_rad_s,
            20.0,
            idle,
        );
        c.range("max_speed_rad_s", self.max_speed_rad_s, idle * 2.0, 1500.0);
        c.table(
            ("full_load_speed_rad_s", &self.full_load_speed_rad_s),
            ("full_load_torque_nm", &self.full_load_torque_nm),
            0.0,
            2000.0,
        );
        c.table(
            ("willans_speed_rad_s", &self.willans_speed_rad_s),
            ("willans_efficiency", &self.willans_efficiency),
            0.05,
            0.6,
        );
        c.table(
            ("willans_speed_rad_s", &self.willans_speed_rad_s),
            ("friction_torque_hot_nm", &self.friction_torque_hot_nm),
            0.0,
            500.0,
        );
        c.range(
            "willans_efficiency_scale",
            self.willans_efficiency_scale,
            0.5,
            1.2,
        );
        c.range(
            "friction_reference_temp_c",
            self.friction_reference_temp_c,
            40.0,
            130.0,
        );
        c.positive("oil_viscosity_b_k", self.oil_viscosity_b_k);
        c.range("oil_viscosity_c_k", self.oil_viscosity_c_k, 50.0, 400.0);
        c.range(
            "friction_viscosity_exponent",
            self.friction_viscosity_exponent,
            0.0,
            1.0,
        );
        c.range("fuel_lhv_j_per_kg", self.fuel_lhv_j_per_kg, 1e7, 1.3e8);
        c.range(
            "fuel_density_kg_per_m3",
            self.fuel_density_kg_per_m3,
            400.0,
            1100.0,
        );
        if let Some(e) = &self.emissions {
            e.check(&mut c.sub("emissions"));
        }
    }
}

impl ThermalParams {
    fn check(&self, c: &mut Section) {
        let open = self.thermostat_open_c;
        c.range("capacity_j_per_k", self.capacity_j_per_k, 5e3, 1e6);
        c.range(
            "coolant_heat_fraction",
            self.coolant_heat_fraction,
            0.0,
            0.6,
        );
        c.range("ambient_temp_c", self.ambient_temp_c, -40.0, 50.0);
        c.range("thermostat_open_c", open, 50.0, 120.0);
        c.range(
            "thermostat_full_c",
            self.thermostat_full_c,
            open + 1.0,
            130.0,
        );
        c.positive(
            "radiator_conductance_w_per_k",
            self.radiator_conductance_w_per_k,
        );
        c.positive(
            "convection_conductance_w_per_k",
            self.convection_conductance_w_per_k,
        );
    }
}

impl MachineParams {
    /// The same checks for EM1 and EM2 (the section names the machine).
    fn check(&self, c: &mut Section) {
        c.positive("inertia_kg_m2", self.inertia_kg_m2);
        c.table(
            ("max_torque_speed_rad_s", &self.max_torque_speed_rad_s),
            ("max_torque_nm", &self.max_torque_nm),
            0.0,
            5000.0,
        );
        c.range("max_regen_torque_nm", self.max_regen_torque_nm, 0.0, 5000.0);
        c.range(
            "loss_copper_w_per_nm2",
            self.loss_copper_w_per_nm2,
            0.0,
            100.0,
        );
        c.range(
            "loss_iron_w_s_per_rad",
            self.loss_iron_w_s_per_rad,
            0.0,
            100.0,
        );
        c.range(
            "loss_windage_w_s3_per_rad3",
            self.loss_windage_w_s3_per_rad3,
            0.0,
            1.0,
        );
        c.range("loss_constant_w", self.loss_constant_w, 0.0, 1e4);
        c.range("gate_torque_nm", self.gate_torque_nm, 1e-3, 100.0);
        c.range("reduction_ratio", self.reduction_ratio, 0.1, 30.0);
    }
}

impl BatteryParams {
    fn check(&self, c: &mut Section) {
        let cells = self.cells_in_series;
        if cells == 0 || cells > 1000 {
            c.fail("cells_in_series", cells, "1..=1000");
        }
        c.range("capacity_ah", self.capacity_ah, 0.1, 500.0);
        let soc = ("soc_breakpoints", self.soc_breakpoints.as_slice());
        c.table(soc, ("cell_ocv_v", &self.cell_ocv_v), 0.5, 5.0);
        c.table(
            soc,
            (
                "cell_resistance_discharge_ohm",
                &self.cell_resistance_discharge_ohm,
            ),
            1e-5,
            1.0,
        );
        c.table(
            soc,
            (
                "cell_resistance_charge_ohm",
                &self.cell_resistance_charge_ohm,
            ),
            1e-5,
            1.0,
        );
        if self.soc_breakpoints.first().is_some_and(|&s| s > 0.0)
            || self.soc_breakpoints.last().is_some_and(|&s| s < 1.0)
        {
            c.fail(
                "soc_breakpoints",
                format!("{:?}", self.soc_breakpoints),
                "breakpoints spanning 0..=1",
            );
        }
        c.range(
            "cell_polarization_resistance_ohm",
            self.cell_polarization_resistance_ohm,
            1e-6,
            1.0,
        );
        c.range(
            "polarization_time_constant_s",
            self.polarization_time_constant_s,
            0.1,
            1000.0,
        );
        c.range("coulombic_efficiency", self.coulombic_efficiency, 0.8, 1.0);
        c.positive("max_discharge_current_a", self.max_discharge_current_a);
        c.positive("max_charge_current_a", self.max_charge_current_a);
        c.range("soc_min", self.soc_min, 0.0, 0.9);
        c.range("soc_max", self.soc_max, self.soc_min + 0.05, 1.0);
        c.range("aux_power_w", self.aux_power_w, 0.0, 1e4);
    }
}

impl DriverParams {
    fn check(&self, c: &mut Section) {
        c.range("kp_per_s", self.kp_per_s, 0.01, 20.0);
        c.range("ki_per_s2", self.ki_per_s2, 0.0, 20.0);
        c.range("integrator_limit_n", self.integrator_limit_n, 0.0, 1e5);
        c.range("feedforward_filter_s", self.feedforward_filter_s, 0.0, 5.0);
        c.range("hold_force_n", self.hold_force_n, 0.0, 2e4);
    }
}

/// Which kinds a group of `[controller]` keys belongs to.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Group {
    /// The hybrids' energy management (combined, mild).
    Hybrid,
    /// Shared by the hybrids and the series thermostat.
    HybridOrSeries,
    /// The shift schedule (every car with a gearbox).
    Gearbox,
    /// The series thermostat.
    Series,
}

impl Group {
    fn applies(self, kind: PlantKind) -> bool {
        use PlantKind::*;
        match self {
            Group::Hybrid => matches!(kind, Combined | Mild),
            Group::HybridOrSeries => matches!(kind, Combined | Mild | Series),
            Group::Gearbox => matches!(kind, Combined | Mild | Conventional),
            Group::Series => kind == Series,
        }
    }
}

impl ControllerParams {
    /// The kind-dependent keys and the kinds they belong to.
    const OPTIONAL: [(&'static str, Group); 25] = [
        ("soc_target", Group::Hybrid),
        ("soc_low", Group::Hybrid),
        ("soc_hysteresis", Group::Hybrid),
        ("ev_max_power_w", Group::Hybrid),
        ("ev_max_speed_mps", Group::Hybrid),
        ("threshold_hysteresis", Group::Hybrid),
        ("engine_min_on_s", Group::HybridOrSeries),
        ("engine_min_off_s", Group::HybridOrSeries),
        ("series_max_speed_mps", Group::Hybrid),
        ("series_speed_rad_s", Group::Hybrid),
        ("series_charge_power_w", Group::HybridOrSeries),
        ("lps_torque_per_soc_nm", Group::Hybrid),
        ("lps_max_torque_nm", Group::Hybrid),
        ("lps_min_load_fraction", Group::Hybrid),
        ("lps_floor_max_soc", Group::Hybrid),
        ("regen_min_speed_mps", Group::HybridOrSeries),
        ("shift_low_speed_rad_s", Group::Gearbox),
        ("shift_high_speed_rad_s", Group::Gearbox),
        ("shift_reference_power_w", Group::Gearbox),
        ("shift_max_speed_rad_s", Group::Gearbox),
        ("shift_hysteresis_rad_s", Group::Gearbox),
        ("shift_torque_reserve", Group::Gearbox),
        ("shift_min_dwell_s", Group::Gearbox),
        ("thermostat_soc_on", Group::Series),
        ("thermostat_soc_off", Group::Series),
    ];

    /// The values of [`ControllerParams::OPTIONAL`] (NaN: absent).
    fn optional_values(&self) -> [f64; 25] {
        [
            self.soc_target,
            self.soc_low,
            self.soc_hysteresis,
            self.ev_max_power_w,
            self.ev_max_speed_mps,
            self.threshold_hysteresis,
            self.engine_min_on_s,
            self.engine_min_off_s,
            self.series_max_speed_mps,
            self.series_speed_rad_s,
            self.series_charge_power_w,
            self.lps_torque_per_soc_nm,
            self.lps_max_torque_nm,
            self.lps_min_load_fraction,
            self.lps_floor_max_soc,
            self.regen_min_speed_mps,
            self.shift_low_speed_rad_s,
            self.shift_high_speed_rad_s,
            self.shift_reference_power_w,
            self.shift_max_speed_rad_s,
            self.shift_hysteresis_rad_s,
            self.shift_torque_reserve,
            self.shift_min_dwell_s,
            self.thermostat_soc_on,
            self.thermostat_soc_off,
        ]
    }

    /// The kind-dependent `[controller]` keys `kind` needs (it must not have
    /// the other ones).
    pub fn keys(kind: PlantKind) -> Vec<&'static str> {
        Self::OPTIONAL
            .iter()
            .filter(|(_, g)| g.applies(kind))
            .map(|(k, _)| *k)
            .collect()
    }

    /// Presence by kind, then the ranges of the keys present. Several bounds
    /// come from the engine speeds and the battery's soc window.
    fn check(&self, c: &mut Section, kind: PlantKind, e: &EngineParams, b: Option<&BatteryParams>) {
        c.range("tick_s", self.tick_s, 0.001, 0.2);
        for ((key, group), value) in Self::OPTIONAL.into_iter().zip(self.optional_values()) {
            match (group.applies(kind), value.is_nan()) {
                (true, true) => c.fail(
                    key,
                    "missing",
                    &format!("a value: kind = \"{}\" needs it", kind.key()),
                ),
                (false, false) => c.fail(
                    key,
                    value,
                    &format!(
                        "no such key: kind = \"{}\" has no use for it; remove it",
                        kind.key()
                    ),
                ),
                _ => {}
            }
        }
        // A correction held for one tick overshoots once bandwidth · tick nears 1.
        c.range(
            "speed_control_bandwidth_per_s",
            self.speed_control_bandwidth_per_s,
            0.1,
            0.9 / self.tick_s.max(1e-3),
        );
        let (idle, max) = (e.idle_speed_rad_s, e.max_speed_rad_s);
        let (soc_min, soc_max) = b.map_or((0.0, 1.0), |b| (b.soc_min, b.soc_max));
        if Group::Hybrid.applies(kind) {
            self.check_hybrid(c, idle, max, soc_min, soc_max);
        }
        if Group::HybridOrSeries.applies(kind) {
            c.range("engine_min_on_s", self.engine_min_on_s, 0.0, 60.0);
            c.range("engine_min_off_s", self.engine_min_off_s, 0.0, 60.0);
            let p = self.series_charge_power_w;
            c.range("series_charge_power_w", p, 0.0, 1e5);
            c.range("regen_min_speed_mps", self.regen_min_speed_mps, 0.0, 10.0);
        }
        if Group::Series.applies(kind) {
            let on = self.thermostat_soc_on;
            c.range("thermostat_soc_on", on, soc_min, soc_max);
            c.range(
                "thermostat_soc_off",
                self.thermostat_soc_off,
                on + 0.01,
                soc_max,
            );
        }
        if Group::Gearbox.applies(kind) {
            self.check_shift(c, e.min_fuel_speed_rad_s, max);
        }
    }

    fn check_hybrid(&self, c: &mut Section, idle: f64, max: f64, soc_min: f64, soc_max: f64) {
        c.range("soc_target", self.soc_target, soc_min, soc_max);
        c.range("soc_low", self.soc_low, soc_min, self.soc_target);
        c.range("soc_hysteresis", self.soc_hysteresis, 0.0, 0.2);
        c.range("ev_max_power_w", self.ev_max_power_w, 0.0, 2e5);
        c.range("ev_max_speed_mps", self.ev_max_speed_mps, 0.0, 60.0);
        c.range("threshold_hysteresis", self.threshold_hysteresis, 0.0, 0.9);
        c.range("series_max_speed_mps", self.series_max_speed_mps, 0.0, 60.0);
        c.range("series_speed_rad_s", self.series_speed_rad_s, idle, max);
        let lps = self.lps_torque_per_soc_nm;
        c.range("lps_torque_per_soc_nm", lps, 0.0, 1e4);
        c.range("lps_max_torque_nm", self.lps_max_torque_nm, 0.0, 500.0);
        let f = self.lps_min_load_fraction;
        c.range("lps_min_load_fraction", f, 0.0, 0.9);
        let floor = self.lps_floor_max_soc;
        c.range("lps_floor_max_soc", floor, self.soc_target, soc_max);
    }

    fn check_shift(&self, c: &mut Section, min_fuel: f64, max: f64) {
        let low = self.shift_low_speed_rad_s;
        c.range("shift_low_speed_rad_s", low, min_fuel, max);
        let high = self.shift_high_speed_rad_s;
        c.range("shift_high_speed_rad_s", high, low, max);
        c.positive("shift_reference_power_w", self.shift_reference_power_w);
        let top = self.shift_max_speed_rad_s;
        c.range("shift_max_speed_rad_s", top, high, max);
        let h = self.shift_hysteresis_rad_s;
        c.range("shift_hysteresis_rad_s", h, 0.0, 200.0);
        c.range("shift_torque_reserve", self.shift_torque_reserve, 0.1, 1.0);
        c.range("shift_min_dwell_s", self.shift_min_dwell_s, 0.0, 20.0);
    }
}

impl AlternatorParams {
    fn check(&self, c: &mut Section) {
        c.range("aux_power_w", self.aux_power_w, 0.0, 1e4);
        c.range("efficiency", self.efficiency, 0.3, 1.0);
        c.range("recharge_power_w", self.recharge_power_w, 0.0, 1e4);
    }
}

impl StarterParams {
    fn check(&self, c: &mut Section) {
        c.range("crank_torque_nm", self.crank_torque_nm, 1.0, 500.0);
        c.range("crank_power_w", self.crank_power_w, 0.0, 2e4);
        c.range("stop_delay_s", self.stop_delay_s, 0.0, 60.0);
        c.range("min_coolant_temp_c", self.min_coolant_temp_c, -40.0, 120.0);
    }
}

/// What a kind says about an optional table.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Need {
    Required,
    Forbidden,
    Optional,
}

impl PlantParams {
    /// Whether `kind` needs, forbids or allows each optional table, and why.
    fn table_needs(kind: PlantKind) -> [(&'static str, Need, &'static str); 6] {
        use Need::*;
        use PlantKind::*;
        let (drv, em1, em2, batt, alt, starter) = match kind {
            Combined => (Required, Required, Required, Required, Forbidden, Forbidden),
            Mild => (
                Required, Required, Forbidden, Required, Forbidden, Forbidden,
            ),
            Conventional => (
                Required, Forbidden, Forbidden, Forbidden, Required, Optional,
            ),
            Series => (
                Forbidden, Required, Required, Required, Forbidden, Forbidden,
            ),
        };
        let why = match kind {
            Combined => "a combined plant has a gearbox, EM1, EM2 and a traction battery",
            Mild => {
                "a mild plant has a gearbox, EM1 and a traction battery, no EM2 (kind = \"combined\" has one)"
            }
            Conventional => {
                "a conventional plant has a gearbox and an alternator, no EM1, no EM2 and no traction battery"
            }
            Series => {
                "a series plant has EM1 (generator), EM2 (traction) and a traction battery, no clutch or gearbox"
            }
        };
        [
            ("driveline", drv, why),
            ("em1", em1, why),
            ("em2", em2, why),
            ("battery", batt, why),
            ("alternator", alt, why),
            (
                "starter",
                starter,
                "only a conventional plant has a stop/start starter (a hybrid starts its engine with EM1)",
            ),
        ]
    }

    /// Checks the tables the kind needs and forbids, then every range; the
    /// error names the key, its value and what was expected
    /// (`em1 = present: expected no [em1] table: a conventional plant has no
    /// EM1 …; remove [em1]`).
    ///
    /// Only the first failure is reported, so the sections are checked in the
    /// order of the file.
    pub fn validate(&self) -> Result<(), FileProblem> {
        let mut c = Check::default();
        let present = [
            self.driveline.is_some(),
            self.em1.is_some(),
            self.em2.is_some(),
            self.battery.is_some(),
            self.alternator.is_some(),
            self.starter.is_some(),
        ];
        for ((table, need, why), here) in Self::table_needs(self.kind).into_iter().zip(present) {
            match (need, here) {
                (Need::Required, false) => c.fail(
                    table,
                    "missing",
                    &format!(
                        "a [{table}] table: kind = \"{}\" needs one ({why})",
                        self.kind.key()
                    ),
                ),
                (Need::Forbidden, true) => c.fail(
                    table,
                    "present",
                    &format!(
                        "no [{table}] table: kind = \"{}\" ({why}); remove [{table}]",
                        self.kind.key()
                    ),
                ),
                _ => {}
            }
        }
        self.vehicle.check(&mut c.section("vehicle"));
        if let Some(d) = &self.driveline {
            d.check(&mut c.section("driveline"));
        }
        self.engine.check(&mut c.section("engine"));
        self.thermal.check(&mut c.section("thermal"));
        if let Some(m) = &self.em1 {
            m.check(&mut c.section("em1"));
        }
        if let Some(m) = &self.em2 {
            m.check(&mut c.section("em2"));
        }
        if let Some(b) = &self.battery {
            b.check(&mut c.section("battery"));
        }
        if let Some(a) = &self.alternator {
            a.check(&mut c.section("alternator"));
        }
        if let Some(s) = &self.starter {
            s.check(&mut c.section("starter"));
        }
        self.driver.check(&mut c.section("driver"));
        self.controller.check(
            &mut c.section("controller"),
            self.kind,
            &self.engine,
            self.battery.as_ref(),
        );
        self.solver.check(&mut c.section("solver"));
        c.finish()
    }
}

impl SolverParams {
    fn check(&self, c: &mut Section) {
        c.range("rtol", self.rtol, 1e-10, 1e-2);
        c.range("atol_speed_mps", self.atol_speed_mps, 1e-10, 1.0);
        c.range("max_step_s", self.max_step_s, 1e-4, 10.0);
    }
}

/// Collects the first validation failure.
#[derive(Default)]
struct Check {
    error: Option<FileProblem>,
}

impl Check {
    /// Records `key = value: expected …` unless an earlier check failed.
    fn fail(&mut self, key: &str, value: impl std::fmt::Display, expected: &str) {
        if self.error.is_none() {
            self.error = Some(FileProblem::Invalid {
                key: key.to_string(),
                value: value.to_string(),
                expected: expected.to_string(),
            });
        }
    }

    /// The checks of one TOML table, whose keys are named `table.key`.
    fn section<'a>(&'a mut self, table: &'a str) -> Section<'a> {
        Section {
            check: self,
            table: table.into(),
        }
    }

    fn finish(self) -> Result<(), FileProblem> {
        self.error.map_or(Ok(()), Err)
    }
}

/// The checks of one TOML table; every key is prefixed with the table's name.
struct Section<'a> {
    check: &'a mut Check,
    table: std::borrow::Cow<'a, str>,
}

impl Section<'_> {
    fn key(&self, key: &str) -> String {
        format!("{}.{key}", self.table)
    }

    /// The checks of a table nested in this one (`engine.emissions`).
    fn sub(&mut self, table: &str) -> Section<'_> {
        Section {
            table: format!("{}.{table}", self.table).into(),
            check: &mut *self.check,
        }
    }

    fn fail(&mut self, key: &str, value: impl std::fmt::Display, expected: &str) {
        let key = self.key(key);
        self.check.fail(&key, value, expected);
    }

    /// A finite value within `lo..=hi`.
    fn range(&mut self, key: &str, value: f64, lo: f64, hi: f64) {
        if !(value.is_finite() && value >= lo && value <= hi) {
            self.fail(key, value, &format!("{lo}..={hi}"));
        }
    }

    /// A finite value > 0.
    fn positive(&mut self, key: &str, value: f64) {
        if !(value.is_finite() && value > 0.0) {
            self.fail(key, value, "> 0");
        }
    }

    /// A lookup table: at least two finite, increasing breakpoints `x`, and
    /// one value `y` per breakpoint within `ylo..=yhi`. Each is `(key, values)`.
    fn table(&mut self, x: (&str, &[f64]), y: (&str, &[f64]), ylo: f64, yhi: f64) {
        let ((xkey, xs), (ykey, ys)) = (x, y);
        if !self.axis(xkey, xs) {
            return;
        }
        if xs.len() != ys.len() {
            let expected = format!("{} (one per `{}`)", xs.len(), self.key(xkey));
            self.fail(ykey, format!("{} values", ys.len()), &expected);
            return;
        }
        for (i, &y) in ys.iter().enumerate() {
            self.range(&format!("{ykey}[{i}]"), y, ylo, yhi);
        }
    }

    /// Breakpoints: at least two, finite and increasing; whether they are.
    fn axis(&mut self, key: &str, xs: &[f64]) -> bool {
        if xs.len() < 2 {
            self.fail(key, format!("{} breakpoints", xs.len()), "at least 2");
            return false;
        }
        for i in 0..xs.len() {
            if !xs[i].is_finite() || (i > 0 && xs[i] <= xs[i - 1]) {
                self.fail(&format!("{key}[{i}]"), xs[i], "finite and increasing");
                return false;
            }
        }
        true
    }
}
