//! The optimisation criterion of the paper's eq. (6) and its constraints:
//! the final soc (charge sustaining as in eq. 7, a window, or free above a
//! floor) and optional hard soc bounds at every step.

use serde::Deserialize;

use crate::error::InvalidSetting;

/// How the final soc is constrained.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FinalSoc {
    /// Charge sustaining (eq. 7): `|soc(N) − soc_final| ≤ final_soc_tolerance`,
    /// with the terminal term `c5·(soc(N) − soc_final)²`.
    #[default]
    Sustaining,
    /// `final_soc_min ≤ soc(N) ≤ final_soc_max`, no terminal term.
    Window,
    /// Charge depleting: `soc(N) ≥ final_soc_floor`, no terminal term.
    Free,
}

impl FinalSoc {
    /// The name as written in a study file.
    pub fn name(self) -> &'static str {
        match self {
            FinalSoc::Sustaining => "sustaining",
            FinalSoc::Window => "window",
            FinalSoc::Free => "free",
        }
    }
}

/// Declares the criterion once: the full [`Criterion`] (every term with its
/// default) and its partial twin [`CriterionLayer`] (every field optional:
/// what a study's `[criterion]`, a plant's `criterion = {…}` and a case's
/// keys set), and [`Criterion::with`], which applies a layer. A new term is
/// one line here, its stage cost in [`Criterion::stage_weights`] (or the
/// DP's stage cost) and, if a metric reports it, one formula below.
macro_rules! criterion_terms {
    (
        values { $( $(#[doc = $doc:literal])+ $field:ident : $ty:ty = $default:expr, )+ }
        optional { $( $(#[doc = $odoc:literal])+ $ofield:ident : $oty:ty, )+ }
    ) => {
        /// The criterion of eq. (6) and the charge-sustaining constraint (7):
        /// `ψ = c1·ṁ_f + c2·(max(soc − soc_max, 0) + max(soc_min − soc, 0))² +
        /// c3·|Δon| + c4·min(|Δγ|, 1)`, `J = Σ ψ·h + c5·(soc(N) − soc_final)²`,
        /// `|soc(N) − soc_final| ≤ final_soc_tolerance` — or, by [`FinalSoc`], a
        /// final-soc window or a floor instead of (7) and the terminal term;
        /// optionally hard soc bounds that no step may leave; and the weighted
        /// extra terms (CO2, energy cost, battery wear, engine-out emissions).
        ///
        /// Built from [`Criterion::default`] and [`CriterionLayer`]s (study,
        /// plant, case) by [`Criterion::with`].
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub struct Criterion {
            $( $(#[doc = $doc])+ pub $field: $ty, )+
            $( $(#[doc = $odoc])+ pub $ofield: Option<$oty>, )+
        }

        impl Default for Criterion {
            fn default() -> Self {
                Criterion {
                    $( $field: $default, )+
                    $( $ofield: None, )+
                }
            }
        }

        /// One layer of criterion keys, every one optional: a study's
        /// `[criterion]` table, a plant's `criterion = { … }` and a case's
        /// keys. Units and meaning as in [`Criterion`]; unknown keys are
        /// refused.
        #[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq)]
        #[serde(deny_unknown_fields)]
        pub struct CriterionLayer {
            $( $(#[doc = $doc])+ #[serde(default)] pub $field: Option<$ty>, )+
            $( $(#[doc = $odoc])+ #[serde(default)] pub $ofield: Option<$oty>, )+
        }

        impl Criterion {
            /// `self` with every key that `layer` sets replaced by its value.
            #[must_use]
            pub fn with(mut self, layer: &CriterionLayer) -> Criterion {
                $( if let Some(v) = layer.$field { self.$field = v; } )+
                $( if layer.$ofield.is_some() { self.$ofield = layer.$ofield; } )+
                self
            }
        }

        impl CriterionLayer {
            /// Every key a layer may set, in declaration order.
            pub const KEYS: &'static [&'static str] =
                &[$( stringify!($field), )+ $( stringify!($ofield), )+];

            /// Reads the value of criterion key `key` from `map` into this
            /// layer, for a table that holds criterion keys beside its own
            /// (a study's `[[case]]`); `false` when `key` is no criterion
            /// key. Errors keep the deserialiser's place (key path, line).
            pub fn read_key<'de, A: serde::de::MapAccess<'de>>(
                &mut self,
                key: &str,
                map: &mut A,
            ) -> Result<bool, A::Error> {
                match key {
                    $( stringify!($field) => self.$field = Some(map.next_value()?), )+
                    $( stringify!($ofield) => self.$ofield = Some(map.next_value()?), )+
                    _ => return Ok(false),
                }
                Ok(true)
            }

            /// The keys this layer sets, in declaration order.
            pub fn keys(&self) -> Vec<&'static str> {
                let mut keys = Vec::new();
                $( if self.$field.is_some() { keys.push(stringify!($field)); } )+
                $( if self.$ofield.is_some() { keys.push(stringify!($ofield)); } )+
                keys
            }
        }
    };
}

criterion_terms! {
    values {
        /// c1: cost per kilogram of fuel, 1/kg (1000 makes the cost "grams").
        c1_fuel_per_kg: f64 = 1000.0,
        /// c2: weight of the squared soc excursion outside the window, 1/s.
        c2_soc_window: f64 = 1.0e4,
        /// c3: cost of one engine start or stop per second of step, 1/s (applied as c3·h).
        c3_engine_switch: f64 = 0.5,
        /// c4: cost of one gear change per second of step, 1/s (applied as c4·h).
        c4_gear_shift: f64 = 0.1,
        /// c5: weight of the squared terminal soc deviation `(soc(N) − soc_final)²`, 1.
        c5_terminal_soc: f64 = 1.0e5,
        /// Lower edge of the soc window, 1.
        soc_min: f64 = 0.4,
        /// Upper edge of the soc window, 1.
        soc_max: f64 = 0.6,
        /// Initial soc, 1 (the paper: 0.5).
        soc0: f64 = 0.5,
        /// Hard charge-sustaining tolerance: |soc(N) − soc_final| must not exceed it, 1.
        final_soc_tolerance: f64 = 0.005,
        /// The final-soc constraint: `sustaining` (default), `window` or `free`.
        final_soc: FinalSoc = FinalSoc::Sustaining,
        /// Tank-to-wheel CO2 per fuel mass, kg/kg (default 3.17: gasoline of
        /// 86.5 % carbon by mass, × 44.01/12.011).
        co2_per_kg_fuel: f64 = 3.17,
        /// CO2 intensity of the electricity for the net battery energy, g/kWh
        /// (default 250, about the EU-27 grid average of 2023 (EEA); modelling
        /// choice).
        electricity_co2_g_per_kwh: f64 = 250.0,
        /// Fuel price per litre, money units per L (default 1.80; modelling choice).
        fuel_price_per_l: f64 = 1.80,
        /// Electricity price per kWh at the plug, money units per kWh (default
        /// 0.30; modelling choice).
        electricity_price_per_kwh: f64 = 0.30,
        /// Charger efficiency, plug to battery, 1 (default 0.90; modelling choice).
        charger_efficiency: f64 = 0.90,
        /// Weight of CO2 (tank-to-wheel plus electricity), 1/g (default 0).
        c_co2_per_g: f64 = 0.0,
        /// Weight of the energy cost, per money unit (default 0).
        c_energy_cost: f64 = 0.0,
        /// Weight of the battery's charge throughput, 1/(A·h) (default 0).
        c_wear_per_ah: f64 = 0.0,
        /// Soc stress of the wear term, 1 (default 0): charge moved at soc
        /// weighs `1 + wear_soc_stress·(2·soc − 1)²` times (up to `1 +
        /// wear_soc_stress` at an empty or full battery, 1 at half charge).
        wear_soc_stress: f64 = 0.0,
        /// Weight of engine-out NOx, 1/g (default 0).
        c_nox_per_g: f64 = 0.0,
        /// Weight of engine-out HC, 1/g (default 0).
        c_hc_per_g: f64 = 0.0,
        /// Weight of engine-out CO, 1/g (default 0).
        c_co_per_g: f64 = 0.0,
    }
    optional {
        /// Target final soc, 1 (default: `soc0`, charge sustaining). Set it to
        /// compare with a controller that ends elsewhere.
        soc_final: f64,
        /// `window`: lowest final soc, 1.
        final_soc_min: f64,
        /// `window`: highest final soc, 1.
        final_soc_max: f64,
        /// `free`: lowest final soc, 1 (charge depleting down to it).
        final_soc_floor: f64,
        /// Hard lower soc bound at every step, 1 (none by default: the DP grid).
        soc_hard_min: f64,
        /// Hard upper soc bound at every step, 1 (none by default: the DP grid).
        soc_hard_max: f64,
    }
}

/// The criterion's terms that are linear in the flows, per unit of each:
/// what the DP's stage cost adds up (see [`Criterion::stage_weights`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StageWeights {
    /// Per kilogram of fuel: c1, plus CO2 and fuel cost, 1/kg.
    pub per_kg_fuel: f64,
    /// Per unit of soc drawn from the battery (negative when charged):
    /// electricity CO2 and cost, 1.
    pub per_soc_drawn: f64,
    /// Per unit of soc moved either way (charge throughput), 1.
    pub per_soc_moved: f64,
    /// [`Criterion::wear_soc_stress`], 1.
    pub soc_stress: f64,
    /// Per kilogram of engine-out NOx, HC and CO (`Species::ALL` order), 1/kg.
    pub per_kg_engine_out: [f64; 3],
}

impl StageWeights {
    /// The flow-linear part of the stage cost per second: fuel and the
    /// weighted engine-out flows (kg/s), 1/s. An unweighted species adds
    /// nothing (eq. 6 alone stays bit for bit).
    #[inline]
    pub fn flow_cost_per_s(&self, fuel_kg_s: f64, engine_out_kg_s: &[f64; 3]) -> f64 {
        let mut cost = self.per_kg_fuel * fuel_kg_s;
        for (&w, &m) in self.per_kg_engine_out.iter().zip(engine_out_kg_s) {
            if w > 0.0 {
                cost += w * m;
            }
        }
        cost
    }

    /// The soc-change part of the stage cost of a step from `soc` by
    /// `dsoc` (1): electricity drawn, and the charge moved weighted by its
    /// soc stress at the step's middle, 1.
    #[inline]
    pub fn soc_cost(&self, soc: f64, dsoc: f64) -> f64 {
        let mut moved = self.per_soc_moved * dsoc.abs();
        if self.soc_stress > 0.0 {
            let x = 2.0 * (soc + 0.5 * dsoc) - 1.0;
            moved *= 1.0 + self.soc_stress * x * x;
        }
        -self.per_soc_drawn * dsoc + moved
    }

    /// Whether any soc-change term is weighted.
    pub fn has_soc_terms(&self) -> bool {
        self.per_soc_drawn != 0.0 || self.per_soc_moved != 0.0
    }
}

impl Criterion {
    /// The soc the trajectory must end at (within `final_soc_tolerance`), 1.
    pub fn soc_target(&self) -> f64 {
        self.soc_final.unwrap_or(self.soc0)
    }

    /// Whether a backward pass under `self` also serves `other`: every
    /// term equal, and the same final target (the initial soc itself only
    /// enters the forward pass). Cases that differ only in the initial
    /// coolant temperature, or in soc0 with an explicit `soc_final`, share
    /// one value function.
    pub fn same_backward(&self, other: &Criterion) -> bool {
        let target = |c: &Criterion| Criterion {
            soc0: 0.0,
            soc_final: Some(c.soc_target()),
            ..*c
        };
        target(self) == target(other)
    }

    /// The soc-window term of ψ, `c2·(max(soc − soc_max, 0) + max(soc_min − soc, 0))²`,
    /// per second.
    #[inline]
    pub fn soc_window_penalty(&self, soc: f64) -> f64 {
        let out = (soc - self.soc_max).max(0.0) + (self.soc_min - soc).max(0.0);
        self.c2_soc_window * out * out
    }

    /// The terminal term `c5·(soc(N) − soc_final)²` (charge sustaining; 0
    /// under a final-soc window or floor).
    pub fn terminal_cost(&self, soc_end: f64) -> f64 {
        if self.final_soc != FinalSoc::Sustaining {
            return 0.0;
        }
        let ds = soc_end - self.soc_target();
        self.c5_terminal_soc * ds * ds
    }

    /// Whether a term needs the plant's battery facts (capacity and
    /// nominal voltage): CO2 or energy cost of electricity, or wear.
    pub fn needs_battery(&self) -> Option<&'static str> {
        if self.c_wear_per_ah > 0.0 {
            Some("c_wear_per_ah")
        } else if self.c_energy_cost > 0.0 {
            Some("c_energy_cost")
        } else if self.c_co2_per_g > 0.0 && self.electricity_co2_g_per_kwh > 0.0 {
            Some("c_co2_per_g")
        } else {
            None
        }
    }

    /// The weights of the flow-linear terms for a plant with fuel density
    /// `fuel_density_kg_per_m3` and battery `battery` (`None`: the terms
    /// that need it must be 0, see [`Criterion::needs_battery`]).
    pub fn stage_weights(
        &self,
        fuel_density_kg_per_m3: f64,
        battery: Option<capsimo_plant::BatteryFacts>,
    ) -> StageWeights {
        let mut per_kg_fuel = self.c1_fuel_per_kg;
        // Added only when weighted, so that eq. (6) alone stays bit for bit;
        // per kg of fuel: the metrics' formulas of one gram, times 1000.
        if self.c_co2_per_g > 0.0 {
            per_kg_fuel += self.c_co2_per_g * self.co2_g(1.0, 0.0) * 1000.0;
        }
        if self.c_energy_cost > 0.0 {
            per_kg_fuel +=
                self.c_energy_cost * self.energy_cost(1.0, 0.0) * 1000.0 / fuel_density_kg_per_m3;
        }
        let (kwh_per_soc, ah_per_soc) =
            battery.map_or((0.0, 0.0), |b| (b.energy_kwh(1.0), b.charge_ah(1.0)));
        StageWeights {
            per_kg_fuel,
            per_soc_drawn: (self.c_co2_per_g * self.co2_g(0.0, 1.0)
                + self.c_energy_cost * self.energy_cost(0.0, 1.0))
                * kwh_per_soc,
            per_soc_moved: self.c_wear_per_ah * ah_per_soc,
            soc_stress: self.wear_soc_stress,
            per_kg_engine_out: self.engine_out_weights().map(|w| w * 1000.0),
        }
    }

    /// CO2 of a trajectory, g: tank-to-wheel from `fuel_g` (g) plus the
    /// electricity intensity times `electricity_kwh`, the net energy drawn
    /// from the battery (kWh; negative when it ended fuller, a credit). The
    /// one formula of the results' metric and the DP's CO2 term.
    #[inline]
    pub fn co2_g(&self, fuel_g: f64, electricity_kwh: f64) -> f64 {
        fuel_g * self.co2_per_kg_fuel + electricity_kwh * self.electricity_co2_g_per_kwh
    }

    /// Energy cost, money units: `fuel_l` litres of fuel at the fuel price
    /// plus the net electricity drawn, `electricity_kwh` (kWh), replaced at
    /// the plug through the charger at the electricity price. The one
    /// formula of the results' metric and the DP's energy-cost term.
    #[inline]
    pub fn energy_cost(&self, fuel_l: f64, electricity_kwh: f64) -> f64 {
        fuel_l * self.fuel_price_per_l
            + electricity_kwh / self.charger_efficiency * self.electricity_price_per_kwh
    }

    /// The weights of engine-out NOx, HC and CO (`Species::ALL` order), 1/g.
    pub fn engine_out_weights(&self) -> [f64; 3] {
        [self.c_nox_per_g, self.c_hc_per_g, self.c_co_per_g]
    }

    /// The engine-out species the criterion weighs, with their keys: the
    /// plant must report each.
    pub fn needs_emissions(&self) -> impl Iterator<Item = (&'static str, capsimo_plant::Species)> {
        ["c_nox_per_g", "c_hc_per_g", "c_co_per_g"]
            .into_iter()
            .zip(capsimo_plant::Species::ALL)
            .zip(self.engine_out_weights())
            .filter(|&(_, w)| w > 0.0)
            .map(|(ks, _)| ks)
    }

    /// The final-soc window `[lo, hi]`, 1, that the DP must meet (after
    /// [`Criterion::validate`]; a floor's window is open upwards).
    pub fn final_window(&self) -> (f64, f64) {
        match self.final_soc {
            FinalSoc::Sustaining => (
                self.soc_target() - self.final_soc_tolerance,
                self.soc_target() + self.final_soc_tolerance,
            ),
            FinalSoc::Window => (
                self.final_soc_min.unwrap_or(f64::NAN),
                self.final_soc_max.unwrap_or(f64::NAN),
            ),
            FinalSoc::Free => (self.final_soc_floor.unwrap_or(f64::NAN), f64::INFINITY),
        }
    }

    /// The hard soc bounds `[lo, hi]`, 1, every step must stay within
    /// (`−∞, ∞` where not set).
    pub fn hard_soc_bounds(&self) -> (f64, f64) {
        (
            self.soc_hard_min.unwrap_or(f64::NEG_INFINITY),
            self.soc_hard_max.unwrap_or(f64::INFINITY),
        )
    }

    /// Checks weights and soc values; the error names the key (without its
    /// table), the value and what was expected.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        let weights = [
            ("c1_fuel_per_kg", self.c1_fuel_per_kg),
            ("c2_soc_window", self.c2_soc_window),
            ("c3_engine_switch", self.c3_engine_switch),
            ("c4_gear_shift", self.c4_gear_shift),
            ("c5_terminal_soc", self.c5_terminal_soc),
            ("c_co2_per_g", self.c_co2_per_g),
            ("c_energy_cost", self.c_energy_cost),
            ("c_wear_per_ah", self.c_wear_per_ah),
            ("wear_soc_stress", self.wear_soc_stress),
            ("c_nox_per_g", self.c_nox_per_g),
            ("c_hc_per_g", self.c_hc_per_g),
            ("c_co_per_g", self.c_co_per_g),
        ];
        for (key, value) in weights {
            if !(value.is_finite() && value >= 0.0) {
                return Err(InvalidSetting::new(key, value, "a finite weight >= 0"));
            }
        }
        if self.c1_fuel_per_kg <= 0.0 {
            return Err(InvalidSetting::new(
                "c1_fuel_per_kg",
                self.c1_fuel_per_kg,
                "a fuel weight > 0",
            ));
        }
        if !(0.0 < self.soc_min && self.soc_min < self.soc_max && self.soc_max < 1.0) {
            return Err(InvalidSetting::new(
                "soc_min, soc_max",
                format!("{}, {}", self.soc_min, self.soc_max),
                "0 < soc_min < soc_max < 1",
            ));
        }
        if !(self.soc0 > 0.0 && self.soc0 < 1.0) {
            return Err(InvalidSetting::new(
                "soc0",
                self.soc0,
                "an initial soc in (0, 1)",
            ));
        }
        if !(self.final_soc_tolerance.is_finite() && self.final_soc_tolerance > 0.0) {
            return Err(InvalidSetting::new(
                "final_soc_tolerance",
                self.final_soc_tolerance,
                "a tolerance > 0",
            ));
        }
        self.validate_constraints()
    }

    /// The final-soc mode's keys and the hard bounds.
    fn validate_constraints(&self) -> Result<(), InvalidSetting> {
        let fraction = |key: &str, v: Option<f64>, need: bool| -> Result<(), InvalidSetting> {
            match v {
                None if need => Err(InvalidSetting::new(
                    key,
                    "(missing)",
                    format!(
                        "a soc in (0, 1) with final_soc = \"{}\"",
                        self.final_soc.name()
                    ),
                )),
                Some(x) if !(x > 0.0 && x < 1.0) => {
                    Err(InvalidSetting::new(key, x, "a soc in (0, 1)"))
                }
                _ => Ok(()),
            }
        };
        let window = self.final_soc == FinalSoc::Window;
        fraction("final_soc_min", self.final_soc_min, window)?;
        fraction("final_soc_max", self.final_soc_max, window)?;
        fraction(
            "final_soc_floor",
            self.final_soc_floor,
            self.final_soc == FinalSoc::Free,
        )?;
        if let (true, Some(lo), Some(hi)) = (window, self.final_soc_min, self.final_soc_max)
            && lo >= hi
        {
            return Err(InvalidSetting::new(
                "final_soc_min, final_soc_max",
                format!("{lo}, {hi}"),
                "final_soc_min < final_soc_max",
            ));
        }
        for (key, v) in [
            ("soc_hard_min", self.soc_hard_min),
            ("soc_hard_max", self.soc_hard_max),
        ] {
            if let Some(x) = v
                && !(0.0..=1.0).contains(&x)
            {
                return Err(InvalidSetting::new(key, x, "a soc in [0, 1]"));
            }
        }
        for (key, v, what) in [
            (
                "co2_per_kg_fuel",
                self.co2_per_kg_fuel,
                "a CO2 mass per fuel mass >= 0 kg/kg",
            ),
            (
                "electricity_co2_g_per_kwh",
                self.electricity_co2_g_per_kwh,
                "an intensity >= 0 g/kWh",
            ),
            (
                "fuel_price_per_l",
                self.fuel_price_per_l,
                "a price >= 0 per L",
            ),
            (
                "electricity_price_per_kwh",
                self.electricity_price_per_kwh,
                "a price >= 0 per kWh",
            ),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(InvalidSetting::new(key, v, what));
            }
        }
        if !(self.charger_efficiency > 0.0 && self.charger_efficiency <= 1.0) {
            return Err(InvalidSetting::new(
                "charger_efficiency",
                self.charger_efficiency,
                "an efficiency in (0, 1]",
            ));
        }
        let (lo, hi) = self.hard_soc_bounds();
        if lo >= hi {
            return Err(InvalidSetting::new(
                "soc_hard_min, soc_hard_max",
                format!("{lo}, {hi}"),
                "soc_hard_min < soc_hard_max",
            ));
        }
        if !(self.soc0 >= lo && self.soc0 <= hi) {
            return Err(InvalidSetting::new(
                "soc0",
                self.soc0,
                format!("a soc within the hard bounds {lo}..{hi}"),
            ));
        }
        Ok(())
    }
}
