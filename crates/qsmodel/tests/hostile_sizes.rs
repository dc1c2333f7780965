//! Map files whose datasets claim absurd dimensions: refused on the claimed
//! shape, before anything is allocated or read. The files are edited here
//! (so their checksum no longer matches and [`MapSet::load`] refuses them
//! unopened); the size limits are the defence for files read unchecked
//! ([`Verify::Skip`]), and these tests read them so.

use capsimo_files::h5::{MAX_DATASET_VALUES, Verify};
use capsimo_qsmodel::io::MAX_MAP_NODES;
use capsimo_qsmodel::testing::AnalyticFactory;
use capsimo_qsmodel::{GeneratorOptions, MapGenerator, MapGrids, MapSet, NoObserver};

/// A small valid map file in `dir`.
fn map_file(dir: &std::path::Path) -> std::path::PathBuf {
    let mut g = MapGrids::default();
    g.ice.omega_s_rad_s.n = 3;
    g.ice.temp_c.n = 2;
    g.em1.omega_s_rad_s.n = 3;
    g.trn.v_veh_mps.n = 3;
    g.em2.v_veh_mps.n = 3;
    let (maps, _) = MapGenerator::new(&AnalyticFactory::default(), g, GeneratorOptions::default())
        .unwrap()
        .generate(&NoObserver)
        .unwrap();
    let path = dir.join("maps.h5");
    maps.save(&path, None).unwrap();
    MapSet::load(&path).unwrap();
    path
}

/// Replaces dataset `name` of `group` by an unwritten (chunked, so nothing
/// is stored) f64 dataset of `shape`, copying its attributes `attrs`.
fn replace_with_huge(
    path: &std::path::Path,
    group: &str,
    name: &str,
    shape: &[usize],
    attrs: &[&str],
) {
    let file = hdf5::File::open_rw(path).unwrap();
    let g = if group.is_empty() {
        file.as_group().unwrap()
    } else {
        file.group(group).unwrap()
    };
    let old = g.dataset(name).unwrap();
    let values: Vec<f64> = attrs
        .iter()
        .map(|a| old.attr(a).unwrap().read_scalar().unwrap())
        .collect();
    drop(old);
    g.unlink(name).unwrap();
    let chunk: Vec<usize> = shape.iter().map(|_| 1).collect();
    let ds = g
        .new_dataset::<f64>()
        .chunk(chunk)
        .shape(shape)
        .create(name)
        .unwrap();
    for (a, v) in attrs.iter().zip(values) {
        ds.new_attr::<f64>()
            .create(*a)
            .unwrap()
            .write_scalar(&v)
            .unwrap();
    }
}

#[test]
fn a_dataset_claiming_a_trillion_values_is_refused_unread() {
    // (Dimensions whose product overflows 64 bits are refused too, by the
    // checked product; hdf5-metno itself cannot write such a file to test it.)
    let dir = tempfile::tempdir().unwrap();
    let path = map_file(dir.path());
    replace_with_huge(&path, "", "ratios_rad_per_m", &[1 << 40], &[]);
    assert!(std::fs::metadata(&path).unwrap().len() < 1 << 20);
    let err = MapSet::load(&path).unwrap_err().to_string();
    assert!(err.contains("damaged or was changed"), "{err}");
    let err = MapSet::load_with(&path, Verify::Skip)
        .unwrap_err()
        .to_string();
    assert!(err.contains("maps.h5"), "{err}");
    assert!(
        err.contains(&format!(
            "dataset `/ratios_rad_per_m` claims dimensions [1099511627776] (1099511627776 values), over the limit of {MAX_DATASET_VALUES} values per dataset"
        )),
        "{err}"
    );
}

#[test]
fn map_axes_whose_grid_is_too_large_are_refused_before_allocating_it() {
    let dir = tempfile::tempdir().unwrap();
    let path = map_file(dir.path());
    // Each axis alone is allowed; their product (the map's nodes) is not.
    let file = hdf5::File::open(&path).unwrap();
    let ice = file.group("ice").unwrap();
    let axis = ice
        .datasets()
        .unwrap()
        .into_iter()
        .find(|d| d.attr("step").is_ok())
        .unwrap();
    let name = axis.name().rsplit('/').next().unwrap().to_string();
    drop((axis, ice, file));
    replace_with_huge(&path, "ice", &name, &[MAX_MAP_NODES], &["start", "step"]);
    let err = MapSet::load_with(&path, Verify::Skip)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains(&format!("over the limit of {MAX_MAP_NODES} nodes per map")),
        "{err}"
    );
    assert!(err.contains("ice: axes of"), "{err}");
}

#[test]
fn a_damaged_battery_map_is_named_not_read_as_truth() {
    let dir = tempfile::tempdir().unwrap();
    let path = map_file(dir.path());
    // A NaN soc rate in f_bat.
    let file = hdf5::File::open_rw(&path).unwrap();
    let ds = file.dataset("battery/dsoc_dt").unwrap();
    let mut values: Vec<f64> = ds.read_raw().unwrap();
    values[7] = f64::NAN;
    ds.write_raw(&values).unwrap();
    drop((ds, file));
    let err = MapSet::load_with(&path, Verify::Skip)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("battery map: value [7] is NaN") && err.contains("the file is damaged"),
        "{err}"
    );
}

#[test]
fn battery_map_axes_too_large_are_refused_before_allocating_them() {
    let dir = tempfile::tempdir().unwrap();
    let path = map_file(dir.path());
    replace_with_huge(
        &path,
        "battery",
        "p_bat",
        &[MAX_MAP_NODES],
        &["start", "step"],
    );
    let err = MapSet::load_with(&path, Verify::Skip)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("battery: axes of")
            && err.contains(&format!("over the limit of {MAX_MAP_NODES}")),
        "{err}"
    );
}
