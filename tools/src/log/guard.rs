//! A pass over an MCAP file's top-level records before the `mcap` crate parses them:
//! every length-prefixed string, map and byte field must fit inside its record. The
//! crate reserves a string's declared length before reading it, so a corrupt length (a
//! flipped bit in a metadata record) would make `irfront-log` ask for gigabytes; found
//! by the `mcap_log` fuzz target. The file is read as cut short at the first record
//! that fails, like any other broken record; so is a chunk declaring more than
//! [`MAX_CHUNK_UNCOMPRESSED`] bytes uncompressed.
//!
//! Chunk contents are walked too: a chunk's CRC field may be 0 (not checked), and the
//! crate's chunk reader zero-fills an inner record's declared length before it knows
//! whether the chunk holds that much (the fuzz target's third finding:
//! `tests/fixtures/mcap-huge-chunk.mcap`). Each chunk is decompressed as a stream
//! (none, zstd, lz4), never held whole: every inner record must end inside the chunk's
//! declared uncompressed size and inside the data the stream really holds, and its own
//! length-prefixed fields must fit. Memory is the decoder's window plus the largest
//! schema or channel record; message bodies are skipped, not buffered. The price is one
//! extra decompression of every chunk (zstd ≈ 1 GB/s), paid once per file read.

use std::io::Read;

/// The largest uncompressed chunk read (1 GiB). irfront closes a chunk at least once
/// per burst; its largest records are a burst's images (a 4× super-resolved average of
/// a 1649 × 813 grid is 86 MB). The `mcap` crate zero-fills a chunk's declared
/// uncompressed size before decompressing into it, so a corrupt size field would ask
/// for exabytes (the fuzz target's second finding).
pub const MAX_CHUNK_UNCOMPRESSED: usize = 1 << 30;

/// The MCAP magic at the start (and end) of a file.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// One field of a record body.
#[derive(Clone, Copy)]
enum F {
    /// Fixed-size bytes.
    Fixed(usize),
    /// `u32` length + UTF-8.
    Str,
    /// `u32` byte length + string→string entries.
    StrMap,
    /// `u32` byte length + fixed-size entries.
    Arr32,
    /// `u32` length + bytes.
    Bytes32,
    /// `u64` length + bytes.
    Bytes64,
}

/// The fields of the record types the reader parses (MCAP spec), `None` for types that
/// hold no length-prefixed field before their raw tail.
fn layout(op: u8) -> Option<&'static [F]> {
    use F::*;
    Some(match op {
        0x01 => &[Str, Str],                                   // Header
        0x03 => &[Fixed(2), Str, Str, Bytes32],                // Schema
        0x04 => &[Fixed(4), Str, Str, StrMap],                 // Channel
        0x06 => &[Fixed(28), Str, Bytes64],                    // Chunk
        0x07 => &[Fixed(2), Arr32],                            // MessageIndex
        0x08 => &[Fixed(32), Arr32, Fixed(8), Str, Fixed(16)], // ChunkIndex
        0x09 => &[Fixed(16), Str, Str, Bytes64, Fixed(4)],     // Attachment
        0x0A => &[Fixed(40), Str, Str],                        // AttachmentIndex
        0x0B => &[Fixed(42), Arr32],                           // Statistics
        0x0C => &[Str, StrMap],                                // Metadata
        0x0D => &[Fixed(16), Str],                             // MetadataIndex
        _ => return None,
    })
}

fn u32_at(b: &[u8], at: usize) -> Option<usize> {
    let s = b.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes([s[0], s[1], s[2], s[3]]) as usize)
}

fn u64_at(b: &[u8], at: usize) -> Option<usize> {
    let s = b.get(at..at.checked_add(8)?)?;
    usize::try_from(u64::from_le_bytes(s.try_into().ok()?)).ok()
}

