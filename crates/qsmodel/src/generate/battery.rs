//! `f_bat` from the machine maps' equilibria ([`crate::battery`]).

use crate::battery::BatteryMap;
use crate::error::QsError;
use crate::grid::{Axis, Map3};
use crate::maps::{Em1Map, Em2Map, EngineOff};

/// `f_bat` of a plant that reports its battery power: at each soc node of
/// `f_EM2` (of `f_EM1` without EM2) the pairs (terminal power W, soc rate
/// 1/s) of every feasible machine node at that soc, the auxiliary load
/// added back, and of the auxiliary load alone.
pub(super) fn battery_map(
    plant: &str,
    engine_off: &EngineOff,
    em1: Option<&Em1Map>,
    em2: Option<&Em2Map>,
) -> Result<BatteryMap, QsError> {
    let socs = match (em2, em1) {
        (Some(m), _) => m.map().axes()[1],
        (None, Some(m)) => m.map().axes()[1],
        (None, None) => {
            return Err(QsError::BatteryPower {
                plant: plant.to_string(),
                problem: "is reported by a plant without electric machines: expected EM1 or EM2"
                    .into(),
            });
        }
    };
    let mut samples: Vec<Vec<(f64, f64)>> = (0..socs.len())
        .map(|i| {
            let [dsoc, p] = engine_off.aux.eval(socs.node(i));
            vec![(p, dsoc)]
        })
        .collect();
    for map in [em1.map(Em1Map::map), em2.map(Em2Map::map)]
        .into_iter()
        .flatten()
    {
        add_machine(&mut samples, &socs, engine_off, map);
    }
    BatteryMap::from_samples(plant, socs, &samples)
}

/// Adds the feasible nodes of a machine map (axes `[x, soc, load]`, outputs
/// `[soc rate, power]` net of the auxiliary load) at the socs of `socs`.
fn add_machine(
    samples: &mut [Vec<(f64, f64)>],
    socs: &Axis,
    engine_off: &EngineOff,
    map: &Map3<2>,
) {
    let axes = map.axes();
    let (ny, nz) = (axes[1].len(), axes[2].len());
    for iy in 0..ny {
        let soc = axes[1].node(iy);
        let Some(row) = (0..socs.len()).find(|&i| (socs.node(i) - soc).abs() < 1e-9) else {
            continue; // a soc node `f_bat` does not have
        };
        let [aux_dsoc, aux_w] = engine_off.aux.eval(soc);
        for ix in 0..axes[0].len() {
            for iz in 0..nz {
                let k = map.index(ix, iy, iz);
                if map.feasible()[k] {
                    let [dsoc, p] = map.values()[k];
                    samples[row].push((p + aux_w, dsoc + aux_dsoc));
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Table1;

    #[test]
    fn a_battery_power_without_electric_machines_is_named() {
        let socs = Axis::linspace(0.3, 0.7, 3).unwrap();
        let temps = Axis::linspace(20.0, 100.0, 2).unwrap();
        let engine_off = EngineOff {
            cooling: Table1::new(temps, vec![[0.0; 2]; 2]).unwrap(),
            aux: Table1::new(socs, vec![[-1e-5, 300.0]; 3]).unwrap(),
        };
        let msg = battery_map("car", &engine_off, None, None)
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("\"car\"") && msg.contains("without electric machines"),
            "{msg}"
        );
    }
}
