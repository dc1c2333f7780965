//! The fmi2 C API. Every entry point catches panics (a panic becomes
//! `fmi2Fatal` with a logged message) and checks its pointers; nothing
//! unwinds across the FFI boundary.
//!
//! # Safety
//!
//! Every `unsafe extern "C"` function here has the FMI 2.0 standard's
//! contract: an instance pointer is null or one that `fmi2Instantiate`
//! returned and `fmi2FreeInstance` has not freed, used from one thread at a
//! time; an array argument holds the `n` elements it is declared with;
//! strings are NUL-terminated.
// The FMI 2.0 function names (fmi2DoStep, ...) are fixed by the standard, and
// the entry points' safety contract is the standard's, stated once above.
#![allow(non_snake_case, clippy::missing_safety_doc)]

use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;

use capsimo_plant::{PlantParams, ReferencePlant};

use crate::slave::Slave;
use crate::vars;

type Status = c_int;
const OK: Status = 0;
const ERROR: Status = 3;
const FATAL: Status = 4;
const CO_SIMULATION: c_int = 1;

/// `fmi2CallbackLogger` (variadic in C; we pass a preformatted message and
/// escape `%`).
type Logger =
    unsafe extern "C" fn(*mut c_void, *const c_char, Status, *const c_char, *const c_char, ...);

/// `fmi2CallbackFunctions`.
#[repr(C)]
pub struct CallbackFunctions {
    logger: Option<Logger>,
    allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    step_finished: Option<unsafe extern "C" fn(*mut c_void, Status)>,
    component_environment: *mut c_void,
}

/// What `fmi2Component` points at.
pub struct Instance {
    slave: Slave,
    name: CString,
    logger: Option<Logger>,
    env: *mut c_void,
    logging_on: bool,
    start_s: f64,
}

/// Sends a message to the host's logger, if it gave one.
fn log_to(
    logger: Option<Logger>,
    env: *mut c_void,
    name: &CStr,
    status: Status,
    category: &str,
    message: &str,
) {
    if let Some(logger) = logger {
        let escape =
            |s: &str| CString::new(s.replace('%', "%%").replace('\0', " ")).unwrap_or_default();
        let (category, message) = (escape(category), escape(message));
        // SAFETY: the host gave us this callback and its environment at instantiation.
        unsafe {
            logger(
                env,
                name.as_ptr(),
                status,
                category.as_ptr(),
                message.as_ptr(),
            )
        };
    }
}

impl Instance {
    fn log(&self, status: Status, category: &str, message: &str) {
        if status != OK || self.logging_on {
            log_to(self.logger, self.env, &self.name, status, category, message);
        }
    }

    /// Maps a result to a status, logging errors.
    fn status(&self, function: &str, result: Result<(), String>) -> Status {
        match result {
            Ok(()) => OK,
            Err(message) => {
                self.log(ERROR, "logStatusError", &format!("{function}: {message}"));
                ERROR
            }
        }
    }
}

/// Runs `f` on the instance behind `c`, catching panics.
unsafe fn with(
    c: *mut c_void,
    function: &str,
    f: impl FnOnce(&mut Instance) -> Result<(), String>,
) -> Status {
    if c.is_null() {
        return ERROR;
    }
    // SAFETY: `c` came from fmi2Instantiate (a leaked Box<Instance>) and the
    // host uses an instance from one thread at a time.
    let instance = unsafe { &mut *c.cast::<Instance>() };
    match catch_unwind(AssertUnwindSafe(|| f(instance))) {
        Ok(result) => instance.status(function, result),
        Err(_) => {
            let _ = catch_unwind(AssertUnwindSafe(|| {
                instance.log(
                    FATAL,
                    "logStatusFatal",
                    &format!("{function}: internal panic"),
                )
            }));
            FATAL
        }
    }
}

/// Turns `(vr, n)` C arrays into slices (empty when `n == 0`).
unsafe fn slices<'a, T>(
    vr: *const u32,
    n: usize,
    values: *const T,
) -> Result<(&'a [u32], *const T), String> {
    if n == 0 {
        return Ok((&[], values));
    }
    if vr.is_null() || values.is_null() {
        return Err("null value-reference or value array".into());
    }
    // SAFETY: the FMI API promises `n` elements behind both pointers.
    Ok((unsafe { std::slice::from_raw_parts(vr, n) }, values))
}

