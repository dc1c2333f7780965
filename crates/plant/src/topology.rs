//! Which parts a plant has, and the powertrain topology they make.
//!
//! A plant says in [`PlantInfo::parts`](crate::PlantInfo::parts) which power
//! sources it has — EM1 on the engine shaft, EM2 at the wheels, a traction
//! battery — and whether its engine may stop and restart during a trip; with
//! [`PlantInfo::gears`](crate::PlantInfo::gears) (0: a fixed reduction, no
//! gearbox) that fixes the [`Topology`]. Maps are generated only for the parts
//! present, and the DP's states and controls follow from the topology:
//!
//! | topology | parts | DP states |
//! |---|---|---|
//! | [`Topology::Conventional`] | engine, gearbox | coolant T, gear, engine fuelled/stopped |
//! | [`Topology::Parallel`] | engine, EM1, battery, gearbox | T, soc, gear, engine |
//! | [`Topology::Combined`] | engine, EM1, EM2, battery, gearbox | T, soc, gear, engine |
//! | [`Topology::Series`] | engine, EM1 (generator), EM2, battery, no gearbox | T, soc, engine |

use crate::error::PlantError;

/// The parts a plant has besides its engine (every plant has one).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Parts {
    /// An electric machine on the engine shaft (EM1: starter-generator of a
    /// parallel hybrid, the generator of a series one).
    pub em1: bool,
    /// An electric machine driving the wheels on its own path (EM2: the
    /// rear-axle machine of the combined car, the traction machine of a
    /// series one).
    pub em2: bool,
    /// A traction battery, whose state of charge is a state of the DP.
    /// Without one, the plant's soc observation is meaningless (held
    /// constant) and the auxiliary load is carried by the engine.
    pub battery: bool,
    /// Whether the engine may stop and restart during a trip (a hybrid's EM1
    /// or a stop/start starter). Without it the engine runs throughout: it
    /// idles at standstill and cuts fuel only while dragged in gear.
    pub stop_start: bool,
}

impl Parts {
    /// Every part: the combined (series-parallel) hybrid, and the default of
    /// plant files that do not say.
    pub const HYBRID: Parts = Parts {
        em1: true,
        em2: true,
        battery: true,
        stop_start: true,
    };

    /// The mild parallel hybrid: EM1 and a battery, no EM2.
    pub const MILD: Parts = Parts {
        em2: false,
        ..Parts::HYBRID
    };

    /// A conventional car: no electric machine, no traction battery, with or
    /// without stop/start.
    pub const fn conventional(stop_start: bool) -> Parts {
        Parts {
            em1: false,
            em2: false,
            battery: false,
            stop_start,
        }
    }

    /// The keys of plant files, results files and Python `info()` that hold
    /// the parts, in the order of [`Parts::flags`].
    pub const KEYS: [&'static str; 4] = ["has_em1", "has_em2", "has_battery", "stop_start"];

    /// The parts as flags in the order of [`Parts::KEYS`].
    pub fn flags(&self) -> [bool; 4] {
        [self.em1, self.em2, self.battery, self.stop_start]
    }

    /// Parts from flags in the order of [`Parts::KEYS`].
    pub fn from_flags([em1, em2, battery, stop_start]: [bool; 4]) -> Parts {
        Parts {
            em1,
            em2,
            battery,
            stop_start,
        }
    }

    /// The topology of these parts with `gears` forward gears (0: a fixed
    /// reduction), or why capsimo cannot optimise it (what is missing).
    pub fn topology(&self, gears: u8) -> Result<Topology, String> {
        let machines = self.em1 || self.em2;
        if machines && !self.battery {
            return Err(format!(
                "{} without a traction battery (has_battery = false): an electric machine needs one",
                self.machine_names()
            ));
        }
        if self.battery && !machines {
            return Err(
                "a traction battery (has_battery = true) without an electric machine to charge or \
                 use it (has_em1 and has_em2 are false)"
                    .into(),
            );
        }
        match (gears, self.em1, self.em2) {
            (0, true, true) => Ok(Topology::Series),
            (0, _, false) => Err(
                "no gearbox (gears = 0) and no EM2 (has_em2 = false): nothing drives the wheels; \
                 a series car needs EM2 as its traction machine"
                    .into(),
            ),
            (0, false, true) => Err(
                "no gearbox (gears = 0) and no EM1 (has_em1 = false): a series car needs EM1 as \
                 its engine's generator (a battery-electric car has nothing for capsimo to optimise)"
                    .into(),
            ),
            (_, false, false) => Ok(Topology::Conventional),
            (_, true, false) => Ok(Topology::Parallel),
            (_, true, true) => Ok(Topology::Combined),
            (_, false, true) => Err(
                "EM2 without EM1 (has_em1 = false, has_em2 = true): a through-the-road hybrid, \
                 which capsimo does not optimise yet (its engine needs EM1 to start and to charge \
                 at standstill)"
                    .into(),
            ),
        }
    }

    fn machine_names(&self) -> &'static str {
        match (self.em1, self.em2) {
            (true, true) => "EM1 and EM2",
            (true, false) => "EM1",
            _ => "EM2",
        }
    }
}

