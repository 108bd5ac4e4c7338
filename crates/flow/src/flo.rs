//! Middlebury `.flo` files: little-endian float32 magic 202021.25 ("PIEH"), int32 width,
//! int32 height, then width × height interleaved float32 (u, v), row-major.

use std::io::Write;
use std::path::Path;

use super::{FlowError, FlowField};

/// The magic number at the start of every `.flo` file.
pub const FLO_MAGIC: f32 = 202021.25;

/// Largest accepted side (px). Middlebury's own reader rejects sides ≥ 100 000 as corrupt.
pub const FLO_MAX_SIDE: i64 = 99_999;

/// Reads a `.flo` file.
pub fn read_flo(path: impl AsRef<Path>) -> Result<FlowField, FlowError> {
    let path = path.as_ref();
    let bytes = std::fs::read(path).map_err(|source| FlowError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_flo(&bytes, path)
}

/// Parses the bytes of a `.flo` file; `path` only names the source in errors.
pub fn parse_flo(bytes: &[u8], path: impl AsRef<Path>) -> Result<FlowField, FlowError> {
    let path = path.as_ref();
    let word = |i: usize| -> [u8; 4] { bytes[i..i + 4].try_into().expect("4 bytes") };
    if bytes.len() < 12 {
        if bytes.len() >= 4 && f32::from_le_bytes(word(0)) != FLO_MAGIC {
            return Err(FlowError::FloBadMagic {
                path: path.to_path_buf(),
                found: f32::from_le_bytes(word(0)),
            });
        }
        return Err(FlowError::FloTruncated {
            path: path.to_path_buf(),
            expected_bytes: 12,
            found_bytes: bytes.len() as u64,
        });
    }
    let magic = f32::from_le_bytes(word(0));
    if magic != FLO_MAGIC {
        return Err(FlowError::FloBadMagic {
            path: path.to_path_buf(),
            found: magic,
        });
    }
    let width = i32::from_le_bytes(word(4)) as i64;
    let height = i32::from_le_bytes(word(8)) as i64;
    if !(1..=FLO_MAX_SIDE).contains(&width) || !(1..=FLO_MAX_SIDE).contains(&height) {
        return Err(FlowError::FloAbsurdSize {
            path: path.to_path_buf(),
            width,
            height,
        });
    }
    let expected = 12 + 8 * (width as u64) * (height as u64);
    let found = bytes.len() as u64;
    if found < expected {
        return Err(FlowError::FloTruncated {
            path: path.to_path_buf(),
            expected_bytes: expected,
            found_bytes: found,
        });
    }
    if found > expected {
        return Err(FlowError::FloTrailingData {
            path: path.to_path_buf(),
            extra_bytes: found - expected,
        });
    }
    let data = bytes[12..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().expect("4 bytes")))
        .collect();
    FlowField::from_data(width as usize, height as usize, data)
}

/// The bytes of a `.flo` file holding `field`.
pub fn encode_flo(field: &FlowField) -> Vec<u8> {
    let mut out = Vec::with_capacity(12 + 4 * field.data().len());
    out.extend_from_slice(&FLO_MAGIC.to_le_bytes());
    out.extend_from_slice(&(field.width() as i32).to_le_bytes());
    out.extend_from_slice(&(field.height() as i32).to_le_bytes());
    for v in field.data() {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// Writes `field` as a `.flo` file (replacing any existing file).
pub fn write_flo(path: impl AsRef<Path>, field: &FlowField) -> Result<(), FlowError> {
    let path = path.as_ref();
    let w = field.width() as i64;
    let h = field.height() as i64;
    if !(1..=FLO_MAX_SIDE).contains(&w) || !(1..=FLO_MAX_SIDE).contains(&h) {
        return Err(FlowError::FloAbsurdSize {
            path: path.to_path_buf(),
            width: w,
            height: h,
        });
    }
    let io = |source| FlowError::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut file = std::fs::File::create(path).map_err(io)?;
    file.write_all(&encode_flo(field)).map_err(io)?;
    file.flush().map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> FlowField {
        FlowField::from_data(3, 2, (0..12).map(|i| i as f32 * 0.5 - 2.0).collect()).unwrap()
    }

    #[test]
    fn round_trip_in_memory_and_on_disk() {
        let f = sample();
        let bytes = encode_flo(&f);
        assert_eq!(bytes.len(), 12 + 48);
        assert_eq!(&bytes[0..4], b"PIEH");
        assert_eq!(parse_flo(&bytes, "mem").unwrap(), f);
        let path = std::env::temp_dir().join(format!("gazestab-flo-{}.flo", std::process::id()));
        write_flo(&path, &f).unwrap();
        assert_eq!(read_flo(&path).unwrap(), f);
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn bad_files_give_clear_errors() {
        let good = encode_flo(&sample());
        let mut bad = good.clone();
        bad[0] = b'X';
        let e = parse_flo(&bad, "x.flo").unwrap_err();
        assert!(matches!(e, FlowError::FloBadMagic { .. }));
        assert!(e.to_string().contains("x.flo"));
        let e = parse_flo(&good[..20], "t.flo").unwrap_err();
        assert!(
            matches!(
                e,
                FlowError::FloTruncated {
                    expected_bytes: 60,
                    found_bytes: 20,
                    ..
                }
            ),
            "{e}"
        );
        assert!(matches!(
            parse_flo(&good[..6], "t.flo"),
            Err(FlowError::FloTruncated { .. })
        ));
        let mut huge = good.clone();
        huge[4..8].copy_from_slice(&(-3i32).to_le_bytes());
        assert!(matches!(
            parse_flo(&huge, "h.flo"),
            Err(FlowError::FloAbsurdSize { width: -3, .. })
        ));
        huge[4..8].copy_from_slice(&i32::MAX.to_le_bytes());
        assert!(matches!(
            parse_flo(&huge, "h.flo"),
            Err(FlowError::FloAbsurdSize { .. })
        ));
        let mut long = good.clone();
        long.push(0);
        assert!(matches!(
            parse_flo(&long, "l.flo"),
            Err(FlowError::FloTrailingData { extra_bytes: 1, .. })
        ));
        let e = read_flo("/nonexistent/dir/f.flo").unwrap_err();
        assert!(e.to_string().contains("/nonexistent/dir/f.flo"));
    }
}
