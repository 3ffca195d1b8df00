//! Closing an MCAP file whose writer has failed (a full disk, an I/O error) as cleanly
//! as the disk allows.
//!
//! The `mcap` writer refuses every call after a failed write, so the file is taken
//! back from it without flushing its buffers, cut back to the end of the last complete
//! chunk (truncation needs no free space) and ended with a `DataEnd` record, a footer
//! without a summary section and the closing magic (50 bytes). The file is then a
//! complete MCAP that any reader streams to its end; if even those 50 bytes do not
//! fit, it still reads up to its last complete chunk, like a file cut by a power loss.

use std::fs::File;
use std::io::{self, BufWriter, Seek, SeekFrom, Write};

use ::mcap::Writer;

/// MCAP magic (start and end of a file).
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
/// Opcode of `DataEnd`.
const OP_DATA_END: u8 = 0x0F;
/// Opcode of `Footer`.
const OP_FOOTER: u8 = 0x02;

/// The 50-byte tail written after the last complete chunk: `DataEnd` (no CRC), a
/// `Footer` with no summary section, and the magic.
pub fn tail() -> [u8; 50] {
    let mut t = [0u8; 50];
    t[0] = OP_DATA_END;
    t[1..9].copy_from_slice(&4u64.to_le_bytes());
    // data_section_crc = 0: not computed (allowed by the specification).
    t[13] = OP_FOOTER;
    t[14..22].copy_from_slice(&20u64.to_le_bytes());
    // summary_start = 0, summary_offset_start = 0, summary_crc = 0.
    t[42..50].copy_from_slice(MAGIC);
    t
}

/// How far the clean close got.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Salvage {
    /// Cut back to the last complete chunk and ended with the footer: a complete file.
    Closed,
    /// Cut back to the last complete chunk; the footer did not fit.
    CutAtChunk,
    /// Not even the cut worked; the file ends wherever the failed write left it.
    AsLeft,
}

/// Takes the failed `writer`'s file back (discarding buffered bytes), cuts it to
/// `good_len` (the end of its last complete chunk) and ends it with [`tail`].
pub fn close_failed(writer: Writer<BufWriter<File>>, good_len: u64) -> Salvage {
    let (mut file, _unwritten) = writer.into_inner().into_parts();
    if file.set_len(good_len).is_err() {
        return Salvage::AsLeft;
    }
    let end = file
        .seek(SeekFrom::Start(good_len))
        .and_then(|_| file.write_all(&tail()))
        .and_then(|()| file.sync_data());
    match end {
        Ok(()) => Salvage::Closed,
        Err(_) => {
            // A partial tail would be a torn record: cut it off again.
            let _ = file.set_len(good_len);
            Salvage::CutAtChunk
        }
    }
}

/// Removes a file that failed before any message reached it (its header and schemas
/// only: nothing worth the space).
pub fn discard(writer: Writer<BufWriter<File>>, path: &std::path::Path) -> io::Result<()> {
    drop(writer.into_inner().into_parts());
    std::fs::remove_file(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tail_is_data_end_footer_magic() {
        let t = tail();
        assert_eq!(t[0], 0x0F);
        assert_eq!(u64::from_le_bytes(t[1..9].try_into().unwrap()), 4);
        assert_eq!(t[13], 0x02);
        assert_eq!(u64::from_le_bytes(t[14..22].try_into().unwrap()), 20);
        assert!(t[22..42].iter().all(|&b| b == 0));
        assert_eq!(&t[42..], MAGIC);
    }
}
