//! What the quasi-static model needs of its maps (paper eq. 4), and the
//! generated [`MapSet`] seen through it.
//!
//! [`PowertrainMaps`] is the interface of the four maps `f_ICE`, `f_EM1`,
//! `f_trn`, `f_EM2` and the engine-off curves: lookups with their operating
//! regions. The QS model ([`crate::QsModel`]) composes them; closed-form maps
//! of tests implement it as well as the generated ones.

use crate::battery::BatteryMap;
use crate::grid::Axis;
use crate::maps::{Em1Map, MapSet};

/// What the QS model needs of a powertrain's maps (paper eq. 4). Every
/// function returns `None` outside the model's operating region.
pub trait PowertrainMaps: Sync {
    /// The powertrain's parts (EM1, EM2, battery, stop/start).
    fn parts(&self) -> capsimo_plant::Parts;
    /// Whether the powertrain has an EM2 at the wheels.
    fn has_em2(&self) -> bool {
        self.parts().em2
    }
    /// Number of forward gears G (gears are 0 = neutral, 1..=G).
    fn gears(&self) -> u8;
    /// `f_ICE`: at shaft speed ω (rad/s), engine torque τ (N·m) and coolant
    /// temperature T (°C): fuel flow (kg/s), coolant rate (K/s), auxiliary soc
    /// rate (1/s).
    fn ice(&self, omega_rad_s: f64, torque_nm: f64, coolant_temp_c: f64) -> Option<IcePoint>;
    /// Engine torque range at ω (rad/s) and T (°C), N·m: (drag torque when
    /// motored with fuel cut — negative —, full-load torque).
    fn ice_torque_bounds(&self, omega_rad_s: f64, coolant_temp_c: f64) -> Option<(f64, f64)>;
    /// Engine speed range of the maps, rad/s (lowest running speed, highest).
    fn ice_speed_range(&self) -> (f64, f64);
    /// `f_EM1`: soc rate (1/s) of EM1 alone at ω (rad/s), EM1 torque τ (N·m)
    /// and soc (1).
    fn em1(&self, omega_rad_s: f64, torque_nm: f64, soc: f64) -> Option<f64>;
    /// EM1 torque range at ω (rad/s) and soc (1), N·m (most regenerative,
    /// most motoring).
    fn em1_torque_bounds(&self, omega_rad_s: f64, soc: f64) -> Option<(f64, f64)>;
    /// The socs (1, ascending) between which [`em1`](Self::em1) and
    /// [`em1_torque_bounds`](Self::em1_torque_bounds) are linear in soc at
    /// fixed speed and torque (the nodes of a gridded map's soc axis), so
    /// that a row of socs can be interpolated from these nodes exactly (up
    /// to rounding). `None` (the default): no such structure, evaluate every
    /// soc.
    fn em1_soc_nodes(&self) -> Option<Vec<f64>> {
        None
    }
    /// `f_trn`: shaft speed (rad/s) and torque (N·m) that give the force
    /// `F_trn` (N) at the wheels at speed v (m/s) in gear γ ≥ 1.
    fn trn(&self, gear: u8, v_mps: f64, force_n: f64) -> Option<(f64, f64)>;
    /// Transmission output force range in gear γ at speed v (m/s), N.
    fn trn_force_bounds(&self, gear: u8, v_mps: f64) -> Option<(f64, f64)>;
    /// `f_EM2`: soc rate (1/s) of EM2 alone giving force F (N) at speed v
    /// (m/s) and soc (1).
    fn em2(&self, v_mps: f64, force_n: f64, soc: f64) -> Option<f64>;
    /// EM2 force range at v (m/s) and soc (1), N (most regenerative, most
    /// driving).
    fn em2_force_bounds(&self, v_mps: f64, soc: f64) -> Option<(f64, f64)>;
    /// Coolant rate with the engine stopped, K/s, at T (°C).
    fn engine_off_coolant_rate(&self, coolant_temp_c: f64) -> f64;
    /// Soc rate of the auxiliary load with the engine stopped, 1/s, at soc (1).
    fn aux_soc_rate(&self, soc: f64) -> f64;
    /// `f_bat`, when the maps compose the parts' electrical powers (the
    /// plant reports its battery power, [`crate::battery`]); `None` (the
    /// default): eq. 4 adds the parts' soc rates.
    fn battery(&self) -> Option<&BatteryMap> {
        None
    }
    /// EM1's electrical power at the battery (W, > 0 motoring) at ω (rad/s),
    /// EM1 torque τ (N·m) and soc (1), excluding the auxiliary load; used
    /// only with [`battery`](Self::battery). `None` outside the region.
    fn em1_power(&self, _omega_rad_s: f64, _torque_nm: f64, _soc: f64) -> Option<f64> {
        None
    }
    /// EM2's electrical power at the battery (W, > 0 driving) giving force
    /// F (N) at speed v (m/s) and soc (1); used only with
    /// [`battery`](Self::battery). `None` outside the region.
    fn em2_power(&self, _v_mps: f64, _force_n: f64, _soc: f64) -> Option<f64> {
        None
    }
    /// Electrical power of the auxiliary load at the battery with the engine
    /// stopped, W, at soc (1); used only with [`battery`](Self::battery).
    fn aux_power(&self, _soc: f64) -> f64 {
        f64::NAN
    }
}

