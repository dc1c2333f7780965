//! The sweep's table: one row per variant × plant × case (one row with the
//! error for a variant that failed), as `DIR/sweep.csv` and `DIR/sweep.h5`
//! (the same columns as datasets with units, and each variant's full
//! results linked in as `variants/ID` when they were written).

use std::cell::Cell;

use capsimo::results::{CaseSummary, CaseTco, PlantAssessment};
use capsimo_plant::StopFlag;
use serde::Serialize;

use crate::error::SweepError;
use crate::plan::Sweep;
use crate::record::{Parameters, VariantRecord, write_text};
use crate::stop::{self, Point};
use crate::variant::variant_dir;

/// One row of the sweep table: a variant × plant × case, or the variant
/// alone when it failed (then `case` is `None` and `error` says why).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SweepRow {
    /// The variant's id.
    pub variant: String,
    /// Its position in the sweep, 0-based.
    pub index: usize,
    /// The varied keys and their values.
    pub parameters: Parameters,
    /// Mass the scalings and battery size add, kg.
    pub added_mass_kg: f64,
    /// The case's summary (`None` for a failed variant, or a plant that
    /// missed a requirement and was not optimised).
    pub case: Option<CaseSummary>,
    /// The plant's assessment (ratings, performance, requirements, cost),
    /// when the study asks for one.
    pub assessment: Option<PlantAssessment>,
    /// Why the variant failed (empty when it did not).
    pub error: String,
}

impl SweepRow {
    /// The rows of `records`, in order: one per case, or one for a
    /// variant without cases.
    pub fn of(records: &[VariantRecord]) -> Vec<SweepRow> {
        let mut rows = Vec::new();
        for r in records {
            let row = |case: Option<&CaseSummary>, assessment: Option<&PlantAssessment>| SweepRow {
                variant: r.id.clone(),
                index: r.index,
                parameters: r.parameters.clone(),
                added_mass_kg: r.added_mass_kg,
                case: case.cloned(),
                assessment: assessment.cloned(),
                error: r.error.clone().unwrap_or_default(),
            };
            let of_plant = |plant: &str| r.assessments.iter().find(|a| a.plant == plant);
            rows.extend(r.cases.iter().map(|c| row(Some(c), of_plant(&c.plant))));
            // A plant without cases (it missed a requirement) keeps a row
            // of its own with its figures.
            let without_cases = r
                .assessments
                .iter()
                .filter(|a| !r.cases.iter().any(|c| c.plant == a.plant));
            rows.extend(without_cases.map(|a| row(None, Some(a))));
            if r.cases.is_empty() && r.assessments.is_empty() {
                rows.push(row(None, None));
            }
        }
        rows
    }
}

/// One column of the table: its name (the unit is part of it, as in JSON:
/// `fuel_g`, `dp_wall_s`; a varied key is named as in `[sweep]`), its unit
/// for HDF5, and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Column {
    /// Column name.
    pub name: String,
    /// Unit (`"g"`, `"1"`, …; empty for text).
    pub unit: &'static str,
    /// Values.
    pub values: Values,
}

/// A column's values.
#[derive(Clone, Debug, PartialEq)]
pub enum Values {
    /// Numbers (NaN where missing).
    Number(Vec<f64>),
    /// Text (empty where missing).
    Text(Vec<String>),
}

/// A number of a case's summary.
type CaseField = fn(&CaseSummary) -> Option<f64>;

