//! `shadecut compare IMAGE.exr REFERENCE.exr`: error metrics of one render against another.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use shadecut::render::film::exr::read;
use shadecut::render::film::metrics::compare;

#[derive(Args)]
pub struct CompareArgs {
    pub image: PathBuf,
    pub reference: PathBuf,
    /// Relative error above which a pixel counts as off.
    #[arg(long, default_value_t = 0.02)]
    pub threshold: f64,
    /// Reference luminance below which a pixel's relative error is not taken.
    #[arg(long, default_value_t = 1e-3)]
    pub floor: f32,
}

pub fn run(args: CompareArgs) -> ExitCode {
    let result = (|| -> Result<String, String> {
        super::check_metric_flags(args.threshold, args.floor)?;
        let a = read(&args.image).map_err(|e| e.to_string())?;
        let b = read(&args.reference).map_err(|e| e.to_string())?;
        if (a.window.width(), a.window.height()) != (b.window.width(), b.window.height()) {
            return Err(format!("{} is {}x{} but {} is {}x{}", args.image.display(), a.window.width(), a.window.height(), args.reference.display(), b.window.width(), b.window.height()));
        }
        // Crops are compared pixel for pixel only where they cover the same pixels.
        if a.window != b.window || (a.width, a.height) != (b.width, b.height) {
            let w = |i: &shadecut::render::film::exr::ExrImage| format!("pixels {},{} to {},{} of {}x{}", i.window.x0, i.window.y0, i.window.x1, i.window.y1, i.width, i.height);
            return Err(format!("{} covers {} but {} covers {}: compare images of the same data window", args.image.display(), w(&a), args.reference.display(), w(&b)));
        }
        let (ra, rb) = (a.rgb().ok_or("the image has no R, G, B channels")?, b.rgb().ok_or("the reference has no R, G, B channels")?);
        let e = compare(&ra, &rb, args.threshold, args.floor);
        // Against an all-black reference the relative figures compared nothing: they used to
        // print as 0 (and the mean difference as a 957-character number), exit 0.
        if e.pixels_counted == 0 {
            return Err(format!(
                "{}: no pixel of the reference has a luminance above --floor {} (of {} pixels), so no relative error could be taken (rmse {:.6}); give a lower --floor, or compare against a reference that is not black",
                args.reference.display(),
                args.floor,
                rb.len(),
                e.rmse
            ));
        }
        // A channel whose reference mean is 0 has no relative mean difference.
        let zero = [0, 1, 2].map(|c| rb.iter().all(|p| p[c] == 0.0));
        let difference = |c: usize| if zero[c] { "n/a".to_string() } else { format!("{:+.4}%", 100.0 * e.mean_difference[c]) };
        let note = if zero.contains(&true) { " (n/a: the reference's mean is 0)" } else { "" };
        Ok(format!(
            "rmse {:.6}\nmean relative error {:.6}\npixels above {} relative error {:.4}%\nmean difference R {} G {} B {}{note}\npixels counted {}",
            e.rmse,
            e.mean_relative,
            args.threshold,
            100.0 * e.fraction_above,
            difference(0),
            difference(1),
            difference(2),
            e.pixels_counted
        ))
    })();
    match result {
        Ok(s) => {
            println!("{s}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{e}");
            ExitCode::FAILURE
        }
    }
}