/// What a part the powertrain does not have answers through
/// [`PowertrainMaps`] (one home for generated and closed-form maps).
pub mod absent {
    /// `f_EM1` without EM1: the shaft takes no torque but the engine's, so
    /// only a zero EM1 torque is feasible, and it draws nothing (1/s).
    pub fn em1_soc_rate(torque_nm: f64) -> Option<f64> {
        (torque_nm == 0.0).then_some(0.0)
    }

    /// EM1's torque range without EM1, N·m.
    pub const EM1_TORQUE_BOUNDS: (f64, f64) = (0.0, 0.0);

    /// The auxiliary soc rate without a traction battery, 1/s: the engine
    /// carries the auxiliaries through an alternator (inside `f_ICE`'s
    /// fuel), and there is no soc to drain.
    pub const AUX_SOC_RATE: f64 = 0.0;
}

/// Outputs of `f_ICE` at one point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IcePoint {
    /// Fuel mass flow, kg/s.
    pub fuel_kg_s: f64,
    /// Coolant temperature rate, K/s.
    pub coolant_rate_k_s: f64,
    /// Soc rate of the auxiliary load, 1/s.
    pub aux_soc_rate: f64,
    /// Electrical power of the auxiliary load at the battery, W (0
    /// without [`PowertrainMaps::battery`]).
    pub aux_power_w: f64,
    /// Engine-out NOx, HC and CO flows (`Species::ALL` order), kg/s.
    pub engine_out_kg_s: [f64; 3],
}

/// The generated maps of a plant, seen through [`PowertrainMaps`].
impl PowertrainMaps for MapSet {
    fn parts(&self) -> capsimo_plant::Parts {
        self.info.parts
    }

    fn gears(&self) -> u8 {
        self.info.gears
    }

    // Temperatures and socs beyond a map's axis take the value at its end
    // (above its hottest temperature the thermostat holds the engine there).
    #[inline]
    fn ice(&self, omega_rad_s: f64, torque_nm: f64, coolant_temp_c: f64) -> Option<IcePoint> {
        let coolant_temp_c = clamp_to(&self.ice.map().axes()[1], coolant_temp_c);
        self.ice
            .eval(omega_rad_s, torque_nm, coolant_temp_c)
            .map(|o| IcePoint {
                fuel_kg_s: o.fuel_kg_s,
                coolant_rate_k_s: o.dtemp_k_per_s,
                aux_soc_rate: if self.info.parts.battery {
                    o.dsoc_aux_per_s
                } else {
                    absent::AUX_SOC_RATE
                },
                aux_power_w: o.p_aux_w,
                engine_out_kg_s: o.engine_out_kg_s,
            })
    }

    #[inline]
    fn ice_torque_bounds(&self, omega_rad_s: f64, coolant_temp_c: f64) -> Option<(f64, f64)> {
        let coolant_temp_c = clamp_to(&self.ice.map().axes()[1], coolant_temp_c);
        finite_pair(self.ice.torque_bounds(omega_rad_s, coolant_temp_c))
    }

    fn ice_speed_range(&self) -> (f64, f64) {
        let axis = &self.ice.map().axes()[0];
        (axis.start(), axis.stop())
    }

    // Below the map's lowest speed see `em1_output`; torque bounds there are
    // those of the lowest speed (the constant-torque region).
    #[inline]
    fn em1(&self, omega_rad_s: f64, torque_nm: f64, soc: f64) -> Option<f64> {
        em1_output(self, Em1Map::eval, omega_rad_s, torque_nm, soc)
    }

    #[inline]
    fn em1_power(&self, omega_rad_s: f64, torque_nm: f64, soc: f64) -> Option<f64> {
        em1_output(self, Em1Map::power_w, omega_rad_s, torque_nm, soc)
    }

    // Trilinear in (ω, soc, τ): at fixed ω and τ linear in soc between the
    // soc nodes (also below the lowest speed, a linear blend of two speeds),
    // constant beyond them (clamped).
    fn em1_soc_nodes(&self) -> Option<Vec<f64>> {
        let axis = &self.em1.as_ref()?.map().axes()[1];
        Some((0..axis.len()).map(|i| axis.node(i)).collect())
    }

