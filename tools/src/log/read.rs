//! Reading one or many MCAP logs of a flight, front to back, record by record: the
//! same pass serves complete files and files cut short (the pass stops at the first
//! broken record and says where). Rotated files are taken in time order (the first
//! message's log time, then the name).
//!
//! A burst's records are written together (summary, average, image, front, PDF); the
//! reader hands each burst to the caller once its records are in, so that a long flight
//! is never held in memory whole.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

use mcap::read::{ChunkFlattener, Options};
use mcap::records::Record;
use prost::Message as _;

use super::LogError;
use super::records::{BurstFront, BurstPdf, FrameFront, Summary};
use irfront_wire::foxglove::{CompressedImage, Log, RawImage};

pub use irfront_wire::topics::{
    TOPIC_AVERAGE, TOPIC_BURST_FRONT, TOPIC_BURST_PDF, TOPIC_DIAGNOSTICS, TOPIC_FRONT, TOPIC_HUMAN,
    TOPIC_LOG, TOPIC_POSE, TOPIC_SUMMARY,
};

/// A float image on the model grid (row-major, NaN where no data).
#[derive(Debug, Clone, PartialEq)]
pub struct GridImage {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// The values.
    pub data: Vec<f32>,
}

/// Everything the log holds about one burst.
#[derive(Debug, Clone)]
pub struct Burst {
    /// The summary.
    pub summary: Summary,
    /// The file it came from.
    pub file: PathBuf,
    /// The burst-averaged % variation (when images were asked for).
    pub average: Option<GridImage>,
    /// The human-readable image as the log stores it: a 16-bit greyscale PNG.
    pub human_png: Option<Vec<u8>>,
    /// The burst's median front (logs from before it was recorded have none).
    pub front: Option<BurstFront>,
    /// The aggregate transition PDF (likewise).
    pub pdf: Option<BurstPdf>,
}

/// What one file held.
#[derive(Debug, Clone)]
pub struct FileFacts {
    /// The file.
    pub path: PathBuf,
    /// Messages read.
    pub messages: u64,
    /// Where reading stopped early, and why (a file cut short by a power loss).
    pub cut: Option<String>,
}

/// What the whole flight's logs held, besides the bursts.
#[derive(Debug, Clone, Default)]
pub struct LogFacts {
    /// Files in the order they were read.
    pub files: Vec<FileFacts>,
    /// Messages per topic.
    pub topics: BTreeMap<String, u64>,
    /// Frames processed (per-frame fronts).
    pub frames: u64,
    /// Frames with at least one front point.
    pub frames_with_front: u64,
    /// Bursts.
    pub bursts: u64,
    /// Earliest and latest log time, ns.
    pub span_ns: Option<(u64, u64)>,
    /// The last run counters (`irfront.Diagnostics`; counters are since start).
    pub diagnostics: Option<serde_json::Value>,
    /// Warning and error log lines: (level, text).
    pub faults: Vec<(i32, String)>,
    /// The rig (metadata `irfront.rig`), as TOML.
    pub rig_toml: Option<String>,
}

/// What to decode besides the summaries.
#[derive(Debug, Clone, Copy, Default)]
pub struct Want {
    /// The images, the burst front and the PDF.
    pub products: bool,
}

fn read_file(path: &Path) -> Result<Vec<u8>, LogError> {
    std::fs::read(path).map_err(|e| LogError::io(path, e))
}

/// The pixels of a `32FC1` burst average. Every size comes from the message: the
/// arithmetic is checked and the rows must lie inside the data, so a corrupt header
/// is an error, never an allocation or a read beyond the message.
fn decode_average(m: &RawImage) -> Result<GridImage, String> {
    let (w, h, step) = (m.width as usize, m.height as usize, m.step as usize);
    let bad = || {
        format!(
            "{w}×{h} {} step {step} with {} bytes",
            m.encoding,
            m.data.len()
        )
    };
    let row_bytes = w.checked_mul(4).ok_or_else(bad)?;
    // The last row ends at (h − 1)·step + row_bytes.
    let needed = match h {
        0 => 0,
        _ => (h - 1)
            .checked_mul(step)
            .and_then(|n| n.checked_add(row_bytes))
            .ok_or_else(bad)?,
    };
    if m.encoding != "32FC1" || step < row_bytes || m.data.len() < needed {
        return Err(bad());
    }
    let mut data = Vec::with_capacity(w * h);
    for row in 0..h {
        let r = &m.data[row * step..row * step + row_bytes];
        data.extend(
            r.chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
        );
    }
    Ok(GridImage {
        width: w,
        height: h,
        data,
    })
}

