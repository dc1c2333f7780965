//! The wire format between an FMU plant and its host process.
//!
//! Every message is a frame: a little-endian `u32` payload length, then the
//! payload, whose first byte is its kind. The parent sends
//! [`OPEN`] (load the unpacked FMU and instantiate it), [`BATCH`] (a list of
//! [`Op`]s, run in order up to the first error) or [`SHUTDOWN`]; the host
//! answers each with [`REPLY_OK`] (the values the `Get` ops read) or
//! [`REPLY_ERR`] (an encoded [`FmuError`]). A host that catches a fatal
//! signal, or the probe signal of a timeout, writes one [`CRASH`] frame
//! (signal, running function, simulation time) before it dies.

use std::path::{Path, PathBuf};

use crate::error::FmuError;
use crate::loader::Instance;

/// Request: load and instantiate.
pub const OPEN: u8 = 1;
/// Request: run a batch of [`Op`]s.
pub const BATCH: u8 = 2;
/// Request: free the instance and exit.
pub const SHUTDOWN: u8 = 3;
/// Reply: done; the values read follow.
pub const REPLY_OK: u8 = 0x10;
/// Reply: an error follows.
pub const REPLY_ERR: u8 = 0x11;
/// Unsolicited: the host caught a signal (`i32` signal, `u8` function, `f64` time).
pub const CRASH: u8 = 0x1F;
/// Sent with [`OPEN`]: a host of another protocol refuses it.
pub const VERSION: u32 = 0xCA75_0001;
/// Longest frame accepted, bytes (a broken peer cannot make us allocate more).
pub const MAX_FRAME: usize = 1 << 28;

/// Function codes: the index into this table names the fmi2 function in
/// replies and crash frames.
pub const FUNCTIONS: [&str; 13] = [
    "fmi2Instantiate",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Reset",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2DoStep",
    "fmi2GetReal",
    "fmi2GetInteger",
    "loading the FMU library",
    "fmi2FreeInstance",
];
/// Code of `fmi2Instantiate` in [`FUNCTIONS`].
pub const F_INSTANTIATE: u8 = 0;
/// Code of `fmi2DoStep`.
pub const F_DO_STEP: u8 = 8;
/// Code of library loading (its initialisers run).
pub const F_LOAD: u8 = 11;
/// Code of `fmi2FreeInstance`.
pub const F_FREE: u8 = 12;

/// Status names as [`FmuError::Call`] carries them.
const STATUSES: [&str; 8] = [
    "fmi2OK",
    "fmi2Warning",
    "fmi2Discard",
    "fmi2Error",
    "fmi2Fatal",
    "fmi2Pending",
    "an unknown status",
    "NULL",
];

/// The name of function code `code` (`"an fmi2 function"` if unknown).
pub fn function_name(code: u8) -> &'static str {
    FUNCTIONS
        .get(usize::from(code))
        .copied()
        .unwrap_or("an fmi2 function")
}