    #[inline]
    fn em1_torque_bounds(&self, omega_rad_s: f64, soc: f64) -> Option<(f64, f64)> {
        let Some(em1) = &self.em1 else {
            return Some(absent::EM1_TORQUE_BOUNDS);
        };
        let omega_rad_s = omega_rad_s.max(em1.map().axes()[0].start());
        finite_pair(em1.torque_bounds(omega_rad_s, clamp_to(&em1.map().axes()[1], soc)))
    }

    #[inline]
    fn trn(&self, gear: u8, v_mps: f64, force_n: f64) -> Option<(f64, f64)> {
        // Below the map's lowest speed (launch) the torque is that of its
        // lowest speed and the shaft speed scales with v (a locked gear).
        let trn = self.trn.as_ref()?;
        let axis = &trn.map().axes()[1];
        let at = clamp_to(axis, v_mps);
        let scale = if v_mps < at && at > 0.0 {
            v_mps.max(0.0) / at
        } else {
            1.0
        };
        trn.eval(gear, at, force_n)
            .map(|o| (o.omega_s_rad_s * scale, o.tau_s_nm))
    }

    #[inline]
    fn trn_force_bounds(&self, gear: u8, v_mps: f64) -> Option<(f64, f64)> {
        let trn = self.trn.as_ref()?;
        finite_pair(trn.force_bounds(gear, clamp_to(&trn.map().axes()[1], v_mps)))
    }

    #[inline]
    fn em2(&self, v_mps: f64, force_n: f64, soc: f64) -> Option<f64> {
        let em2 = self.em2.as_ref()?;
        let axes = em2.map().axes();
        em2.eval(clamp_to(&axes[0], v_mps), force_n, clamp_to(&axes[1], soc))
    }

    #[inline]
    fn em2_power(&self, v_mps: f64, force_n: f64, soc: f64) -> Option<f64> {
        let em2 = self.em2.as_ref()?;
        let axes = em2.map().axes();
        em2.power_w(clamp_to(&axes[0], v_mps), force_n, clamp_to(&axes[1], soc))
    }

    #[inline]
    fn em2_force_bounds(&self, v_mps: f64, soc: f64) -> Option<(f64, f64)> {
        let em2 = self.em2.as_ref()?;
        let axes = em2.map().axes();
        finite_pair(em2.force_bounds(clamp_to(&axes[0], v_mps), clamp_to(&axes[1], soc)))
    }

    fn engine_off_coolant_rate(&self, coolant_temp_c: f64) -> f64 {
        self.engine_off
            .dtemp_k_per_s(clamp_to(self.engine_off.cooling.axis(), coolant_temp_c))
    }

    fn aux_soc_rate(&self, soc: f64) -> f64 {
        if !self.info.parts.battery {
            return absent::AUX_SOC_RATE;
        }
        self.engine_off
            .aux
            .eval(clamp_to(self.engine_off.aux.axis(), soc))[0]
    }

    fn battery(&self) -> Option<&BatteryMap> {
        self.battery.as_ref()
    }

    fn aux_power(&self, soc: f64) -> f64 {
        self.engine_off
            .aux
            .eval(clamp_to(self.engine_off.aux.axis(), soc))[1]
    }
}

/// One output of `f_EM1` (`eval`: its soc rate or power) at ω (rad/s), τ
/// (N·m) and soc (1). Below the map's lowest speed (an engine dragged at a
/// low gearbox speed) it is extrapolated linearly in speed from the two
/// lowest speed nodes: an electric machine's power τ·ω plus losses is close
/// to linear in ω at fixed torque.
#[inline]
fn em1_output(
    maps: &MapSet,
    eval: impl Fn(&Em1Map, f64, f64, f64) -> Option<f64>,
    omega_rad_s: f64,
    torque_nm: f64,
    soc: f64,
) -> Option<f64> {
    let Some(em1) = &maps.em1 else {
        return absent::em1_soc_rate(torque_nm);
    };
    let soc = clamp_to(&em1.map().axes()[1], soc);
    let axis = &em1.map().axes()[0];
    if omega_rad_s >= axis.start() || axis.len() < 2 {
        return eval(em1, omega_rad_s, torque_nm, soc);
    }
    let (w0, w1) = (axis.start(), axis.start() + axis.step());
    let (r0, r1) = (
        eval(em1, w0, torque_nm, soc)?,
        eval(em1, w1, torque_nm, soc)?,
    );
    Some(r0 + (omega_rad_s.max(0.0) - w0) / (w1 - w0) * (r1 - r0))
}

fn clamp_to(axis: &Axis, x: f64) -> f64 {
    x.clamp(axis.start(), axis.stop())
}

fn finite_pair((lo, hi): (f64, f64)) -> Option<(f64, f64)> {
    (lo.is_finite() && hi.is_finite() && lo <= hi).then_some((lo, hi))
}
