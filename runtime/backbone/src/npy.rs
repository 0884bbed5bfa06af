//! Reading and writing NumPy `.npy` files of little-endian float32 in C order.
//!
//! The `features` command takes raw NCHW input tensors and writes raw model outputs in this
//! format so they can be compared against onnxruntime / PyTorch numerically. Only what
//! those tools write for `np.float32` arrays is accepted: format versions 1.0, 2.0 and 3.0,
//! `descr` `'<f4'`, `fortran_order: False`.
//!
//! ```
//! use cotrate_backbone::npy::{NpyArray, write_npy, read_npy};
//! let dir = std::env::temp_dir().join("cotrate_npy_doc");
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("a.npy");
//! let a = NpyArray { shape: vec![2, 3], data: vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0] };
//! write_npy(&path, &a).unwrap();
//! assert_eq!(read_npy(&path).unwrap(), a);
//! ```

use std::path::Path;

use crate::BackboneError;

const MAGIC: &[u8] = b"\x93NUMPY";

/// A float32 array in C (row-major) order with its shape.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// Dimensions, outermost first; empty for a scalar.
    pub shape: Vec<usize>,
    /// `shape.iter().product()` values in row-major order.
    pub data: Vec<f32>,
}

/// Reads a `.npy` file holding a little-endian float32 C-order array.
pub fn read_npy(path: &Path) -> Result<NpyArray, BackboneError> {
    let bytes = std::fs::read(path).map_err(|source| BackboneError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_npy(&bytes).map_err(|reason| BackboneError::Npy {
        path: path.to_path_buf(),
        reason,
    })
}

/// Parses the bytes of a `.npy` file; the error is a human-readable reason.
pub fn parse_npy(bytes: &[u8]) -> Result<NpyArray, String> {
    if bytes.len() < 10 || &bytes[..6] != MAGIC {
        return Err("missing \\x93NUMPY magic".into());
    }
    let major = bytes[6];
    let (header_len, header_start): (usize, usize) = match major {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 => {
            if bytes.len() < 12 {
                return Err("truncated header length".into());
            }
            (
                u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
                12,
            )
        }
        v => return Err(format!("unsupported format version {v}")),
    };
    let data_start = header_start
        .checked_add(header_len)
        .filter(|&e| e <= bytes.len())
        .ok_or_else(|| format!("header of {header_len} bytes runs past end of file"))?;
    let header = std::str::from_utf8(&bytes[header_start..data_start])
        .map_err(|_| "header is not UTF-8/ASCII".to_string())?;

    let descr = dict_value(header, "descr")?;
    let descr = descr.trim_matches(|c| c == '\'' || c == '"');
    if descr != "<f4" {
        return Err(format!(
            "dtype {descr} is not little-endian float32 ('<f4')"
        ));
    }
    let fortran = dict_value(header, "fortran_order")?;
    if fortran != "False" {
        return Err(format!(
            "fortran_order is {fortran}; only C order is supported"
        ));
    }
    let shape = parse_shape(dict_value(header, "shape")?)?;

    let count = shape
        .iter()
        .try_fold(1usize, |acc, &d| acc.checked_mul(d))
        .ok_or_else(|| "shape volume overflows".to_string())?;
    let payload = &bytes[data_start..];
    let needed = count
        .checked_mul(4)
        .ok_or_else(|| "shape volume overflows".to_string())?;
    if payload.len() != needed {
        return Err(format!(
            "shape {shape:?} needs {needed} data bytes, file has {}",
            payload.len()
        ));
    }
    let data = payload
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Ok(NpyArray { shape, data })
}

/// Writes `array` as a version 1.0 `.npy` file (what `np.save` writes for small headers).
pub fn write_npy(path: &Path, array: &NpyArray) -> Result<(), BackboneError> {
    let bytes = encode_npy(&array.shape, &array.data).map_err(|reason| BackboneError::Npy {
        path: path.to_path_buf(),
        reason,
    })?;
    std::fs::write(path, bytes).map_err(|source| BackboneError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Encodes a float32 array of `shape` as `.npy` bytes.
pub fn encode_npy(shape: &[usize], data: &[f32]) -> Result<Vec<u8>, String> {
    let count: usize = shape.iter().product();
    if count != data.len() {
        return Err(format!(
            "shape {shape:?} has {count} values, data has {}",
            data.len()
        ));
    }
    let shape_txt = match shape.len() {
        1 => format!("({},)", shape[0]),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|d| d.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let mut header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape_txt}, }}");
    // The magic, version and length take 10 bytes; the header, ending in '\n', pads the
    // whole preamble to a multiple of 64 so the data is aligned (NEP 1).
    let total = 10 + header.len() + 1;
    let pad = (64 - total % 64) % 64;
    header.extend(std::iter::repeat_n(' ', pad));
    header.push('\n');
    let header_len =
        u16::try_from(header.len()).map_err(|_| "header longer than 65535 bytes".to_string())?;
    let mut out = Vec::with_capacity(10 + header.len() + 4 * data.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&[1, 0]);
    out.extend_from_slice(&header_len.to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in data {
        out.extend_from_slice(&v.to_le_bytes());
    }
    Ok(out)
}

/// The raw text of `key`'s value in the header's Python dict literal.
fn dict_value<'h>(header: &'h str, key: &str) -> Result<&'h str, String> {
    let pat_a = format!("'{key}':");
    let pat_b = format!("\"{key}\":");
    let start = header
        .find(&pat_a)
        .map(|i| i + pat_a.len())
        .or_else(|| header.find(&pat_b).map(|i| i + pat_b.len()))
        .ok_or_else(|| format!("header has no '{key}' key"))?;
    let rest = header[start..].trim_start();
    let end = if rest.starts_with('(') {
        rest.find(')').map(|i| i + 1)
    } else {
        rest.find([',', '}'])
    }
    .ok_or_else(|| format!("unterminated value for '{key}'"))?;
    Ok(rest[..end].trim())
}

fn parse_shape(txt: &str) -> Result<Vec<usize>, String> {
    let inner = txt
        .strip_prefix('(')
        .and_then(|t| t.strip_suffix(')'))
        .ok_or_else(|| format!("shape {txt} is not a tuple"))?;
    inner
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.trim_end_matches('L')
                .parse::<usize>()
                .map_err(|_| format!("bad dimension {s:?}"))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_shapes() {
        for shape in [vec![], vec![5], vec![1, 3, 2, 2]] {
            let n: usize = shape.iter().product();
            let data: Vec<f32> = (0..n).map(|i| i as f32 * 0.5 - 1.0).collect();
            let bytes = encode_npy(&shape, &data).unwrap();
            assert_eq!(
                (10 + u16::from_le_bytes([bytes[8], bytes[9]]) as usize) % 64,
                0
            );
            let back = parse_npy(&bytes).unwrap();
            assert_eq!(back.shape, shape);
            assert_eq!(back.data, data);
        }
    }

    #[test]
    fn rejects_other_dtypes_and_truncation() {
        let mut bytes = encode_npy(&[2], &[1.0, 2.0]).unwrap();
        let mut f8 = bytes.clone();
        let at = f8.windows(3).position(|w| w == b"<f4").unwrap();
        f8[at + 2] = b'8';
        assert!(parse_npy(&f8).unwrap_err().contains("float32"));
        bytes.pop();
        assert!(parse_npy(&bytes)
            .unwrap_err()
            .contains("needs 8 data bytes"));
        assert!(parse_npy(b"not an npy file").is_err());
    }
}
