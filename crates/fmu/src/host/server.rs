//! The FMU host: the only process that runs the FMU's code. It answers the
//! frames of [`super::protocol`] on its stdin/stdout until told to shut down
//! or until its parent goes away.

use std::io::{Read, Write};
use std::sync::Arc;
use std::sync::atomic::{AtomicI32, AtomicU8, AtomicU64, Ordering};

use super::protocol::{
    self, BATCH, Decoder, Encoder, F_FREE, F_INSTANTIATE, F_LOAD, OPEN, Op, OpenRequest, REPLY_OK,
    SHUTDOWN,
};
use crate::error::FmuError;
use crate::loader::{Fmu, Instance, preload};
use crate::md::ModelDescription;

/// The protocol's output descriptor, for the signal handler (−1: none).
static PROTO_FD: AtomicI32 = AtomicI32::new(-1);
/// The function code running now (see [`protocol::FUNCTIONS`]).
static CURRENT: AtomicU8 = AtomicU8::new(F_LOAD);
/// Simulation time of the running call, s, as `f64` bits (NaN: unknown).
static CURRENT_T: AtomicU64 = AtomicU64::new(0x7FF8_0000_0000_0000);

fn running(function: u8, t_s: Option<f64>) {
    CURRENT.store(function, Ordering::Relaxed);
    if let Some(t) = t_s {
        CURRENT_T.store(t.to_bits(), Ordering::Relaxed);
    }
}

/// Serves on the process's stdin and stdout (the `capsimo fmu-host`
/// subcommand and `python -m capsimo._fmu_host`). First the protocol moves to
/// private descriptors and stdout is pointed at stderr, so that an FMU that
/// prints cannot corrupt the replies; fatal signals are reported to the
/// parent before the process dies.
#[cfg(unix)]
pub fn serve_stdio() -> Result<(), FmuError> {
    use std::os::fd::FromRawFd;
    let io_error = |action: &'static str| {
        let source = std::io::Error::last_os_error();
        move || FmuError::Io {
            path: "<stdio>".into(),
            action,
            source,
        }
    };
    // SAFETY: plain descriptor calls on the process's own stdio; the new
    // descriptors are owned by the Files below and nothing else.
    let (input, output) = unsafe {
        let input = libc::fcntl(0, libc::F_DUPFD_CLOEXEC, 3);
        let output = libc::fcntl(1, libc::F_DUPFD_CLOEXEC, 3);
        if input < 0 || output < 0 {
            return Err(io_error("cannot duplicate stdin/stdout")());
        }
        if libc::dup2(2, 1) < 0 {
            return Err(io_error("cannot point stdout at stderr")());
        }
        let null = libc::open(c"/dev/null".as_ptr(), libc::O_RDONLY);
        if null >= 0 {
            libc::dup2(null, 0);
            libc::close(null);
        }
        (
            std::fs::File::from_raw_fd(input),
            std::fs::File::from_raw_fd(output),
        )
    };
    PROTO_FD.store(std::os::fd::AsRawFd::as_raw_fd(&output), Ordering::Relaxed);
    install_signal_handlers();
    serve(input, output)
}

/// Writes the crash frame and dies of the signal (the probe signal
/// `SIGUSR1` of a timeout only reports: the parent kills the process).
#[cfg(unix)]
extern "C" fn on_signal(sig: libc::c_int) {
    let fd = PROTO_FD.load(Ordering::Relaxed);
    let t = f64::from_bits(CURRENT_T.load(Ordering::Relaxed));
    let frame = protocol::crash_frame(sig, CURRENT.load(Ordering::Relaxed), t);
    // SAFETY: write, signal and raise are async-signal-safe; the frame is on the stack.
    unsafe {
        if fd >= 0 {
            libc::write(fd, frame.as_ptr().cast(), frame.len());
        }
        if sig != libc::SIGUSR1 {
            libc::signal(sig, libc::SIG_DFL);
            libc::raise(sig);
        }
    }
}

