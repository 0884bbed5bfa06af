//! Camera images into rgb8 (paper, "Visual Traversability Estimation Model": the backbone
//! reads RGB frames): `sensor_msgs/msg/Image` in `rgb8`, `bgr8`, `rgba8`, `bgra8` or `mono8`
//! (rows of `step` bytes, padding skipped) and `sensor_msgs/msg/CompressedImage` in JPEG or
//! PNG (the `image` crate; the format is sniffed from the data's magic bytes, so both the
//! plain `jpeg` and image_transport's `rgb8; jpeg compressed bgr8` format strings work).
//!
//! The output goes into a caller buffer [`Rgb8Frame`] that is reused frame after frame: a raw
//! image of an already seen size allocates nothing; a compressed one allocates inside the
//! `image` crate's decoder (that is the cost of JPEG / PNG, kept at the edge).
//!
//! Bad input is a typed [`AdapterError`], never a panic: an encoding outside the list
//! ([`AdapterError::UnknownImageEncoding`], carrying its name for the run report's drops),
//! data shorter than `step * height` ([`AdapterError::ImageTruncated`]), a `step` shorter
//! than a row, a zero or huge size, or a compressed stream that does not decode
//! ([`AdapterError::ImageDecode`]).
//!
//! ```
//! use cotrate_adapters::image_decode::{decode_image, Rgb8Frame};
//! use cotrate_adapters::ros2_msgs::sensor_msgs::Image;
//! let msg = Image { height: 1, width: 2, encoding: "bgr8".into(), step: 6,
//!     data: vec![1, 2, 3, 4, 5, 6], ..Default::default() };
//! let mut frame = Rgb8Frame::default();
//! decode_image(&msg, &mut frame).unwrap();
//! assert_eq!((frame.width, frame.height), (2, 1));
//! assert_eq!(frame.rgb, [3, 2, 1, 6, 5, 4]);
//! ```

use crate::ros2_msgs::sensor_msgs::{CompressedImage, Image};
use crate::AdapterError;

/// Largest width or height accepted (px).
pub const MAX_IMAGE_SIDE: u32 = 8192;

/// A decoded frame: `3 * width * height` bytes, row-major RGB; the buffer is reused.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Rgb8Frame {
    pub width: usize,
    pub height: usize,
    pub rgb: Vec<u8>,
}

impl Rgb8Frame {
    /// A frame whose buffer already holds `width * height` pixels (no growth up to that).
    pub fn with_capacity(width: usize, height: usize) -> Rgb8Frame {
        Rgb8Frame {
            width: 0,
            height: 0,
            rgb: Vec::with_capacity(3 * width * height),
        }
    }

    fn set_size(&mut self, width: usize, height: usize) {
        self.width = width;
        self.height = height;
        self.rgb.resize(3 * width * height, 0);
    }
}

/// Channel order of a raw encoding: bytes per pixel and the byte offsets of R, G, B.
fn layout(encoding: &str) -> Option<(usize, [usize; 3])> {
    match encoding {
        "rgb8" => Some((3, [0, 1, 2])),
        "bgr8" => Some((3, [2, 1, 0])),
        "rgba8" => Some((4, [0, 1, 2])),
        "bgra8" => Some((4, [2, 1, 0])),
        "mono8" | "8UC1" => Some((1, [0, 0, 0])),
        _ => None,
    }
}

fn check_side(width: u32, height: u32, what: &'static str) -> Result<(), AdapterError> {
    if width == 0 || height == 0 || width > MAX_IMAGE_SIDE || height > MAX_IMAGE_SIDE {
        return Err(AdapterError::ImageDecode {
            format: what.into(),
            reason: format!("size {width} x {height} outside 1..={MAX_IMAGE_SIDE}"),
        });
    }
    Ok(())
}