/// The flattened record stream of a buffer, complete or cut short.
fn records(buf: &[u8]) -> Result<ChunkFlattener<'_>, mcap::McapError> {
    ChunkFlattener::new_with_options(
        super::guard::consistent_prefix(buf),
        Options::IgnoreEndMagic | Options::ValidateChunkCrcs,
    )
}

/// The log time of a file's first message (for ordering rotated files).
fn first_log_time(buf: &[u8]) -> Option<u64> {
    for r in records(buf).ok()? {
        match r {
            Ok(Record::Message { header, .. }) => return Some(header.log_time),
            Ok(_) => {}
            Err(_) => return None,
        }
    }
    None
}

/// Bytes read from the start of each file to find its first message (the header,
/// metadata and first chunk; a chunk cut by the limit still yields its first messages).
const ORDER_PREFIX: u64 = 8 << 20;

/// The files in time order: first message's log time, then name.
pub fn time_order(paths: &[PathBuf]) -> Result<Vec<PathBuf>, LogError> {
    use std::io::Read as _;
    let mut keyed = Vec::with_capacity(paths.len());
    for p in paths {
        let mut buf = Vec::new();
        std::fs::File::open(p)
            .and_then(|f| f.take(ORDER_PREFIX).read_to_end(&mut buf))
            .map_err(|e| LogError::io(p, e))?;
        keyed.push((first_log_time(&buf).unwrap_or(u64::MAX), p.clone()));
    }
    keyed.sort();
    Ok(keyed.into_iter().map(|(_, p)| p).collect())
}

/// A burst whose records are still arriving.
struct Pending {
    burst: Burst,
}

fn decode_err(path: &Path, topic: &str, reason: impl ToString) -> LogError {
    LogError::Decode {
        path: path.into(),
        topic: topic.into(),
        reason: reason.to_string(),
    }
}

/// Reads `paths` (in time order) and calls `on_burst` with every burst, in order, and
/// what has been read so far (the rig metadata comes before the first burst);
/// `progress` is called with bytes done and bytes in all.
pub fn read_flight(
    paths: &[PathBuf],
    want: Want,
    mut progress: impl FnMut(u64, u64),
    mut on_burst: impl FnMut(Burst, &LogFacts) -> Result<(), LogError>,
) -> Result<LogFacts, LogError> {
    let mut facts = LogFacts::default();
    let ordered = time_order(paths)?;
    let total: u64 = ordered
        .iter()
        .map(|p| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0))
        .sum();
    let mut done = 0u64;
    for path in &ordered {
        let buf = read_file(path)?;
        let mut file = FileFacts {
            path: path.clone(),
            messages: 0,
            cut: None,
        };
        let mut topics: HashMap<u16, String> = HashMap::new();
        let mut pending: Option<Pending> = None;
        let stream = records(&buf).map_err(|source| LogError::Mcap {
            path: path.clone(),
            cause: source,
        })?;
        let mut since_progress = 0u64;
        for (n_records, rec) in stream.enumerate() {
            let rec = match rec {
                Ok(r) => r,
                Err(source) if n_records == 0 => {
                    // Not even a header: not an MCAP log (or cut before anything).
                    return Err(LogError::Mcap {
                        path: path.clone(),
                        cause: source,
                    });
                }
                Err(e) => {
                    file.cut = Some(e.to_string());
                    break;
                }
            };
            match rec {
                Record::Channel(c) => {
                    topics.insert(c.id, c.topic);
                }
                Record::Metadata(m) if m.name == "irfront.rig" => {
                    if let Some(t) = m.metadata.get("rig.toml") {
                        facts.rig_toml = Some(t.clone());
                    }
                }
                Record::Message { header, data } => {
                    file.messages += 1;
                    let Some(topic) = topics.get(&header.channel_id) else {
                        continue;
                    };
                    *facts.topics.entry(topic.clone()).or_insert(0) += 1;
                    if topic == TOPIC_FRONT || topic == TOPIC_SUMMARY {
                        // The frames' span (diagnostics before the first frame say 0).
                        let t = header.log_time;
                        facts.span_ns = Some(match facts.span_ns {
                            None => (t, t),
                            Some((a, b)) => (a.min(t), b.max(t)),
                        });
                    }
                    since_progress += data.len() as u64;
                    if file.messages % 64 == 0 {
                        // Message bytes are about the (compressed) file bytes' order.
                        progress(done + since_progress.min(buf.len() as u64), total);
                    }
                    on_message(
                        path,
                        topic,
                        &data,
                        want,
                        &mut facts,
                        &mut pending,
                        &mut on_burst,
                    )?;
                }
                _ => {}
            }
        }
        if let Some(p) = pending.take() {
            on_burst(p.burst, &facts)?;
        }
        done += buf.len() as u64;
        progress(done, total);
        facts.files.push(file);
    }
    Ok(facts)
}