/// The case fields of a row after the varied values: (column, unit, value).
const CASE_FIELDS: [(&str, &str, CaseField); 21] = [
    ("fuel_g", "g", |c| Some(c.fuel_g)),
    ("fuel_l_per_100km", "L/100km", |c| Some(c.fuel_l_per_100km)),
    ("normalized", "1", |c| Some(c.normalized)),
    ("soc_final", "1", |c| Some(c.soc_final)),
    ("co2_g_per_km", "g/km", |c| Some(c.metrics.co2_g_per_km)),
    ("nox_g_per_km", "g/km", |c| c.metrics.engine_out_g_per_km[0]),
    ("hc_g_per_km", "g/km", |c| c.metrics.engine_out_g_per_km[1]),
    ("co_g_per_km", "g/km", |c| c.metrics.engine_out_g_per_km[2]),
    ("battery_throughput_ah", "A*h", |c| {
        c.metrics.battery_throughput_ah
    }),
    ("electricity_kwh", "kW*h", |c| c.metrics.electricity_kwh),
    ("energy_cost", "money", |c| c.metrics.energy_cost),
    ("engine_starts", "1", |c| Some(c.engine_starts as f64)),
    ("gear_shifts", "1", |c| Some(c.gear_shifts as f64)),
    ("cost", "1", |c| Some(c.cost)),
    ("replay_fuel_g", "g", |c| Some(c.verify.fuel_g)),
    ("replay_discrepancy_pct", "%", |c| {
        Some(c.verify.discrepancy_pct)
    }),
    ("replay_soc_final", "1", |c| Some(c.verify.soc_final)),
    ("replay_max_speed_error_kmh", "km/h", |c| {
        Some(c.verify.max_speed_error_kmh)
    }),
    ("dp_wall_s", "s", |c| Some(c.dp_wall_s)),
    ("dp_evaluations_per_s", "1/s", |c| {
        Some(c.dp_evaluations_per_s)
    }),
    ("t0_c", "degC", |c| Some(c.t0_c)),
];

/// The table of `records` as columns: `variant`, `index`, the varied
/// keys, `added_mass_kg`, `plant`, `case`, `cycle` (the name of the case's
/// cycle; `case_cycle` when an axis is `cycle`), the case fields, `error`.
pub fn columns(sweep: &Sweep, records: &[VariantRecord]) -> Vec<Column> {
    let rows = SweepRow::of(records);
    let text = |f: &dyn Fn(&SweepRow) -> String| Values::Text(rows.iter().map(f).collect());
    let number = |f: &dyn Fn(&SweepRow) -> Option<f64>| {
        Values::Number(rows.iter().map(|r| f(r).unwrap_or(f64::NAN)).collect())
    };
    let column = |name: &str, unit: &'static str, values| Column {
        name: name.into(),
        unit,
        values,
    };
    let mut cols = vec![
        column("variant", "", text(&|r| r.variant.clone())),
        column("index", "1", number(&|r| Some(r.index as f64))),
    ];
    for a in &sweep.spec.axes {
        let key = a.key.as_str();
        let numeric = a
            .values
            .iter()
            .all(|v| crate::record::ParameterValue::of_toml(v).as_f64().is_some());
        cols.push(if numeric {
            column(
                key,
                "as in the plant or study file",
                number(&|r| r.parameters.get(key).and_then(|v| v.as_f64())),
            )
        } else {
            column(
                key,
                "",
                text(&|r| r.parameters.get(key).map(|v| v.text()).unwrap_or_default()),
            )
        });
    }
    cols.push(column(
        "added_mass_kg",
        "kg",
        number(&|r| Some(r.added_mass_kg)),
    ));
    cols.push(column(
        "plant",
        "",
        text(&|r| match (&r.case, &r.assessment) {
            (Some(c), _) => c.plant.clone(),
            (None, Some(a)) => a.plant.clone(),
            (None, None) => String::new(),
        }),
    ));
    cols.push(column(
        "case",
        "",
        text(&|r| r.case.as_ref().map(|c| c.case.clone()).unwrap_or_default()),
    ));
    // The case's cycle (its name); `case_cycle` beside a `cycle` axis.
    let axis_named_cycle = sweep.spec.axes.iter().any(|a| a.key == "cycle");
    cols.push(column(
        if axis_named_cycle {
            "case_cycle"
        } else {
            "cycle"
        },
        "",
        text(&|r| r.case.as_ref().map(|c| c.cycle.clone()).unwrap_or_default()),
    ));
    for (name, unit, field) in CASE_FIELDS {
        cols.push(column(
            name,
            unit,
            number(&|r| r.case.as_ref().and_then(field)),
        ));
    }
    assessment_columns(&rows, &mut cols);
    cols.push(column("error", "", text(&|r| r.error.clone())));
    cols
}

