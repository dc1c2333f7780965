//! What a generation run tells besides the maps: the observer hooks, the
//! figures of each map and the record of every simulated point.

use serde::Serialize;

use super::signals::N_SIGNALS;
use crate::maps::MapKind;

/// Hooks called during generation (progress bars, logging). Every hook does
/// nothing by default; they are called from worker threads.
pub trait GenerationObserver: Sync {
    /// A map starts with `lines` sweep lines.
    fn map_started(&self, _map: MapKind, _lines: usize) {}
    /// A sweep line finished after simulating `points` points.
    fn line_done(&self, _map: MapKind, _points: usize) {}
    /// A map finished.
    fn map_done(&self, _map: MapKind, _stats: &MapStats) {}
}

/// An observer that does nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoObserver;

impl GenerationObserver for NoObserver {}

/// Figures of one map's generation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct MapStats {
    /// Simulated points (grid nodes tried plus bound refinements).
    pub points: usize,
    /// Points that settled inside the operating region.
    pub settled: usize,
    /// Points the plant could not hold.
    pub infeasible: usize,
    /// Points inside the operating region still moving at the time cap
    /// (not used in the map; listed in [`GenerationReport::unsettled`]):
    /// near zero for a well-behaved plant.
    pub unsettled: usize,
    /// Points beyond a line's last equilibrium, probing for the operating
    /// region's edge, still moving at the cap: unsettled by design (a
    /// limit such as the engine's drag or full load lies there).
    pub edge_probes: usize,
    /// Simulated time, s.
    pub simulated_s: f64,
    /// Wall time, s.
    pub wall_s: f64,
    /// Sweep lines.
    pub lines: usize,
    /// Nodes of the saved map.
    pub nodes: usize,
    /// Nodes of the saved map inside the operating region.
    pub feasible_nodes: usize,
}

/// A point that never settled.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UnsettledPoint {
    /// Map name.
    pub map: &'static str,
    /// The grid point and load.
    pub point: String,
    /// First watched signal still moving at the cap.
    pub signal: &'static str,
}

/// Outcome of one simulated point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum PointStatus {
    /// Settled inside the operating region.
    Settled,
    /// The plant could not hold the point.
    Infeasible,
    /// Still moving at the cap.
    Unsettled,
}

/// Record of one simulated point (for diagnostics and tests).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PointRecord {
    /// Map name.
    pub map: &'static str,
    /// Index of the sweep line within its map.
    pub line: usize,
    /// Load input applied (`tau_load` N·m or `F_load` N).
    pub load: f64,
    /// Measured map key at the end (`τ_s`/`τ_EM1` N·m or `F_veh` N).
    pub key: f64,
    /// Outcome.
    pub status: PointStatus,
    /// Time from the input change to the end of the point, s.
    pub duration_s: f64,
    /// Watched signals at the end, see [`SIGNALS`](super::SIGNALS).
    pub signals: [f64; N_SIGNALS],
}

/// Everything a generation run reports besides the maps.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct GenerationReport {
    /// `f_ICE`.
    pub ice: MapStats,
    /// `f_EM1`.
    pub em1: MapStats,
    /// `f_trn`.
    pub trn: MapStats,
    /// `f_EM2` (zero for a plant without EM2).
    pub em2: MapStats,
    /// Engine-off curves.
    pub engine_off: MapStats,
    /// Points inside the operating region that never settled (edge probes
    /// are only counted, in [`MapStats::edge_probes`]).
    pub unsettled: Vec<UnsettledPoint>,
    /// Every simulated point.
    #[serde(skip)]
    pub points: Vec<PointRecord>,
    /// Total simulated time, s.
    pub simulated_s_total: f64,
    /// Total wall time, s.
    pub wall_s: f64,
}

impl GenerationReport {
    /// The figures of one map.
    pub fn stats(&self, map: MapKind) -> &MapStats {
        match map {
            MapKind::Ice => &self.ice,
            MapKind::Em1 => &self.em1,
            MapKind::Trn => &self.trn,
            MapKind::Em2 => &self.em2,
            MapKind::EngineOff => &self.engine_off,
        }
    }

    pub(super) fn stats_mut(&mut self, map: MapKind) -> &mut MapStats {
        match map {
            MapKind::Ice => &mut self.ice,
            MapKind::Em1 => &mut self.em1,
            MapKind::Trn => &mut self.trn,
            MapKind::Em2 => &mut self.em2,
            MapKind::EngineOff => &mut self.engine_off,
        }
    }
}
