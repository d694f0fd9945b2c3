//! `shadecut merge`: joins crops (rendered with `--crop`, e.g. on a farm) into one EXR.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use super::outputs::{Output, refuse_missing_folders, refuse_overwrites};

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
    let outputs = [Output::new("-o", &args.output), Output::new("the PNG preview", args.output.with_extension("png"))];
    if !args.output.extension().is_some_and(|e| e.eq_ignore_ascii_case("exr")) {
        eprintln!("-o {}: the merged image is an OpenEXR image and its name must end in .exr", args.output.display());
        return ExitCode::FAILURE;
    }
    if let Err(message) = refuse_missing_folders(&outputs).and_then(|()| refuse_overwrites(&outputs, &args.inputs)) {
        eprintln!("{message}");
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
