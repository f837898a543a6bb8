//! The library's error type: every failure names the file (or parameter) and what is wrong.

use std::path::{Path, PathBuf};

/// Everything that can go wrong in gabornorm, each variant carrying enough context to print
/// one self-explanatory line.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A mesh file is malformed or uses a feature gabornorm does not support.
    #[error("{}: {reason}", path.display())]
    Mesh { path: PathBuf, reason: String },
    /// An image (PSD, LUT strip, PNG output) could not be decoded, encoded or used.
    #[error("{}: {reason}", path.display())]
    Image { path: PathBuf, reason: String },
    /// A preset file (the command line's saved look) is malformed or names an unknown option.
    #[error("{}: {reason}", path.display())]
    Preset { path: PathBuf, reason: String },
    /// A parameter is out of its valid range or inconsistent with the others.
    #[error("invalid parameter: {0}")]
    InvalidParameter(String),
    /// No usable GPU adapter, a missing capability, or a failed GPU operation.
    #[error("GPU: {0}")]
    Gpu(String),
    /// No window can be opened (no display server, or one that cannot present).
    #[error("{0}")]
    Display(String),
    /// The work asked for is over a limit (the memory budget, a buffer or storage limit);
    /// `remedies` name the settings that would bring it under, so that a front end can
    /// print them in its own terms ([`Error::describe`]).
    #[error("{}", self.describe(|r| r.describe(r.setting.name())))]
    TooLarge {
        /// The file being worked on, when known.
        path: Option<PathBuf>,
        reason: String,
        remedies: Vec<Remedy>,
    },
}

/// A setting of a run that a [`Remedy`] changes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Setting {
    /// The stationarity scale `L`, in wavelengths.
    Stationarity,
    /// The noise frequency.
    Frequency,
    /// Subdividing the mesh to edges of `L / 2`.
    Subdivision,
    /// The surface window's sample spacing, in units of `L`.
    WindowSpacing,
    /// The contrast window (surface or tangent).
    Window,
    /// The image size.
    ImageSize,
    /// The memory budget.
    MemoryBudget,
}

impl Setting {
    /// The library's name of the setting (what a [`crate::pipeline::JobSettings`] user
    /// changes).
    pub fn name(self) -> &'static str {
        match self {
            Setting::Stationarity => "the stationarity scale L",
            Setting::Frequency => "the frequency",
            Setting::Subdivision => "subdivision",
            Setting::WindowSpacing => "the window spacing",
            Setting::Window => "the window",
            Setting::ImageSize => "the image size",
            Setting::MemoryBudget => "the memory budget (GABORNORM_MEMORY_BUDGET)",
        }
    }
}

/// One way out of an [`Error::TooLarge`].
#[derive(Clone, Debug, PartialEq)]
pub struct Remedy {
    pub setting: Setting,
    pub change: Change,
}

/// What a [`Remedy`] does to its setting.
#[derive(Clone, Debug, PartialEq)]
pub enum Change {
    /// Raise it from `from` to about `to` (`unit` follows the numbers, e.g. `" L"`).
    Raise {
        from: f64,
        to: f64,
        unit: &'static str,
    },
    /// Lower it from `from` to about `to`.
    Lower {
        from: f64,
        to: f64,
        unit: &'static str,
    },
    /// Lower it (no single value fits).
    Reduce,
    /// Set it to the named value (e.g. the tangent window, or off).
    Set(&'static str),
}

impl Remedy {
    pub fn new(setting: Setting, change: Change) -> Remedy {
        Remedy { setting, change }
    }

    /// The remedy in words, with the setting spelled by `name`.
    pub fn describe(&self, name: &str) -> String {
        match &self.change {
            Change::Raise { from, to, unit } => {
                format!(
                    "raise {name} from {} to about {}{unit}",
                    number(*from),
                    number(*to)
                )
            }
            Change::Lower { from, to, unit } => {
                format!(
                    "lower {name} from {} to about {}{unit}",
                    number(*from),
                    number(*to)
                )
            }
            Change::Reduce => format!("lower {name}"),
            Change::Set(value) => format!("set {name} to {value}"),
        }
    }
}

/// A number as a user would type it: three significant digits, no trailing zeros.
fn number(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let digits = (2 - x.abs().log10().floor() as i32).max(0) as usize;
    let text = format!("{x:.digits$}");
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text
    }
}

impl Error {
    /// A mesh error for `path` with a human-readable `reason`.
    pub fn mesh(path: &Path, reason: impl Into<String>) -> Self {
        Error::Mesh {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }

    /// An image error for `path` with a human-readable `reason`.
    pub fn image(path: &Path, reason: impl Into<String>) -> Self {
        Error::Image {
            path: path.to_path_buf(),
            reason: reason.into(),
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    }

    /// An invalid-parameter error.
    pub fn param(reason: impl Into<String>) -> Self {
        Error::InvalidParameter(reason.into())
    }

    /// An over-a-limit error with the ways out.
    pub fn too_large(reason: impl Into<String>, remedies: Vec<Remedy>) -> Self {
        Error::TooLarge {
            path: None,
            reason: reason.into(),
            remedies,
        }
    }

    /// The error about `path`: parameter and limit errors raised while working on a file
    /// gain its name (I/O, mesh and image errors name their own file already).
    pub fn in_file(self, path: &Path) -> Self {
        match self {
            Error::InvalidParameter(reason) => Error::mesh(path, reason),
            Error::TooLarge {
                path: None,
                reason,
                remedies,
            } => Error::TooLarge {
                path: Some(path.to_path_buf()),
                reason,
                remedies,
            },
            other => other,
        }
    }

    /// The message with each remedy put in words by `remedy` (a CLI names its options);
    /// for other variants, the usual message.
    pub fn describe(&self, remedy: impl Fn(&Remedy) -> String) -> String {
        let Error::TooLarge {
            path,
            reason,
            remedies,
        } = self
        else {
            return self.to_string();
        };
        let mut text = match path {
            Some(path) => format!("{}: {reason}", path.display()),
            None => reason.clone(),
        };
        let ways: Vec<String> = remedies.iter().map(remedy).collect();
        if let Some((last, first)) = ways.split_last() {
            text += ": ";
            if !first.is_empty() {
                text += &first.join(", ");
                text += ", or ";
            }
            text += last;
        }
        text
    }
}

/// Result alias used across the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;