/// Fills the C array `value` with `get` of each of the `n` value references
/// in `vr`, stopping at the first error.
unsafe fn get_each<T>(
    vr: *const u32,
    n: usize,
    value: *mut T,
    mut get: impl FnMut(u32) -> Result<T, String>,
) -> Result<(), String> {
    // SAFETY: the FMI API promises `n` writable elements behind `value`.
    let (vrs, out) = unsafe { slices(vr, n, value.cast_const()) }?;
    for (k, &r) in vrs.iter().enumerate() {
        // SAFETY: k < n, and `value` has n writable elements (the caller's contract).
        unsafe { *out.cast_mut().add(k) = get(r)? };
    }
    Ok(())
}

/// Calls `set` with each of the `n` value references in `vr` and its value
/// from the C array `value`, stopping at the first error.
unsafe fn set_each<T: Copy>(
    vr: *const u32,
    n: usize,
    value: *const T,
    mut set: impl FnMut(u32, T) -> Result<(), String>,
) -> Result<(), String> {
    // SAFETY: the FMI API promises `n` elements behind `value`.
    let (vrs, values) = unsafe { slices(vr, n, value) }?;
    for (k, &r) in vrs.iter().enumerate() {
        // SAFETY: k < n, and `value` has n elements (the caller's contract).
        set(r, unsafe { *values.add(k) })?;
    }
    Ok(())
}

/// The answer to getting or setting `n` String variables: the FMU has none,
/// so only `n == 0` succeeds.
fn no_strings(n: usize) -> Result<(), String> {
    if n == 0 {
        Ok(())
    } else {
        Err("this FMU has no String variables".into())
    }
}

/// Decodes a `file://` URI (with `%xx` escapes) into a path.
fn uri_to_path(uri: &str) -> Result<PathBuf, String> {
    let rest = uri
        .strip_prefix("file://localhost")
        .or_else(|| uri.strip_prefix("file://"))
        .or_else(|| uri.strip_prefix("file:"))
        .ok_or_else(|| format!("resource location `{uri}` is not a file: URI"))?;
    let bytes = rest.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' && i + 2 < bytes.len() {
            if let Some(b) = rest
                .get(i + 1..i + 3)
                .and_then(|h| u8::from_str_radix(h, 16).ok())
            {
                out.push(b);
                i += 3;
                continue;
            }
        }
        out.push(bytes[i]);
        i += 1;
    }
    let text =
        String::from_utf8(out).map_err(|_| format!("resource location `{uri}` is not UTF-8"))?;
    Ok(PathBuf::from(text))
}

/// Loads the plant from `<resources>/plant.toml`, checking the GUID.
fn load_plant(guid: &str, resources: &str) -> Result<ReferencePlant, String> {
    let path = uri_to_path(resources)?.join("plant.toml");
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let expected = vars::guid(&text);
    if guid != expected {
        return Err(format!(
            "GUID mismatch: the host passed {guid}, but {} gives {expected}",
            path.display()
        ));
    }
    let params = PlantParams::from_toml_str(&text, &path).map_err(|e| e.to_string())?;
    ReferencePlant::new(params).map_err(|e| e.to_string())
}

unsafe fn string(s: *const c_char) -> String {
    if s.is_null() {
        return String::new();
    }
    // SAFETY: FMI strings are NUL-terminated.
    unsafe { CStr::from_ptr(s) }.to_string_lossy().into_owned()
}

/// `fmi2Instantiate`: a co-simulation instance of the plant in `resources/plant.toml`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: *const c_char,
    fmu_type: c_int,
    guid: *const c_char,
    resource_location: *const c_char,
    functions: *const CallbackFunctions,
    _visible: c_int,
    logging_on: c_int,
) -> *mut c_void {
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: pointers from the host, checked for null.
        let (logger, env) = match unsafe { functions.as_ref() } {
            Some(f) => (f.logger, f.component_environment),
            None => (None, std::ptr::null_mut()),
        };
        // SAFETY: the host passes a NUL-terminated string or null.
        let name = unsafe { string(instance_name) };
        let fail = |message: String| {
            let cname = CString::new(name.clone()).unwrap_or_default();
            log_to(
                logger,
                env,
                &cname,
                ERROR,
                "logStatusError",
                &format!("fmi2Instantiate: {message}"),
            );
            std::ptr::null_mut()
        };
        if fmu_type != CO_SIMULATION {
            return fail("this FMU supports co-simulation only (fmi2CoSimulation)".into());
        }
        // SAFETY: the host passes NUL-terminated strings or null.
        let (guid, resources) = unsafe { (string(guid), string(resource_location)) };
        match load_plant(&guid, &resources) {
            Ok(plant) => Box::into_raw(Box::new(Instance {
                slave: Slave::new(plant),
                name: CString::new(name.clone()).unwrap_or_default(),
                logger,
                env,
                logging_on: logging_on != 0,
                start_s: 0.0,
            }))
            .cast::<c_void>(),
            Err(message) => fail(message),
        }
    }));
    result.unwrap_or(std::ptr::null_mut())
}

