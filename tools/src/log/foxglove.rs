//! The two Foxglove well-known image schemas the log carries (`foxglove.RawImage`,
//! `foxglove.CompressedImage`), decoded with `prost` by their field tags (the same
//! tags as `firmware-app/proto/foxglove/*.proto`).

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

/// `foxglove.RawImage`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct RawImage {
    /// Timestamp of the image.
    #[prost(message, optional, tag = "1")]
    pub timestamp: Option<Timestamp>,
    /// Frame of reference.
    #[prost(string, tag = "7")]
    pub frame_id: String,
    /// Width, px.
    #[prost(fixed32, tag = "2")]
    pub width: u32,
    /// Height, px.
    #[prost(fixed32, tag = "3")]
    pub height: u32,
    /// Encoding (`32FC1`).
    #[prost(string, tag = "4")]
    pub encoding: String,
    /// Bytes per row.
    #[prost(fixed32, tag = "5")]
    pub step: u32,
    /// The pixels.
    #[prost(bytes = "vec", tag = "6")]
    pub data: Vec<u8>,
}

/// `foxglove.CompressedImage`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct CompressedImage {
    /// Timestamp of the image.
    #[prost(message, optional, tag = "1")]
    pub timestamp: Option<Timestamp>,
    /// Frame of reference.
    #[prost(string, tag = "4")]
    pub frame_id: String,
    /// The compressed bytes.
    #[prost(bytes = "vec", tag = "2")]
    pub data: Vec<u8>,
    /// Format (`png`).
    #[prost(string, tag = "3")]
    pub format: String,
}

/// `foxglove.Log`.
#[derive(Clone, PartialEq, prost::Message)]
pub struct Log {
    /// Timestamp.
    #[prost(message, optional, tag = "1")]
    pub timestamp: Option<Timestamp>,
    /// 1 debug, 2 info, 3 warning, 4 error, 5 fatal.
    #[prost(int32, tag = "2")]
    pub level: i32,
    /// The text.
    #[prost(string, tag = "3")]
    pub message: String,
    /// Logger name.
    #[prost(string, tag = "4")]
    pub name: String,
    /// Source file.
    #[prost(string, tag = "5")]
    pub file: String,
    /// Source line.
    #[prost(fixed32, tag = "6")]
    pub line: u32,
}
