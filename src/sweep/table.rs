//! The sweep's table: one row per variant × plant × case (one row with the
//! error for a variant that failed), as `DIR/sweep.csv` and `DIR/sweep.h5`
//! (the same columns as datasets with units, and each variant's full
//! results linked in as `variants/ID` when they were written).

use std::path::Path;

use serde_json::Value;

use super::Sweep;
use super::variant::{variant_dir, write_text};
use crate::error::Error;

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

/// The case fields of a row after the varied values: (column, JSON path
/// in a case of `capsimo run --json`, unit).
const CASE_FIELDS: [(&str, &[&str], &str); 21] = [
    ("fuel_g", &["fuel_g"], "g"),
    ("fuel_l_per_100km", &["fuel_l_per_100km"], "L/100km"),
    ("normalized", &["normalized"], "1"),
    ("soc_final", &["soc_final"], "1"),
    ("co2_g_per_km", &["metrics", "co2_g_per_km"], "g/km"),
    ("nox_g_per_km", &["metrics", "nox_g_per_km"], "g/km"),
    ("hc_g_per_km", &["metrics", "hc_g_per_km"], "g/km"),
    ("co_g_per_km", &["metrics", "co_g_per_km"], "g/km"),
    (
        "battery_throughput_ah",
        &["metrics", "battery_throughput_ah"],
        "A*h",
    ),
    ("electricity_kwh", &["metrics", "electricity_kwh"], "kW*h"),
    ("energy_cost", &["metrics", "energy_cost"], "money"),
    ("engine_starts", &["engine_starts"], "1"),
    ("gear_shifts", &["gear_shifts"], "1"),
    ("cost", &["cost"], "1"),
    ("replay_fuel_g", &["verify", "fuel_g"], "g"),
    (
        "replay_discrepancy_pct",
        &["verify", "discrepancy_pct"],
        "%",
    ),
    ("replay_soc_final", &["verify", "soc_final"], "1"),
    (
        "replay_max_speed_error_kmh",
        &["verify", "max_speed_error_kmh"],
        "km/h",
    ),
    ("dp_wall_s", &["dp_wall_s"], "s"),
    ("dp_evaluations_per_s", &["dp_evaluations_per_s"], "1/s"),
    ("t0_c", &["t0_c"], "degC"),
];

/// The table of `records` (variant records of [`super::run_variant`]):
/// `variant`, `index`, the varied keys, `added_mass_kg`, `plant`, `case`,
/// the case fields, `error`.
pub fn table(sweep: &Sweep, records: &[Value]) -> Vec<Column> {
    let mut rows: Vec<(&Value, Option<&Value>)> = Vec::new();
    for r in records {
        match r["cases"].as_array() {
            Some(cases) if !cases.is_empty() => rows.extend(cases.iter().map(|c| (r, Some(c)))),
            _ => rows.push((r, None)),
        }
    }
    let text = |f: &dyn Fn(&Value, Option<&Value>) -> String| {
        Values::Text(rows.iter().map(|(r, c)| f(r, *c)).collect())
    };
    let number = |f: &dyn Fn(&Value, Option<&Value>) -> Option<f64>| {
        Values::Number(
            rows.iter()
                .map(|(r, c)| f(r, *c).unwrap_or(f64::NAN))
                .collect(),
        )
    };
    let mut cols = vec![
        Column {
            name: "variant".into(),
            unit: "",
            values: text(&|r, _| r["id"].as_str().unwrap_or_default().into()),
        },
        Column {
            name: "index".into(),
            unit: "1",
            values: number(&|r, _| r["index"].as_f64()),
        },
    ];
    for a in &sweep.spec.axes {
        let key = a.key.as_str();
        let values = if a.values.iter().all(|v| super::scale::as_f64(v).is_some()) {
            number(&|r, _| r["parameters"][key].as_f64())
        } else {
            text(&|r, _| match &r["parameters"][key] {
                Value::String(s) => s.clone(),
                other => other.to_string(),
            })
        };
        cols.push(Column {
            name: a.key.clone(),
            unit: if matches!(values, Values::Number(_)) {
                "as in the plant or study file"
            } else {
                ""
            },
            values,
        });
    }
    cols.push(Column {
        name: "added_mass_kg".into(),
        unit: "kg",
        values: number(&|r, _| r["added_mass_kg"].as_f64()),
    });
    for (name, field) in [("plant", "plant"), ("case", "case")] {
        cols.push(Column {
            name: name.into(),
            unit: "",
            values: text(&|_, c| c.and_then(|c| c[field].as_str()).unwrap_or_default().into()),
        });
    }
    for (name, path, unit) in CASE_FIELDS {
        let get = move |_: &Value, c: Option<&Value>| {
            let mut v = c?;
            for p in path {
                v = v.get(p)?;
            }
            v.as_f64()
        };
        cols.push(Column {
            name: name.into(),
            unit,
            values: number(&get),
        });
    }
    cols.push(Column {
        name: "error".into(),
        unit: "",
        values: text(&|r, _| r["error"].as_str().unwrap_or_default().into()),
    });
    cols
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
    out
}

/// Writes `DIR/sweep.csv` and `DIR/sweep.h5` (each atomically).
pub fn write_tables(sweep: &Sweep, records: &[Value]) -> Result<(), Error> {
    let cols = table(sweep, records);
    write_text(&sweep.out_dir.join("sweep.csv"), &csv(&cols))?;
    let path = sweep.out_dir.join("sweep.h5");
    capsimo_files::write_atomically(&path, |tmp| write_h5(tmp, sweep, &cols, records))
        .map_err(|e| Error::output(&path, e.to_string()))
}

/// The HDF5 file of the table: group `table` with one dataset per column
/// (numbers with their `units`, text as strings), the study text as an
/// attribute, and `variants/ID` external links to the variants' results.
fn write_h5(path: &Path, sweep: &Sweep, cols: &[Column], records: &[Value]) -> hdf5::Result<()> {
    use capsimo_files::h5;
    let file = hdf5::File::create(path)?;
    h5::write_str_attr(&file, "study_toml", &sweep.study.text)?;
    h5::write_attr(&file, "variant_count", records.len() as u64)?;
    let table = file.create_group("table")?;
    for c in cols {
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
        let Some(id) = r["id"].as_str() else { continue };
        let results = variant_dir(&sweep.out_dir, id).join("results.h5");
        if results.is_file() {
            // Relative to sweep.h5's folder: the output folder can move.
            variants.link_external(&format!("variants/{id}/results.h5"), "/", id)?;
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
