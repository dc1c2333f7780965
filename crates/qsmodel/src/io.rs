//! Saving and loading a [`MapSet`] as HDF5 (readable by h5py and MATLAB).
//!
//! Layout (row-major; every dataset has a `units` attribute):
//! ```text
//! /                      attrs format = "capsimo-maps", format_version = 3, plant_name,
//!                              gears, has_em1, has_em2, has_battery, stop_start, mode, config_toml, [report_json],
//!                              emissions ("nox,hc,co": the engine-out flows the
//!                              plant reports; the ice map's other flows are 0)
//! /ratios_rad_per_m      [gears]        measured ω_s / v_veh per gear
//! /<map> (ice, em1, trn, em2: em1 only with EM1, trn only with gears > 0,
//!        em2 only with EM2)  attrs title (f_ICE…), axes = "x,y,z", outputs = "a,b"
//!   <x>, <y>, <z>        1-D axes, attrs units, start, step
//!   <output>…            [nx, ny, nz]   values (extrapolated beyond the bounds)
//!   feasible             [nx, ny, nz]   uint8, 1 inside the operating region
//!   <z>_min, <z>_max     [nx, ny]       operating-region bounds of the load axis (NaN: none)
//! /engine_off            temp [nT], dtemp_dt [nT], dsoc_aux_dt [nT],
//!                        soc [nS], dsoc_aux_dt_vs_soc [nS], [p_aux_vs_soc [nS] W]
//! /battery               f_bat, only from a plant that reports its battery power:
//!                        soc [nS], p_bat [nP] W, dsoc_dt [nS, nP] 1/s
//! ```
//! The electrical powers (`ice/p_aux`, `em1/p_em1`, `em2/p_em2`,
//! `engine_off/p_aux_vs_soc`, W) are written only from a plant that reports
//! its battery power; version 3 files (without them) still read.
//! The file is written to a temporary file in the target's directory and
//! renamed over the target, so an error never leaves a partial file.

use capsimo_files::h5::{
    OpenError, Verify, open_checked, read_attr, read_series, read_str_attr as read_str, write_attr,
    write_series, write_str_attr as write_str,
};
use ndarray::{Array2, Array3};
use std::path::{Path, PathBuf};

use capsimo_plant::Species;

use crate::battery::BatteryMap;
use crate::error::QsError;
use crate::generate::GenerationReport;
use crate::grid::{Axis, Map3, Table1};
use crate::maps::{Em1Map, Em2Map, EngineOff, IceMap, MapMeta, MapSet, MapSetInfo, TrnMap};

/// Value of the root `format` attribute.
pub const FORMAT: &str = "capsimo-maps";
/// Value of the root `format_version` attribute.
pub const FORMAT_VERSION: u32 = 4;
/// Most nodes (product of its three axes' lengths) a map read from a file may
/// have: 2^20 = 1 048 576 (the reference maps have about 2 000; a node holds up
/// to 7 values, so at most ~60 MB a map). Checked on the axes' claimed
/// lengths, before the nodes are allocated.
pub const MAX_MAP_NODES: usize = 1 << 20;