fn on_message(
    path: &Path,
    topic: &str,
    data: &[u8],
    want: Want,
    facts: &mut LogFacts,
    pending: &mut Option<Pending>,
    on_burst: &mut impl FnMut(Burst, &LogFacts) -> Result<(), LogError>,
) -> Result<(), LogError> {
    match topic {
        TOPIC_FRONT => {
            let f: FrameFront =
                serde_json::from_slice(data).map_err(|e| decode_err(path, topic, e))?;
            facts.frames += 1;
            if f.n_valid > 0 {
                facts.frames_with_front += 1;
            }
            let _ = (f.frame, f.burst);
        }
        TOPIC_SUMMARY => {
            let summary: Summary =
                serde_json::from_slice(data).map_err(|e| decode_err(path, topic, e))?;
            facts.bursts += 1;
            if let Some(p) = pending.take() {
                on_burst(p.burst, facts)?;
            }
            *pending = Some(Pending {
                burst: Burst {
                    summary,
                    file: path.into(),
                    average: None,
                    human_png: None,
                    front: None,
                    pdf: None,
                },
            });
        }
        TOPIC_AVERAGE if want.products => {
            let m = RawImage::decode(data).map_err(|e| decode_err(path, topic, e))?;
            let image = decode_average(&m).map_err(|e| decode_err(path, topic, e))?;
            if let Some(p) = pending.as_mut() {
                p.burst.average = Some(image);
            }
        }
        TOPIC_HUMAN if want.products => {
            let m = CompressedImage::decode(data).map_err(|e| decode_err(path, topic, e))?;
            if let Some(p) = pending.as_mut() {
                p.burst.human_png = Some(m.data);
            }
        }
        TOPIC_BURST_FRONT if want.products => {
            let f: BurstFront =
                serde_json::from_slice(data).map_err(|e| decode_err(path, topic, e))?;
            if let Some(p) = pending
                .as_mut()
                .filter(|p| p.burst.summary.burst == f.burst)
            {
                p.burst.front = Some(f);
            }
        }
        TOPIC_BURST_PDF if want.products => {
            let f: BurstPdf =
                serde_json::from_slice(data).map_err(|e| decode_err(path, topic, e))?;
            if let Some(p) = pending
                .as_mut()
                .filter(|p| p.burst.summary.burst == f.burst)
            {
                p.burst.pdf = Some(f);
            }
        }
        TOPIC_DIAGNOSTICS => {
            if let Ok(v) = serde_json::from_slice::<serde_json::Value>(data) {
                facts.diagnostics = Some(v);
            }
        }
        TOPIC_LOG => match Log::decode(data) {
            Ok(m) if m.level >= 3 => facts.faults.push((m.level, m.message)),
            _ => {}
        },
        _ => {}
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn raw(width: u32, height: u32, step: u32, bytes: usize) -> RawImage {
        RawImage {
            timestamp: None,
            frame_id: String::new(),
            width,
            height,
            encoding: "32FC1".into(),
            step,
            data: vec![0; bytes],
        }
    }

    #[test]
    fn average_rows_padded_by_step_decode() {
        let g = decode_average(&raw(2, 3, 12, 2 * 12 + 8)).unwrap();
        assert_eq!((g.width, g.height, g.data.len()), (2, 3, 6));
    }

    /// Found while writing the fuzz target `mcap_log`: a step larger than the row with only
    /// width·height·4 bytes used to index beyond the data; huge sizes used to overflow.
    #[test]
    fn corrupt_average_headers_are_errors() {
        assert!(decode_average(&raw(2, 3, 12, 2 * 3 * 4)).is_err());
        assert!(decode_average(&raw(u32::MAX, u32::MAX, u32::MAX, 64)).is_err());
        assert!(decode_average(&raw(4, 1, 8, 64)).is_err());
        let mut m = raw(1, 1, 4, 4);
        m.encoding = "16UC1".into();
        assert!(decode_average(&m).is_err());
    }
}