/// Skips one `u32`-prefixed string at `at` inside `b`; the offset after it.
fn string(b: &[u8], at: usize) -> Option<usize> {
    let n = u32_at(b, at)?;
    let end = at.checked_add(4)?.checked_add(n)?;
    (end <= b.len()).then_some(end)
}

/// True if every length-prefixed field of a record body of type `op` fits in `body`.
fn body_fits(op: u8, body: &[u8]) -> bool {
    let Some(fields) = layout(op) else {
        return true;
    };
    if op == 0x06 && u64_at(body, 16).is_none_or(|n| n > MAX_CHUNK_UNCOMPRESSED) {
        return false;
    }
    let mut at = 0usize;
    for f in fields {
        let next = match *f {
            F::Fixed(n) => at.checked_add(n).filter(|&e| e <= body.len()),
            F::Str => string(body, at),
            F::Bytes32 => u32_at(body, at)
                .and_then(|n| at.checked_add(4)?.checked_add(n))
                .filter(|&e| e <= body.len()),
            F::Bytes64 => u64_at(body, at)
                .and_then(|n| at.checked_add(8)?.checked_add(n))
                .filter(|&e| e <= body.len()),
            F::Arr32 => u32_at(body, at)
                .and_then(|n| at.checked_add(4)?.checked_add(n))
                .filter(|&e| e <= body.len()),
            F::StrMap => u32_at(body, at).and_then(|n| {
                let start = at.checked_add(4)?;
                let end = start.checked_add(n)?;
                let map = body.get(..end)?;
                let mut p = start;
                while p < end {
                    p = string(map, string(map, p)?)?;
                }
                Some(end)
            }),
        };
        match next {
            Some(n) => at = n,
            None => return false,
        }
    }
    true
}

/// How a walk of a chunk's inner records ended.
#[derive(PartialEq)]
enum Walk {
    /// Every declared byte read, every record consistent.
    Whole,
    /// The data (or the decoder) ended before the declared size: right for a chunk the
    /// file cuts short, wrong for a whole one.
    Short,
    /// An inner record that cannot be: longer than what the chunk declares is left, or
    /// with fields that do not fit.
    Broken,
}

/// True if the records inside a chunk body are consistent: each inner record's length
/// ends inside the declared uncompressed size and inside the decompressed data, and its
/// fields fit. `cut`: the file ends inside this chunk, so `body` is only its start (the
/// reader decompresses what is there); then running out of data is no fault, but an
/// inner record longer than the chunk declares still is, and so is an uncompressed chunk
/// declaring another size than its records'. An unknown compression is left to the
/// reader (it says so).
fn chunk_contents_fit(body: &[u8], cut: bool) -> bool {
    let Some(declared) = u64_at(body, 16) else {
        return cut; // a cut header: the reader stops there
    };
    if declared > MAX_CHUNK_UNCOMPRESSED {
        return false;
    }
    let Some(after_name) = string(body, 28) else {
        return cut;
    };
    let name = &body[32..after_name];
    let Some(n) = u64_at(body, after_name) else {
        return cut;
    };
    if name.is_empty() && n != declared {
        return false;
    }
    let start = after_name + 8;
    let records = match start.checked_add(n).and_then(|e| body.get(start..e)) {
        Some(r) => r,
        None if cut => &body[start..],
        None => return false,
    };
    let stream: Box<dyn Read + '_> = match name {
        b"" => Box::new(records),
        b"zstd" => match zstd::stream::read::Decoder::with_buffer(records) {
            Ok(d) => Box::new(d),
            Err(_) => return cut,
        },
        b"lz4" => match lz4::Decoder::new(records) {
            Ok(d) => Box::new(d),
            Err(_) => return cut,
        },
        _ => return true,
    };
    match walk_inner_records(stream, declared) {
        Walk::Whole => true,
        Walk::Short => cut,
        Walk::Broken => false,
    }
}

