//! A small FMI 2.0 co-simulation host: unpack the archive, read
//! `modelDescription.xml`, load the platform binary with `libloading`, and
//! drive instances through the fmi2 C API.
//!
//! One [`Fmu`] (one loaded library) is shared by all its [`Instance`]s through
//! an [`Arc`]; each instance is created by `fmi2Instantiate` and freed by
//! `fmi2FreeInstance` when dropped.

use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

use crate::error::FmuError;
use crate::md::ModelDescription;

type Status = c_int;
type Component = *mut c_void;

fn status_name(s: Status) -> &'static str {
    match s {
        0 => "fmi2OK",
        1 => "fmi2Warning",
        2 => "fmi2Discard",
        3 => "fmi2Error",
        4 => "fmi2Fatal",
        5 => "fmi2Pending",
        _ => "an unknown status",
    }
}

/// Host logger, declared with the five fixed arguments of the variadic C
/// `fmi2CallbackLogger` (the format arguments are not read; `%%` is shown as `%`).
type Logger =
    unsafe extern "C" fn(*mut c_void, *const c_char, Status, *const c_char, *const c_char);

#[repr(C)]
struct CallbackFunctions {
    logger: Logger,
    allocate_memory: unsafe extern "C" fn(usize, usize) -> *mut c_void,
    free_memory: unsafe extern "C" fn(*mut c_void),
    step_finished: Option<unsafe extern "C" fn(*mut c_void, Status)>,
    component_environment: *mut c_void,
}

unsafe extern "C" {
    fn calloc(n: usize, size: usize) -> *mut c_void;
    fn free(p: *mut c_void);
}

/// Messages an instance logged, newest last (at most [`LOG_KEEP`]).
type LogBuffer = Mutex<Vec<String>>;
const LOG_KEEP: usize = 20;

unsafe extern "C" fn host_logger(
    env: *mut c_void,
    _name: *const c_char,
    status: Status,
    category: *const c_char,
    message: *const c_char,
) {
    let _ = std::panic::catch_unwind(|| {
        if env.is_null() || message.is_null() {
            return;
        }
        // SAFETY: `env` is the LogBuffer of the instance (alive while it is); strings are NUL-terminated.
        let buffer = unsafe { &*env.cast::<LogBuffer>() };
        let text = |p: *const c_char| {
            if p.is_null() {
                String::new()
            } else {
                // SAFETY: `p` is not null, and FMI strings are NUL-terminated.
                unsafe { CStr::from_ptr(p) }
                    .to_string_lossy()
                    .replace("%%", "%")
            }
        };
        let line = format!(
            "[{} {}] {}",
            status_name(status),
            text(category),
            text(message)
        );
        if let Ok(mut log) = buffer.lock() {
            if log.len() >= LOG_KEEP {
                log.remove(0);
            }
            log.push(line);
        }
    });
}

/// The fmi2 functions capsimo calls.
struct Api {
    instantiate: unsafe extern "C" fn(
        *const c_char,
        c_int,
        *const c_char,
        *const c_char,
        *const CallbackFunctions,
        c_int,
        c_int,
    ) -> Component,
    free_instance: unsafe extern "C" fn(Component),
    setup_experiment: unsafe extern "C" fn(Component, c_int, f64, f64, c_int, f64) -> Status,
    enter_initialization_mode: unsafe extern "C" fn(Component) -> Status,
    exit_initialization_mode: unsafe extern "C" fn(Component) -> Status,
    reset: unsafe extern "C" fn(Component) -> Status,
    get_real: unsafe extern "C" fn(Component, *const u32, usize, *mut f64) -> Status,
    get_integer: unsafe extern "C" fn(Component, *const u32, usize, *mut c_int) -> Status,
    get_boolean: unsafe extern "C" fn(Component, *const u32, usize, *mut c_int) -> Status,
    set_real: unsafe extern "C" fn(Component, *const u32, usize, *const f64) -> Status,
    set_integer: unsafe extern "C" fn(Component, *const u32, usize, *const c_int) -> Status,
    set_boolean: unsafe extern "C" fn(Component, *const u32, usize, *const c_int) -> Status,
    do_step: unsafe extern "C" fn(Component, f64, f64, c_int) -> Status,
}

/// An FMU unpacked into a temporary folder, its model description read; no
/// code of the FMU has run (the folder is removed on drop).
pub struct Unpacked {
    path: PathBuf,
    md: ModelDescription,
    /// The platform binary, relative to `dir` (`binaries/linux64/<id>.so`).
    binary: String,
    dir: tempfile::TempDir,
}

impl std::fmt::Debug for Unpacked {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Unpacked")
            .field("path", &self.path)
            .field("dir", &self.dir.path())
            .finish_non_exhaustive()
    }
}