/// `fmi2FreeInstance`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: *mut c_void) {
    if !c.is_null() {
        let _ = catch_unwind(AssertUnwindSafe(|| {
            // SAFETY: `c` is the Box leaked by fmi2Instantiate, freed once.
            drop(unsafe { Box::from_raw(c.cast::<Instance>()) })
        }));
    }
}

/// `fmi2GetTypesPlatform`: `"default"`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`: `"2.0"`.
#[unsafe(no_mangle)]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2SetDebugLogging`: switches debug messages on or off (categories ignored).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: *mut c_void,
    logging_on: c_int,
    _n: usize,
    _categories: *const *const c_char,
) -> Status {
    // SAFETY: `c` is null (refused by `with`) or from fmi2Instantiate (the FMI contract).
    unsafe {
        with(c, "fmi2SetDebugLogging", |i| {
            i.logging_on = logging_on != 0;
            Ok(())
        })
    }
}

/// `fmi2SetupExperiment`: remembers the start time (tolerance and stop time are ignored).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: *mut c_void,
    _tol_defined: c_int,
    _tol: f64,
    start: f64,
    _stop_defined: c_int,
    _stop: f64,
) -> Status {
    // SAFETY: `c` is null (refused by `with`) or from fmi2Instantiate (the FMI contract).
    unsafe {
        with(c, "fmi2SetupExperiment", |i| {
            i.start_s = start;
            Ok(())
        })
    }
}

/// `fmi2EnterInitializationMode`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: *mut c_void) -> Status {
    // SAFETY: `c` is null (refused by `with`) or from fmi2Instantiate (the FMI contract).
    unsafe { with(c, "fmi2EnterInitializationMode", |_| Ok(())) }
}

/// `fmi2ExitInitializationMode`: resets the plant to the parameters `soc0`, `T0`, `v0`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: *mut c_void) -> Status {
    // SAFETY: `c` is null (refused by `with`) or from fmi2Instantiate (the FMI contract).
    unsafe {
        with(c, "fmi2ExitInitializationMode", |i| {
            let start = i.start_s;
            i.slave.initialise(start)
        })
    }
}

/// `fmi2Terminate`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: *mut c_void) -> Status {
    // SAFETY: `c` is null (refused by `with`) or from fmi2Instantiate (the FMI contract).
    unsafe { with(c, "fmi2Terminate", |_| Ok(())) }
}

/// `fmi2Reset`: back to the start values; initialise again before stepping.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: *mut c_void) -> Status {
    // SAFETY: `c` is null (refused by `with`) or from fmi2Instantiate (the FMI contract).
    unsafe {
        with(c, "fmi2Reset", |i| {
            i.slave.start_values();
            i.start_s = 0.0;
            Ok(())
        })
    }
}

/// Defines `fmi2Get<Type>` and `fmi2Set<Type>` for each variable type the FMU
/// has: they move `n` values between the C array `value` and the slave, one
/// value reference at a time, through the slave's getter and setter;
/// `to_c` and `from_c` convert between the slave's type and the C type.
macro_rules! get_set {
    ($(
        $get:ident, $set:ident: $c:ty =>
            $slave_get:ident, $slave_set:ident, $to_c:expr, $from_c:expr;
    )*) => {$(
        #[doc = concat!("`", stringify!($get), "`.")]
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $get(
            c: *mut c_void,
            vr: *const u32,
            n: usize,
            value: *mut $c,
        ) -> Status {
            // SAFETY: `c` as for every entry point; `vr` and `value` hold `n`
            // elements (the FMI contract), checked for null by `slices`.
            unsafe {
                with(c, stringify!($get), |i| {
                    get_each(vr, n, value, |r| i.slave.$slave_get(r).map($to_c))
                })
            }
        }

        #[doc = concat!("`", stringify!($set), "`.")]
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $set(
            c: *mut c_void,
            vr: *const u32,
            n: usize,
            value: *const $c,
        ) -> Status {
            // SAFETY: `c` as for every entry point; `vr` and `value` hold `n`
            // elements (the FMI contract), checked for null by `slices`.
            unsafe {
                with(c, stringify!($set), |i| {
                    set_each(vr, n, value, |r, v| i.slave.$slave_set(r, $from_c(v)))
                })
            }
        }
    )*};
}

get_set! {
    fmi2GetReal, fmi2SetReal: f64 => get_real, set_real, |x| x, |x| x;
    fmi2GetInteger, fmi2SetInteger: c_int => get_integer, set_integer, |x| x, |x| x;
    fmi2GetBoolean, fmi2SetBoolean: c_int => get_boolean, set_boolean, c_int::from, |x| x != 0;
}

