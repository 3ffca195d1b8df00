//! `irfront-log recover`: copies every complete message of a log cut short (power
//! loss, `kill -9`) into a clean MCAP with indexes and a summary, with its schemas,
//! channels, metadata and attachments. Reading stops at the first broken record: what
//! lies behind it cannot be trusted.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use mcap::read::{ChunkFlattener, Options};
use mcap::records::{MessageHeader, Record};
use mcap::{Attachment, WriteOptions};

use super::LogError;

/// What `recover` kept.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Recovered {
    /// Messages copied.
    pub messages: u64,
    /// Metadata records copied.
    pub metadata: u64,
    /// Attachments copied.
    pub attachments: u64,
    /// Where the input stopped being readable, if it did.
    pub cut: Option<String>,
}

/// Copies the readable part of `input` into `output`.
pub fn recover(input: &Path, output: &Path) -> Result<Recovered, LogError> {
    let buf = std::fs::read(input).map_err(|e| LogError::io(input, e))?;
    let merr = |path: &Path| {
        let path = path.to_path_buf();
        move |source| LogError::Mcap {
            path: path.clone(),
            cause: source,
        }
    };
    let stream = ChunkFlattener::new_with_options(
        super::guard::consistent_prefix(&buf),
        Options::IgnoreEndMagic | Options::ValidateChunkCrcs,
    )
    .map_err(merr(input))?;
    let f = File::create(output).map_err(|e| LogError::io(output, e))?;
    let mut w = WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .compression_threads(0)
        .profile("")
        .library(concat!("irfront-log recover ", env!("CARGO_PKG_VERSION")))
        .create(BufWriter::new(f))
        .map_err(merr(output))?;
    let mut out = Recovered {
        messages: 0,
        metadata: 0,
        attachments: 0,
        cut: None,
    };
    // Input ids → output ids.
    let mut schemas: HashMap<u16, u16> = HashMap::new();
    let mut channels: HashMap<u16, u16> = HashMap::new();
    for rec in stream {
        let rec = match rec {
            Ok(r) => r,
            Err(e) => {
                out.cut = Some(e.to_string());
                break;
            }
        };
        match rec {
            Record::Schema { header, data } => {
                if let std::collections::hash_map::Entry::Vacant(v) = schemas.entry(header.id) {
                    let id = w
                        .add_schema(&header.name, &header.encoding, &data)
                        .map_err(merr(output))?;
                    v.insert(id);
                }
            }
            Record::Channel(c) => {
                if channels.contains_key(&c.id) {
                    continue;
                }
                let schema = if c.schema_id == 0 {
                    0
                } else {
                    match schemas.get(&c.schema_id) {
                        Some(&s) => s,
                        None => continue, // a channel without its schema: unreadable
                    }
                };
                let meta: BTreeMap<String, String> = c.metadata.clone();
                let id = w
                    .add_channel(schema, &c.topic, &c.message_encoding, &meta)
                    .map_err(merr(output))?;
                channels.insert(c.id, id);
            }
            Record::Message { header, data } => {
                let Some(&ch) = channels.get(&header.channel_id) else {
                    continue;
                };
                let h = MessageHeader {
                    channel_id: ch,
                    ..header
                };
                w.write_to_known_channel(&h, &data).map_err(merr(output))?;
                out.messages += 1;
            }
            Record::Metadata(m) => {
                w.write_metadata(&m).map_err(merr(output))?;
                out.metadata += 1;
            }
            Record::Attachment { header, data, .. } => {
                w.attach(&Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name.clone(),
                    media_type: header.media_type.clone(),
                    data: std::borrow::Cow::Borrowed(&data),
                })
                .map_err(merr(output))?;
                out.attachments += 1;
            }
            _ => {}
        }
    }
    w.finish().map_err(merr(output))?;
    Ok(out)
}