fn code_of(table: &[&'static str], name: &str) -> u8 {
    table.iter().position(|n| *n == name).unwrap_or(255) as u8
}

/// One fmi2 call of a batch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Op<'a> {
    /// `fmi2SetupExperiment` at this start time, s.
    SetupExperiment(f64),
    /// `fmi2EnterInitializationMode`.
    EnterInit,
    /// `fmi2ExitInitializationMode`.
    ExitInit,
    /// `fmi2Reset`.
    Reset,
    /// `fmi2SetReal`.
    SetReal(&'a [u32], &'a [f64]),
    /// `fmi2SetInteger`.
    SetInteger(&'a [u32], &'a [i32]),
    /// `fmi2SetBoolean`.
    SetBoolean(&'a [u32], &'a [bool]),
    /// `n` calls of `fmi2DoStep` of `h` s each from `t` s.
    DoSteps {
        /// Start time, s.
        t: f64,
        /// Step, s.
        h: f64,
        /// Number of steps.
        n: u32,
    },
    /// `fmi2GetReal`; the values are appended to the reals read.
    GetReal(&'a [u32]),
    /// `fmi2GetInteger`; appended to the integers read.
    GetInteger(&'a [u32]),
}

impl Op<'_> {
    /// Its function code in [`FUNCTIONS`].
    pub fn code(&self) -> u8 {
        match self {
            Op::SetupExperiment(_) => 1,
            Op::EnterInit => 2,
            Op::ExitInit => 3,
            Op::Reset => 4,
            Op::SetReal(..) => 5,
            Op::SetInteger(..) => 6,
            Op::SetBoolean(..) => 7,
            Op::DoSteps { .. } => F_DO_STEP,
            Op::GetReal(_) => 9,
            Op::GetInteger(_) => 10,
        }
    }

    /// Runs the call(s) on `inst`, appending what `Get` ops read.
    pub fn run(
        &self,
        inst: &mut Instance,
        reals: &mut Vec<f64>,
        ints: &mut Vec<i32>,
        mut on_step: impl FnMut(f64),
    ) -> Result<(), FmuError> {
        match *self {
            Op::SetupExperiment(t) => inst.setup_experiment(t),
            Op::EnterInit => inst.enter_initialization_mode(),
            Op::ExitInit => inst.exit_initialization_mode(),
            Op::Reset => inst.reset(),
            Op::SetReal(vr, v) => inst.set_real(vr, v),
            Op::SetInteger(vr, v) => inst.set_integer(vr, v),
            Op::SetBoolean(vr, v) => inst.set_boolean(vr, v),
            Op::DoSteps { t, h, n } => {
                for k in 0..n {
                    let tk = t + f64::from(k) * h;
                    on_step(tk);
                    inst.do_step(tk, h)?;
                }
                Ok(())
            }
            Op::GetReal(vr) => {
                let start = reals.len();
                reals.resize(start + vr.len(), 0.0);
                inst.get_real(vr, &mut reals[start..])
            }
            Op::GetInteger(vr) => {
                let start = ints.len();
                ints.resize(start + vr.len(), 0);
                inst.get_integer(vr, &mut ints[start..])
            }
        }
    }

    /// Appends its wire form.
    pub fn encode(&self, e: &mut Encoder) {
        e.u8(self.code());
        match *self {
            Op::SetupExperiment(t) => e.f64(t),
            Op::EnterInit | Op::ExitInit | Op::Reset => {}
            Op::SetReal(vr, v) => {
                let n = vr.len().min(v.len());
                e.u32s(&vr[..n]);
                v[..n].iter().for_each(|&x| e.f64(x));
            }
            Op::SetInteger(vr, v) => {
                let n = vr.len().min(v.len());
                e.u32s(&vr[..n]);
                v[..n].iter().for_each(|&x| e.i32(x));
            }
            Op::SetBoolean(vr, v) => {
                let n = vr.len().min(v.len());
                e.u32s(&vr[..n]);
                v[..n].iter().for_each(|&x| e.u8(u8::from(x)));
            }
            Op::DoSteps { t, h, n } => {
                e.f64(t);
                e.f64(h);
                e.u32(n);
            }
            Op::GetReal(vr) | Op::GetInteger(vr) => e.u32s(vr),
        }
    }
}

/// What an [`OPEN`] request carries: the FMU unpacked by the parent.
#[derive(Clone, Debug, PartialEq)]
pub struct OpenRequest {
    /// The `.fmu` file (for messages).
    pub fmu: PathBuf,
    /// The folder it is unpacked in.
    pub dir: PathBuf,
    /// The platform binary, relative to `dir`.
    pub binary: String,
    /// Instance name.
    pub name: String,
    /// Libraries to load first with `RTLD_GLOBAL`.
    pub preload: Vec<PathBuf>,
}

impl OpenRequest {
    /// The whole frame payload.
    pub fn encode(&self, e: &mut Encoder) {
        e.u8(OPEN);
        e.u32(VERSION);
        e.path(&self.fmu);
        e.path(&self.dir);
        e.str(&self.binary);
        e.str(&self.name);
        e.u32(self.preload.len() as u32);
        self.preload.iter().for_each(|p| e.path(p));
    }

    /// Reads the payload after its kind byte.
    pub fn decode(d: &mut Decoder) -> Result<OpenRequest, String> {
        let version = d.u32()?;
        if version != VERSION {
            return Err(format!(
                "protocol {version:#x}, this host speaks {VERSION:#x}"
            ));
        }
        let fmu = d.path()?;
        let dir = d.path()?;
        let binary = d.str()?;
        let name = d.str()?;
        let n = d.u32()?;
        let preload = (0..n).map(|_| d.path()).collect::<Result<_, _>>()?;
        Ok(OpenRequest {
            fmu,
            dir,
            binary,
            name,
            preload,
        })
    }
}

/// Encodes an error of the host for a [`REPLY_ERR`] frame.
pub fn encode_error(e: &mut Encoder, err: &FmuError) {
    e.u8(REPLY_ERR);
    match err {
        FmuError::Call {
            function,
            status,
            at,
            messages,
            t_s,
            ..
        } => {
            e.u8(1);
            e.u8(code_of(&FUNCTIONS, function));
            e.u8(code_of(&STATUSES, status));
            e.str(at);
            e.str(messages);
            e.f64(t_s.unwrap_or(f64::NAN));
        }
        FmuError::Load {
            library, message, ..
        } => {
            e.u8(2);
            e.str(library);
            e.str(message);
        }
        other => {
            e.u8(3);
            e.str(&other.to_string());
        }
    }
}

/// Decodes a [`REPLY_ERR`] payload (after its kind byte) into the error of
/// the FMU `path`; `program` names the host for other failures.
pub fn decode_error(d: &mut Decoder, path: &Path, program: &str) -> Result<FmuError, String> {
    Ok(match d.u8()? {
        1 => {
            let function = function_name(d.u8()?);
            let status = STATUSES
                .get(usize::from(d.u8()?))
                .copied()
                .unwrap_or("an unknown status");
            FmuError::Call {
                path: path.to_path_buf(),
                function,
                status,
                at: d.str()?,
                messages: d.str()?,
                t_s: Some(d.f64()?).filter(|t| t.is_finite()),
            }
        }
        2 => FmuError::Load {
            path: path.to_path_buf(),
            library: d.str()?,
            message: d.str()?,
        },
        _ => FmuError::Host {
            path: path.to_path_buf(),
            program: program.to_string(),
            message: d.str()?,
        },
    })
}

/// The crash frame, built without allocating (a signal handler writes it):
/// length 14, [`CRASH`], signal, function code, time (NaN: unknown).
pub fn crash_frame(signal: i32, function: u8, t_s: f64) -> [u8; 18] {
    let mut f = [0u8; 18];
    f[..4].copy_from_slice(&14u32.to_le_bytes());
    f[4] = CRASH;
    f[5..9].copy_from_slice(&signal.to_le_bytes());
    f[9] = function;
    f[10..18].copy_from_slice(&t_s.to_le_bytes());
    f
}

/// Builds frames: call [`Encoder::begin`], append, then [`Encoder::finish`].
#[derive(Debug, Default)]
pub struct Encoder {
    /// The frame bytes, length prefix first.
    pub buf: Vec<u8>,
}

impl Encoder {
    /// Starts a new frame (keeps the allocation).
    pub fn begin(&mut self) {
        self.buf.clear();
        self.buf.extend_from_slice(&[0; 4]);
    }
    /// Writes the length prefix; the frame is `buf`.
    pub fn finish(&mut self) -> &[u8] {
        let n = (self.buf.len() - 4) as u32;
        self.buf[..4].copy_from_slice(&n.to_le_bytes());
        &self.buf
    }
    /// One byte.
    pub fn u8(&mut self, v: u8) {
        self.buf.push(v);
    }
    /// A little-endian `u32`.
    pub fn u32(&mut self, v: u32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// A little-endian `i32`.
    pub fn i32(&mut self, v: i32) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// A little-endian `f64`.
    pub fn f64(&mut self, v: f64) {
        self.buf.extend_from_slice(&v.to_le_bytes());
    }
    /// A count, then the values.
    pub fn u32s(&mut self, v: &[u32]) {
        self.u32(v.len() as u32);
        v.iter().for_each(|&x| self.u32(x));
    }
    /// A string: its byte count, then its UTF-8 bytes.
    pub fn str(&mut self, s: &str) {
        self.u32(s.len() as u32);
        self.buf.extend_from_slice(s.as_bytes());
    }
    /// A path as bytes (Unix) or UTF-8 (elsewhere).
    pub fn path(&mut self, p: &Path) {
        #[cfg(unix)]
        let bytes = std::os::unix::ffi::OsStrExt::as_bytes(p.as_os_str()).to_vec();
        #[cfg(not(unix))]
        let bytes = p.to_string_lossy().into_owned().into_bytes();
        self.u32(bytes.len() as u32);
        self.buf.extend_from_slice(&bytes);
    }
}

/// Reads a frame payload; every read checks the length.
#[derive(Debug)]
pub struct Decoder<'a> {
    data: &'a [u8],
    pos: usize,
}

impl<'a> Decoder<'a> {
    /// A decoder at the start of `data`.
    pub fn new(data: &'a [u8]) -> Decoder<'a> {
        Decoder { data, pos: 0 }
    }
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.data.len());
        let end = end.ok_or_else(|| format!("a frame of {} bytes ends early", self.data.len()))?;
        let s = &self.data[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn array<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let mut a = [0; N];
        a.copy_from_slice(self.take(N)?);
        Ok(a)
    }
    /// Whether every byte has been read.
    pub fn done(&self) -> bool {
        self.pos == self.data.len()
    }
    /// One byte.
    pub fn u8(&mut self) -> Result<u8, String> {
        Ok(self.take(1)?[0])
    }
    /// A little-endian `u32`.
    pub fn u32(&mut self) -> Result<u32, String> {
        self.array().map(u32::from_le_bytes)
    }
    /// A little-endian `i32`.
    pub fn i32(&mut self) -> Result<i32, String> {
        self.array().map(i32::from_le_bytes)
    }
    /// A little-endian `f64`.
    pub fn f64(&mut self) -> Result<f64, String> {
        self.array().map(f64::from_le_bytes)
    }
    /// A count (checked against the bytes left, `size` bytes per item).
    pub fn count(&mut self, size: usize) -> Result<usize, String> {
        let n = self.u32()? as usize;
        if n.saturating_mul(size) > self.data.len() - self.pos {
            return Err(format!("a count of {n} exceeds the frame"));
        }
        Ok(n)
    }
    /// A byte count, then that many bytes.
    pub fn bytes(&mut self) -> Result<&'a [u8], String> {
        let n = self.count(1)?;
        self.take(n)
    }
    /// A string as [`Encoder::str`] writes it (invalid UTF-8 replaced).
    pub fn str(&mut self) -> Result<String, String> {
        Ok(String::from_utf8_lossy(self.bytes()?).into_owned())
    }
    /// A path as [`Encoder::path`] writes it.
    pub fn path(&mut self) -> Result<PathBuf, String> {
        let b = self.bytes()?;
        #[cfg(unix)]
        let p = PathBuf::from(<std::ffi::OsStr as std::os::unix::ffi::OsStrExt>::from_bytes(b));
        #[cfg(not(unix))]
        let p = PathBuf::from(String::from_utf8_lossy(b).into_owned());
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn open_requests_and_errors_survive_the_wire() {
        let open = OpenRequest {
            fmu: "/a/b c.fmu".into(),
            dir: "/tmp/x".into(),
            binary: "binaries/linux64/m.so".into(),
            name: "m-0".into(),
            preload: vec!["/lib/libpython.so".into()],
        };
        let mut e = Encoder::default();
        e.begin();
        open.encode(&mut e);
        let frame = e.finish().to_vec();
        let mut d = Decoder::new(&frame[4..]);
        assert_eq!(d.u8().unwrap(), OPEN);
        assert_eq!(OpenRequest::decode(&mut d).unwrap(), open);
        assert!(d.done());

        let call = FmuError::Call {
            path: "x.fmu".into(),
            function: "fmi2DoStep",
            status: "fmi2Discard",
            at: " at t = 1.000 s".into(),
            messages: ": [fmi2Error] boom".into(),
            t_s: Some(1.0),
        };
        e.begin();
        encode_error(&mut e, &call);
        let frame = e.finish().to_vec();
        let mut d = Decoder::new(&frame[5..]);
        let back = decode_error(&mut d, Path::new("x.fmu"), "host").unwrap();
        assert_eq!(back.to_string(), call.to_string());
        assert!(matches!(back, FmuError::Call { t_s: Some(1.0), .. }));
    }

    #[test]
    fn truncated_frames_are_errors_not_panics() {
        let mut d = Decoder::new(&[5, 0, 0, 0, 1]);
        assert!(d.bytes().is_err());
        let mut d = Decoder::new(&[1, 2]);
        assert!(d.f64().is_err());
        let f = crash_frame(11, F_DO_STEP, 2.5);
        let mut d = Decoder::new(&f[4..]);
        assert_eq!(
            (d.u8(), d.i32(), d.u8(), d.f64()),
            (Ok(CRASH), Ok(11), Ok(F_DO_STEP), Ok(2.5))
        );
    }
}
