//! Unpacking an FMU archive within bounded memory, disk and time: the limits
//! below are checked on the bytes actually decompressed (not only on the sizes
//! the archive declares), so a zip bomb is refused part-way through.

use std::io::Read;
use std::path::Path;

use crate::error::FmuError;
use crate::md::ModelDescription;

/// Most entries (files and folders) an FMU archive may hold.
pub const MAX_ENTRIES: usize = 10_000;
/// Most bytes one entry may decompress to (512 MiB).
pub const MAX_ENTRY_BYTES: u64 = 512 << 20;
/// Most bytes all entries together may decompress to (1 GiB).
pub const MAX_TOTAL_BYTES: u64 = 1 << 30;
use crate::md::MAX_MODEL_DESCRIPTION_BYTES;

/// The FMI platform folder (`binaries/<folder>/` in an archive) and library
/// suffix of this build.
pub const PLATFORM: (&str, &str) = if cfg!(target_os = "windows") {
    ("win64", ".dll")
} else if cfg!(target_os = "macos") {
    ("darwin64", ".dylib")
} else if cfg!(target_pointer_width = "32") {
    ("linux32", ".so")
} else {
    ("linux64", ".so")
};

/// The limits [`unpack_with`] enforces; [`Limits::DEFAULT`] holds the
/// constants above (tests use smaller ones).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// Most entries.
    pub entries: usize,
    /// Most bytes one entry may decompress to.
    pub entry_bytes: u64,
    /// Most bytes all entries may decompress to.
    pub total_bytes: u64,
}

impl Limits {
    /// [`MAX_ENTRIES`], [`MAX_ENTRY_BYTES`], [`MAX_TOTAL_BYTES`].
    pub const DEFAULT: Limits = Limits {
        entries: MAX_ENTRIES,
        entry_bytes: MAX_ENTRY_BYTES,
        total_bytes: MAX_TOTAL_BYTES,
    };
}

/// What [`unpack`] found in an archive.
#[derive(Debug)]
pub struct Unpacked {
    /// The parsed model description.
    pub md: ModelDescription,
    /// The path inside the archive of this platform's binary (it exists).
    pub binary: String,
}

fn limit_error(path: &Path, limit: &'static str, value: u64, entry: &str) -> FmuError {
    FmuError::ArchiveLimit {
        path: path.to_path_buf(),
        limit,
        value,
        entry: entry.to_string(),
    }
}

/// Reads at most `max` bytes of `reader`; more is an [`FmuError::ArchiveLimit`].
fn read_bounded(
    reader: &mut impl Read,
    max: u64,
    path: &Path,
    limit: &'static str,
    entry: &str,
) -> Result<Vec<u8>, FmuError> {
    let mut bytes = Vec::new();
    reader
        .take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| FmuError::NotZip {
            path: path.to_path_buf(),
            message: format!("cannot read {entry}: {e}"),
        })?;
    if bytes.len() as u64 > max {
        return Err(limit_error(path, limit, max, entry));
    }
    Ok(bytes)
}

/// Opens the FMU archive at `path`, parses its `modelDescription.xml`, checks
/// that it has a binary for this platform and unpacks it into `into` (an empty
/// folder), refusing archives over [`MAX_ENTRIES`], [`MAX_ENTRY_BYTES`],
/// [`MAX_TOTAL_BYTES`] or [`MAX_MODEL_DESCRIPTION_BYTES`] and entries whose
/// names leave the folder. Loads no library.
pub fn unpack(path: &Path, into: &Path) -> Result<Unpacked, FmuError> {
    unpack_with(path, into, &Limits::DEFAULT)
}