/// A raw `sensor_msgs/msg/Image` into `out` (rgb8).
pub fn decode_image(msg: &Image, out: &mut Rgb8Frame) -> Result<(), AdapterError> {
    let Some((bpp, [r, g, b])) = layout(&msg.encoding) else {
        return Err(AdapterError::UnknownImageEncoding {
            encoding: msg.encoding.clone(),
        });
    };
    check_side(msg.width, msg.height, "raw image")?;
    let (w, h, step) = (msg.width as usize, msg.height as usize, msg.step as usize);
    if step < w * bpp {
        return Err(AdapterError::ImageDecode {
            format: msg.encoding.clone(),
            reason: format!("step {step} < width {w} x {bpp} bytes"),
        });
    }
    // The last row needs only its pixels, not the padding after them.
    let needed = step * (h - 1) + w * bpp;
    if msg.data.len() < needed {
        return Err(AdapterError::ImageTruncated {
            encoding: msg.encoding.clone(),
            len: msg.data.len(),
            needed,
        });
    }
    out.set_size(w, h);
    for (row, dst) in out.rgb.chunks_exact_mut(3 * w).enumerate() {
        let src = &msg.data[row * step..row * step + w * bpp];
        for (px, s) in dst.chunks_exact_mut(3).zip(src.chunks_exact(bpp)) {
            px[0] = s[r];
            px[1] = s[g];
            px[2] = s[b];
        }
    }
    Ok(())
}

/// A `sensor_msgs/msg/CompressedImage` (JPEG or PNG) into `out` (rgb8).
pub fn decode_compressed(msg: &CompressedImage, out: &mut Rgb8Frame) -> Result<(), AdapterError> {
    let format = match image::guess_format(&msg.data) {
        Ok(f @ (image::ImageFormat::Jpeg | image::ImageFormat::Png)) => f,
        Ok(_) | Err(_) => {
            let lower = msg.format.to_ascii_lowercase();
            if !(lower.contains("jpeg") || lower.contains("jpg") || lower.contains("png")) {
                return Err(AdapterError::UnknownImageEncoding {
                    encoding: msg.format.clone(),
                });
            }
            return Err(AdapterError::ImageDecode {
                format: msg.format.clone(),
                reason: "data does not start with a JPEG or PNG signature".into(),
            });
        }
    };
    let img = image::load_from_memory_with_format(&msg.data, format).map_err(|e| {
        AdapterError::ImageDecode {
            format: msg.format.clone(),
            reason: e.to_string(),
        }
    })?;
    check_side(img.width(), img.height(), "compressed image")?;
    let rgb = img.into_rgb8();
    out.set_size(rgb.width() as usize, rgb.height() as usize);
    out.rgb.copy_from_slice(rgb.as_raw());
    Ok(())
}

