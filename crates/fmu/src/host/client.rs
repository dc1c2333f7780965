//! The parent's side of an FMU host: start the process, send batches, turn a
//! dead or hung host into a typed error (and reap it).

use std::io::Read;
use std::os::fd::{AsRawFd, OwnedFd};
use std::os::unix::net::UnixStream;
use std::os::unix::process::ExitStatusExt;
use std::path::PathBuf;
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use super::protocol::{
    self, BATCH, CRASH, Decoder, Encoder, F_INSTANTIATE, Op, OpenRequest, REPLY_ERR, REPLY_OK,
    SHUTDOWN,
};
use super::{host_command, signal_name};
use crate::error::{FmuError, HostExit};
use crate::loader::Unpacked;

/// How long a host that died or was told to shut down may take to exit
/// before it is killed.
const EXIT_GRACE: Duration = Duration::from_secs(2);
/// How long a hung host may take to report what it is running.
const PROBE_WAIT: Duration = Duration::from_millis(300);

/// What a crash frame said: signal, function code, time (s).
type Crash = (i32, u8, Option<f64>);

/// How reading a reply ended, other than with a reply.
enum End {
    /// The host closed its end (it died, or exited).
    Closed,
    /// No reply within `call_timeout_s`.
    Timeout,
}

/// One FMU instance in its own host process. Dropping it shuts the host
/// down (and reaps it).
pub struct Client {
    child: Child,
    sock: UnixStream,
    fmu: PathBuf,
    program: String,
    timeout: Duration,
    timeout_s: f64,
    enc: Encoder,
    /// Bytes read and not yet consumed.
    rbuf: Vec<u8>,
    /// The payload of the last frame read.
    frame: Vec<u8>,
    /// The host has died or was killed (no more requests).
    dead: bool,
}

impl std::fmt::Debug for Client {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Client")
            .field("pid", &self.child.id())
            .field("fmu", &self.fmu)
            .finish_non_exhaustive()
    }
}

