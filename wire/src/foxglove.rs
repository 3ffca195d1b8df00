//! The Foxglove well-known schemas used by the log (`foxglove.RawImage`,
//! `foxglove.CompressedImage`, `foxglove.Log`), as hand-written `prost::Message` derives
//! with the tags of `proto/foxglove/*.proto`, and their `FileDescriptorSet`s (the MCAP
//! schema data) generated once with `protoc` (see `proto/README.md`).
//!
//! Hand-written rather than `prost-build` or the `foxglove` crate: three small messages,
//! no build script, no protoc at build time, ~0 extra crates.

/// Serialized `FileDescriptorSet` of `foxglove/RawImage.proto`.
pub const RAW_IMAGE_FDS: &[u8] = include_bytes!("../proto/foxglove/RawImage.fds");
/// Serialized `FileDescriptorSet` of `foxglove/CompressedImage.proto`.
pub const COMPRESSED_IMAGE_FDS: &[u8] = include_bytes!("../proto/foxglove/CompressedImage.fds");
/// Serialized `FileDescriptorSet` of `foxglove/Log.proto`.
pub const LOG_FDS: &[u8] = include_bytes!("../proto/foxglove/Log.fds");

/// `google.protobuf.Timestamp`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Timestamp {
    /// Seconds since the epoch.
    #[prost(int64, tag = "1")]
    pub seconds: i64,
    /// Nanoseconds, 0..1e9.
    #[prost(int32, tag = "2")]
    pub nanos: i32,
}

impl Timestamp {
    /// From nanoseconds.
    pub fn from_ns(ns: u64) -> Self {
        Self {
            seconds: (ns / 1_000_000_000) as i64,
            nanos: (ns % 1_000_000_000) as i32,
        }
    }
}

/// `foxglove.RawImage`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct RawImage {
    /// Timestamp of image.
    #[prost(message, optional, tag = "1")]
    pub timestamp: Option<Timestamp>,
    /// Frame of reference.
    #[prost(string, tag = "7")]
    pub frame_id: String,
    /// Image width.
    #[prost(fixed32, tag = "2")]
    pub width: u32,
    /// Image height.
    #[prost(fixed32, tag = "3")]
    pub height: u32,
    /// Encoding of the raw image data (`32FC1`, `mono16`).
    #[prost(string, tag = "4")]
    pub encoding: String,
    /// Byte length of a single row.
    #[prost(fixed32, tag = "5")]
    pub step: u32,
    /// Raw image data.
    #[prost(bytes = "vec", tag = "6")]
    pub data: Vec<u8>,
}

/// `foxglove.CompressedImage`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct CompressedImage {
    /// Timestamp of image.
    #[prost(message, optional, tag = "1")]
    pub timestamp: Option<Timestamp>,
    /// Frame of reference.
    #[prost(string, tag = "4")]
    pub frame_id: String,
    /// Compressed image data.
    #[prost(bytes = "vec", tag = "2")]
    pub data: Vec<u8>,
    /// Image format (`png`).
    #[prost(string, tag = "3")]
    pub format: String,
}

/// `foxglove.Log`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Log {
    /// Timestamp of log message.
    #[prost(message, optional, tag = "1")]
    pub timestamp: Option<Timestamp>,
    /// Log level (`foxglove.Log.Level`: 1 debug, 2 info, 3 warning, 4 error, 5 fatal).
    #[prost(int32, tag = "2")]
    pub level: i32,
    /// Log message.
    #[prost(string, tag = "3")]
    pub message: String,
    /// Process or node name.
    #[prost(string, tag = "4")]
    pub name: String,
    /// Filename.
    #[prost(string, tag = "5")]
    pub file: String,
    /// Line number in the file.
    #[prost(fixed32, tag = "6")]
    pub line: u32,
}

#[cfg(test)]
mod tests {
    use super::*;
    use prost::Message;

    #[test]
    fn raw_image_wire_format() {
        let m = RawImage {
            timestamp: Some(Timestamp::from_ns(1_500_000_000)),
            frame_id: "g".into(),
            width: 2,
            height: 1,
            encoding: "mono16".into(),
            step: 4,
            data: vec![1, 2, 3, 4],
        };
        let b = m.encode_to_vec();
        // field 1 (timestamp, len 5): 08 01 10 80 CA B5 EE 01 ...; field 2 fixed32 = 0x15.
        assert_eq!(b[0], 0x0A);
        assert!(b.windows(5).any(|w| w == [0x15, 2, 0, 0, 0]));
        assert_eq!(RawImage::decode(&b[..]).unwrap(), m);
        assert!(RAW_IMAGE_FDS.windows(8).any(|w| w == b"RawImage"));
        assert!(LOG_FDS.windows(3).any(|w| w == b"Log"));
    }
}
