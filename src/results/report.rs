//! Reports of a study — run or read back: the paper's Table 1 as text, and the JSON summary that
//! `capsimo run --json` prints and Python returns.

use std::fmt::Write as _;

use serde_json::Value;

use super::summary::{CaseSummary, StudySummary};
use super::{CaseResult, StudyResults};

/// One case of `results` in the JSON summary ([`CaseSummary`]; NaN becomes
/// null).
pub fn case_json(results: &StudyResults, c: &CaseResult) -> Value {
    serde_json::to_value(CaseSummary::of(results, c)).unwrap_or(Value::Null)
}

/// The JSON summary ([`StudySummary`]): `{ "cases": [ {plant, case, fuel_g,
/// fuel_l_per_100km, normalized, soc_final, engine_starts, gear_shifts,
/// verify: {fuel_g, discrepancy_pct, soc_final, …}, dp_wall_s, …} ],
/// "plants": [..], "study", "cycle", "cycles", "wall_s" }`.
pub fn summary_json(results: &StudyResults) -> Value {
    serde_json::to_value(StudySummary::of(results)).unwrap_or(Value::Null)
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
    // A row of each case's cycle when the cases run on several.
    let several = results.several_cycles();
    let on = if several {
        &results.case_cycles[..]
    } else {
        &[]
    };
    let width = widest(
        &mut f
            .cases
            .iter()
            .map(|c| c.name.len())
            .chain(on.iter().map(String::len)),
        10,
    );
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
    if several {
        let _ = write!(out, "{:<label$}", "cycle");
        for cycle in on {
            let _ = write!(out, "{cycle:>width$}");
        }
        out.push('\n');
    }
    // A failed (plant, case) shows as `failed`, its reason in the details.
    let cell = |p: usize, c: usize| results.case(&f.plants[p].name, &f.cases[c].name);
    for (p, plant) in f.plants.iter().enumerate() {
        let _ = write!(out, "{:<label$}", plant.name);
        for c in 0..cases {
            let unmet = results
                .assessment(&plant.name)
                .is_some_and(|a| a.meets_requirements == Some(false) && !a.evaluated);
            match cell(p, c) {
                Some(r) => write!(out, "{:>width$.3}", r.normalized),
                None if unmet => write!(out, "{:>width$}", "unmet"),
                None => write!(out, "{:>width$}", "failed"),
            }
            .ok();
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
            match (cell(base_plant, c), cell(p, c)) {
                (Some(base), Some(this)) => write!(
                    out,
                    "{:>width$.2}",
                    (base.fuel_g - this.fuel_g) / base.fuel_g * 100.0
                ),
                _ => write!(out, "{:>width$}", "-"),
            }
            .ok();
        }
        out.push('\n');
    }
    for ((plant, case), on) in results.missing_baselines() {
        let why = if results.failure(&plant, &case).is_some() {
            "failed"
        } else {
            "did not run"
        };
        let _ = write!(out, "(not normalised: the baseline {plant} / {case} {why}");
        if several {
            // Each case once, in study order.
            let names: Vec<&str> = f
                .cases
                .iter()
                .map(|k| k.name.as_str())
                .filter(|k| on.iter().any(|c| c.case == *k))
                .collect();
            let _ = write!(out, ", for cases {}", names.join(", "));
        }
        out.push_str(")\n");
    }
    out
}