impl Client {
    /// Starts a host for the FMU unpacked in `unpacked`, has it load the
    /// library (after the `preload` ones) and instantiate `name`. Every call
    /// may take at most `timeout_s` s.
    pub fn spawn(
        unpacked: &Unpacked,
        preload: &[PathBuf],
        name: &str,
        timeout_s: f64,
    ) -> Result<Client, FmuError> {
        let fmu = unpacked.path().to_path_buf();
        let host_error = |program: String, message: String| FmuError::Host {
            path: fmu.clone(),
            program,
            message,
        };
        let command = host_command().map_err(|m| host_error("(none)".into(), m))?;
        let program = command.to_string();
        let io = |what: &'static str| {
            let program = program.clone();
            move |e: std::io::Error| host_error(program, format!("{what}: {e}"))
        };
        let (ours, theirs) = UnixStream::pair().map_err(io("cannot create a socket pair"))?;
        let theirs_out = theirs
            .try_clone()
            .map_err(io("cannot create a socket pair"))?;
        let child = Command::new(&command.program)
            .args(&command.args)
            .stdin(Stdio::from(OwnedFd::from(theirs)))
            .stdout(Stdio::from(OwnedFd::from(theirs_out)))
            .stderr(Stdio::inherit())
            .spawn()
            .map_err(io("cannot start"))?;
        let timeout = Duration::from_secs_f64(timeout_s);
        let mut client = Client {
            child,
            sock: ours,
            fmu: fmu.clone(),
            program: program.clone(),
            timeout,
            timeout_s,
            enc: Encoder::default(),
            rbuf: Vec::new(),
            frame: Vec::new(),
            dead: false,
        };
        client
            .sock
            .set_read_timeout(Some(timeout))
            .map_err(io("cannot set the timeout"))?;
        #[cfg(any(target_os = "macos", target_os = "ios", target_os = "freebsd"))]
        // SAFETY: setting an int socket option on our own socket.
        unsafe {
            // No SIGPIPE when writing to a dead host (Linux uses MSG_NOSIGNAL).
            let on: libc::c_int = 1;
            libc::setsockopt(
                client.sock.as_raw_fd(),
                libc::SOL_SOCKET,
                libc::SO_NOSIGPIPE,
                (&on as *const libc::c_int).cast(),
                std::mem::size_of::<libc::c_int>() as libc::socklen_t,
            );
        }
        client.enc.begin();
        OpenRequest {
            fmu: fmu.clone(),
            dir: unpacked.dir().to_path_buf(),
            binary: unpacked.binary().to_string(),
            name: name.to_string(),
            preload: preload.to_vec(),
        }
        .encode(&mut client.enc);
        match client.request((F_INSTANTIATE, None)) {
            Ok(()) => Ok(client),
            Err(FmuError::HostDied {
                how: HostExit::Exited { code },
                ..
            }) => Err(host_error(
                program,
                format!("exited with status {code} before it answered (is it an FMU host?)"),
            )),
            Err(e) => Err(e),
        }
    }

    /// The host's process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Runs `ops` in the host, in order up to the first error, in one round
    /// trip; what `Get` ops read is appended to `reals` and `ints`.
    pub fn call(
        &mut self,
        ops: &[Op],
        reals: &mut Vec<f64>,
        ints: &mut Vec<i32>,
    ) -> Result<(), FmuError> {
        self.enc.begin();
        self.enc.u8(BATCH);
        self.enc.u32(ops.len() as u32);
        ops.iter().for_each(|op| op.encode(&mut self.enc));
        // Named if the host cannot say what it was running: the step, else the first call.
        let fallback = ops
            .iter()
            .find_map(|op| match op {
                Op::DoSteps { t, .. } => Some((op.code(), Some(*t))),
                _ => None,
            })
            .or_else(|| ops.first().map(|op| (op.code(), None)))
            .unwrap_or((protocol::F_FREE, None));
        self.request(fallback)?;
        let mut d = Decoder::new(&self.frame[1..]);
        let parsed: Result<(), String> = (|| {
            let n = d.count(8)?;
            for _ in 0..n {
                reals.push(d.f64()?);
            }
            let n = d.count(4)?;
            for _ in 0..n {
                ints.push(d.i32()?);
            }
            Ok(())
        })();
        parsed.map_err(|m| self.protocol_error(m))
    }

    fn protocol_error(&mut self, message: String) -> FmuError {
        self.kill();
        FmuError::Host {
            path: self.fmu.clone(),
            program: self.program.clone(),
            message: format!("broken reply: {message}"),
        }
    }

    /// Sends the frame in `enc` and waits for its reply (in `frame`): `Ok`
    /// for [`REPLY_OK`], the decoded error for [`REPLY_ERR`].
    fn request(&mut self, fallback: (u8, Option<f64>)) -> Result<(), FmuError> {
        if self.dead {
            return Err(FmuError::Host {
                path: self.fmu.clone(),
                program: self.program.clone(),
                message: "the host process has already ended".into(),
            });
        }
        if self.send().is_err() {
            return Err(self.died(None, fallback));
        }
        let deadline = Instant::now() + self.timeout;
        let mut crash = None;
        loop {
            match self.next_frame(deadline) {
                Ok(CRASH) => crash = self.crash_of_frame().or(crash),
                Ok(REPLY_OK) if crash.is_none() => return Ok(()),
                Ok(REPLY_ERR) if crash.is_none() => {
                    let mut d = Decoder::new(&self.frame[1..]);
                    return match protocol::decode_error(&mut d, &self.fmu, &self.program) {
                        Ok(e) => Err(e),
                        Err(m) => Err(self.protocol_error(m)),
                    };
                }
                Ok(kind) if crash.is_none() => {
                    return Err(self.protocol_error(format!("unknown reply kind {kind}")));
                }
                // A reply after a crash report: the process is dying anyway.
                Ok(_) => {}
                Err(End::Closed) => return Err(self.died(crash, fallback)),
                Err(End::Timeout) if crash.is_some() => return Err(self.died(crash, fallback)),
                Err(End::Timeout) => return Err(self.timed_out(fallback)),
            }
        }
    }

    /// Writes all of `enc` without risking `SIGPIPE` on a dead host.
    fn send(&mut self) -> std::io::Result<()> {
        let buf = self.enc.finish();
        let mut sent = 0;
        while sent < buf.len() {
            // SAFETY: the pointer and length describe the unsent rest of `buf`.
            let n = unsafe {
                libc::send(
                    self.sock.as_raw_fd(),
                    buf[sent..].as_ptr().cast(),
                    buf.len() - sent,
                    SEND_FLAGS,
                )
            };
            if n < 0 {
                let e = std::io::Error::last_os_error();
                if e.kind() == std::io::ErrorKind::Interrupted {
                    continue;
                }
                return Err(e);
            }
            sent += n as usize;
        }
        Ok(())
    }

    /// Reads the next frame into `frame`, returning its kind byte.
    fn next_frame(&mut self, deadline: Instant) -> Result<u8, End> {
        loop {
            if self.rbuf.len() >= 4 {
                let n = u32::from_le_bytes([self.rbuf[0], self.rbuf[1], self.rbuf[2], self.rbuf[3]])
                    as usize;
                if n == 0 || n > protocol::MAX_FRAME {
                    return Err(End::Closed);
                }
                if self.rbuf.len() >= 4 + n {
                    self.frame.clear();
                    self.frame.extend_from_slice(&self.rbuf[4..4 + n]);
                    self.rbuf.drain(..4 + n);
                    return Ok(self.frame[0]);
                }
            }
            let mut chunk = [0u8; 4096];
            match (&self.sock).read(&mut chunk) {
                Ok(0) => return Err(End::Closed),
                Ok(n) => self.rbuf.extend_from_slice(&chunk[..n]),
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e)
                    if matches!(
                        e.kind(),
                        std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                    ) =>
                {
                    return Err(End::Timeout);
                }
                Err(_) => return Err(End::Closed),
            }
            if Instant::now() > deadline {
                return Err(End::Timeout);
            }
        }
    }

    fn crash_of_frame(&self) -> Option<Crash> {
        let mut d = Decoder::new(self.frame.get(1..)?);
        let signal = d.i32().ok()?;
        let function = d.u8().ok()?;
        let t = d.f64().ok()?;
        Some((signal, function, t.is_finite().then_some(t)))
    }

    /// Waits for (and reaps) a host that is ending, killing it after
    /// [`EXIT_GRACE`].
    fn reap(&mut self) -> Option<ExitStatus> {
        let start = Instant::now();
        loop {
            match self.child.try_wait() {
                Ok(Some(status)) => return Some(status),
                Ok(None) if start.elapsed() < EXIT_GRACE => {
                    std::thread::sleep(Duration::from_millis(1));
                }
                _ => {
                    let _ = self.child.kill();
                    return self.child.wait().ok();
                }
            }
        }
    }

    fn kill(&mut self) {
        if !self.dead {
            self.dead = true;
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }

    /// The error of a host that ended during a request.
    fn died(&mut self, crash: Option<Crash>, fallback: (u8, Option<f64>)) -> FmuError {
        self.dead = true;
        let how = match self.reap() {
            Some(status) => match (status.signal(), status.code()) {
                (Some(number), _) => HostExit::Signal {
                    number,
                    name: signal_name(number),
                },
                (None, Some(code)) => HostExit::Exited { code },
                _ => HostExit::Unknown,
            },
            None => HostExit::Unknown,
        };
        let (function, t_s) = named(crash, fallback);
        FmuError::HostDied {
            path: self.fmu.clone(),
            function,
            t_s,
            how,
        }
    }

    /// Asks a hung host what it is running (`SIGUSR1`), then kills it.
    fn timed_out(&mut self, fallback: (u8, Option<f64>)) -> FmuError {
        // SAFETY: signalling our own child, which has not been reaped yet.
        unsafe {
            libc::kill(self.child.id() as libc::pid_t, libc::SIGUSR1);
        }
        let deadline = Instant::now() + PROBE_WAIT;
        let _ = self.sock.set_read_timeout(Some(PROBE_WAIT));
        let mut crash = None;
        while crash.is_none() {
            match self.next_frame(deadline) {
                Ok(CRASH) => crash = self.crash_of_frame(),
                Ok(_) => {}
                Err(_) => break,
            }
        }
        self.kill();
        let (function, t_s) = named(crash, fallback);
        FmuError::HostTimeout {
            path: self.fmu.clone(),
            function,
            t_s,
            timeout_s: self.timeout_s,
        }
    }
}

/// The function and time a crash frame names, else the fallback's.
fn named(crash: Option<Crash>, fallback: (u8, Option<f64>)) -> (&'static str, Option<f64>) {
    match crash {
        Some((_, function, t)) => (protocol::function_name(function), t.or(fallback.1)),
        None => (protocol::function_name(fallback.0), fallback.1),
    }
}

#[cfg(any(target_os = "linux", target_os = "android"))]
const SEND_FLAGS: libc::c_int = libc::MSG_NOSIGNAL;
#[cfg(not(any(target_os = "linux", target_os = "android")))]
const SEND_FLAGS: libc::c_int = 0;

impl Drop for Client {
    /// Asks the host to free its instance and exit; kills it if it does not
    /// within [`EXIT_GRACE`]. Either way the process is reaped.
    fn drop(&mut self) {
        if self.dead {
            return;
        }
        self.dead = true;
        self.enc.begin();
        self.enc.u8(SHUTDOWN);
        if self.send().is_err() {
            let _ = self.child.kill();
        }
        let _ = self.sock.shutdown(std::net::Shutdown::Write);
        let _ = self.reap();
    }
}
