//! The watched signals: what the equilibrium detector sees of a plant, by
//! name and by index.

use capsimo_plant::{Observation, PlantInputs};

use crate::maps::MapKind;

/// Number of signals (the watched ones and the recorded engine-out flows).
pub(super) const N_SIGNALS: usize = 11;

/// The watched signals of one sample, indexed by the constants below (the
/// order of [`SIGNALS`]).
pub(super) type Signals = [f64; N_SIGNALS];

/// Vehicle speed, m/s.
pub(super) const V_VEH: usize = 0;
/// Shaft speed, rad/s.
pub(super) const OMEGA_S: usize = 1;
/// Shaft torque, N·m.
pub(super) const TAU_S: usize = 2;
/// Vehicle force, N.
pub(super) const F_VEH: usize = 3;
/// Fuel flow, kg/s.
pub(super) const FUEL_FLOW: usize = 4;
/// Natural `d soc/dt` (without the hold controller's external rate), 1/s.
pub(super) const DSOC_NATURAL: usize = 5;
/// Natural coolant `d T/dt` (without the hold controller's external rate), K/s.
pub(super) const DTEMP_NATURAL: usize = 6;
/// Engine-out NOx, HC and CO flows (`Species::ALL` order), kg/s: recorded
/// for `f_ICE`, never watched (they follow the fuel flow and the coolant
/// temperature, which are).
pub(super) const ENGINE_OUT: [usize; 3] = [7, 8, 9];
/// Electrical power at the battery's terminals, W (0 unless the plant
/// reports it): recorded, never watched (it follows the soc rate, which is).
pub(super) const BATTERY_POWER: usize = 10;

/// Names of the watched signals, in the order of [`SignalScales::as_array`](crate::config::SignalScales::as_array).
pub const SIGNALS: [&str; N_SIGNALS] = {
    let mut names = [""; N_SIGNALS];
    names[V_VEH] = "v_veh";
    names[OMEGA_S] = "omega_s";
    names[TAU_S] = "tau_s";
    names[F_VEH] = "f_veh";
    names[FUEL_FLOW] = "fuel_flow";
    names[DSOC_NATURAL] = "dsoc_dt_natural";
    names[DTEMP_NATURAL] = "dtemp_dt_natural";
    names[ENGINE_OUT[0]] = capsimo_plant::ENGINE_OUT_FIELDS[0];
    names[ENGINE_OUT[1]] = capsimo_plant::ENGINE_OUT_FIELDS[1];
    names[ENGINE_OUT[2]] = capsimo_plant::ENGINE_OUT_FIELDS[2];
    names[BATTERY_POWER] = capsimo_plant::BATTERY_POWER_FIELD;
    names
};

/// The watched signals of an observation; the natural rates are the
/// observed ones less the external rates the hold controller applies; the
/// battery power is 0 unless `battery_power` (the plant reports it).
pub(super) fn measure(o: &Observation, inputs: &PlantInputs, battery_power: bool) -> Signals {
    let mut s = [0.0; N_SIGNALS];
    s[V_VEH] = o.v_veh_mps;
    s[OMEGA_S] = o.omega_s_rad_s;
    s[TAU_S] = o.tau_s_nm;
    s[F_VEH] = o.f_veh_n;
    s[FUEL_FLOW] = o.fuel_flow_kg_s;
    s[DSOC_NATURAL] = o.dsoc_dt_per_s - inputs.soc_ext_per_s;
    s[DTEMP_NATURAL] = o.dcoolant_dt_k_per_s - inputs.coolant_ext_k_per_s;
    for (k, &i) in ENGINE_OUT.iter().enumerate() {
        s[i] = o.engine_out_kg_s[k];
    }
    s[BATTERY_POWER] = if battery_power {
        o.battery_power_w
    } else {
        0.0
    };
    s
}

/// The signals (see [`SIGNALS`]) whose settling matters for a map: its key,
/// its outputs and the vehicle speed. Others may keep moving (e.g. a plant
/// controller cycling the engine's start/stop only moves the coolant rate,
/// which `f_trn` does not record).
pub fn watched(map: MapKind) -> [bool; N_SIGNALS] {
    let signals: &[usize] = match map {
        MapKind::Ice => &[
            V_VEH,
            OMEGA_S,
            TAU_S,
            FUEL_FLOW,
            DSOC_NATURAL,
            DTEMP_NATURAL,
        ],
        MapKind::Em1 => &[V_VEH, OMEGA_S, TAU_S, DSOC_NATURAL],
        MapKind::Trn => &[V_VEH, OMEGA_S, TAU_S, F_VEH],
        MapKind::Em2 => &[V_VEH, F_VEH, DSOC_NATURAL],
        MapKind::EngineOff => &[V_VEH, DSOC_NATURAL, DTEMP_NATURAL],
    };
    let mut w = [false; N_SIGNALS];
    for &i in signals {
        w[i] = true;
    }
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_watched_sets_keep_their_order() {
        assert_eq!(
            SIGNALS,
            [
                "v_veh",
                "omega_s",
                "tau_s",
                "f_veh",
                "fuel_flow",
                "dsoc_dt_natural",
                "dtemp_dt_natural",
                "nox_flow",
                "hc_flow",
                "co_flow",
                "battery_power",
            ]
        );
        let expected = [
            (MapKind::Ice, [true, true, true, false, true, true, true]),
            (MapKind::Em1, [true, true, true, false, false, true, false]),
            (MapKind::Trn, [true, true, true, true, false, false, false]),
            (MapKind::Em2, [true, false, false, true, false, true, false]),
            (
                MapKind::EngineOff,
                [true, false, false, false, false, true, true],
            ),
        ];
        for (map, w) in expected {
            assert_eq!(watched(map)[..7], w, "{map:?}");
            assert_eq!(
                watched(map)[7..],
                [false; 4],
                "{map:?}: engine-out flows, power"
            );
        }
    }
}
