//! The parallel driver: the worker pool, the lines of one map run in
//! parallel (each worker owning a plant), and the booking of their points.

use std::time::Instant;

use rayon::prelude::*;

use super::MapGenerator;
use super::assemble::{assemble, finish_stats};
use super::lines::LineSpec;
use super::report::{
    GenerationObserver, GenerationReport, MapStats, PointRecord, PointStatus, UnsettledPoint,
};
use super::signals::{SIGNALS, Signals};
use super::sweep::LineResult;
use super::worker::Worker;
use crate::error::QsError;
use crate::grid::{Axis, Map3};
use crate::maps::MapKind;

/// What a generation run carries from map to map.
pub(super) struct Run<'r> {
    pub pool: rayon::ThreadPool,
    pub observer: &'r dyn GenerationObserver,
    pub report: GenerationReport,
}

impl MapGenerator<'_> {
    /// The worker pool: the requested threads (rayon's default otherwise),
    /// at most the factory's instances.
    pub(super) fn pool(&self) -> Result<rayon::ThreadPool, QsError> {
        let threads = self
            .options
            .threads
            .unwrap_or_else(rayon::current_num_threads)
            .max(1);
        let threads = self
            .factory
            .max_instances()
            .map_or(threads, |m| threads.min(m.max(1)));
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| QsError::ThreadPool(e.to_string()))
    }

    /// Runs the lines of a map, resamples them onto the map's grid (`out`
    /// gives a line's outputs from the watched signals of an equilibrium)
    /// and books the figures.
    pub(super) fn sweep_map<const N: usize>(
        &self,
        run: &mut Run<'_>,
        map: MapKind,
        axes: [Axis; 3],
        lines: &[LineSpec],
        out: impl Fn(&LineSpec, &Signals) -> [f64; N],
    ) -> Result<(Map3<N>, Vec<LineResult>), QsError> {
        let results = self.run_map(run, map, lines)?;
        let m = assemble(axes, lines, &results, out)?;
        finish_stats(&mut run.report, map, &m);
        Ok((m, results))
    }

    /// Runs the lines of one map in parallel and books the figures.
    pub(super) fn run_map(
        &self,
        run: &mut Run<'_>,
        map: MapKind,
        lines: &[LineSpec],
    ) -> Result<Vec<LineResult>, QsError> {
        let start = Instant::now();
        run.observer.map_started(map, lines.len());
        let results = self.run_lines(&run.pool, map, lines, run.observer)?;
        self.book_points(map, lines, &results, &mut run.report)?;
        let stats = run.report.stats_mut(map);
        book_stats(stats, lines, &results);
        stats.wall_s = start.elapsed().as_secs_f64();
        self.check_settling(map, lines, &results, stats)?;
        run.observer.map_done(map, stats);
        Ok(results)
    }

    /// The lines on the pool, each worker creating its plant on its first line.
    fn run_lines(
        &self,
        pool: &rayon::ThreadPool,
        map: MapKind,
        lines: &[LineSpec],
        observer: &dyn GenerationObserver,
    ) -> Result<Vec<LineResult>, QsError> {
        pool.install(|| {
            lines
                .par_iter()
                .map_init(
                    || None::<Worker<'_>>,
                    |worker, spec| {
                        if worker.is_none() {
                            *worker = Some(Worker::new(
                                self.factory.create()?,
                                &self.grids,
                                self.options.mode,
                                map,
                            ));
                        }
                        let w = worker
                            .as_mut()
                            .ok_or_else(|| QsError::ThreadPool("no worker".into()))?;
                        let r = w.run_line(spec)?;
                        observer.line_done(map, r.points.len());
                        Ok(r)
                    },
                )
                .collect()
        })
    }

    /// Records every point, and the unsettled ones apart (or fails on the
    /// first of them, see [`GeneratorOptions::fail_on_unsettled`](super::GeneratorOptions::fail_on_unsettled)).
    fn book_points(
        &self,
        map: MapKind,
        lines: &[LineSpec],
        results: &[LineResult],
        report: &mut GenerationReport,
    ) -> Result<(), QsError> {
        let cap = self.grids.detector.max_time_s;
        for r in results {
            let spec = &lines[r.spec_index];
            for p in &r.points {
                if p.status == PointStatus::Unsettled && !p.edge_probe {
                    let point = format!("{}, load = {:.4}", spec.label, p.load);
                    if self.options.fail_on_unsettled {
                        return Err(QsError::Unsettled {
                            map: map.name(),
                            point,
                            signal: SIGNALS[p.signal],
                            cap_s: cap,
                        });
                    }
                    report.unsettled.push(UnsettledPoint {
                        map: map.name(),
                        point,
                        signal: SIGNALS[p.signal],
                    });
                }
                report.points.push(PointRecord {
                    map: map.name(),
                    line: spec.index,
                    load: p.load,
                    key: p.key,
                    status: p.status,
                    duration_s: p.duration_s,
                    signals: p.signals,
                });
            }
        }
        Ok(())
    }
}

