//! Image files: PNG output (8-bit RGB, 16-bit gray from a [`Field`]), written atomically
//! (a temporary file renamed into place; several outputs staged and committed together,
//! [`Staged`]), any decodable image as input (colour or a gray [`Field`]), the output-path
//! check every command runs before its work, and the RGB side-by-side layout.
//!
//! Temporary files carry the process id in their names, so that an interrupted process can
//! remove its own ([`remove_temporary_files_in`], which the command line calls on SIGINT and
//! SIGTERM for the folders it writes into); the library keeps no list of them.

use std::fs::{self, File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use image::codecs::png::PngEncoder;
use image::{ImageBuffer, Luma, Rgb, RgbImage};

use crate::field::Field;
use crate::{Error, Result};

/// Checks an output path before any work: the name must end in `.png` (any case), and its
/// folder must exist and take a new file (a temporary file is created there and removed).
pub fn check_png_output(path: &Path) -> Result<()> {
    check_name_and_folder(path)?;
    check_output_place(path)
}

/// Checks where any output file goes, before any work: `path` is not a folder, its folder
/// exists and takes a new file (a temporary file is created there and removed).
pub fn check_output_place(path: &Path) -> Result<()> {
    check_folder(path)?;
    let (probe, _) = create_temp_next_to(path).map_err(|e| match e {
        Error::Io { source, .. } => Error::image(
            path,
            format!("the output folder does not take new files: {source}"),
        ),
        other => other,
    })?;
    drop(probe);
    Ok(())
}

/// `path` is not a folder and its folder exists.
fn check_folder(path: &Path) -> Result<()> {
    if path.is_dir() {
        return Err(Error::image(path, "the output is an existing folder"));
    }
    let parent = path.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(dir) = parent.filter(|dir| !dir.is_dir()) {
        return Err(Error::image(
            path,
            format!("the output folder {} does not exist", dir.display()),
        ));
    }
    Ok(())
}

/// The name ends in `.png`, the path is not a folder and its folder exists.
fn check_name_and_folder(path: &Path) -> Result<()> {
    let is_png = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("png"));
    if !is_png {
        return Err(Error::image(
            path,
            "output images are PNG: the file name must end in .png",
        ));
    }
    check_folder(path)
}

/// The name of this process's `n`-th temporary file for an output named `name`: hidden, next
/// to the output, and recognizable by [`remove_temporary_files_in`].
fn temporary_name(name: &str, n: u64) -> String {
    format!(".{name}.{}.{n}.tmp", std::process::id())
}

/// Removes this process's temporary files in `dir` (outputs being written, not yet renamed
/// into place): what an interrupted write would leave behind. An application calls it on
/// SIGINT/SIGTERM for each folder it writes into. Returns how many were removed.
pub fn remove_temporary_files_in(dir: &Path) -> usize {
    let suffix_of = |name: &str| -> Option<bool> {
        let rest = name.strip_prefix('.')?.strip_suffix(".tmp")?;
        let (rest, counter) = rest.rsplit_once('.')?;
        let (_, pid) = rest.rsplit_once('.')?;
        Some(counter.bytes().all(|b| b.is_ascii_digit()) && pid == std::process::id().to_string())
    };
    let Ok(entries) = fs::read_dir(dir) else {
        return 0;
    };
    entries
        .flatten()
        .filter(|entry| entry.file_name().to_str().and_then(suffix_of) == Some(true))
        .filter(|entry| fs::remove_file(entry.path()).is_ok())
        .count()
}

/// A temporary file next to `path`, removed on drop unless it was renamed into place.
struct TempFile {
    path: PathBuf,
    keep: bool,
}

impl TempFile {
    /// Renames the file to `target` (replacing it, with the replaced file's permissions: a
    /// private 0600 output stays private); it is no longer temporary.
    fn commit(mut self, target: &Path) -> Result<()> {
        if let Ok(existing) = fs::metadata(target) {
            fs::set_permissions(&self.path, existing.permissions())
                .map_err(|e| Error::io(target, e))?;
        }
        fs::rename(&self.path, target).map_err(|e| Error::io(target, e))?;
        self.keep = true;
        Ok(())
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if !self.keep {
            let _ = fs::remove_file(&self.path);
        }
    }
}

