//! `capsimo maps`: generate and save the quasi-static maps of a plant.
//! (Filled in with the map generator; see issue 5.)

/// Arguments of `capsimo maps`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Plant parameter file or study file (TOML).
    input: std::path::PathBuf,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    anyhow::bail!("`capsimo maps {}` is not available yet: the map generator is not built", args.input.display())
}
