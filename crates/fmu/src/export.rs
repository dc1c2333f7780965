//! `capsimo export-fmu`: the reference plant as an FMI 2.0 co-simulation FMU.
//!
//! The archive holds `modelDescription.xml` (written from
//! [`capsimo_fmu_slave::vars::VARIABLES`]), the slave library as
//! `binaries/<platform>/capsimo_fmu_slave.<so|dylib|dll>`, and the plant's
//! parameter file as `resources/plant.toml`. The GUID is a hash of that file
//! ([`capsimo_fmu_slave::vars::guid`]).

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use capsimo_fmu_slave::vars::{self, Causality, Kind, MODEL_IDENTIFIER, VARIABLES};
use capsimo_plant::PlantParams;
use capsimo_plant::reference::sizing::Component;

use crate::error::FmuError;
use crate::unzip::PLATFORM;

/// Environment variable naming the slave library explicitly.
pub const SLAVE_ENV: &str = "CAPSIMO_FMU_SLAVE";

/// File name of the built slave library on this platform (`libcapsimo_fmu_slave.so`).
pub fn slave_file_name() -> String {
    let (_, suffix) = PLATFORM;
    let prefix = if cfg!(target_os = "windows") {
        ""
    } else {
        "lib"
    };
    format!("{prefix}{MODEL_IDENTIFIER}{suffix}")
}