#[cfg(unix)]
fn install_signal_handlers() {
    for sig in [
        libc::SIGSEGV,
        libc::SIGBUS,
        libc::SIGFPE,
        libc::SIGILL,
        libc::SIGABRT,
        libc::SIGUSR1,
    ] {
        // SAFETY: a zeroed sigaction with our handler; SA_ONSTACK uses the
        // alternate stack Rust sets up, so a stack overflow is reported too.
        unsafe {
            let mut action: libc::sigaction = std::mem::zeroed();
            action.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
            action.sa_flags = libc::SA_ONSTACK;
            libc::sigemptyset(&mut action.sa_mask);
            libc::sigaction(sig, &action, std::ptr::null_mut());
        }
    }
}

/// Reads one frame payload into `buf`; `Ok(false)` at a clean end of input.
fn read_frame(input: &mut impl Read, buf: &mut Vec<u8>) -> std::io::Result<bool> {
    let mut len = [0u8; 4];
    match input.read_exact(&mut len) {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::UnexpectedEof => return Ok(false),
        Err(e) => return Err(e),
    }
    let n = u32::from_le_bytes(len) as usize;
    if n > protocol::MAX_FRAME {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("a frame of {n} bytes"),
        ));
    }
    buf.resize(n, 0);
    input.read_exact(buf)?;
    Ok(true)
}

/// The host's state: the loaded FMU and its one instance.
#[derive(Default)]
struct Host {
    // Field order: the instance is freed before the library is unloaded.
    inst: Option<Instance>,
    fmu: Option<Arc<Fmu>>,
    /// Scratch buffers reused by every batch.
    vr: Vec<u32>,
    reals_in: Vec<f64>,
    ints_in: Vec<i32>,
    bools_in: Vec<bool>,
    reals: Vec<f64>,
    ints: Vec<i32>,
}

/// Serves frames from `input`, answering on `output`, until [`SHUTDOWN`] or
/// the end of `input` (the parent went away).
pub fn serve(mut input: impl Read, mut output: impl Write) -> Result<(), FmuError> {
    let io = |action: &'static str| {
        move |source| FmuError::Io {
            path: "<fmu host>".into(),
            action,
            source,
        }
    };
    let mut host = Host::default();
    let mut frame = Vec::new();
    let mut reply = Encoder::default();
    while read_frame(&mut input, &mut frame).map_err(io("cannot read a request"))? {
        reply.begin();
        let mut d = Decoder::new(&frame);
        let kind = d.u8().unwrap_or(0);
        let result = match kind {
            OPEN => host.open(&mut d),
            BATCH => host.batch(&mut d),
            SHUTDOWN => {
                running(F_FREE, None);
                host.inst = None;
                Ok(())
            }
            other => Err(Failure::Protocol(format!("unknown request kind {other}"))),
        };
        match result {
            Ok(()) => {
                reply.u8(REPLY_OK);
                reply.u32(host.reals.len() as u32);
                host.reals.iter().for_each(|&x| reply.f64(x));
                reply.u32(host.ints.len() as u32);
                host.ints.iter().for_each(|&x| reply.i32(x));
            }
            Err(Failure::Fmu(e)) => protocol::encode_error(&mut reply, &e),
            Err(Failure::Protocol(message)) => protocol::encode_error(
                &mut reply,
                &FmuError::Host {
                    path: "<fmu host>".into(),
                    program: "request".into(),
                    message,
                },
            ),
        }
        output
            .write_all(reply.finish())
            .and_then(|()| output.flush())
            .map_err(io("cannot write a reply"))?;
        if kind == SHUTDOWN {
            break;
        }
    }
    Ok(())
}

/// Why a request failed: the FMU said so, or the request was malformed.
enum Failure {
    Fmu(FmuError),
    Protocol(String),
}