/// Per-case details: fuel, soc, switching counts, verification, DP time;
/// each case's cycle too when the cases run on several.
pub fn details(results: &StudyResults) -> String {
    let mut out = String::new();
    let several = results.several_cycles();
    let cycle_of = |cycle: &str| {
        if several {
            format!("{cycle:<10} ")
        } else {
            String::new()
        }
    };
    let _ = writeln!(
        out,
        "{:<12} {:<11} {}{:>8} {:>9} {:>9} {:>7} {:>7} {:>10} {:>9} {:>9} {:>8} {:>8}",
        "plant",
        "case",
        cycle_of("cycle"),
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
            "{:<12} {:<11} {}{:>8.1} {:>9.2} {:>9.4} {:>7} {:>7} {:>10.1} {:>9.2} {:>9.4} {:>8.2} {:>8.2}",
            c.plant,
            c.case,
            cycle_of(&c.cycle),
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
    for f in &results.failures {
        let _ = writeln!(
            out,
            "{:<12} {:<11} failed in {}: {}",
            f.plant,
            f.case.as_deref().unwrap_or("(all)"),
            f.stage,
            f.message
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

/// The assessment of every plant (`[performance]`, `[requirements]`,
/// `[cost]`) and each case's TCO (`[tco]`); empty when the study asks for
/// none.
pub fn assessment_table(results: &StudyResults) -> String {
    let mut out = String::new();
    if results.assessments.is_empty() {
        return out;
    }
    let num =
        |v: Option<f64>, digits: usize| v.map_or("-".to_string(), |v| format!("{v:.digits$}"));
    // Every figure any plant has, in a stable order, then the cost.
    let mut keys: Vec<&String> = results
        .assessments
        .iter()
        .flat_map(|a| a.performance.keys())
        .collect();
    keys.sort();
    keys.dedup();
    let _ = write!(
        out,
        "{:<12} {:>9} {:>9} {:>7} {:>7}",
        "plant", "engine kW", "EM2 kW", "batt kWh", "mass kg"
    );
    for k in &keys {
        let _ = write!(out, " {:>k$}", k, k = k.len().max(8));
    }
    let _ = writeln!(out, " {:>10} {:>6}", "cost USD", "meets");
    for a in &results.assessments {
        let rating = |key: &str| a.ratings.get(key).copied();
        let _ = write!(
            out,
            "{:<12} {:>9} {:>9} {:>7} {:>7}",
            a.plant,
            num(rating("engine_kw"), 1),
            num(rating("em2_kw"), 1),
            num(rating("battery_kwh"), 2),
            num(rating("mass_kg"), 0)
        );
        for k in &keys {
            let v = a.performance.get(*k).copied().flatten();
            let _ = write!(out, " {:>w$}", num(v, 2), w = k.len().max(8));
        }
        let cost = a
            .component_cost
            .as_ref()
            .and_then(|c| c.get("total_usd").copied());
        let meets = match a.meets_requirements {
            None => "-",
            Some(true) => "yes",
            Some(false) => "no",
        };
        let _ = writeln!(out, " {:>10} {:>6}", num(cost, 0), meets);
    }
    for a in &results.assessments {
        for m in &a.missed {
            let _ = writeln!(out, "{}: misses {m}", a.plant);
        }
        for (k, e) in &a.performance_errors {
            let _ = writeln!(out, "{}: no {k}: {e}", a.plant);
        }
    }
    if let Some(b) = &results.cost_basis {
        let coefficients: Vec<String> = b
            .coefficients
            .iter()
            .map(|(k, v)| format!("{k} = {v}"))
            .collect();
        let _ = writeln!(
            out,
            "cost: preset {} (USD of {}; {}): {}",
            b.preset,
            b.dollar_year,
            b.source,
            coefficients.join(", ")
        );
    }
    let tcos: Vec<_> = results
        .cases
        .iter()
        .filter_map(|c| results.tco(c).map(|t| (c, t)))
        .collect();
    if !tcos.is_empty() {
        let _ = writeln!(
            out,
            "{:<12} {:<11} {:>13} {:>14} {:>10} {:>10}",
            "plant", "case", "energy $/km", "energy PV USD", "TCO USD", "TCO $/km"
        );
        for (c, t) in tcos {
            let _ = writeln!(
                out,
                "{:<12} {:<11} {:>13.4} {:>14.0} {:>10.0} {:>10.4}",
                c.plant,
                c.case,
                t.energy_cost_per_km,
                t.energy_discounted_usd,
                t.tco_usd,
                t.tco_usd_per_km
            );
        }
    }
    out
}