fn create_temp_next_to(path: &Path) -> Result<(TempFile, File)> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    loop {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let tmp = dir.join(temporary_name(&name, n));
        match OpenOptions::new().write(true).create_new(true).open(&tmp) {
            Ok(f) => {
                return Ok((
                    TempFile {
                        path: tmp,
                        keep: false,
                    },
                    f,
                ));
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(Error::io(path, e)),
        }
    }
}

/// An output written to its temporary file, not yet in place: [`Staged::commit`] renames it,
/// dropping it removes it. Several outputs of one command are staged first and committed
/// together, so that a failure leaves none of them.
pub struct Staged {
    temp: TempFile,
    target: PathBuf,
}

impl Staged {
    /// Puts the file in place.
    pub fn commit(self) -> Result<()> {
        self.temp.commit(&self.target)
    }
}

/// Encodes into a temporary file next to `path` (checked to end in `.png`, in a folder that
/// exists).
fn stage(path: &Path, encode: impl FnOnce(&mut BufWriter<File>) -> Result<()>) -> Result<Staged> {
    check_name_and_folder(path)?;
    let (temp, file) = create_temp_next_to(path)?;
    let mut w = BufWriter::new(file);
    encode(&mut w)?;
    w.flush().map_err(|e| Error::io(path, e))?;
    drop(w);
    Ok(Staged {
        temp,
        target: path.to_path_buf(),
    })
}

/// Writes `bytes` to `path` atomically (a temporary file next to it renamed into place; on
/// any error `path` is untouched), for outputs that are not images (presets).
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    stage_bytes(path, bytes)?.commit()
}

/// Stages `bytes` for `path` (see [`Staged`]): several files of one output (a shader export)
/// then appear together or not at all.
pub fn stage_bytes(path: &Path, bytes: &[u8]) -> Result<Staged> {
    let (temp, mut file) = create_temp_next_to(path)?;
    file.write_all(bytes).map_err(|e| Error::io(path, e))?;
    file.flush().map_err(|e| Error::io(path, e))?;
    drop(file);
    Ok(Staged {
        temp,
        target: path.to_path_buf(),
    })
}

/// Stages an 8-bit RGB PNG (see [`Staged`]).
pub fn stage_rgb8(path: impl AsRef<Path>, img: &RgbImage) -> Result<Staged> {
    let path = path.as_ref();
    stage(path, |w| {
        img.write_with_encoder(PngEncoder::new(w))
            .map_err(|e| Error::image(path, format!("cannot encode PNG: {e}")))
    })
}

/// Writes an 8-bit RGB PNG atomically (a temporary file renamed into place; on any error
/// `path` is untouched). The path must end in `.png`.
pub fn write_rgb8(path: impl AsRef<Path>, img: &RgbImage) -> Result<()> {
    stage_rgb8(path, img)?.commit()
}

/// Writes `field` as a 16-bit grayscale PNG atomically, `[lo, hi]` mapped to black..white
/// (values outside clamped; `hi <= lo` maps `[lo, lo + 1]`). The path must end in `.png`.
pub fn write_gray16(path: impl AsRef<Path>, field: &Field, lo: f32, hi: f32) -> Result<()> {
    stage_gray16(path, field, lo, hi)?.commit()
}

/// Stages [`write_gray16`]'s file (see [`Staged`]).
pub fn stage_gray16(path: impl AsRef<Path>, field: &Field, lo: f32, hi: f32) -> Result<Staged> {
    let path = path.as_ref();
    let span = if hi > lo { hi - lo } else { 1.0 };
    let values: Vec<u16> = field
        .data
        .iter()
        .map(|&v| (((v - lo) / span).clamp(0.0, 1.0) * 65535.0).round() as u16)
        .collect();
    let (width, height) = (
        u32::try_from(field.width).map_err(|_| Error::image(path, "image too wide"))?,
        u32::try_from(field.height).map_err(|_| Error::image(path, "image too tall"))?,
    );
    let img: ImageBuffer<Luma<u16>, Vec<u16>> = ImageBuffer::from_raw(width, height, values)
        .ok_or_else(|| Error::image(path, "the field's size does not match its values"))?;
    stage(path, |w| {
        img.write_with_encoder(PngEncoder::new(w))
            .map_err(|e| Error::image(path, format!("cannot encode PNG: {e}")))
    })
}

