//! CDR as ROS 2 serializes messages (and rosbag2 stores them in MCAP with message encoding
//! `cdr`): a 4-byte encapsulation header (`00 01 00 00`: plain CDR, little-endian), then the
//! fields by RustDDS's `cdr-encoding` with the serde types of [`crate::msg`], aligned from
//! the end of the header.

use byteorder::{BigEndian, LittleEndian};
use ros2_client::dds::rustdds::cdr_encoding::{from_bytes, to_writer};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// The message encoding of CDR in MCAP.
pub const MESSAGE_ENCODING: &str = "cdr";

/// The encapsulation header of little-endian plain CDR (what the recorder writes).
pub const CDR_LE: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// The encapsulation header of big-endian plain CDR (read too).
pub const CDR_BE: [u8; 4] = [0x00, 0x00, 0x00, 0x00];

/// `m` as little-endian CDR with its encapsulation header.
pub fn encode<M: Serialize>(m: &M) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(64);
    encode_into(m, &mut out)?;
    Ok(out)
}

/// Appends `m` as little-endian CDR with its encapsulation header to `out`.
pub fn encode_into<M: Serialize>(m: &M, out: &mut Vec<u8>) -> Result<(), String> {
    out.extend_from_slice(&CDR_LE);
    to_writer::<M, LittleEndian, _>(&mut *out, m).map_err(|e| format!("CDR encoding: {e}"))
}

/// A message from CDR with its encapsulation header (little- or big-endian plain CDR);
/// trailing bytes (the alignment padding some writers add) are allowed, missing ones are an
/// error.
pub fn decode<M: DeserializeOwned>(data: &[u8]) -> Result<M, String> {
    if data.len() < 4 {
        return Err(format!(
            "{} bytes, shorter than the CDR encapsulation header",
            data.len()
        ));
    }
    let (head, body) = data.split_at(4);
    let r = match [head[0], head[1]] {
        [0x00, 0x01] => from_bytes::<M, LittleEndian>(body),
        [0x00, 0x00] => from_bytes::<M, BigEndian>(body),
        _ => {
            return Err(format!(
                "encapsulation {:02x} {:02x} is not plain CDR (00 00 or 00 01)",
                head[0], head[1]
            ))
        }
    };
    r.map(|(m, _)| m)
        .map_err(|e| format!("CDR decoding ({} bytes): {e}", data.len()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{Header, Imu, StringMsg, Time};

    #[test]
    fn header_then_fields_aligned_from_the_payload() {
        let m = Imu {
            header: Header {
                stamp: Time { sec: 3, nanosec: 4 },
                frame_id: "imu".into(),
            },
            ..Imu::default()
        };
        let b = encode(&m).unwrap();
        assert_eq!(&b[..4], &CDR_LE);
        // sec, nanosec, frame_id length 4 ("imu\0"), then the quaternion's x aligned to 8
        // counted from the payload (offset 16 there, 20 in the buffer).
        assert_eq!(&b[4..8], &3i32.to_le_bytes());
        assert_eq!(&b[8..12], &4u32.to_le_bytes());
        assert_eq!(&b[12..16], &4u32.to_le_bytes());
        assert_eq!(&b[16..20], b"imu\0");
        assert_eq!(
            b.len(),
            4 + 16 + 4 * 8 + 9 * 8 + 3 * 8 + 9 * 8 + 3 * 8 + 9 * 8
        );
        assert_eq!(decode::<Imu>(&b).unwrap(), m);
    }

    #[test]
    fn big_endian_is_read_and_garbage_is_an_error() {
        let mut b = CDR_BE.to_vec();
        b.extend_from_slice(&3u32.to_be_bytes());
        b.extend_from_slice(b"ab\0");
        assert_eq!(decode::<StringMsg>(&b).unwrap().data, "ab");
        assert!(decode::<StringMsg>(&[0, 1])
            .unwrap_err()
            .contains("shorter"));
        assert!(decode::<StringMsg>(&[7, 7, 0, 0, 1, 0, 0, 0])
            .unwrap_err()
            .contains("not plain CDR"));
        // A string longer than the data.
        let mut short = CDR_LE.to_vec();
        short.extend_from_slice(&100u32.to_le_bytes());
        assert!(decode::<StringMsg>(&short).is_err());
    }
}
