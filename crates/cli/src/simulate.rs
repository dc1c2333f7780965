//! `capsimo simulate`: a plant over a cycle with its own controller.
//! (Filled in with the reference plants; see issue 3.)

/// Arguments of `capsimo simulate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Plant parameter file (TOML), e.g. plants/compact-combined.toml.
    #[arg(long)]
    plant: std::path::PathBuf,
    /// Shipped cycle name (see `capsimo cycles`) or a CSV file.
    #[arg(long)]
    cycle: String,
}

pub fn run(args: &Args) -> anyhow::Result<()> {
    anyhow::bail!("`capsimo simulate --plant {}` is not available yet: the reference plants are not built", args.plant.display())
}
