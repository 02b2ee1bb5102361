use std::path::PathBuf;

use iivs::Model;

use super::CliResult;

#[derive(clap::Args)]
pub struct Args {
    /// The URDF file.
    urdf: PathBuf,
}

pub fn run(args: Args) -> CliResult {
    let model = Model::from_urdf_file(&args.urdf)?;
    super::emit(&iivs::multibody::summary(&model))?;
    Ok(())
}