/// `fmi2GetString`: the FMU has no String variables.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetString(
    c: *mut c_void,
    _vr: *const u32,
    n: usize,
    _value: *mut *const c_char,
) -> Status {
    // SAFETY: `c` is null (refused by `with`) or from fmi2Instantiate (the FMI contract).
    unsafe { with(c, "fmi2GetString", |_| no_strings(n)) }
}

/// `fmi2SetString`: the FMU has no String variables.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetString(
    c: *mut c_void,
    _vr: *const u32,
    n: usize,
    _value: *const *const c_char,
) -> Status {
    // SAFETY: `c` is null (refused by `with`) or from fmi2Instantiate (the FMI contract).
    unsafe { with(c, "fmi2SetString", |_| no_strings(n)) }
}

/// `fmi2DoStep`: integrates the plant from `t` over `h` seconds.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(c: *mut c_void, t: f64, h: f64, _no_prior: c_int) -> Status {
    // SAFETY: `c` is null (refused by `with`) or from fmi2Instantiate (the FMI contract).
    unsafe { with(c, "fmi2DoStep", |i| i.slave.do_step(t, h)) }
}

/// Defines FMI functions this FMU does not support: each logs and returns `fmi2Error`.
macro_rules! unsupported {
    ($($name:ident($($arg:ident: $ty:ty),*);)*) => {$(
        #[doc = concat!("`", stringify!($name), "`: not supported (returns fmi2Error).")]
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(c: *mut c_void, $($arg: $ty),*) -> Status {
            $(let _ = $arg;)*
            // SAFETY: `c` is null (refused by `with`) or an instance of
            // fmi2Instantiate (the FMI contract).
            unsafe { with(c, stringify!($name), |_| Err("not supported by this FMU".into())) }
        }
    )*};
}

unsupported! {
    fmi2GetFMUstate(s: *mut *mut c_void);
    fmi2SetFMUstate(s: *mut c_void);
    fmi2FreeFMUstate(s: *mut *mut c_void);
    fmi2SerializedFMUstateSize(s: *mut c_void, size: *mut usize);
    fmi2SerializeFMUstate(s: *mut c_void, bytes: *mut c_char, size: usize);
    fmi2DeSerializeFMUstate(bytes: *const c_char, size: usize, s: *mut *mut c_void);
    fmi2GetDirectionalDerivative(u: *const u32, nu: usize, z: *const u32, nz: usize, dv: *const f64, dz: *mut f64);
    fmi2SetRealInputDerivatives(vr: *const u32, n: usize, order: *const c_int, value: *const f64);
    fmi2GetRealOutputDerivatives(vr: *const u32, n: usize, order: *const c_int, value: *mut f64);
    fmi2CancelStep();
    fmi2GetStatus(kind: c_int, value: *mut c_int);
    fmi2GetRealStatus(kind: c_int, value: *mut f64);
    fmi2GetIntegerStatus(kind: c_int, value: *mut c_int);
    fmi2GetBooleanStatus(kind: c_int, value: *mut c_int);
    fmi2GetStringStatus(kind: c_int, value: *mut *const c_char);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_uris_become_paths() {
        assert_eq!(
            uri_to_path("file:///tmp/a%20b/resources").unwrap(),
            PathBuf::from("/tmp/a b/resources")
        );
        assert_eq!(uri_to_path("file:/tmp/x").unwrap(), PathBuf::from("/tmp/x"));
        assert_eq!(
            uri_to_path("file://localhost/tmp/x/").unwrap(),
            PathBuf::from("/tmp/x/")
        );
        assert!(uri_to_path("http://x").is_err());
    }

    #[test]
    fn null_instances_and_bad_types_are_errors_not_crashes() {
        // SAFETY: a null instance is refused before any use; the strings are
        // NUL-terminated and a null callback table is allowed.
        unsafe {
            assert_eq!(fmi2DoStep(std::ptr::null_mut(), 0.0, 1.0, 0), ERROR);
            let c = fmi2Instantiate(
                c"x".as_ptr(),
                0,
                c"{}".as_ptr(),
                c"file:///nonexistent".as_ptr(),
                std::ptr::null(),
                0,
                0,
            );
            assert!(c.is_null());
            let c = fmi2Instantiate(
                c"x".as_ptr(),
                1,
                c"{}".as_ptr(),
                c"file:///nonexistent".as_ptr(),
                std::ptr::null(),
                0,
                0,
            );
            assert!(c.is_null());
        }
    }
}