impl From<FmuError> for Failure {
    fn from(e: FmuError) -> Failure {
        Failure::Fmu(e)
    }
}

impl From<String> for Failure {
    fn from(e: String) -> Failure {
        Failure::Protocol(e)
    }
}

impl Host {
    fn open(&mut self, d: &mut Decoder) -> Result<(), Failure> {
        self.reals.clear();
        self.ints.clear();
        let req = OpenRequest::decode(d)?;
        if self.inst.is_some() {
            return Err("the host already has an instance".to_string().into());
        }
        running(F_LOAD, None);
        preload(&req.fmu, &req.preload)?;
        let md_path = req.dir.join("modelDescription.xml");
        let xml = std::fs::read_to_string(&md_path).map_err(|source| FmuError::Io {
            path: md_path,
            action: "cannot read the unpacked model description",
            source,
        })?;
        let md = ModelDescription::parse(&xml, &req.fmu)?;
        let fmu = Fmu::load_unpacked(&req.fmu, md, &req.dir, &req.binary)?;
        running(F_INSTANTIATE, None);
        self.inst = Some(Instance::new(&fmu, &req.name)?);
        self.fmu = Some(fmu);
        Ok(())
    }

    fn batch(&mut self, d: &mut Decoder) -> Result<(), Failure> {
        self.reals.clear();
        self.ints.clear();
        let inst = self
            .inst
            .as_mut()
            .ok_or_else(|| "no instance: OPEN first".to_string())?;
        let n = d.u32()?;
        for _ in 0..n {
            let code = d.u8()?;
            let vrs = |d: &mut Decoder, vr: &mut Vec<u32>| -> Result<usize, String> {
                let n = d.count(4)?;
                vr.clear();
                for _ in 0..n {
                    vr.push(d.u32()?);
                }
                Ok(n)
            };
            let op = match code {
                1 => Op::SetupExperiment(d.f64()?),
                2 => Op::EnterInit,
                3 => Op::ExitInit,
                4 => Op::Reset,
                5 => {
                    let n = vrs(d, &mut self.vr)?;
                    self.reals_in.clear();
                    for _ in 0..n {
                        self.reals_in.push(d.f64()?);
                    }
                    Op::SetReal(&self.vr, &self.reals_in)
                }
                6 => {
                    let n = vrs(d, &mut self.vr)?;
                    self.ints_in.clear();
                    for _ in 0..n {
                        self.ints_in.push(d.i32()?);
                    }
                    Op::SetInteger(&self.vr, &self.ints_in)
                }
                7 => {
                    let n = vrs(d, &mut self.vr)?;
                    self.bools_in.clear();
                    for _ in 0..n {
                        self.bools_in.push(d.u8()? != 0);
                    }
                    Op::SetBoolean(&self.vr, &self.bools_in)
                }
                8 => Op::DoSteps {
                    t: d.f64()?,
                    h: d.f64()?,
                    n: d.u32()?,
                },
                9 => {
                    vrs(d, &mut self.vr)?;
                    Op::GetReal(&self.vr)
                }
                10 => {
                    vrs(d, &mut self.vr)?;
                    Op::GetInteger(&self.vr)
                }
                other => return Err(format!("unknown operation {other}").into()),
            };
            running(
                op.code(),
                match op {
                    Op::SetupExperiment(t) => Some(t),
                    _ => None,
                },
            );
            let end = match op {
                Op::DoSteps { t, h, n } => Some(t + f64::from(n) * h),
                _ => None,
            };
            op.run(inst, &mut self.reals, &mut self.ints, |t| {
                running(protocol::F_DO_STEP, Some(t))
            })?;
            // Later calls of the batch happen at the end of the step.
            if let Some(t) = end {
                CURRENT_T.store(t.to_bits(), Ordering::Relaxed);
            }
        }
        Ok(())
    }
}

impl Drop for Host {
    fn drop(&mut self) {
        running(F_FREE, None);
        self.inst = None;
    }
}