/// The assessment's columns: `meets_requirements` (1, 0; NaN without
/// `[requirements]`), `missed`, every performance figure any row has,
/// `component_usd`, and the case's `tco_usd` and `tco_usd_per_km`.
fn assessment_columns(rows: &[SweepRow], cols: &mut Vec<Column>) {
    if rows.iter().all(|r| r.assessment.is_none()) {
        return;
    }
    let number = |f: &dyn Fn(&SweepRow) -> Option<f64>| {
        Values::Number(rows.iter().map(|r| f(r).unwrap_or(f64::NAN)).collect())
    };
    let a = |r: &SweepRow| r.assessment.clone();
    cols.push(Column {
        name: "meets_requirements".into(),
        unit: "1",
        values: number(&|r| a(r)?.meets_requirements.map(|m| f64::from(u8::from(m)))),
    });
    cols.push(Column {
        name: "missed".into(),
        unit: "",
        values: Values::Text(
            rows.iter()
                .map(|r| a(r).map(|a| a.missed.join("; ")).unwrap_or_default())
                .collect(),
        ),
    });
    let mut keys: Vec<String> = rows
        .iter()
        .filter_map(|r| r.assessment.as_ref())
        .flat_map(|a| a.performance.keys().cloned())
        .collect();
    keys.sort();
    keys.dedup();
    for key in keys {
        let values = number(&|r| {
            r.assessment
                .as_ref()?
                .performance
                .get(&key)
                .copied()
                .flatten()
        });
        cols.push(Column {
            name: key.clone(),
            unit: capsimo_performance::figure_unit(&key).unwrap_or("1"),
            values,
        });
    }
    cols.push(Column {
        name: "component_usd".into(),
        unit: "USD",
        values: number(&|r| {
            r.assessment
                .as_ref()?
                .component_cost
                .as_ref()?
                .get("total_usd")
                .copied()
        }),
    });
    for (name, unit, field) in [
        (
            "tco_usd",
            "USD",
            (|t: &CaseTco| t.tco_usd) as fn(&CaseTco) -> f64,
        ),
        ("tco_usd_per_km", "USD/km", |t: &CaseTco| t.tco_usd_per_km),
    ] {
        cols.push(Column {
            name: name.into(),
            unit,
            values: number(&|r| r.case.as_ref()?.tco.as_ref().map(field)),
        });
    }
}

/// Number of rows of a table.
pub fn rows(cols: &[Column]) -> usize {
    cols.first().map_or(0, |c| match &c.values {
        Values::Number(v) => v.len(),
        Values::Text(v) => v.len(),
    })
}

/// The table as CSV text (a header of the column names; text quoted where
/// needed; numbers in full precision, empty where missing).
pub fn csv(cols: &[Column]) -> String {
    match csv_checked(cols, || Ok::<(), std::convert::Infallible>(())) {
        Ok(text) => text,
        Err(never) => match never {},
    }
}

/// [`csv`], calling `check` before each row (the first error ends it).
fn csv_checked<E>(cols: &[Column], mut check: impl FnMut() -> Result<(), E>) -> Result<String, E> {
    let quote = |s: &str| {
        if s.contains([',', '"', '\n', '\r']) {
            format!("\"{}\"", s.replace('"', "\"\""))
        } else {
            s.to_string()
        }
    };
    let mut out = cols
        .iter()
        .map(|c| quote(&c.name))
        .collect::<Vec<_>>()
        .join(",");
    out.push('\n');
    for i in 0..rows(cols) {
        check()?;
        let cells: Vec<String> = cols
            .iter()
            .map(|c| match &c.values {
                Values::Number(v) if v[i].is_nan() => String::new(),
                Values::Number(v) => format!("{:?}", v[i]),
                Values::Text(v) => quote(&v[i]),
            })
            .collect();
        out.push_str(&cells.join(","));
        out.push('\n');
    }
    Ok(out)
}

/// Writes `DIR/sweep.csv` and `DIR/sweep.h5` from the finished records
/// (an error when a variant is not finished); returns the records. Not
/// stoppable: see [`write_tables_with_stop`].
pub fn write_tables(sweep: &Sweep) -> Result<Vec<VariantRecord>, SweepError> {
    write_tables_with_stop(sweep, &StopFlag::new())
}

