//! A stand-alone FMU host (what `capsimo fmu-host` runs): serves the FMU
//! host protocol on stdin/stdout. Any arguments are ignored, so that it can
//! stand in `CAPSIMO_FMU_HOST` (which is called with `fmu-host`).

use std::process::ExitCode;

fn main() -> ExitCode {
    #[cfg(unix)]
    match capsimo_fmu::host::serve_stdio() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("capsimo-fmu-host: {e}");
            ExitCode::FAILURE
        }
    }
    #[cfg(not(unix))]
    {
        eprintln!("capsimo-fmu-host: FMU host processes need a Unix system");
        ExitCode::FAILURE
    }
}