/// Finds the slave library: `explicit`, else `$CAPSIMO_FMU_SLAVE`, else in
/// the `deps/` folder beside the running executable (where cargo rebuilds it
/// together with `capsimo`, so it always matches), else beside the executable
/// (an installed copy, or `cargo build -p capsimo-fmu-slave`), else in
/// `../deps` (for cargo examples).
pub fn find_slave_library(explicit: Option<&Path>) -> Result<PathBuf, FmuError> {
    let missing = |path: PathBuf, why: &str| FmuError::Export {
        path,
        message: why.to_string(),
    };
    if let Some(p) = explicit {
        return if p.is_file() {
            Ok(p.to_path_buf())
        } else {
            Err(missing(
                p.to_path_buf(),
                "the slave library given does not exist",
            ))
        };
    }
    if let Some(p) = std::env::var_os(SLAVE_ENV) {
        let p = PathBuf::from(p);
        return if p.is_file() {
            Ok(p)
        } else {
            Err(missing(
                p,
                &format!("${SLAVE_ENV} names a file that does not exist"),
            ))
        };
    }
    let name = slave_file_name();
    let exe_dir = std::env::current_exe()
        .ok()
        .and_then(|e| e.parent().map(Path::to_path_buf));
    for dir in exe_dir
        .iter()
        .flat_map(|d| [d.join("deps"), d.clone(), d.join("../deps")])
    {
        if dir.join(&name).is_file() {
            return Ok(dir.join(&name));
        }
    }
    Err(missing(
        PathBuf::from(&name),
        &format!(
            "the FMU slave library {name} is neither beside the capsimo executable nor named by ${SLAVE_ENV}; build it with `cargo build --release -p capsimo-fmu-slave`"
        ),
    ))
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// FMI unit definitions of the SI units the variables use: (name, base-unit attributes).
const UNITS: [(&str, &str); 10] = [
    ("N", r#"kg="1" m="1" s="-2""#),
    ("N.m", r#"kg="1" m="2" s="-2""#),
    ("1/s", r#"s="-1""#),
    ("K/s", r#"K="1" s="-1""#),
    ("m/s", r#"m="1" s="-1""#),
    ("rad", r#"rad="1""#),
    ("rad/s", r#"rad="1" s="-1""#),
    ("degC", r#"K="1" offset="273.15""#),
    ("kg/s", r#"kg="1" s="-1""#),
    ("W", r#"kg="1" m="2" s="-3""#),
];

/// The `modelDescription.xml` of the exported plant.
pub fn model_description_xml(params: &PlantParams, guid: &str) -> String {
    let mut x = String::new();
    let name = xml_escape(&params.name);
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<fmiModelDescription fmiVersion="2.0" modelName="{name}" guid="{guid}" description="capsimo reference plant {name}: a dynamic HEV model behind the capsimo plant contract" generationTool="capsimo {}" variableNamingConvention="flat" numberOfEventIndicators="0">"#,
        env!("CARGO_PKG_VERSION")
    );
    let _ = writeln!(
        x,
        r#"  <CoSimulation modelIdentifier="{MODEL_IDENTIFIER}" canHandleVariableCommunicationStepSize="true" canBeInstantiatedOnlyOncePerProcess="false" canNotUseMemoryManagementFunctions="true" canGetAndSetFMUstate="false" canSerializeFMUstate="false" providesDirectionalDerivative="false"/>"#
    );
    x.push_str("  <UnitDefinitions>\n");
    for (unit, base) in UNITS {
        let _ = writeln!(
            x,
            r#"    <Unit name="{}"><BaseUnit {base}/></Unit>"#,
            xml_escape(unit)
        );
    }
    x.push_str("  </UnitDefinitions>\n");
    x.push_str(r#"  <DefaultExperiment startTime="0" stopTime="10" stepSize="0.1"/>"#);
    x.push_str("\n  <ModelVariables>\n");
    let mut outputs = Vec::new();
    for (k, v) in VARIABLES.iter().enumerate() {
        let (causality, variability) = match (v.causality, v.kind) {
            (Causality::Input, Kind::Real) => ("input", "continuous"),
            (Causality::Input, _) => ("input", "discrete"),
            (Causality::Parameter, _) => ("parameter", "fixed"),
            (Causality::Output, Kind::Real) => ("output", "continuous"),
            (Causality::Output, _) => ("output", "discrete"),
        };
        let initial = if v.causality == Causality::Parameter {
            r#" initial="exact""#
        } else {
            ""
        };
        if v.causality == Causality::Output {
            outputs.push(k + 1);
        }
        let unit = if v.unit.is_empty() || v.unit == "1" {
            String::new()
        } else {
            format!(r#" unit="{}""#, xml_escape(v.unit))
        };
        let start = match (v.causality, v.kind) {
            (Causality::Output, _) => String::new(),
            (_, Kind::Boolean) => format!(r#" start="{}""#, v.start != 0.0),
            (_, Kind::Integer) => format!(r#" start="{}""#, v.start as i64),
            (_, Kind::Real) => format!(r#" start="{:?}""#, v.start),
        };
        let ty = match v.kind {
            Kind::Real => "Real",
            Kind::Integer => "Integer",
            Kind::Boolean => "Boolean",
        };
        let _ = writeln!(
            x,
            r#"    <ScalarVariable name="{}" valueReference="{}" causality="{causality}" variability="{variability}"{initial} description="{}"><{ty}{unit}{start}/></ScalarVariable>"#,
            v.name,
            v.vr,
            xml_escape(v.description)
        );
    }
    x.push_str("  </ModelVariables>\n  <ModelStructure>\n    <Outputs>\n");
    for k in &outputs {
        let _ = writeln!(x, r#"      <Unknown index="{k}"/>"#);
    }
    x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
    for k in &outputs {
        let _ = writeln!(x, r#"      <Unknown index="{k}"/>"#);
    }
    x.push_str("    </InitialUnknowns>\n  </ModelStructure>\n</fmiModelDescription>\n");
    x
}

/// An FMU plant file (`kind = "fmu"`) that maps the exported FMU one to one;
/// `fmu` is the FMU's path relative to where the plant file will be.
pub fn plant_file_toml(params: &PlantParams, fmu: &str, guid: &str) -> String {
    let e = &params.engine;
    let em2 = if params.em2.is_some() {
        "em2_enable = \"u_em2\"\n"
    } else {
        ""
    };
    // The ratings, from the same parameters the reference plant reports.
    let mut ratings = String::new();
    for (key, value) in [
        ("engine_kw", params.peak_power_kw(Component::Engine)),
        ("engine_displacement_l", Some(e.displacement_l)),
        ("em1_kw", params.peak_power_kw(Component::Em1)),
        ("em2_kw", params.peak_power_kw(Component::Em2)),
    ] {
        if let Some(v) = value {
            let _ = writeln!(ratings, "{key} = {v:?}");
        }
    }
    let plug_in = params.battery.as_ref().is_some_and(|b| b.plug_in);
    // A car without a traction battery declares none.
    let battery = params.battery.as_ref().map_or(String::new(), |b| {
        format!(
            "battery_capacity_ah = {:?}\nbattery_nominal_voltage_v = {:?}\n",
            b.capacity_ah,
            b.ocv_v(0.5)
        )
    });
    format!(
        r#"# FMU plant: the capsimo reference plant "{name}" exported with `capsimo export-fmu`.
kind = "fmu"
name = "{name}-fmu"
fmu = "{fmu}"
guid = "{guid}"

[info]
gears = {gears}
{parts}mass_kg = {mass:?}
fuel_lhv_j_per_kg = {lhv:?}
fuel_density_kg_per_m3 = {rho:?}
{battery}plug_in = {plug_in}
{ratings}
[inputs]
ice_enable = "u_ice"
em1_enable = "u_em1"
{em2}brake_enable = "u_brk"
f_load = "F_load"
tau_load = "tau_load"
soc_ext = "soc_ext"
coolant_ext = "T_ext"
gear_hold = "gear_hold"
v_dem = "v_dem"
slope = "slope"
ice_torque = "ice_torque_cmd"
ice_torque_set = "ice_torque_set"
em2_force = "em2_force_cmd"
em2_force_set = "em2_force_set"
shaft_speed = "shaft_speed_cmd"
shaft_speed_set = "shaft_speed_set"
engine_on = "engine_on_cmd"
engine_on_set = "engine_on_set"

[initial]
soc = "soc0"
coolant_temp = "T0"
v_veh = "v0"

[outputs]
soc = "soc"
dsoc_dt = "dsoc_dt"
coolant_temp = "T"
dcoolant_dt = "dT_dt"
gear = "gear"
fuel_flow = "fuel_flow"
v_veh = "v_veh"
f_veh = "F_veh"
tau_s = "tau_s"
omega_s = "omega_s"
{emissions}{battery_power}"#,
        name = params.name,
        gears = params.driveline.as_ref().map_or(0, |d| d.gear_ratios.len()),
        parts = params
            .parts()
            .flags()
            .iter()
            .zip(capsimo_plant::Parts::KEYS)
            .map(|(v, k)| format!("{k} = {v}\n"))
            .collect::<String>(),
        mass = params.vehicle.mass_kg,
        lhv = e.fuel_lhv_j_per_kg,
        rho = e.fuel_density_kg_per_m3,
        // The engine-out flows are mapped only when the plant reports them
        // (the FMU's outputs are then nonzero).
        emissions = if e.emissions.is_some() {
            "nox_flow = \"nox_flow\"\nhc_flow = \"hc_flow\"\nco_flow = \"co_flow\"\n"
        } else {
            ""
        },
        // The battery power is mapped when the reference plant reports it:
        // with a traction battery.
        battery_power = if params.battery.is_some() {
            format!("{0} = \"{0}\"\n", capsimo_plant::BATTERY_POWER_FIELD)
        } else {
            String::new()
        },
    )
}

/// What an export wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Exported {
    /// The FMU.
    pub fmu: PathBuf,
    /// Its GUID.
    pub guid: String,
    /// The model name (the plant's name).
    pub model_name: String,
    /// The slave library that went in.
    pub slave: PathBuf,
}

/// Writes the reference plant of `plant_file` as an FMU to `output`
/// (atomically: a temporary file renamed into place).
pub fn export_fmu(plant_file: &Path, output: &Path, slave: &Path) -> Result<Exported, FmuError> {
    let text = std::fs::read_to_string(plant_file).map_err(|source| FmuError::Io {
        path: plant_file.to_path_buf(),
        action: "cannot read the plant file",
        source,
    })?;
    let params =
        PlantParams::from_toml_str(&text, plant_file).map_err(|e| FmuError::PlantFile {
            path: plant_file.to_path_buf(),
            message: e.to_string(),
        })?;
    let library = std::fs::read(slave).map_err(|source| FmuError::Io {
        path: slave.to_path_buf(),
        action: "cannot read the slave library",
        source,
    })?;
    let guid = vars::guid(&text);
    let xml = model_description_xml(&params, &guid);
    let io = |action: &'static str| {
        move |source| FmuError::Io {
            path: output.to_path_buf(),
            action,
            source,
        }
    };
    let (platform, suffix) = PLATFORM;
    let entries: [(String, &[u8]); 3] = [
        ("modelDescription.xml".into(), xml.as_bytes()),
        (
            format!("binaries/{platform}/{MODEL_IDENTIFIER}{suffix}"),
            &library,
        ),
        ("resources/plant.toml".into(), text.as_bytes()),
    ];
    let zip_error = |e: zip::result::ZipError| FmuError::Export {
        path: output.to_path_buf(),
        message: format!("cannot write the archive: {e}"),
    };
    // The archive is built in memory (a few MiB) and then written: a full
    // disk is then one failed write of a plain file, and no half-finished
    // `ZipWriter` is dropped (its drop would finish it and print its error).
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .unix_permissions(0o755);
    for (name, bytes) in entries {
        zip.start_file(name, options).map_err(zip_error)?;
        zip.write_all(bytes).map_err(io("cannot write"))?;
    }
    let archive = zip.finish().map_err(zip_error)?.into_inner();
    capsimo_files::write_atomically(output, |tmp| {
        let mut file = std::fs::File::create(tmp)
            .map_err(io("cannot create a temporary file beside the output"))?;
        file.write_all(&archive)
            .and_then(|()| file.sync_all())
            .map_err(io("cannot write"))
    })
    .map_err(|e| match e {
        capsimo_files::WriteError::Write(e) => e,
        capsimo_files::WriteError::Persist { source, .. } => FmuError::Io {
            path: output.to_path_buf(),
            action: "cannot move the FMU into place",
            source,
        },
        other => FmuError::Export {
            path: output.to_path_buf(),
            message: other.to_string(),
        },
    })?;
    Ok(Exported {
        fmu: output.to_path_buf(),
        guid,
        model_name: params.name,
        slave: slave.to_path_buf(),
    })
}