/// Largest share of a map's simulated points that may fail to settle (edge
/// probes included): the reference plants stay near 11 % (all of them edge
/// probes); a plant beyond it does not reach equilibria (it oscillates or
/// drifts), and a map built from the few points that settled would mislead.
pub const MAX_UNSETTLED_SHARE: f64 = 0.5;

/// Largest share of a map's simulated points inside the operating region
/// that may fail to settle (the reference plants: none).
pub const MAX_UNSETTLED_INSIDE_SHARE: f64 = 0.1;

impl MapGenerator<'_> {
    /// Refuses a map whose points mostly did not settle (see
    /// [`MAX_UNSETTLED_SHARE`], [`MAX_UNSETTLED_INSIDE_SHARE`]).
    fn check_settling(
        &self,
        map: MapKind,
        lines: &[LineSpec],
        results: &[LineResult],
        stats: &MapStats,
    ) -> Result<(), QsError> {
        let points = stats.points.max(1) as f64;
        let unsettled = stats.unsettled + stats.edge_probes;
        if (unsettled as f64) <= MAX_UNSETTLED_SHARE * points
            && (stats.unsettled as f64) <= MAX_UNSETTLED_INSIDE_SHARE * points
        {
            return Ok(());
        }
        // The first unsettled point, inside the region if any is.
        let all = results
            .iter()
            .flat_map(|r| r.points.iter().map(move |p| (r, p)));
        let first = all
            .clone()
            .find(|(_, p)| p.status == PointStatus::Unsettled && !p.edge_probe)
            .or_else(|| {
                all.clone()
                    .find(|(_, p)| p.status == PointStatus::Unsettled)
            });
        let (point, signal) = first.map_or((String::new(), ""), |(r, p)| {
            let spec = &lines[r.spec_index];
            (spec.point_label(p.load), SIGNALS[p.signal])
        });
        Err(QsError::NotSettling {
            plant: self.plant_info().name.clone(),
            map: map.name(),
            unsettled,
            inside: stats.unsettled,
            points: stats.points,
            cap_s: self.grids.detector.max_time_s,
            point,
            signal,
        })
    }
}

/// Books the line, point and simulated-time counts of a map.
fn book_stats(stats: &mut MapStats, lines: &[LineSpec], results: &[LineResult]) {
    stats.lines = lines.len();
    for r in results {
        stats.points += r.points.len();
        stats.simulated_s += r.simulated_s;
        for p in &r.points {
            match p.status {
                PointStatus::Settled => stats.settled += 1,
                PointStatus::Infeasible => stats.infeasible += 1,
                PointStatus::Unsettled if p.edge_probe => stats.edge_probes += 1,
                PointStatus::Unsettled => stats.unsettled += 1,
            }
        }
    }
}