/// [`write_tables`] that ends once `stop` is raised (looked at before each
/// record read, each CSV row, each HDF5 column and variant link) with
/// [`capsimo::Error::Interrupted`], leaving both table files as they were.
pub fn write_tables_with_stop(
    sweep: &Sweep,
    stop: &StopFlag,
) -> Result<Vec<VariantRecord>, SweepError> {
    let records = sweep.records_with_stop(stop)?;
    write_tables_of(sweep, &records, stop)?;
    Ok(records)
}

/// Writes `DIR/sweep.csv` and `DIR/sweep.h5` of `records` (each
/// atomically). Stopped, it writes neither: the CSV text is made first,
/// then the HDF5 file (its temporary file removed when stopped), and only
/// then are both moved into place, with no look at `stop` between.
pub(crate) fn write_tables_of(
    sweep: &Sweep,
    records: &[VariantRecord],
    stop: &StopFlag,
) -> Result<(), SweepError> {
    let cols = columns(sweep, records);
    let text = csv_checked(&cols, || stop::check(stop, stop::TABLE, Point::Row))?;
    let path = sweep.out_dir.join("sweep.h5");
    // A stop inside the HDF5 writer is an hdf5 error to it; `stopped`
    // tells the two apart.
    let stopped = Cell::new(false);
    let check = || match stop::check(stop, stop::TABLE, Point::Hdf5) {
        Ok(()) => Ok(()),
        Err(_) => {
            stopped.set(true);
            Err(hdf5::Error::from("stopped"))
        }
    };
    capsimo_files::h5::create_checked(&path, |file| write_h5(file, sweep, &cols, records, &check))
        .map_err(|e| {
            if stopped.get() {
                SweepError::Run(capsimo::Error::Interrupted { stage: stop::TABLE })
            } else {
                SweepError::output(&path, e.to_string())
            }
        })?;
    write_text(&sweep.out_dir.join("sweep.csv"), &text)
}

/// The HDF5 file of the table: group `table` with one dataset per column
/// (numbers with their `units`, text as strings), the study text as an
/// attribute, and `variants/ID` external links to the variants' results.
/// `check` is called before each column and each link (its error ends
/// the writing).
fn write_h5(
    file: &hdf5::File,
    sweep: &Sweep,
    cols: &[Column],
    records: &[VariantRecord],
    check: &dyn Fn() -> hdf5::Result<()>,
) -> hdf5::Result<()> {
    use capsimo_files::h5;
    h5::write_str_attr(file, "study_toml", &sweep.study.text)?;
    h5::write_attr(file, "variant_count", records.len() as u64)?;
    let table = file.create_group("table")?;
    for c in cols {
        check()?;
        match &c.values {
            Values::Number(v) => {
                h5::write_series(&table, &c.name, c.unit, v)?;
            }
            Values::Text(v) => {
                let v: Vec<hdf5::types::VarLenUnicode> = v
                    .iter()
                    .map(|s| {
                        s.parse::<hdf5::types::VarLenUnicode>()
                            .map_err(|e| hdf5::Error::from(e.to_string()))
                    })
                    .collect::<hdf5::Result<_>>()?;
                h5::write_series(&table, &c.name, "", &v)?;
            }
        }
    }
    let variants = file.create_group("variants")?;
    for r in records {
        check()?;
        let results = variant_dir(&sweep.out_dir, &r.id).join("results.h5");
        if results.is_file() {
            // Relative to sweep.h5's folder: the output folder can move.
            variants.link_external(&format!("variants/{}/results.h5", r.id), "/", &r.id)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_quotes_text_where_needed_and_writes_numbers_in_full() {
        let cols = vec![
            Column {
                name: "variant".into(),
                unit: "",
                values: Values::Text(vec!["a".into(), "b".into()]),
            },
            Column {
                name: "fuel_g".into(),
                unit: "g",
                values: Values::Number(vec![0.1 + 0.2, f64::NAN]),
            },
            Column {
                name: "error".into(),
                unit: "",
                values: Values::Text(vec![String::new(), "plant \"x\", case y:\nbad".into()]),
            },
        ];
        assert_eq!(rows(&cols), 2);
        let text = csv(&cols);
        assert_eq!(
            text,
            "variant,fuel_g,error\na,0.30000000000000004,\nb,,\"plant \"\"x\"\", case y:\nbad\"\n"
        );
    }
}