/// An unpacked FMU with its library loaded.
pub struct Fmu {
    path: PathBuf,
    md: ModelDescription,
    resource_uri: CString,
    guid: CString,
    api: Api,
    // Field order matters: the library is unloaded before the folder goes.
    _lib: libloading::Library,
    /// `None` when the folder belongs to another process (an FMU host).
    _dir: Option<tempfile::TempDir>,
}

impl std::fmt::Debug for Fmu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Fmu")
            .field("path", &self.path)
            .field("model", &self.md.model_name)
            .finish_non_exhaustive()
    }
}

/// `file://` URI of a folder, percent-encoding all but unreserved characters and `/`.
pub fn file_uri(dir: &Path) -> String {
    let mut uri = String::from("file://");
    for b in dir.to_string_lossy().bytes() {
        if b.is_ascii_alphanumeric() || b"/-._~".contains(&b) {
            uri.push(char::from(b));
        } else {
            uri.push_str(&format!("%{b:02X}"));
        }
    }
    uri
}

/// Loads libraries such as libpython with `RTLD_GLOBAL` before an FMU that
/// needs their symbols (pythonfmu FMUs). They stay loaded for the process.
pub fn preload(fmu: &Path, libraries: &[PathBuf]) -> Result<(), FmuError> {
    for lib in libraries {
        let load_error = |message: String| FmuError::Load {
            path: fmu.to_path_buf(),
            library: lib.display().to_string(),
            message,
        };
        #[cfg(unix)]
        {
            use libloading::os::unix::{Library, RTLD_GLOBAL, RTLD_NOW};
            // SAFETY: loading a shared library runs its initialisers; the user named it.
            let handle = unsafe { Library::open(Some(lib), RTLD_NOW | RTLD_GLOBAL) }
                .map_err(|e| load_error(e.to_string()))?;
            // Never unloaded: the FMU's library may hold pointers into it.
            std::mem::forget(handle);
        }
        #[cfg(not(unix))]
        {
            // SAFETY: as above.
            let handle =
                unsafe { libloading::Library::new(lib) }.map_err(|e| load_error(e.to_string()))?;
            std::mem::forget(handle);
        }
    }
    Ok(())
}

impl Fmu {
    /// Unpacks and loads the FMU at `path`.
    pub fn open(path: &Path) -> Result<Arc<Fmu>, FmuError> {
        Fmu::load(Unpacked::open(path)?)
    }

    /// Loads the library of an unpacked FMU (its initialisers run here).
    pub fn load(unpacked: Unpacked) -> Result<Arc<Fmu>, FmuError> {
        let Unpacked {
            path,
            md,
            binary,
            dir,
        } = unpacked;
        let (dir_path, dir) = (dir.path().to_path_buf(), Some(dir));
        Fmu::load_parts(path, md, &dir_path, &binary, dir)
    }

    /// Loads `binary` (relative to `dir`) of an FMU unpacked by another
    /// process, which keeps the folder; `path` names the FMU in messages.
    pub fn load_unpacked(
        path: &Path,
        md: ModelDescription,
        dir: &Path,
        binary: &str,
    ) -> Result<Arc<Fmu>, FmuError> {
        Fmu::load_parts(path.to_path_buf(), md, dir, binary, None)
    }

    fn load_parts(
        path: PathBuf,
        md: ModelDescription,
        dir_path: &Path,
        binary: &str,
        dir: Option<tempfile::TempDir>,
    ) -> Result<Arc<Fmu>, FmuError> {
        let p = || path.clone();
        let library = dir_path.join(binary);
        let load_error = |message: String| FmuError::Load {
            path: p(),
            library: binary.to_string(),
            message,
        };
        // SAFETY: loading the FMU's library runs its initialisers; that is what an FMU is for.
        let lib =
            unsafe { libloading::Library::new(&library) }.map_err(|e| load_error(e.to_string()))?;
        macro_rules! sym {
            ($name:literal) => {
                // SAFETY: the fmi2 function types of the FMI 2.0 standard; the
                // pointers live as long as `lib`, which the Fmu keeps.
                *unsafe { lib.get(concat!($name, "\0").as_bytes()) }.map_err(|e| {
                    FmuError::Load {
                        path: p(),
                        library: format!("{binary} symbol {}", $name),
                        message: e.to_string(),
                    }
                })?
            };
        }
        let api = Api {
            instantiate: sym!("fmi2Instantiate"),
            free_instance: sym!("fmi2FreeInstance"),
            setup_experiment: sym!("fmi2SetupExperiment"),
            enter_initialization_mode: sym!("fmi2EnterInitializationMode"),
            exit_initialization_mode: sym!("fmi2ExitInitializationMode"),
            reset: sym!("fmi2Reset"),
            get_real: sym!("fmi2GetReal"),
            get_integer: sym!("fmi2GetInteger"),
            get_boolean: sym!("fmi2GetBoolean"),
            set_real: sym!("fmi2SetReal"),
            set_integer: sym!("fmi2SetInteger"),
            set_boolean: sym!("fmi2SetBoolean"),
            do_step: sym!("fmi2DoStep"),
        };
        let cstring = |s: String, what: &str| {
            CString::new(s).map_err(|_| FmuError::ModelDescription {
                path: p(),
                message: format!("{what} contains a NUL byte"),
            })
        };
        Ok(Arc::new(Fmu {
            resource_uri: cstring(file_uri(&dir_path.join("resources")), "the unpack folder")?,
            guid: cstring(md.guid.clone(), "guid")?,
            path,
            md,
            api,
            _lib: lib,
            _dir: dir,
        }))
    }