/// Decodes any image the `image` crate reads (format guessed from the content), with errors
/// naming the file.
pub fn read_image(path: &Path) -> Result<image::DynamicImage> {
    decode_image(&read_image_bytes(path)?, path)
}

/// The bytes of the input image `path` (at most [`MAX_IMAGE_FILE_BYTES`], a regular file).
pub fn read_image_bytes(path: &Path) -> Result<Vec<u8>> {
    crate::budget::read_bounded(
        path,
        MAX_IMAGE_FILE_BYTES,
        "the size an input image may have",
        Error::image,
    )
}

/// The width and height an encoded image declares in its header (nothing decoded).
pub fn image_dimensions(bytes: &[u8], path: &Path) -> Result<(u32, u32)> {
    image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| Error::io(path, e))?
        .into_dimensions()
        .map_err(|e| Error::image(path, format!("cannot read the image header: {e}")))
}

/// The largest input image file (PSD images, LUT strips, maps, diffs) read.
pub const MAX_IMAGE_FILE_BYTES: u64 = 256 << 20;

/// Decodes image `bytes` (format guessed from the content) within the `image` crate's
/// default limits (512 MiB of decoded pixels); `path` only names the file in errors.
pub fn decode_image(bytes: &[u8], path: &Path) -> Result<image::DynamicImage> {
    image::ImageReader::new(std::io::Cursor::new(bytes))
        .with_guessed_format()
        .map_err(|e| Error::io(path, e))?
        .decode()
        .map_err(|e| Error::image(path, format!("cannot decode image: {e}")))
}

/// Reads any image the crate decodes (PNG, JPEG; 8 or 16 bits) as a field of luma in
/// [0, 1]. Colour images are converted with the Rec. 709 luma weights on the stored
/// (gamma-encoded) values; alpha is ignored. An empty image is an error.
pub fn read_gray(path: impl AsRef<Path>) -> Result<Field> {
    let path = path.as_ref();
    gray_field(&read_image(path)?, path)
}

/// A decoded image as a field of luma in [0, 1] (see [`read_gray`]).
pub fn gray_field(image: &image::DynamicImage, path: &Path) -> Result<Field> {
    let luma = image.to_luma32f();
    let (width, height) = luma.dimensions();
    Field::from_vec(width as usize, height as usize, luma.into_raw())
        .map_err(|_| Error::image(path, "the image is empty"))
}

