//! CDR payloads as ROS 2 stores them in bags: a 4-byte encapsulation header
//! (`00 01 00 00` little endian, `00 00 00 00` big endian) and the body.
//!
//! Owns decoding any serde message struct from such a payload (the byte order
//! comes from header byte 1; the cdr-encoding crate does not read the header,
//! so it is stripped here) and encoding one, always little endian with the
//! header. Does not know any message type.
//!
//! Memory: decoding allocates for bytes present only. Every string and sequence
//! length is checked against the bytes left before anything is taken, and a
//! sequence grows as its elements decode (its length field reserves nothing), so a
//! payload claiming 2³² elements fails at its end. A decoded value takes at most
//! ≈ 12× its payload (the worst case: a sequence of empty strings, 4 bytes each on
//! the wire, 24 in memory, doubled by the vector's growth).

use byteorder::{BigEndian, LittleEndian};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// Length of the encapsulation header in front of every CDR body.
pub const ENCAPSULATION_HEADER_LEN: usize = 4;

/// Header of a little-endian plain CDR payload (`CDR_LE`), the one ROS 2 writes.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Header of a big-endian plain CDR payload (`CDR_BE`).
pub const CDR_BE_HEADER: [u8; 4] = [0x00, 0x00, 0x00, 0x00];

/// Byte order named by an encapsulation header.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ByteOrder {
    /// `CDR_LE` (`00 01`).
    LittleEndian,
    /// `CDR_BE` (`00 00`).
    BigEndian,
}

/// What went wrong with a CDR payload.
#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    /// Fewer bytes than the 4-byte encapsulation header.
    #[error("CDR payload too short: {len} bytes, need at least 4 for the encapsulation header")]
    TooShort {
        /// Length of the payload in bytes.
        len: usize,
    },
    /// The first two header bytes name no plain CDR encapsulation.
    #[error(
        "unknown CDR encapsulation {:02x} {:02x} (expected 00 01 little endian or 00 00 big endian)",
        bytes[0],
        bytes[1]
    )]
    UnknownEncapsulation {
        /// The first two bytes of the payload.
        bytes: [u8; 2],
    },
    /// The body did not decode as the requested type.
    #[error("CDR body does not decode as {type_name}: {source}")]
    Decode {
        /// Rust type that was requested.
        type_name: &'static str,
        /// Error from the CDR deserializer.
        #[source]
        source: cdr_encoding::Error,
    },
    /// The value could not be encoded.
    #[error("cannot encode {type_name} as CDR: {source}")]
    Encode {
        /// Rust type that was given.
        type_name: &'static str,
        /// Error from the CDR serializer.
        #[source]
        source: cdr_encoding::Error,
    },
}

/// Reads the encapsulation header and returns the byte order and the body.
pub fn split_header(payload: &[u8]) -> Result<(ByteOrder, &[u8]), CdrError> {
    if payload.len() < ENCAPSULATION_HEADER_LEN {
        return Err(CdrError::TooShort { len: payload.len() });
    }
    let order = match (payload[0], payload[1]) {
        (0x00, 0x01) => ByteOrder::LittleEndian,
        (0x00, 0x00) => ByteOrder::BigEndian,
        (a, b) => return Err(CdrError::UnknownEncapsulation { bytes: [a, b] }),
    };
    Ok((order, &payload[ENCAPSULATION_HEADER_LEN..]))
}

/// Decodes a CDR payload (header + body) as `T`.
///
/// Trailing bytes after the value are accepted (ROS 2 pads bodies to 4 bytes).
pub fn decode<T: DeserializeOwned>(payload: &[u8]) -> Result<T, CdrError> {
    let (order, body) = split_header(payload)?;
    let decoded = match order {
        ByteOrder::LittleEndian => cdr_encoding::from_bytes::<T, LittleEndian>(body),
        ByteOrder::BigEndian => cdr_encoding::from_bytes::<T, BigEndian>(body),
    };
    decoded
        .map(|(value, _consumed)| value)
        .map_err(|source| CdrError::Decode {
            type_name: std::any::type_name::<T>(),
            source,
        })
}

/// Encodes `value` as a little-endian CDR payload with its header.
pub fn encode<T: Serialize>(value: &T) -> Result<Vec<u8>, CdrError> {
    encode_with(value, ByteOrder::LittleEndian)
}

/// Encodes `value` with the given byte order and the matching header.
/// Bags from ROS 2 are little endian; big endian exists for tests and odd
/// publishers.
pub fn encode_with<T: Serialize>(value: &T, order: ByteOrder) -> Result<Vec<u8>, CdrError> {
    let body = match order {
        ByteOrder::LittleEndian => cdr_encoding::to_vec::<T, LittleEndian>(value),
        ByteOrder::BigEndian => cdr_encoding::to_vec::<T, BigEndian>(value),
    }
    .map_err(|source| CdrError::Encode {
        type_name: std::any::type_name::<T>(),
        source,
    })?;
    let header = match order {
        ByteOrder::LittleEndian => CDR_LE_HEADER,
        ByteOrder::BigEndian => CDR_BE_HEADER,
    };
    let mut payload = Vec::with_capacity(ENCAPSULATION_HEADER_LEN + body.len());
    payload.extend_from_slice(&header);
    payload.extend_from_slice(&body);
    Ok(payload)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Float64 {
        data: f64,
    }

    #[derive(Debug, PartialEq, Serialize, Deserialize)]
    struct Named {
        level: u8,
        name: String,
        values: Vec<f64>,
    }

    #[test]
    fn little_endian_float64_layout() {
        let payload = encode(&Float64 { data: 1.5 }).unwrap();
        assert_eq!(payload.len(), 12);
        assert_eq!(&payload[..4], &CDR_LE_HEADER);
        assert_eq!(&payload[4..], &1.5f64.to_le_bytes());
        assert_eq!(decode::<Float64>(&payload).unwrap(), Float64 { data: 1.5 });
    }

    #[test]
    fn big_endian_decodes_by_header() {
        let mut payload = CDR_BE_HEADER.to_vec();
        payload.extend_from_slice(&(-2.25f64).to_be_bytes());
        assert_eq!(decode::<Float64>(&payload).unwrap().data, -2.25);
        let value = Named {
            level: 2,
            name: "input_shaft".into(),
            values: vec![1.0, -3.5],
        };
        let be = encode_with(&value, ByteOrder::BigEndian).unwrap();
        assert_eq!(&be[..4], &CDR_BE_HEADER);
        // string length 12 (11 chars + NUL) big endian, after the u8 and 3 padding bytes
        assert_eq!(&be[4 + 4..4 + 8], &[0, 0, 0, 12]);
        assert_eq!(decode::<Named>(&be).unwrap(), value);
        let le = encode(&value).unwrap();
        assert_eq!(&le[4 + 4..4 + 8], &[12, 0, 0, 0]);
        assert_eq!(decode::<Named>(&le).unwrap(), value);
    }

    #[test]
    fn errors_say_what_failed() {
        let short = decode::<Float64>(&[0, 1]).unwrap_err();
        assert!(matches!(short, CdrError::TooShort { len: 2 }));
        assert!(short.to_string().contains("too short"));

        let unknown = decode::<Float64>(&[0, 7, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8]).unwrap_err();
        assert!(matches!(
            unknown,
            CdrError::UnknownEncapsulation { bytes: [0, 7] }
        ));

        let body = decode::<Float64>(&[0, 1, 0, 0, 1, 2, 3]).unwrap_err();
        assert!(matches!(body, CdrError::Decode { .. }));
        assert!(body.to_string().contains("Float64"), "{body}");
    }
}