/// Walks `declared` bytes of inner records from `stream` (see [`chunk_contents_fit`]).
fn walk_inner_records(mut stream: impl Read, declared: usize) -> Walk {
    let mut remaining = declared;
    let mut body = Vec::new();
    while remaining > 0 {
        let mut head = [0u8; 9];
        if remaining < head.len() {
            return Walk::Broken;
        }
        if stream.read_exact(&mut head).is_err() {
            return Walk::Short;
        }
        remaining -= head.len();
        let op = head[0];
        let Some(len) = u64_at(&head, 1).filter(|&l| l <= remaining) else {
            return Walk::Broken;
        };
        remaining -= len;
        let mut part = (&mut stream).take(len as u64);
        if layout(op).is_some() {
            // Schema, channel (or a record that does not belong in a chunk): small, and
            // read_to_end grows only with the bytes really there.
            body.clear();
            if part.read_to_end(&mut body).is_err() || body.len() != len {
                return Walk::Short;
            }
            if !body_fits(op, &body) {
                return Walk::Broken;
            }
        } else if std::io::copy(&mut part, &mut std::io::sink()).ok() != Some(len as u64) {
            return Walk::Short;
        }
    }
    Walk::Whole
}

/// The prefix of `buf` whose top-level records all have consistent field lengths: the
/// whole buffer, or up to the first record that does not (or its cut-off start).
pub fn consistent_prefix(buf: &[u8]) -> &[u8] {
    if !buf.starts_with(MAGIC) {
        return buf; // not an MCAP: the reader says so
    }
    let mut at = MAGIC.len();
    loop {
        let Some(&op) = buf.get(at) else {
            return buf;
        };
        let Some(len) = u64_at(buf, at + 1) else {
            return buf; // a cut header: the reader stops there
        };
        let Some(end) = (at + 9).checked_add(len).filter(|&e| e <= buf.len()) else {
            // A cut record (or the end magic): the reader stops there, but it decompresses
            // the start of a cut chunk, sized by the chunk's own header.
            let cut_chunk_fits = op != 0x06 || chunk_contents_fit(&buf[at + 9..], true);
            return if cut_chunk_fits { buf } else { &buf[..at] };
        };
        let body = &buf[at + 9..end];
        if !body_fits(op, body) || (op == 0x06 && !chunk_contents_fit(body, false)) {
            return &buf[..at];
        }
        at = end;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(op: u8, body: &[u8]) -> Vec<u8> {
        let mut r = vec![op];
        r.extend_from_slice(&(body.len() as u64).to_le_bytes());
        r.extend_from_slice(body);
        r
    }

    /// The magic and a header record: the start of every test file.
    fn file_start() -> Vec<u8> {
        let mut f = MAGIC.to_vec();
        f.extend(record(0x01, &[s(""), s("irfront")].concat()));
        f
    }

    fn s(text: &str) -> Vec<u8> {
        let mut v = (text.len() as u32).to_le_bytes().to_vec();
        v.extend_from_slice(text.as_bytes());
        v
    }

    fn metadata(name: &str, k: &str, v: &str) -> Vec<u8> {
        let entries = [s(k), s(v)].concat();
        let mut body = s(name);
        body.extend_from_slice(&(entries.len() as u32).to_le_bytes());
        body.extend_from_slice(&entries);
        record(0x0C, &body)
    }

    #[test]
    fn a_sound_file_is_kept_whole() {
        let mut f = file_start();
        f.extend(metadata("irfront.rig", "rig.toml", "[camera]"));
        assert_eq!(consistent_prefix(&f).len(), f.len());
    }

    /// The fuzz target's finding: a metadata string declaring 1.8 GB in a 13 KB file.
    #[test]
    fn a_string_longer_than_its_record_cuts_the_file_there() {
        let mut f = file_start();
        let good = f.len();
        let mut bad = metadata("irfront.rig", "rig.toml", "[camera]");
        // The map's first key length → 0x6FFF_FFFF.
        let key_len_at = 9 + 4 + "irfront.rig".len() + 4;
        bad[key_len_at..key_len_at + 4].copy_from_slice(&0x6FFF_FFFFu32.to_le_bytes());
        f.extend(bad);
        f.extend(metadata("later", "k", "v"));
        assert_eq!(consistent_prefix(&f).len(), good);
    }

    /// Real logs (the fuzz seeds: a demo flight, whole and cut) are kept whole, summary
    /// section (statistics, indexes) included.
    #[test]
    fn real_logs_are_kept_whole() {
        for name in ["demo.mcap", "demo-cut.mcap"] {
            let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("../fuzz/seeds/mcap_log")
                .join(name);
            let f = std::fs::read(&p).unwrap();
            assert_eq!(consistent_prefix(&f).len(), f.len(), "{name}");
        }
    }

    /// The fuzz target's inputs themselves: read as cut before the broken record (a
    /// metadata string too long for its record; an inner record of a CRC-less chunk
    /// declaring more than the chunk holds).
    #[test]
    fn the_fuzz_inputs_are_cut_before_their_broken_record() {
        for name in [
            "mcap-oom-metadata-string.mcap",
            "mcap-huge-chunk.mcap",
            "mcap-cut-chunk-size.mcap",
        ] {
            let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("tests/fixtures")
                .join(name);
            let f = std::fs::read(&p).unwrap();
            let kept = consistent_prefix(&f).len();
            assert!(kept < f.len(), "{name}: {kept} of {}", f.len());
        }
    }

    /// A chunk body: times, declared uncompressed size, CRC 0, compression, records.
    fn chunk(declared: u64, compression: &str, records: &[u8]) -> Vec<u8> {
        let mut body = vec![0u8; 16];
        body.extend_from_slice(&declared.to_le_bytes());
        body.extend_from_slice(&[0; 4]);
        body.extend(s(compression));
        body.extend_from_slice(&(records.len() as u64).to_le_bytes());
        body.extend_from_slice(records);
        record(0x06, &body)
    }

    fn message(data: &[u8]) -> Vec<u8> {
        let mut body = vec![0u8; 22];
        body.extend_from_slice(data);
        record(0x05, &body)
    }

    #[test]
    fn inner_records_must_end_inside_their_chunk() {
        let head = file_start();
        let good = head.len();
        let inner = [message(b"abc"), message(b"defg")].concat();
        // Sound, uncompressed and zstd: kept whole.
        let zstd = zstd::encode_all(&inner[..], 3).unwrap();
        for (c, bytes) in [("", inner.clone()), ("zstd", zstd.clone())] {
            let f = [head.clone(), chunk(inner.len() as u64, c, &bytes)].concat();
            assert_eq!(consistent_prefix(&f).len(), f.len(), "{c:?}");
        }
        // A message declaring ~1 TB inside a 60-byte chunk (the fixture's kind).
        let mut huge = inner.clone();
        huge[1..9].copy_from_slice(&(1u64 << 40).to_le_bytes());
        let f = [head.clone(), chunk(inner.len() as u64, "", &huge)].concat();
        assert_eq!(consistent_prefix(&f).len(), good);
        // A chunk declaring more than its stream decompresses to.
        let f = [head.clone(), chunk(inner.len() as u64 + 100, "zstd", &zstd)].concat();
        assert_eq!(consistent_prefix(&f).len(), good);
        // Corrupt compressed bytes.
        let mut bad = zstd.clone();
        let mid = bad.len() / 2;
        bad[mid] ^= 0xFF;
        bad.truncate(mid + 1);
        let f = [head.clone(), chunk(inner.len() as u64, "zstd", &bad)].concat();
        assert_eq!(consistent_prefix(&f).len(), good);
        // A schema inside a chunk whose name runs past the schema.
        let schema = record(
            0x03,
            &[vec![1, 0], s("x"), s("protobuf"), vec![9, 0, 0, 0]].concat(),
        );
        let f = [head, chunk(schema.len() as u64, "", &schema)].concat();
        assert_eq!(consistent_prefix(&f).len(), good);
    }

    /// A chunk the file cuts short is decompressed as far as it goes: its header must
    /// still be sane (the fuzz target's fourth finding: a cut chunk declaring 8 EB
    /// uncompressed), and so must the inner records that are there.
    #[test]
    fn a_cut_chunk_is_checked_as_far_as_it_goes() {
        let head = file_start();
        let good = head.len();
        let inner = [message(b"abc"), message(b"defg")].concat();
        let zstd = zstd::encode_all(&inner[..], 3).unwrap();
        // Cut inside its records: kept (the reader reads what is there).
        for (c, bytes) in [("", inner.clone()), ("zstd", zstd.clone())] {
            let mut f = [head.clone(), chunk(inner.len() as u64, c, &bytes)].concat();
            f.truncate(f.len() - 5);
            assert_eq!(consistent_prefix(&f).len(), f.len(), "{c:?}");
        }
        // Cut, declaring 8 EB uncompressed.
        let mut f = [head.clone(), chunk(0x7373 << 48, "zstd", &zstd)].concat();
        f.truncate(f.len() - 5);
        assert_eq!(consistent_prefix(&f).len(), good);
        // Cut, an inner record longer than the chunk.
        let mut huge = inner.clone();
        huge[1..9].copy_from_slice(&(1u64 << 40).to_le_bytes());
        let mut f = [head.clone(), chunk(inner.len() as u64, "", &huge)].concat();
        f.truncate(f.len() - 5);
        assert_eq!(consistent_prefix(&f).len(), good);
        // Cut in the chunk's own header: left to the reader.
        let mut f = [head, chunk(inner.len() as u64, "", &inner)].concat();
        f.truncate(good + 9 + 10);
        assert_eq!(consistent_prefix(&f).len(), f.len());
    }

    /// Chunks as the mcap crate writes them with each compression are kept whole.
    #[test]
    fn chunks_of_every_compression_are_kept_whole() {
        for c in [
            None,
            Some(mcap::Compression::Zstd),
            Some(mcap::Compression::Lz4),
        ] {
            let mut out = std::io::Cursor::new(Vec::new());
            let mut w = mcap::WriteOptions::new()
                .compression(c)
                .chunk_size(Some(4096))
                .create(&mut out)
                .unwrap();
            let ch = w.add_channel(0, "/t", "raw", &Default::default()).unwrap();
            for i in 0..200u32 {
                let header = mcap::records::MessageHeader {
                    channel_id: ch,
                    sequence: i,
                    log_time: u64::from(i),
                    publish_time: u64::from(i),
                };
                w.write_to_known_channel(&header, &[i as u8; 300]).unwrap();
            }
            w.finish().unwrap();
            drop(w);
            let f = out.into_inner();
            assert_eq!(consistent_prefix(&f).len(), f.len(), "{c:?}");
        }
    }

    #[test]
    fn a_chunk_declaring_more_than_a_gigabyte_cuts_the_file_there() {
        let mut f = file_start();
        let good = f.len();
        let mut body = vec![0u8; 16];
        body.extend_from_slice(&0x7265_6765_746e_692bu64.to_le_bytes());
        body.extend_from_slice(&[0; 4]);
        body.extend(s("zstd"));
        body.extend_from_slice(&3u64.to_le_bytes());
        body.extend_from_slice(&[1, 2, 3]);
        f.extend(record(0x06, &body));
        assert_eq!(consistent_prefix(&f).len(), good);
    }

    #[test]
    fn cut_records_and_other_bytes_are_left_to_the_reader() {
        let mut f = file_start();
        let n = f.len();
        f.extend_from_slice(&[0x0C, 0xFF, 0xFF]);
        assert_eq!(consistent_prefix(&f).len(), n + 3);
        assert_eq!(consistent_prefix(b"not an mcap").len(), 11);
    }
}