/// `left` and `right` next to each other, separated by a `gap`-pixel column of `gap_colour`;
/// the shorter image is padded at the bottom with `gap_colour`.
pub fn side_by_side(left: &RgbImage, right: &RgbImage, gap: u32, gap_colour: Rgb<u8>) -> RgbImage {
    let width = left
        .width()
        .saturating_add(gap)
        .saturating_add(right.width());
    let height = left.height().max(right.height());
    let mut out = RgbImage::from_pixel(width, height, gap_colour);
    for (x, y, p) in left.enumerate_pixels() {
        out.put_pixel(x, y, *p);
    }
    let x0 = left.width() + gap;
    for (x, y, p) in right.enumerate_pixels() {
        if let Some(xx) = x0.checked_add(x).filter(|&xx| xx < width) {
            out.put_pixel(xx, y, *p);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp_dir(tag: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("gabornorm-io-{tag}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&d);
        fs::create_dir_all(&d).unwrap();
        d
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn rgb8_and_gray16_round_trip() {
        let dir = temp_dir("rt");
        let img = RgbImage::from_fn(7, 3, |x, y| Rgb([(x * 30) as u8, (y * 80) as u8, 200]));
        let p = dir.join("a.png");
        write_rgb8(&p, &img).unwrap();
        let back = image::open(&p).unwrap().into_rgb8();
        assert_eq!(back, img);
        // Overwriting an existing file works.
        write_rgb8(&p, &RgbImage::new(2, 2)).unwrap();
        assert_eq!(image::open(&p).unwrap().into_rgb8().dimensions(), (2, 2));

        let values: Vec<u16> = (0..12).map(|i| (i * 5957) as u16).collect();
        let field = Field::from_fn(4, 3, |x, y| 2.0 * values[y * 4 + x] as f32 / 65535.0 - 1.0);
        let p16 = dir.join("g.PNG");
        write_gray16(&p16, &field, -1.0, 1.0).unwrap();
        let back = image::open(&p16).unwrap().into_luma16();
        assert_eq!(back.into_raw(), values);
        let g = read_gray(&p16).unwrap();
        assert_eq!((g.width, g.height), (4, 3));
        for (a, b) in g.data.iter().zip(&values) {
            assert!((a - *b as f32 / 65535.0).abs() < 1e-6);
        }
        assert_eq!(g.get(0, 0), 0.0);

        // Colour input becomes luma; white stays 1.
        let white = RgbImage::from_pixel(2, 2, Rgb([255, 255, 255]));
        let pw = dir.join("w.png");
        write_rgb8(&pw, &white).unwrap();
        assert!(
            read_gray(&pw)
                .unwrap()
                .data
                .iter()
                .all(|v| (v - 1.0).abs() < 1e-6)
        );
        // Only the written files, no temporaries.
        assert_eq!(entries(&dir), vec!["a.png", "g.PNG", "w.png"]);
        fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn failed_writes_leave_nothing_behind() {
        let dir = temp_dir("fail");
        let img = RgbImage::new(4, 4);
        // Missing directory: refused before anything is created.
        let missing = dir.join("nope").join("x.png");
        let err = write_rgb8(&missing, &img).unwrap_err().to_string();
        assert!(err.contains("does not exist"), "{err}");
        assert!(!missing.exists());
        // Wrong or missing extension.
        for name in ["x.jpg", "x", "x.png.bak"] {
            let p = dir.join(name);
            let err = write_rgb8(&p, &img).unwrap_err();
            assert!(err.to_string().contains(".png"), "{err}");
            assert!(write_gray16(&p, &Field::zeros(1, 1), 0.0, 1.0).is_err());
            assert!(!p.exists());
        }
        // A field whose values do not match its size.
        let p = dir.join("g.png");
        let broken = Field {
            width: 3,
            height: 3,
            data: vec![0.0; 8],
        };
        assert!(write_gray16(&p, &broken, 0.0, 1.0).is_err());
        // An encoder error (zero-size image) removes the temporary file.
        let _ = write_rgb8(dir.join("empty.png"), &RgbImage::new(0, 0));
        let _ = write_gray16(dir.join("empty16.png"), &Field::zeros(0, 0), 0.0, 1.0);
        let left: Vec<String> = entries(&dir)
            .into_iter()
            .filter(|n| n.ends_with(".tmp"))
            .collect();
        assert!(left.is_empty(), "{left:?}");
        assert!(!p.exists());
        // Reading errors name the file.
        let err = read_gray(dir.join("missing.png")).unwrap_err().to_string();
        assert!(err.contains("missing.png"));
        fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn side_by_side_layout() {
        let a = RgbImage::from_pixel(3, 5, Rgb([255, 0, 0]));
        let b = RgbImage::from_pixel(4, 2, Rgb([0, 0, 255]));
        let g = Rgb([9, 9, 9]);
        let s = side_by_side(&a, &b, 2, g);
        assert_eq!(s.dimensions(), (9, 5));
        assert_eq!(*s.get_pixel(0, 4), Rgb([255, 0, 0]));
        assert_eq!(*s.get_pixel(3, 0), g);
        assert_eq!(*s.get_pixel(4, 0), g);
        assert_eq!(*s.get_pixel(5, 1), Rgb([0, 0, 255]));
        assert_eq!(*s.get_pixel(8, 1), Rgb([0, 0, 255]));
        assert_eq!(*s.get_pixel(8, 2), g);
        assert_eq!(side_by_side(&a, &b, 0, g).dimensions(), (7, 5));
    }
}