impl Default for Parts {
    fn default() -> Self {
        Parts::HYBRID
    }
}

/// The powertrain topologies capsimo optimises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Topology {
    /// Engine and gearbox only (with or without stop/start).
    Conventional,
    /// A parallel hybrid with EM1 on the engine shaft (the mild car).
    Parallel,
    /// The combined (series-parallel) hybrid: EM1 on the engine shaft, EM2
    /// at the wheels.
    Combined,
    /// A series hybrid: the engine drives EM1 as a generator only; EM2
    /// drives the wheels through a fixed reduction.
    Series,
}

impl Topology {
    /// Lower-case name (`conventional`, `parallel`, `combined`, `series`).
    pub fn key(self) -> &'static str {
        match self {
            Topology::Conventional => "conventional",
            Topology::Parallel => "parallel",
            Topology::Combined => "combined",
            Topology::Series => "series",
        }
    }
}

impl crate::PlantInfo {
    /// The plant's topology, or [`PlantError::UnsupportedTopology`] naming
    /// what is missing.
    pub fn topology(&self) -> Result<Topology, PlantError> {
        self.parts
            .topology(self.gears)
            .map_err(|problem| PlantError::UnsupportedTopology {
                plant: self.name.clone(),
                problem,
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_supported_topology_follows_from_its_parts() {
        assert_eq!(Parts::HYBRID.topology(6), Ok(Topology::Combined));
        assert_eq!(Parts::HYBRID.topology(0), Ok(Topology::Series));
        let mild = Parts {
            em2: false,
            ..Parts::HYBRID
        };
        assert_eq!(mild.topology(6), Ok(Topology::Parallel));
        assert_eq!(
            Parts::conventional(true).topology(6),
            Ok(Topology::Conventional)
        );
        assert_eq!(
            Parts::conventional(false).topology(5),
            Ok(Topology::Conventional)
        );
    }

    #[test]
    fn an_unsupported_topology_names_what_is_missing() {
        let no_battery = Parts {
            battery: false,
            ..Parts::HYBRID
        };
        let e = no_battery.topology(6).unwrap_err();
        assert!(e.contains("has_battery = false"), "{e}");
        let lone_battery = Parts {
            battery: true,
            ..Parts::conventional(true)
        };
        assert!(lone_battery.topology(6).unwrap_err().contains("has_em1"));
        let no_drive = Parts::conventional(false).topology(0).unwrap_err();
        assert!(no_drive.contains("gears = 0") && no_drive.contains("has_em2"));
        let no_generator = Parts {
            em1: false,
            ..Parts::HYBRID
        };
        assert!(
            no_generator
                .topology(0)
                .unwrap_err()
                .contains("has_em1 = false")
        );
        assert!(
            no_generator
                .topology(6)
                .unwrap_err()
                .contains("EM2 without EM1")
        );
    }

    #[test]
    fn flags_round_trip_in_key_order() {
        let p = Parts {
            em1: true,
            em2: false,
            battery: true,
            stop_start: false,
        };
        assert_eq!(Parts::from_flags(p.flags()), p);
        assert_eq!(Parts::KEYS[1], "has_em2");
    }
}
