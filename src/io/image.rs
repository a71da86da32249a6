//! Colour and depth images: decoding any format the `image` crate reads (grey, RGBA and 16-bit
//! converted to 8-bit RGB), 16-bit depth PNGs, and PNG writing.

use std::io::BufWriter;
use std::path::Path;

use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{DynamicImage, ImageEncoder, ImageReader, RgbImage};

use crate::error::{Error, Result};

/// A depth map: raw 16-bit values, `scale` raw units per metre (1000 for millimetres, 5000 for
/// TUM); 0 and 65535 mean "no depth".
#[derive(Debug, Clone)]
pub struct DepthImage {
    pub width: u32,
    pub height: u32,
    pub raw: Vec<u16>,
    pub scale: f32,
}

impl DepthImage {
    /// Depth in metres at (column, row), or `None` where invalid.
    #[inline]
    pub fn metres(&self, col: u32, row: u32) -> Option<f32> {
        let v = self.raw[(row * self.width + col) as usize];
        (v != 0 && v != u16::MAX).then(|| v as f32 / self.scale)
    }
}

fn decode(path: &Path) -> Result<DynamicImage> {
    let reader = ImageReader::open(path).map_err(|e| Error::io(path, e))?.with_guessed_format().map_err(|e| Error::io(path, e))?;
    if reader.format().is_none() {
        return Err(Error::image(path, "not an image in a known format"));
    }
    reader.decode().map_err(|e| Error::image(path, format!("could not decode ({e})")))
}

/// Colour images narrower or lower than this many pixels are refused: they carry no usable
/// picture, and upscaling them to the model's size would only feed it noise.
pub const MIN_IMAGE_SIDE: u32 = 32;

/// Reads a colour image of any supported format as 8-bit RGB; refuses one with a side under
/// [`MIN_IMAGE_SIDE`] pixels.
pub fn read_rgb(path: &Path) -> Result<RgbImage> {
    let img = decode(path)?;
    check_image_size(path, img.width(), img.height())?;
    Ok(img.into_rgb8())
}

/// Refuses an empty image, or one with a side under [`MIN_IMAGE_SIDE`] pixels (`name`: its file,
/// or what the caller calls it).
pub fn check_image_size(name: &Path, w: u32, h: u32) -> Result<()> {
    if w == 0 || h == 0 {
        return Err(Error::image(name, "image is empty"));
    }
    if w < MIN_IMAGE_SIDE || h < MIN_IMAGE_SIDE {
        return Err(Error::image(name, format!("{w}x{h} pixels, at least {MIN_IMAGE_SIDE} on each side are needed")));
    }
    Ok(())
}

/// An 8-bit RGB image from `w` x `h` pixels in row order (3 bytes each), with [`read_rgb`]'s
/// size checks (`name` names it in errors).
pub fn rgb_from_pixels(name: &Path, w: u32, h: u32, pixels: Vec<u8>) -> Result<RgbImage> {
    check_image_size(name, w, h)?;
    let want = w as usize * h as usize * 3;
    if pixels.len() != want {
        return Err(Error::image(name, format!("{} bytes for {w}x{h} RGB pixels, expected {want}", pixels.len())));
    }
    RgbImage::from_raw(w, h, pixels).ok_or_else(|| Error::image(name, "could not make an RGB image of the pixels"))
}

/// Reads a single-channel 16-bit depth PNG; `expected` (width, height) is checked when given.
pub fn read_depth(path: &Path, scale: f32, expected: Option<(u32, u32)>) -> Result<DepthImage> {
    let img = decode(path)?;
    let (w, h) = (img.width(), img.height());
    if let Some((ew, eh)) = expected {
        if (w, h) != (ew, eh) {
            return Err(Error::image(path, format!("depth image is {w}x{h}, expected {ew}x{eh}")));
        }
    }
    let raw = match img {
        DynamicImage::ImageLuma16(b) => b.into_raw(),
        other => return Err(Error::image(path, format!("depth must be a 16-bit single-channel PNG, found {:?}", other.color()))),
    };
    Ok(DepthImage { width: w, height: h, raw, scale })
}

/// Writes an 8-bit RGB PNG (fast compression), atomically.
pub fn write_rgb_png(path: &Path, img: &RgbImage) -> Result<()> {
    let mut bytes = Vec::new();
    PngEncoder::new_with_quality(BufWriter::new(&mut bytes), CompressionType::Fast, FilterType::Sub)
        .write_image(img.as_raw(), img.width(), img.height(), image::ExtendedColorType::Rgb8)
        .map_err(|e| Error::image(path, format!("could not encode PNG ({e})")))?;
    super::write_atomic(path, &bytes)
}

/// Writes a 16-bit grey PNG (a depth map), atomically.
pub fn write_depth_png(path: &Path, depth: &DepthImage) -> Result<()> {
    let mut bytes = Vec::new();
    let ne: Vec<u8> = depth.raw.iter().flat_map(|v| v.to_ne_bytes()).collect();
    PngEncoder::new_with_quality(BufWriter::new(&mut bytes), CompressionType::Fast, FilterType::Sub)
        .write_image(&ne, depth.width, depth.height, image::ExtendedColorType::L16)
        .map_err(|e| Error::image(path, format!("could not encode PNG ({e})")))?;
    super::write_atomic(path, &bytes)
}
