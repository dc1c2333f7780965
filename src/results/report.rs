//! Reports of a study — run or read back: the paper's Table 1 as text, and the JSON summary that
//! `capsimo run --json` prints and Python returns.

use std::fmt::Write as _;

use serde_json::{Value, json};

use super::{CaseResult, StudyResults};

/// One case of the JSON summary (NaN becomes null).
pub fn case_json(c: &CaseResult) -> Value {
    json!({
        "plant": c.plant,
        "case": c.case,
        "t0_c": c.t0_c,
        "fuel_g": c.fuel_g,
        "fuel_l_per_100km": c.fuel_l_per_100km,
        "normalized": c.normalized,
        "soc_final": c.soc_final,
        "engine_starts": c.engine_starts,
        "gear_shifts": c.gear_shifts,
        "cost": c.cost,
        "soc_value_g": c.soc_value_g,
        "metrics": c.metrics.json(),
        "verify": {
            "fuel_g": c.verify.fuel_g,
            "discrepancy_pct": c.verify.discrepancy_pct,
            "soc_final": c.verify.soc_final,
            "soc_difference": c.verify.soc_difference,
            "fuel_soc_corrected_g": c.verify.fuel_soc_corrected_g,
            "corrected_discrepancy_pct": c.verify.corrected_discrepancy_pct,
            "max_speed_error_kmh": c.verify.max_speed_error_kmh,
            "split_forced": c.verify.split_forced,
            "metrics": c.verify.metrics.json(),
        },
        "dp_wall_s": c.dp_wall_s,
        "dp_backward_from": c.dp_backward_from,
        "dp_memory_bytes": c.dp_memory_bytes,
        "dp_evaluations_per_s": c.dp_evaluations_per_s,
    })
}

/// The JSON summary: `{ "cases": [ {plant, case, fuel_g, fuel_l_per_100km,
/// normalized, soc_final, engine_starts, gear_shifts, verify: {fuel_g,
/// discrepancy_pct, soc_final, …}, dp_wall_s, …} ], "wall_s": .. }`.
pub fn summary_json(results: &StudyResults) -> Value {
    let cases: Vec<Value> = results.cases.iter().map(case_json).collect();
    let plants: Vec<Value> = results
        .plants
        .iter()
        .map(|p| {
            json!({
                "plant": p.name,
                "file": p.file.display().to_string(),
                "own_controller_fuel_g": p.demand.own_controller_fuel_g,
                "demand_max_speed_error_kmh": p.demand.max_speed_error_kmh,
                "maps_file": p.maps_file.display().to_string(),
                "maps_cached": p.maps_cached,
                "maps_wall_s": p.maps_wall_s,
            })
        })
        .collect();
    json!({ "study": results.study.file.name, "cycle": results.cycle.name(), "cases": cases, "plants": plants, "wall_s": results.wall_s })
}

/// The paper's Table 1: normalised fuel per plant (rows) and case (columns),
/// and the improvement of every other plant over the baseline's plant, %.
pub fn table1(results: &StudyResults) -> String {
    let f = &results.study.file;
    let (base_plant, _) = results.study.baseline().unwrap_or((0, 0));
    let cases = f.cases.len();
    // Column widths: the longest name or the minimum, and two spaces.
    let widest = |names: &mut dyn Iterator<Item = usize>, minimum: usize| {
        names.max().unwrap_or(0).max(minimum) + 2
    };
    let width = widest(&mut f.cases.iter().map(|c| c.name.len()), 10);
    let label = widest(
        &mut f.plants.iter().map(|p| p.name.len()),
        "Improvement [%]".len() + 2,
    );
    let mut out = String::new();
    let _ = write!(out, "{:<label$}", "Normalized fuel");
    for c in &f.cases {
        let _ = write!(out, "{:>width$}", c.name);
    }
    out.push('\n');
    for (p, plant) in f.plants.iter().enumerate() {
        let _ = write!(out, "{:<label$}", plant.name);
        for c in 0..cases {
            let _ = write!(out, "{:>width$.3}", results.cases[p * cases + c].normalized);
        }
        out.push('\n');
    }
    for (p, plant) in f.plants.iter().enumerate() {
        if p == base_plant {
            continue;
        }
        let name = if f.plants.len() > 2 {
            format!("Improvement {} [%]", plant.name)
        } else {
            "Improvement [%]".to_string()
        };
        let _ = write!(out, "{name:<label$}");
        for c in 0..cases {
            let base = results.cases[base_plant * cases + c].fuel_g;
            let this = results.cases[p * cases + c].fuel_g;
            let _ = write!(out, "{:>width$.2}", (base - this) / base * 100.0);
        }
        out.push('\n');
    }
    out
}

/// Per-case details: fuel, soc, switching counts, verification, DP time.
pub fn details(results: &StudyResults) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<12} {:<11} {:>8} {:>9} {:>9} {:>7} {:>7} {:>10} {:>9} {:>9} {:>8} {:>8}",
        "plant",
        "case",
        "fuel g",
        "L/100km",
        "soc end",
        "starts",
        "shifts",
        "replay g",
        "diff %",
        "soc diff",
        "corr %",
        "DP s"
    );
    for c in &results.cases {
        let _ = writeln!(
            out,
            "{:<12} {:<11} {:>8.1} {:>9.2} {:>9.4} {:>7} {:>7} {:>10.1} {:>9.2} {:>9.4} {:>8.2} {:>8.2}",
            c.plant,
            c.case,
            c.fuel_g,
            c.fuel_l_per_100km,
            c.soc_final,
            c.engine_starts,
            c.gear_shifts,
            c.verify.fuel_g,
            c.verify.discrepancy_pct,
            c.verify.soc_difference,
            c.verify.corrected_discrepancy_pct,
            c.dp_wall_s
        );
    }
    out
}

/// Every metric per case (optimum and replay); `-` where the plant lacks
/// what a metric needs.
pub fn metrics_table(results: &StudyResults) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<12} {:<11} {:>9} {:>9} {:>10} {:>9} {:>9} {:>13} {:>16} {:>12} {:>13}",
        "plant",
        "case",
        "CO2 g/km",
        "replay",
        "NOx g/km",
        "HC g/km",
        "CO g/km",
        "throughput Ah",
        "electricity kWh",
        "energy cost",
        "replay cost"
    );
    let opt =
        |v: Option<f64>, digits: usize| v.map_or("-".to_string(), |v| format!("{v:.digits$}"));
    for c in &results.cases {
        let (m, r) = (&c.metrics, &c.verify.metrics);
        let [nox, hc, co] = m.engine_out_g_per_km;
        let _ = writeln!(
            out,
            "{:<12} {:<11} {:>9.1} {:>9.1} {:>10} {:>9} {:>9} {:>13} {:>16} {:>12} {:>13}",
            c.plant,
            c.case,
            m.co2_g_per_km,
            r.co2_g_per_km,
            opt(nox, 4),
            opt(hc, 4),
            opt(co, 3),
            opt(m.battery_throughput_ah, 2),
            opt(m.electricity_kwh, 4),
            opt(m.energy_cost, 3),
            opt(r.energy_cost, 3)
        );
    }
    out
}
