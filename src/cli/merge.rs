//! `shadecut merge`: joins crops (rendered with `--crop`, e.g. on a farm) into one EXR.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

#[derive(Args)]
pub struct MergeArgs {
    /// The crop EXRs.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// The merged EXR (a PNG preview is written beside it).
    #[arg(short, long)]
    pub output: PathBuf,
}

pub fn run(args: MergeArgs) -> ExitCode {
    // The merged image (or its PNG preview) must not overwrite a crop it is made of.
    let png = args.output.with_extension("png");
    if let Some(input) = args.inputs.iter().find(|i| super::render::same_file(i, &args.output) || super::render::same_file(i, &png)) {
        eprintln!("-o {}: the merged image would overwrite its input {}", args.output.display(), input.display());
        return ExitCode::FAILURE;
    }
    let result = shadecut::render::film::merge::merge(&args.inputs).and_then(|img| shadecut::render::film::merge::write_merged(&img, &args.output));
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}
