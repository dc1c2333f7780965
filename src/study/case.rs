//! A study's `[[case]]` table: its own keys and the criterion's, read by a
//! hand-written visitor so that an unknown key is refused where it is.

use serde::Deserialize;

use super::CriterionLayer;

/// One case: initial conditions and the case's layer of the criterion.
/// Deserialises from a `[[case]]` table: `name`, `t0_c` and any key of
/// `[criterion]` beside them; unknown keys are refused with their place.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// Name used in tables and results (e.g. `"cold"`).
    pub name: String,
    /// Initial coolant temperature, °C.
    pub t0_c: f64,
    /// The case's criterion keys (any key of `[criterion]`, e.g.
    /// `c3_engine_switch = 0.0`), applied last.
    pub criterion: CriterionLayer,
    /// The case's own cycle (`cycle = "hwfet"`: a shipped name or a CSV
    /// path, resolved as the study's `cycle`); `None`: the study's.
    pub cycle: Option<String>,
    /// The case's own baseline, as `"plant/case"` (`baseline = ...`);
    /// `None`: the study's rule (docs/studies.md, "Normalisation").
    pub baseline: Option<String>,
}

/// The keys of a `[[case]]` table: its own, then the criterion's.
static CASE_KEYS: std::sync::LazyLock<Vec<&'static str>> = std::sync::LazyLock::new(|| {
    ["name", "t0_c", "cycle", "baseline"]
        .into_iter()
        .chain(CriterionLayer::KEYS.iter().copied())
        .collect()
});

/// A key of a `[[case]]` table, refused while it is read when unknown (so
/// that the error points at the key).
struct CaseKey(&'static str);

impl<'de> Deserialize<'de> for CaseKey {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<CaseKey, D::Error> {
        let key = std::borrow::Cow::<'de, str>::deserialize(d)?;
        match CASE_KEYS.iter().find(|k| **k == key) {
            Some(k) => Ok(CaseKey(k)),
            None => Err(serde::de::Error::unknown_field(&key, &CASE_KEYS)),
        }
    }
}

impl<'de> Deserialize<'de> for Case {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Case, D::Error> {
        use serde::de::{Error as _, MapAccess, Visitor};
        struct CaseVisitor;
        impl<'de> Visitor<'de> for CaseVisitor {
            type Value = Case;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a [[case]] table: name, t0_c, cycle, baseline and criterion keys")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Case, A::Error> {
                let (mut name, mut t0_c) = (None, None);
                let (mut cycle, mut baseline) = (None, None);
                let mut criterion = CriterionLayer::default();
                while let Some(CaseKey(key)) = map.next_key::<CaseKey>()? {
                    match key {
                        "name" => name = Some(map.next_value()?),
                        "t0_c" => t0_c = Some(map.next_value()?),
                        "cycle" => cycle = Some(map.next_value()?),
                        "baseline" => baseline = Some(map.next_value()?),
                        k if criterion.read_key(k, &mut map)? => {}
                        k => return Err(A::Error::unknown_field(k, &CASE_KEYS)),
                    }
                }
                Ok(Case {
                    name: name.ok_or_else(|| A::Error::missing_field("name"))?,
                    t0_c: t0_c.ok_or_else(|| A::Error::missing_field("t0_c"))?,
                    criterion,
                    cycle,
                    baseline,
                })
            }
        }
        d.deserialize_struct("Case", &CASE_KEYS, CaseVisitor)
    }
}
