//! Where a factory's FMU instances run: in this process, sharing one loaded
//! library, or each in an FMU host process.

use std::path::Path;
#[cfg(unix)]
use std::path::PathBuf;
use std::sync::Arc;

use crate::error::FmuError;
use crate::host::protocol::Op;
#[cfg(unix)]
use crate::loader::Unpacked;
use crate::loader::{Fmu, Instance};
use crate::md::ModelDescription;

/// Where the instances of a factory run.
pub(super) enum Backend {
    /// In this process, sharing one loaded library.
    Local(Arc<Fmu>),
    /// Each in its own FMU host process ([`crate::host`]).
    #[cfg(unix)]
    Process {
        unpacked: Box<Unpacked>,
        preload: Vec<PathBuf>,
        /// `call_timeout_s`, s.
        timeout_s: f64,
    },
}

impl Backend {
    /// The FMU file.
    pub(super) fn path(&self) -> &Path {
        match self {
            Backend::Local(fmu) => fmu.path(),
            #[cfg(unix)]
            Backend::Process { unpacked, .. } => unpacked.path(),
        }
    }

    /// The FMU's model description.
    pub(super) fn model_description(&self) -> &ModelDescription {
        match self {
            Backend::Local(fmu) => fmu.model_description(),
            #[cfg(unix)]
            Backend::Process { unpacked, .. } => unpacked.model_description(),
        }
    }

    /// A new instance (`fmi2Instantiate`; in a new host process when isolated).
    pub(super) fn instantiate(&self, name: &str) -> Result<Slave, FmuError> {
        match self {
            Backend::Local(fmu) => Instance::new(fmu, name).map(Slave::Local),
            #[cfg(unix)]
            Backend::Process {
                unpacked,
                preload,
                timeout_s,
            } => crate::host::Client::spawn(unpacked, preload, name, *timeout_s).map(Slave::Remote),
        }
    }
}

/// An instance in this process or in an FMU host.
pub(super) enum Slave {
    Local(Instance),
    #[cfg(unix)]
    Remote(crate::host::Client),
}

impl Slave {
    /// Runs `ops` in order up to the first error (one round trip to a host).
    pub(super) fn call(
        &mut self,
        ops: &[Op],
        reals: &mut Vec<f64>,
        ints: &mut Vec<i32>,
    ) -> Result<(), FmuError> {
        match self {
            Slave::Local(inst) => ops
                .iter()
                .try_for_each(|op| op.run(inst, reals, ints, |_| {})),
            #[cfg(unix)]
            Slave::Remote(client) => client.call(ops, reals, ints),
        }
    }

    /// Whether the instance runs in an FMU host.
    pub(super) fn is_remote(&self) -> bool {
        !matches!(self, Slave::Local(_))
    }
}