fn h5err(path: &Path) -> impl Fn(hdf5::Error) -> QsError + '_ {
    move |e| QsError::Hdf5 {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

fn write_axis(group: &hdf5::Group, (name, units): (&str, &str), axis: &Axis) -> hdf5::Result<()> {
    let ds = write_series(group, name, units, &axis.nodes())?;
    write_attr(&ds, "start", axis.start())?;
    write_attr(&ds, "step", axis.step())
}

fn read_axis(group: &hdf5::Group, name: &str) -> hdf5::Result<Axis> {
    let ds = group.dataset(name)?;
    let n = ds.shape().first().copied().unwrap_or(0);
    let start: f64 = read_attr(&ds, "start")?;
    let step: f64 = read_attr(&ds, "step")?;
    Axis::new(start, step, n).map_err(|e| hdf5::Error::from(e.to_string()))
}

/// Writes a map; its optional outputs (past `meta.required`) only if
/// `optional` (the plant reports its battery power).
fn write_map<const N: usize>(
    file: &hdf5::Group,
    meta: &MapMeta,
    map: &Map3<N>,
    optional: bool,
) -> hdf5::Result<()> {
    let g = file.create_group(meta.name)?;
    write_str(&g, "title", meta.title)?;
    write_str(&g, "axes", &meta.axes.map(|a| a.0).join(","))?;
    write_str(
        &g,
        "outputs",
        &meta
            .outputs
            .iter()
            .map(|o| o.0)
            .collect::<Vec<_>>()
            .join(","),
    )?;
    let axes = map.axes();
    for (a, m) in axes.iter().zip(meta.axes) {
        write_axis(&g, m, a)?;
    }
    let shape3 = (axes[0].len(), axes[1].len(), axes[2].len());
    let shape2 = (axes[0].len(), axes[1].len());
    for (o, (name, units)) in meta.outputs.iter().enumerate() {
        let data: Vec<f64> = map.values().iter().map(|v| v[o]).collect();
        if o >= meta.required && !optional {
            continue; // an optional output the plant does not report
        }
        let arr =
            Array3::from_shape_vec(shape3, data).map_err(|e| hdf5::Error::from(e.to_string()))?;
        let ds = g.new_dataset_builder().with_data(&arr).create(*name)?;
        write_str(&ds, "units", units)?;
    }
    let mask: Vec<u8> = map.feasible().iter().map(|&f| u8::from(f)).collect();
    let ds = g
        .new_dataset_builder()
        .with_data(
            &Array3::from_shape_vec(shape3, mask).map_err(|e| hdf5::Error::from(e.to_string()))?,
        )
        .create("feasible")?;
    write_str(&ds, "units", "1")?;
    let (zname, zunits) = meta.axes[2];
    for (suffix, data) in [("min", map.lower()), ("max", map.upper())] {
        let arr = Array2::from_shape_vec(shape2, data.to_vec())
            .map_err(|e| hdf5::Error::from(e.to_string()))?;
        let ds = g
            .new_dataset_builder()
            .with_data(&arr)
            .create(format!("{zname}_{suffix}").as_str())?;
        write_str(&ds, "units", zunits)?;
    }
    Ok(())
}

fn read_map<const N: usize>(file: &hdf5::Group, meta: &MapMeta) -> hdf5::Result<Map3<N>> {
    let g = file.group(meta.name)?;
    let axes = [
        read_axis(&g, meta.axes[0].0)?,
        read_axis(&g, meta.axes[1].0)?,
        read_axis(&g, meta.axes[2].0)?,
    ];
    // The axes' lengths are the claimed dimensions of their datasets (nothing
    // read yet): bound their product before allocating the nodes.
    let nodes = axes
        .iter()
        .try_fold(1_usize, |n, a| n.checked_mul(a.len()))
        .filter(|&n| n <= MAX_MAP_NODES)
        .ok_or_else(|| {
            hdf5::Error::from(format!(
                "{}: axes of {} x {} x {} nodes, over the limit of {MAX_MAP_NODES} nodes per map",
                meta.name,
                axes[0].len(),
                axes[1].len(),
                axes[2].len()
            ))
        })?;
    let mut values = vec![[0.0; N]; nodes];
    for (o, (name, _)) in meta.outputs.iter().enumerate() {
        if o >= meta.required && !g.link_exists(name) {
            values.iter_mut().for_each(|v| v[o] = 0.0);
            continue; // an optional output the plant did not report: 0
        }
        let data: Vec<f64> = read_series(&g, name)?;
        if data.len() != nodes {
            return Err(format!(
                "{}/{name} has {} values for {nodes} nodes",
                meta.name,
                data.len()
            )
            .into());
        }
        for (v, d) in values.iter_mut().zip(data) {
            v[o] = d;
        }
    }
    let feasible: Vec<bool> = read_series::<u8>(&g, "feasible")?
        .into_iter()
        .map(|b| b != 0)
        .collect();
    let zname = meta.axes[2].0;
    let lower: Vec<f64> = read_series(&g, &format!("{zname}_min"))?;
    let upper: Vec<f64> = read_series(&g, &format!("{zname}_max"))?;
    let map = Map3::new(axes, values, feasible, lower, upper)
        .map_err(|e| hdf5::Error::from(e.to_string()))?;
    check_values(meta, &map).map_err(hdf5::Error::from)?;
    Ok(map)
}

/// Largest mass flow a map may hold, kg/s: 10 kg/s, ten times a large ship
/// engine's fuel flow. A value beyond it is damage, not physics.
pub const MAX_FLOW_KG_S: f64 = 10.0;

/// The second line of defence for a map file whose bytes are not checked
/// (no checksum, or [`Verify::Skip`]): at every node the map marks feasible,
/// each output is finite, and each mass flow (an output in kg/s: fuel and
/// engine-out emissions) lies in 0..=[`MAX_FLOW_KG_S`]. The message names the
/// map, output, node and value.
pub fn check_values<const N: usize>(meta: &MapMeta, map: &Map3<N>) -> Result<(), String> {
    let axes = map.axes();
    let (ny, nz) = (axes[1].len(), axes[2].len());
    for (node, (v, &feasible)) in map.values().iter().zip(map.feasible()).enumerate() {
        if !feasible {
            continue;
        }
        for (&value, (name, units)) in v.iter().zip(meta.outputs) {
            let flow = *units == "kg/s";
            let ok = value.is_finite() && (!flow || (0.0..=MAX_FLOW_KG_S).contains(&value));
            if !ok {
                let at = [node / (ny * nz), (node / nz) % ny, node % nz];
                let coords: Vec<String> = (0..3)
                    .map(|i| {
                        let (axis, unit) = meta.axes[i];
                        format!("{axis} = {} {unit}", axes[i].nodes()[at[i]])
                    })
                    .collect();
                let expected = if flow {
                    format!("a mass flow in 0..={MAX_FLOW_KG_S} kg/s")
                } else {
                    "a finite value".to_string()
                };
                return Err(format!(
                    "{}/{name} at feasible node {at:?} ({}) is {value:e} {units}: expected {expected}; the file is damaged",
                    meta.name,
                    coords.join(", ")
                ));
            }
        }
    }
    Ok(())
}

fn write_table(
    g: &hdf5::Group,
    axis: (&str, &str),
    table_axis: &Axis,
    columns: &[(&str, &str, Vec<f64>)],
) -> hdf5::Result<()> {
    write_axis(g, axis, table_axis)?;
    for (name, units, data) in columns {
        write_series(g, name, units, data)?;
    }
    Ok(())
}

fn write_all(
    file: &hdf5::Group,
    maps: &MapSet,
    report: Option<&GenerationReport>,
) -> hdf5::Result<()> {
    write_str(file, "format", FORMAT)?;
    write_attr(file, "format_version", FORMAT_VERSION)?;
    write_str(file, "plant_name", &maps.info.plant_name)?;
    write_attr(file, "gears", u32::from(maps.info.gears))?;
    for (key, flag) in capsimo_plant::Parts::KEYS
        .iter()
        .zip(maps.info.parts.flags())
    {
        write_attr(file, key, u8::from(flag))?;
    }
    write_str(file, "mode", &maps.info.mode)?;
    write_str(file, "config_toml", &maps.info.config_toml)?;
    let emissions: Vec<&str> = maps.info.emissions.iter().map(|s| s.key()).collect();
    write_str(file, "emissions", &emissions.join(","))?;
    if let Some(r) = report {
        let json = serde_json::to_string(r).map_err(|e| hdf5::Error::from(e.to_string()))?;
        write_str(file, "report_json", &json)?;
    }
    write_series(
        file,
        "ratios_rad_per_m",
        "rad/m",
        &maps.info.ratios_rad_per_m,
    )?;
    let powers = maps.battery.is_some();
    write_map(file, &IceMap::META, maps.ice.map(), powers)?;
    if let Some(em1) = &maps.em1 {
        write_map(file, &Em1Map::META, em1.map(), powers)?;
    }
    if let Some(trn) = &maps.trn {
        write_map(file, &TrnMap::META, trn.map(), powers)?;
    }
    if let Some(em2) = &maps.em2 {
        write_map(file, &Em2Map::META, em2.map(), powers)?;
    }
    let g = file.create_group("engine_off")?;
    let c = &maps.engine_off.cooling;
    write_table(
        &g,
        ("temp", "degC"),
        c.axis(),
        &[
            ("dtemp_dt", "K/s", c.values().iter().map(|v| v[0]).collect()),
            (
                "dsoc_aux_dt",
                "1/s",
                c.values().iter().map(|v| v[1]).collect(),
            ),
        ],
    )?;
    let a = &maps.engine_off.aux;
    let mut columns = vec![(
        "dsoc_aux_dt_vs_soc",
        "1/s",
        a.values().iter().map(|v| v[0]).collect::<Vec<f64>>(),
    )];
    if maps.battery.is_some() {
        columns.push((
            "p_aux_vs_soc",
            "W",
            a.values().iter().map(|v| v[1]).collect(),
        ));
    }
    write_table(&g, ("soc", "1"), a.axis(), &columns)?;
    if let Some(b) = &maps.battery {
        write_battery(file, b)?;
    }
    Ok(())
}

/// The `/battery` group: `f_bat`'s axes and soc rates.
fn write_battery(file: &hdf5::Group, b: &BatteryMap) -> hdf5::Result<()> {
    let g = file.create_group("battery")?;
    write_str(&g, "title", "f_bat")?;
    write_axis(&g, BatteryMap::AXES[0], b.soc_axis())?;
    write_axis(&g, BatteryMap::AXES[1], b.power_axis())?;
    let shape = (b.soc_axis().len(), b.power_axis().len());
    let arr = Array2::from_shape_vec(shape, b.values().to_vec())
        .map_err(|e| hdf5::Error::from(e.to_string()))?;
    let (name, units) = BatteryMap::OUTPUT;
    let ds = g.new_dataset_builder().with_data(&arr).create(name)?;
    write_str(&ds, "units", units)
}

/// The `/battery` group, if the file has one.
fn read_battery(file: &hdf5::Group) -> hdf5::Result<Option<BatteryMap>> {
    if !file.link_exists("battery") {
        return Ok(None);
    }
    let g = file.group("battery")?;
    let soc = read_axis(&g, BatteryMap::AXES[0].0)?;
    let power = read_axis(&g, BatteryMap::AXES[1].0)?;
    if soc.len().saturating_mul(power.len()) > MAX_MAP_NODES {
        return Err(format!(
            "battery: axes of {} x {} nodes, over the limit of {MAX_MAP_NODES}",
            soc.len(),
            power.len()
        )
        .into());
    }
    let values: Vec<f64> = read_series(&g, BatteryMap::OUTPUT.0)?;
    BatteryMap::new(soc, power, values)
        .map(Some)
        .map_err(|e| hdf5::Error::from(format!("{e}; the file is damaged")))
}

/// The `emissions` attribute: species keys separated by commas.
fn read_emissions(list: &str) -> hdf5::Result<Vec<Species>> {
    list.split(',')
        .filter(|k| !k.is_empty())
        .map(|k| {
            Species::from_key(k).ok_or_else(|| {
                hdf5::Error::from(format!(
                    "attribute `emissions`: unknown species `{k}` (expected nox, hc or co)"
                ))
            })
        })
        .collect()
}

fn read_all(file: &hdf5::Group) -> hdf5::Result<MapSet> {
    let format = read_str(file, "format")?;
    let version: u32 = read_attr(file, "format_version")?;
    // Version 3 differs only by the optional powers and `/battery`.
    if format != FORMAT || !(version == FORMAT_VERSION || version == 3) {
        return Err(format!("not a capsimo map file (format `{format}` version {version})").into());
    }
    let gears: u32 = read_attr(file, "gears")?;
    // Files written before the parts were recorded hold only has_em2 (and
    // every plant had EM1, a battery, stop/start and a gearbox).
    let flag = |key: &str| read_attr::<u8>(file, key).map(|v| v != 0);
    let parts = capsimo_plant::Parts {
        em1: flag("has_em1").unwrap_or(true),
        em2: flag("has_em2")?,
        battery: flag("has_battery").unwrap_or(true),
        stop_start: flag("stop_start").unwrap_or(true),
    };
    let gears = u8::try_from(gears).map_err(|e| hdf5::Error::from(e.to_string()))?;
    let info = MapSetInfo {
        plant_name: read_str(file, "plant_name")?,
        gears,
        parts,
        config_toml: read_str(file, "config_toml")?,
        mode: read_str(file, "mode")?,
        ratios_rad_per_m: read_series(file, "ratios_rad_per_m")?,
        emissions: read_emissions(&read_str(file, "emissions")?)?,
    };
    let g = file.group("engine_off")?;
    let temp = read_axis(&g, "temp")?;
    let dt: Vec<f64> = read_series(&g, "dtemp_dt")?;
    let aux_t: Vec<f64> = read_series(&g, "dsoc_aux_dt")?;
    let soc = read_axis(&g, "soc")?;
    let aux_s: Vec<f64> = read_series(&g, "dsoc_aux_dt_vs_soc")?;
    let battery = read_battery(file)?;
    let aux_w: Vec<f64> = if battery.is_some() {
        read_series(&g, "p_aux_vs_soc")?
    } else {
        vec![0.0; aux_s.len()]
    };
    if aux_w.len() != aux_s.len() {
        return Err(format!(
            "engine_off/p_aux_vs_soc has {} values for {} socs; the file is damaged",
            aux_w.len(),
            aux_s.len()
        )
        .into());
    }
    for (name, values) in [
        ("dtemp_dt", &dt),
        ("dsoc_aux_dt", &aux_t),
        ("dsoc_aux_dt_vs_soc", &aux_s),
    ]
    .into_iter()
    .chain(battery.is_some().then_some(("p_aux_vs_soc", &aux_w)))
    {
        if let Some((i, v)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(format!(
                "engine_off/{name}[{i}] is {v}: expected a finite value; the file is damaged"
            )
            .into());
        }
    }
    let to_h5 = |e: QsError| hdf5::Error::from(e.to_string());
    let engine_off = EngineOff {
        cooling: Table1::new(
            temp,
            dt.into_iter().zip(aux_t).map(|(a, b)| [a, b]).collect(),
        )
        .map_err(to_h5)?,
        aux: Table1::new(
            soc,
            aux_s.into_iter().zip(aux_w).map(|(a, p)| [a, p]).collect(),
        )
        .map_err(to_h5)?,
    };
    Ok(MapSet {
        ice: IceMap(read_map(file, &IceMap::META)?),
        em1: if parts.em1 {
            Some(Em1Map(read_map(file, &Em1Map::META)?))
        } else {
            None
        },
        trn: if gears > 0 {
            Some(TrnMap(read_map(file, &TrnMap::META)?))
        } else {
            None
        },
        em2: if parts.em2 {
            Some(Em2Map(read_map(file, &Em2Map::META)?))
        } else {
            None
        },
        engine_off,
        battery,
        info,
    })
}

impl MapSet {
    /// Saves the maps (and optionally the generation report, as JSON) to
    /// `path`, atomically, with the file's checksum.
    pub fn save(&self, path: &Path, report: Option<&GenerationReport>) -> Result<(), QsError> {
        capsimo_files::h5::create_checked(path, |file| write_all(file, self, report)).map_err(|e| {
            match e {
                capsimo_files::WriteError::Full { path, full } => QsError::DiskFull { path, full },
                other => QsError::Hdf5 {
                    path: path.to_path_buf(),
                    message: other.to_string(),
                },
            }
        })
    }

    /// Writes the maps (the layout of a map file) into `group` of an open
    /// HDF5 file, e.g. a results file's `/plants/<plant>/maps`.
    pub fn write_to_group(
        &self,
        group: &hdf5::Group,
        report: Option<&GenerationReport>,
    ) -> Result<(), QsError> {
        let path = PathBuf::from(group.filename());
        write_all(group, self, report).map_err(h5err(&path))
    }

    /// Reads maps written by [`MapSet::write_to_group`] (or a map file's root).
    pub fn read_from_group(group: &hdf5::Group) -> Result<MapSet, QsError> {
        let path = PathBuf::from(group.filename());
        read_all(group).map_err(h5err(&path))
    }

    /// Loads maps saved by [`MapSet::save`], after checking the file's
    /// checksum (a damaged file, or one without a checksum, is refused before
    /// libhdf5 opens it).
    pub fn load(path: &Path) -> Result<MapSet, QsError> {
        MapSet::load_with(path, Verify::Checksum)
    }

    /// [`MapSet::load`], with the checksum check skipped when `verify` is
    /// [`Verify::Skip`] (a file edited on purpose). The values are checked
    /// either way ([`check_values`]).
    pub fn load_with(path: &Path, verify: Verify) -> Result<MapSet, QsError> {
        let file = open_checked(path, verify).map_err(|e| match e {
            OpenError::Checksum(e) => QsError::Checksum(e),
            other => QsError::Hdf5 {
                path: path.to_path_buf(),
                message: other.to_string(),
            },
        })?;
        read_all(&file).map_err(h5err(path))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_emissions_attribute_lists_known_species_only() {
        assert_eq!(read_emissions("").unwrap(), vec![]);
        assert_eq!(
            read_emissions("nox,co").unwrap(),
            vec![Species::Nox, Species::Co]
        );
        let e = read_emissions("nox,pm").unwrap_err().to_string();
        assert!(
            e.contains("unknown species `pm`") && e.contains("nox, hc or co"),
            "{e}"
        );
    }
}
