//! `gabornorm diff`: FLIP and per-pixel statistics of two images
//! ([`gabornorm::diff::diff_files`]).

use std::path::PathBuf;

use clap::Args;
use gabornorm::Result;
use gabornorm::diff::{Pixels, Tolerance, diff_files};
use gabornorm::image_io;

/// Arguments of `gabornorm diff`.
#[derive(Args, Debug, Clone)]
pub struct DiffArgs {
    /// Reference image (any PNG or JPEG; 16-bit gray keeps full precision for the statistics).
    pub a: PathBuf,
    /// Test image, same size as the reference.
    pub b: PathBuf,
    /// Write FLIP's error heat-map (magma colour map) to this PNG.
    #[arg(long, value_name = "D.png")]
    pub heatmap: Option<PathBuf>,
    /// Fail when the mean FLIP error exceeds this (over the foreground when the images
    /// share a background colour in their corners: see --all-pixels).
    #[arg(long, default_value_t = Tolerance::default().flip_mean, value_parser = crate::cli::ranges::finite, allow_negative_numbers = true)]
    pub threshold: f32,
    /// Average the FLIP error over every pixel, background included.
    #[arg(long)]
    pub all_pixels: bool,
    /// Fail when the largest per-pixel FLIP error exceeds this.
    #[arg(long, value_name = "FLIP", value_parser = crate::cli::ranges::finite, allow_negative_numbers = true)]
    pub max_flip: Option<f32>,
    /// Fail when more than this fraction of pixels have a channel differing by more than 2/255.
    #[arg(long, value_name = "FRACTION")]
    pub max_differing: Option<f64>,
}

impl DiffArgs {
    /// The tolerance these arguments ask for.
    fn tolerance(&self) -> Tolerance {
        Tolerance {
            flip_mean: self.threshold,
            pixels: if self.all_pixels {
                Pixels::All
            } else {
                Pixels::Foreground
            },
            flip_max: self.max_flip,
            differing_pixels: self.max_differing,
        }
    }
}

/// `gabornorm diff A B`: prints the report line on stdout, writes the heat-map when asked
/// (also on failure) and returns whether the report is within the tolerance; when it is
/// not, says which bound failed on stderr. Unreadable files, different sizes, invalid
/// thresholds and an unwritable heat-map path are errors (exit status 2, `main.rs`).
pub fn run(args: &DiffArgs) -> Result<bool> {
    let tolerance = args.tolerance();
    tolerance.validate()?;
    if let Some(path) = &args.heatmap {
        image_io::check_png_output(path)?;
        // The heat-map must not replace an input (the reference, typically).
        let same = |input: &PathBuf| {
            std::fs::canonicalize(input)
                .ok()
                .is_some_and(|input| std::fs::canonicalize(path).ok().as_ref() == Some(&input))
        };
        if same(&args.a) || same(&args.b) {
            return Err(gabornorm::Error::param(format!(
                "--heatmap {} is one of the compared images; name another file",
                path.display()
            )));
        }
    }
    let (report, heatmap) = diff_files(&args.a, &args.b)?;
    crate::say!("{report}");
    if let Some(path) = &args.heatmap {
        image_io::write_rgb8(path, &heatmap)?;
    }
    match report.check(&tolerance) {
        Ok(()) => Ok(true),
        Err(why) => {
            eprintln!(
                "{} differs from {}: {why}",
                args.b.display(),
                args.a.display()
            );
            Ok(false)
        }
    }
}