/// Name of the drop reason a decode error counts as in a run report (`image_<what>`; an
/// unknown encoding carries its name, so each shows up on its own line).
pub fn drop_reason(e: &AdapterError) -> String {
    match e {
        AdapterError::UnknownImageEncoding { encoding } => {
            format!("image_unknown_encoding_{encoding}")
        }
        AdapterError::ImageTruncated { .. } => "image_truncated".into(),
        AdapterError::CdrDecode { .. } => "image_bad_cdr".into(),
        _ => "image_undecodable".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(encoding: &str, w: u32, h: u32, step: u32, data: Vec<u8>) -> Image {
        Image {
            height: h,
            width: w,
            encoding: encoding.into(),
            step,
            data,
            ..Image::default()
        }
    }

    #[test]
    fn image_raw_encodings_become_rgb8_and_skip_row_padding() {
        let mut out = Rgb8Frame::with_capacity(2, 2);
        // 2 x 2 rgba8 with 2 bytes of padding per row.
        let data = vec![
            1, 2, 3, 9, 4, 5, 6, 9, 0, 0, 7, 8, 9, 9, 10, 11, 12, 9, 0, 0,
        ];
        decode_image(&raw("rgba8", 2, 2, 10, data), &mut out).unwrap();
        assert_eq!(out.rgb, [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12]);
        decode_image(&raw("mono8", 2, 1, 2, vec![7, 200]), &mut out).unwrap();
        assert_eq!((out.width, out.height), (2, 1));
        assert_eq!(out.rgb, [7, 7, 7, 200, 200, 200]);
        decode_image(&raw("bgra8", 1, 1, 4, vec![1, 2, 3, 4]), &mut out).unwrap();
        assert_eq!(out.rgb, [3, 2, 1]);
        decode_image(&raw("rgb8", 1, 1, 3, vec![1, 2, 3]), &mut out).unwrap();
        assert_eq!(out.rgb, [1, 2, 3]);
    }

    #[test]
    fn image_unknown_encoding_truncated_and_bad_step_are_typed_errors() {
        let mut out = Rgb8Frame::default();
        let e = decode_image(&raw("yuv422", 2, 2, 4, vec![0; 8]), &mut out).unwrap_err();
        assert!(
            matches!(&e, AdapterError::UnknownImageEncoding { encoding } if encoding == "yuv422")
        );
        assert_eq!(drop_reason(&e), "image_unknown_encoding_yuv422");
        let e = decode_image(&raw("rgb8", 4, 4, 12, vec![0; 40]), &mut out).unwrap_err();
        assert!(
            matches!(
                e,
                AdapterError::ImageTruncated {
                    len: 40,
                    needed: 48,
                    ..
                }
            ),
            "{e}"
        );
        assert_eq!(drop_reason(&e), "image_truncated");
        let e = decode_image(&raw("rgb8", 4, 1, 8, vec![0; 12]), &mut out).unwrap_err();
        assert!(matches!(e, AdapterError::ImageDecode { .. }), "{e}");
        let e = decode_image(&raw("rgb8", 0, 1, 0, vec![]), &mut out).unwrap_err();
        assert!(matches!(e, AdapterError::ImageDecode { .. }), "{e}");
    }

    fn encoded(format: image::ImageFormat) -> Vec<u8> {
        let img = image::RgbImage::from_fn(16, 8, |x, y| {
            image::Rgb([(x * 16) as u8, (y * 32) as u8, 128])
        });
        let mut bytes = std::io::Cursor::new(Vec::new());
        img.write_to(&mut bytes, format).unwrap();
        bytes.into_inner()
    }

    #[test]
    fn image_png_and_jpeg_decode_and_truncated_streams_fail_typed() {
        let mut out = Rgb8Frame::default();
        let png = encoded(image::ImageFormat::Png);
        let msg = CompressedImage {
            format: "png".into(),
            data: png.clone(),
            ..CompressedImage::default()
        };
        decode_compressed(&msg, &mut out).unwrap();
        assert_eq!((out.width, out.height), (16, 8));
        // Pixel (x 3, y 3).
        assert_eq!(&out.rgb[3 * (3 * 16 + 3)..][..3], [48, 96, 128]);
        let jpeg = encoded(image::ImageFormat::Jpeg);
        let msg = CompressedImage {
            format: "rgb8; jpeg compressed bgr8".into(),
            data: jpeg.clone(),
            ..CompressedImage::default()
        };
        decode_compressed(&msg, &mut out).unwrap();
        assert_eq!((out.width, out.height), (16, 8));
        // JPEG is lossy: the blue plane stays near 128.
        assert!(out
            .rgb
            .chunks_exact(3)
            .all(|p| (i32::from(p[2]) - 128).abs() < 12));
        for (format, data) in [("png", &png), ("jpeg", &jpeg)] {
            let msg = CompressedImage {
                format: format.into(),
                data: data[..data.len() / 2].to_vec(),
                ..CompressedImage::default()
            };
            let e = decode_compressed(&msg, &mut out).unwrap_err();
            assert!(
                matches!(e, AdapterError::ImageDecode { .. }),
                "{format}: {e}"
            );
        }
        let msg = CompressedImage {
            format: "tiff".into(),
            data: vec![1, 2, 3, 4],
            ..CompressedImage::default()
        };
        let e = decode_compressed(&msg, &mut out).unwrap_err();
        assert_eq!(drop_reason(&e), "image_unknown_encoding_tiff");
    }
}