/// [`unpack`] with other [`Limits`] (`modelDescription.xml` keeps
/// [`MAX_MODEL_DESCRIPTION_BYTES`]).
pub fn unpack_with(path: &Path, into: &Path, limits: &Limits) -> Result<Unpacked, FmuError> {
    let p = || path.to_path_buf();
    let file = std::fs::File::open(path).map_err(|source| FmuError::Io {
        path: p(),
        action: "cannot open the FMU",
        source,
    })?;
    let mut archive = zip::ZipArchive::new(file).map_err(|e| FmuError::NotZip {
        path: p(),
        message: e.to_string(),
    })?;
    if archive.len() > limits.entries {
        return Err(limit_error(path, "entries", limits.entries as u64, ""));
    }
    let xml = {
        let mut entry = archive
            .by_name("modelDescription.xml")
            .map_err(|_| FmuError::NoModelDescription { path: p() })?;
        let name = "modelDescription.xml";
        let bytes = read_bounded(
            &mut entry,
            MAX_MODEL_DESCRIPTION_BYTES,
            path,
            "bytes of modelDescription.xml",
            name,
        )?;
        String::from_utf8(bytes).map_err(|e| FmuError::ModelDescription {
            path: p(),
            message: format!("not UTF-8 text: {e}"),
        })?
    };
    let md = ModelDescription::parse(&xml, path)?;
    let (platform, suffix) = PLATFORM;
    let binary = format!("binaries/{platform}/{}{suffix}", md.model_identifier);
    if archive.index_for_name(&binary).is_none() {
        let others: Vec<&str> = archive
            .file_names()
            .filter(|n| n.starts_with("binaries/") && !n.ends_with('/'))
            .collect();
        let available = if others.is_empty() {
            ", it has no binaries".to_string()
        } else {
            format!(", it has: {}", others.join(", "))
        };
        return Err(FmuError::NoBinary {
            path: p(),
            expected: binary,
            available,
        });
    }
    extract(&mut archive, path, into, limits)?;
    Ok(Unpacked { md, binary })
}

/// Writes every entry of `archive` under `into`, counting decompressed bytes:
/// an entry is refused up front if its declared size is over the limits, and
/// part-way through if its actual bytes are.
fn extract(
    archive: &mut zip::ZipArchive<std::fs::File>,
    path: &Path,
    into: &Path,
    limits: &Limits,
) -> Result<(), FmuError> {
    let io = |action: &'static str| {
        move |source| FmuError::Io {
            path: path.to_path_buf(),
            action,
            source,
        }
    };
    let mut total: u64 = 0;
    for i in 0..archive.len() {
        let mut entry = archive.by_index(i).map_err(|e| FmuError::NotZip {
            path: path.to_path_buf(),
            message: format!("cannot unpack entry {i}: {e}"),
        })?;
        let name = entry.name().to_string();
        let Some(relative) = entry.enclosed_name() else {
            return Err(FmuError::NotZip {
                path: path.to_path_buf(),
                message: format!("entry `{name}` would be unpacked outside the FMU's folder"),
            });
        };
        let target = into.join(relative);
        if entry.is_dir() {
            std::fs::create_dir_all(&target)
                .map_err(io("cannot create a folder to unpack into"))?;
            continue;
        }
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent).map_err(io("cannot create a folder to unpack into"))?;
        }
        let room = limits.total_bytes - total;
        let (max, limit, value) = if room < limits.entry_bytes {
            (room, "bytes in total", limits.total_bytes)
        } else {
            (limits.entry_bytes, "bytes per entry", limits.entry_bytes)
        };
        if entry.size() > max {
            return Err(limit_error(path, limit, value, &name));
        }
        let mut out = std::fs::File::create(&target).map_err(io("cannot unpack a file"))?;
        let written = std::io::copy(&mut (&mut entry).take(max + 1), &mut out).map_err(|e| {
            FmuError::NotZip {
                path: path.to_path_buf(),
                message: format!("cannot unpack {name}: {e}"),
            }
        })?;
        if written > max {
            return Err(limit_error(path, limit, value, &name));
        }
        total += written;
    }
    Ok(())
}