    /// The FMU file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Its model description.
    pub fn model_description(&self) -> &ModelDescription {
        &self.md
    }
}

impl Unpacked {
    /// Unpacks the FMU at `path` into a new temporary folder and reads its
    /// model description (no code of the FMU runs).
    pub fn open(path: &Path) -> Result<Unpacked, FmuError> {
        let p = || path.to_path_buf();
        let dir = tempfile::Builder::new()
            .prefix("capsimo-fmu-")
            .tempdir()
            .map_err(|source| FmuError::Io {
                path: p(),
                action: "cannot create a folder to unpack into",
                source,
            })?;
        let crate::unzip::Unpacked { md, binary } = crate::unzip::unpack(path, dir.path())?;
        Ok(Unpacked {
            path: p(),
            md,
            binary,
            dir,
        })
    }

    /// The FMU file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Its model description.
    pub fn model_description(&self) -> &ModelDescription {
        &self.md
    }

    /// The folder it is unpacked in.
    pub fn dir(&self) -> &Path {
        self.dir.path()
    }

    /// The platform binary, relative to [`Unpacked::dir`].
    pub fn binary(&self) -> &str {
        &self.binary
    }
}

/// One co-simulation instance (`fmi2Component`), freed on drop.
pub struct Instance {
    fmu: Arc<Fmu>,
    c: Component,
    // Both must outlive `c`: the FMU keeps pointers to them.
    _callbacks: Box<CallbackFunctions>,
    log: Box<LogBuffer>,
}

// SAFETY: FMI 2.0 lets an instance be used from any thread, one call at a time;
// `&mut self` on every call guarantees that.
unsafe impl Send for Instance {}

impl Instance {
    /// `fmi2Instantiate` as a co-simulation slave named `name`.
    pub fn new(fmu: &Arc<Fmu>, name: &str) -> Result<Instance, FmuError> {
        let log: Box<LogBuffer> = Box::new(Mutex::new(Vec::new()));
        let callbacks = Box::new(CallbackFunctions {
            logger: host_logger,
            allocate_memory: calloc,
            free_memory: free,
            step_finished: None,
            component_environment: (&*log as *const LogBuffer).cast_mut().cast(),
        });
        let name = CString::new(name.replace('\0', " ")).unwrap_or_default();
        // SAFETY: valid NUL-terminated strings and callbacks that outlive the instance.
        let c = unsafe {
            (fmu.api.instantiate)(
                name.as_ptr(),
                1,
                fmu.guid.as_ptr(),
                fmu.resource_uri.as_ptr(),
                &*callbacks,
                0,
                0,
            )
        };
        let instance = Instance {
            fmu: Arc::clone(fmu),
            c,
            _callbacks: callbacks,
            log,
        };
        if c.is_null() {
            return Err(instance.error("fmi2Instantiate", "NULL", None));
        }
        Ok(instance)
    }

    fn error(&self, function: &'static str, status: &'static str, t_s: Option<f64>) -> FmuError {
        let messages = self
            .log
            .lock()
            .map(|mut l| std::mem::take(&mut *l))
            .unwrap_or_default();
        FmuError::Call {
            path: self.fmu.path.clone(),
            function,
            status,
            at: t_s.map(|t| format!(" at t = {t:.3} s")).unwrap_or_default(),
            t_s,
            messages: if messages.is_empty() {
                String::new()
            } else {
                format!(": {}", messages.join("; "))
            },
        }
    }

    fn check(
        &self,
        function: &'static str,
        status: Status,
        t_s: Option<f64>,
    ) -> Result<(), FmuError> {
        match status {
            0 | 1 => Ok(()),
            s => Err(self.error(function, status_name(s), t_s)),
        }
    }

    /// Whether the last error was fatal (the instance must be freed): an
    /// `fmi2Fatal` status, or an FMU host that died, hung or cannot be used.
    pub fn is_fatal(err: &FmuError) -> bool {
        matches!(
            err,
            FmuError::Call {
                status: "fmi2Fatal",
                ..
            } | FmuError::HostDied { .. }
                | FmuError::HostTimeout { .. }
                | FmuError::Host { .. }
        )
    }

    /// `fmi2SetupExperiment` (no tolerance, no stop time) at `start_s`.
    pub fn setup_experiment(&mut self, start_s: f64) -> Result<(), FmuError> {
        // SAFETY: `c` is a live instance of this library.
        let s = unsafe { (self.fmu.api.setup_experiment)(self.c, 0, 0.0, start_s, 0, 0.0) };
        self.check("fmi2SetupExperiment", s, None)
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> Result<(), FmuError> {
        // SAFETY: as above.
        let s = unsafe { (self.fmu.api.enter_initialization_mode)(self.c) };
        self.check("fmi2EnterInitializationMode", s, None)
    }

    /// `fmi2ExitInitializationMode`.
    pub fn exit_initialization_mode(&mut self) -> Result<(), FmuError> {
        // SAFETY: as above.
        let s = unsafe { (self.fmu.api.exit_initialization_mode)(self.c) };
        self.check("fmi2ExitInitializationMode", s, None)
    }

    /// `fmi2Reset`.
    pub fn reset(&mut self) -> Result<(), FmuError> {
        // SAFETY: as above.
        let s = unsafe { (self.fmu.api.reset)(self.c) };
        self.check("fmi2Reset", s, None)
    }

    /// `fmi2DoStep` from `t_s` over `h_s`.
    pub fn do_step(&mut self, t_s: f64, h_s: f64) -> Result<(), FmuError> {
        // SAFETY: as above.
        let s = unsafe { (self.fmu.api.do_step)(self.c, t_s, h_s, 1) };
        self.check("fmi2DoStep", s, Some(t_s))
    }

    /// `fmi2SetReal`.
    pub fn set_real(&mut self, vr: &[u32], values: &[f64]) -> Result<(), FmuError> {
        let n = vr.len().min(values.len());
        // SAFETY: `n` elements behind both pointers.
        let s = unsafe { (self.fmu.api.set_real)(self.c, vr.as_ptr(), n, values.as_ptr()) };
        self.check("fmi2SetReal", s, None)
    }

    /// `fmi2SetInteger`.
    pub fn set_integer(&mut self, vr: &[u32], values: &[i32]) -> Result<(), FmuError> {
        let n = vr.len().min(values.len());
        // SAFETY: as above.
        let s = unsafe { (self.fmu.api.set_integer)(self.c, vr.as_ptr(), n, values.as_ptr()) };
        self.check("fmi2SetInteger", s, None)
    }

    /// `fmi2SetBoolean`.
    pub fn set_boolean(&mut self, vr: &[u32], values: &[bool]) -> Result<(), FmuError> {
        let ints: Vec<c_int> = values.iter().map(|&b| c_int::from(b)).collect();
        let n = vr.len().min(ints.len());
        // SAFETY: as above.
        let s = unsafe { (self.fmu.api.set_boolean)(self.c, vr.as_ptr(), n, ints.as_ptr()) };
        self.check("fmi2SetBoolean", s, None)
    }

    /// `fmi2GetReal` into `out`.
    pub fn get_real(&mut self, vr: &[u32], out: &mut [f64]) -> Result<(), FmuError> {
        let n = vr.len().min(out.len());
        // SAFETY: as above.
        let s = unsafe { (self.fmu.api.get_real)(self.c, vr.as_ptr(), n, out.as_mut_ptr()) };
        self.check("fmi2GetReal", s, None)
    }

    /// `fmi2GetInteger` into `out`.
    pub fn get_integer(&mut self, vr: &[u32], out: &mut [i32]) -> Result<(), FmuError> {
        let n = vr.len().min(out.len());
        // SAFETY: as above.
        let s = unsafe { (self.fmu.api.get_integer)(self.c, vr.as_ptr(), n, out.as_mut_ptr()) };
        self.check("fmi2GetInteger", s, None)
    }

    /// `fmi2GetBoolean` into `out`.
    pub fn get_boolean(&mut self, vr: &[u32], out: &mut [bool]) -> Result<(), FmuError> {
        let mut ints = vec![0 as c_int; vr.len().min(out.len())];
        // SAFETY: as above.
        let s = unsafe {
            (self.fmu.api.get_boolean)(self.c, vr.as_ptr(), ints.len(), ints.as_mut_ptr())
        };
        self.check("fmi2GetBoolean", s, None)?;
        for (o, i) in out.iter_mut().zip(ints) {
            *o = i != 0;
        }
        Ok(())
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        if !self.c.is_null() {
            // SAFETY: `c` is live and freed exactly once.
            unsafe { (self.fmu.api.free_instance)(self.c) };
        }
    }
}
