//! A check of an MCAP record's body before the `mcap` crate parses it, so that a
//! damaged length field costs nothing.
//!
//! Why: the crate's record parser (binrw) reserves a string's claimed length before
//! it reads the string, so a Channel record whose topic claims 1.4 GB asked for a
//! 1.4 GB block from a 13 KB file (found by the `bag_mcap` fuzz target); and it
//! slices an attachment's CRC out of the body without checking that the body holds
//! it (a panic). [`record_fits`] walks the fields of every record type that holds a
//! string (MCAP specification, records section) and refuses a body where a string's
//! length runs past the bytes left or an attachment lacks its CRC; the other fields
//! are left to the crate, which checks them against the body itself.
//! [`summary_fits`] applies it to every record of a file's summary section, which
//! the crate's summary reader parses without a hook in between.
//!
//! [`ChunkGuard`] walks the file's records ahead of the crate's linear reader and
//! refuses an uncompressed chunk whose inner records run past the chunk's records
//! field: the crate subtracts each inner record's length from what is left of the
//! field without checking it (an overflow: a panic with overflow checks, and with
//! them off the bytes after the chunk read as if inside it; `bag_mcap` fuzz
//! target, finding 7).
//!
//! Bounds: reads one summary record at a time, each at most the summary section;
//! the guard reads 9-byte record heads and the 40 fixed bytes of a chunk's header,
//! never a body.

use std::io::{Read, Seek, SeekFrom};

/// Record opcodes that hold strings (MCAP specification).
mod op {
    pub const HEADER: u8 = 0x01;
    pub const FOOTER: u8 = 0x02;
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const CHUNK: u8 = 0x06;
    pub const CHUNK_INDEX: u8 = 0x08;
    pub const ATTACHMENT: u8 = 0x09;
    pub const ATTACHMENT_INDEX: u8 = 0x0A;
    pub const METADATA: u8 = 0x0C;
    pub const METADATA_INDEX: u8 = 0x0D;
}

/// The record's name, for messages.
pub(crate) fn record_name(opcode: u8) -> &'static str {
    match opcode {
        op::HEADER => "Header",
        op::FOOTER => "Footer",
        op::SCHEMA => "Schema",
        op::CHANNEL => "Channel",
        0x05 => "Message",
        op::CHUNK => "Chunk",
        0x07 => "Message Index",
        op::CHUNK_INDEX => "Chunk Index",
        op::ATTACHMENT => "Attachment",
        op::ATTACHMENT_INDEX => "Attachment Index",
        0x0B => "Statistics",
        op::METADATA => "Metadata",
        op::METADATA_INDEX => "Metadata Index",
        0x0E => "Summary Offset",
        0x0F => "Data End",
        _ => "unknown",
    }
}

/// The body's fields, read front to back as the crate's parser reads them.
struct Fields<'a> {
    rest: &'a [u8],
}

impl Fields<'_> {
    fn skip(&mut self, n: usize) -> Result<(), &'static str> {
        if n > self.rest.len() {
            return Err("a field runs past the end of the record");
        }
        self.rest = &self.rest[n..];
        Ok(())
    }

    fn u32(&mut self) -> Result<u32, &'static str> {
        let bytes: [u8; 4] = self
            .rest
            .get(..4)
            .and_then(|b| b.try_into().ok())
            .ok_or("a field runs past the end of the record")?;
        self.rest = &self.rest[4..];
        Ok(u32::from_le_bytes(bytes))
    }

    /// A string: u32 length, then that many bytes.
    fn string(&mut self) -> Result<(), &'static str> {
        let len = self.u32()? as usize;
        if len > self.rest.len() {
            return Err("a string's length runs past the end of the record");
        }
        self.rest = &self.rest[len..];
        Ok(())
    }

    /// A map of string to string: u32 length in bytes, then key and value strings
    /// while fewer bytes than that were read (as the crate reads it: the last entry
    /// may run past the map's length).
    fn string_map(&mut self) -> Result<(), &'static str> {
        let byte_len = self.u32()? as usize;
        let start = self.rest.len();
        while start - self.rest.len() < byte_len {
            self.string()?;
            self.string()?;
        }
        Ok(())
    }

    /// A map or array of fixed-size entries: u32 length in bytes, then entries of
    /// `entry` bytes while fewer bytes than that were read.
    fn fixed_map(&mut self, entry: usize) -> Result<(), &'static str> {
        let byte_len = self.u32()? as usize;
        let entries = byte_len.div_ceil(entry);
        self.skip(entries.saturating_mul(entry))
    }
}

/// Whether the crate may parse this record body: `Err` names what is wrong.
pub(crate) fn record_fits(opcode: u8, body: &[u8]) -> Result<(), &'static str> {
    let mut f = Fields { rest: body };
    match opcode {
        op::HEADER => {
            f.string()?; // profile
            f.string()?; // library
        }
        op::SCHEMA => {
            f.skip(2)?; // id
            f.string()?; // name
            f.string()?; // encoding
        }
        op::CHANNEL => {
            f.skip(4)?; // id, schema id
            f.string()?; // topic
            f.string()?; // message encoding
            f.string_map()?; // metadata
        }
        op::CHUNK => {
            f.skip(8 + 8 + 8 + 4)?; // start, end, uncompressed size and CRC
            f.string()?; // compression
        }
        op::CHUNK_INDEX => {
            f.skip(8 * 4)?; // start, end, chunk offset and length
            f.fixed_map(2 + 8)?; // message index offsets: channel id → offset
            f.skip(8)?; // message index length
            f.string()?; // compression
        }
        op::ATTACHMENT => {
            f.skip(8 + 8)?; // log and create time
            f.string()?; // name
            f.string()?; // media type
            f.skip(8)?; // data length (the crate checks it against the body)
            if f.rest.len() < 4 {
                return Err("the attachment has no room for its CRC");
            }
        }
        op::ATTACHMENT_INDEX => {
            f.skip(8 * 5)?; // offset, length, log and create time, data size
            f.string()?; // name
            f.string()?; // media type
        }
        op::METADATA => {
            f.string()?; // name
            f.string_map()?; // metadata
        }
        op::METADATA_INDEX => {
            f.skip(8 + 8)?; // offset, length
            f.string()?; // name
        }
        _ => {}
    }
    Ok(())
}

/// Magic, then the footer record: opcode, length, summary start, summary offset
/// start and summary CRC.
const FOOTER_RECORD_BYTES: u64 = 1 + 8 + 8 + 8 + 4;
const MAGIC_BYTES: u64 = 8;

/// Whether every record of the summary section of an MCAP file of `size` bytes
/// fits ([`record_fits`]): `Ok(false)` when one does not, or when a record runs past
/// the section (its summary must not be used). A file without a footer or without a
/// summary passes: the summary reader then finds none.
pub(crate) fn summary_fits(file: &mut (impl Read + Seek), size: u64) -> std::io::Result<bool> {
    let Some(footer_at) = size.checked_sub(MAGIC_BYTES + FOOTER_RECORD_BYTES) else {
        return Ok(true);
    };
    file.seek(SeekFrom::Start(footer_at))?;
    let mut footer = [0u8; FOOTER_RECORD_BYTES as usize];
    file.read_exact(&mut footer)?;
    // Always 8 bytes: fixed ranges of fixed-size buffers.
    let le64 = |b: &[u8]| u64::from_le_bytes(b.try_into().unwrap_or_default());
    // As the crate's summary reader takes the footer: by its opcode, whatever its
    // length field says (fuzz finding 8: a footer claiming 296 GB, whose summary
    // the crate read while this check took the file for one without a summary).
    if footer[0] != op::FOOTER {
        return Ok(true);
    }
    let summary_start = le64(&footer[9..17]);
    if summary_start == 0 {
        return Ok(true);
    }
    // A summary starting inside the footer would be parsed from the footer's bytes.
    if summary_start >= footer_at {
        return Ok(false);
    }
    file.seek(SeekFrom::Start(summary_start))?;
    let mut at = summary_start;
    let mut body = Vec::new();
    while at < footer_at {
        let mut head = [0u8; 9];
        if footer_at - at < 9 {
            return Ok(false);
        }
        file.read_exact(&mut head)?;
        let len = le64(&head[1..9]);
        let left = footer_at - at - 9;
        if len > left {
            return Ok(false);
        }
        // A chunk here would be read as the linear reader reads one, unguarded
        // ([`ChunkGuard`]); a summary section holds none.
        if head[0] == op::CHUNK {
            return Ok(false);
        }
        body.clear();
        // `len` is within the section, which is within the file.
        file.by_ref().take(len).read_to_end(&mut body)?;
        if body.len() as u64 != len || record_fits(head[0], &body).is_err() {
            return Ok(false);
        }
        at += 9 + len;
    }
    Ok(true)
}

/// The fixed part of a chunk record's body: start and end time, uncompressed size,
/// uncompressed CRC, then the compression name's u32 length (MCAP specification).
const CHUNK_FIXED_BYTES: u64 = 8 + 8 + 8 + 4 + 4;
/// An inner or top-level record's head: opcode and u64 length.
const RECORD_HEAD_BYTES: u64 = 9;

/// A damaged chunk the guard found: where the chunk record starts and why.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) struct DamagedChunk {
    pub(crate) chunk_at: u64,
    pub(crate) why: String,
}

/// Walks an MCAP file's top-level records ahead of the crate's linear reader (module
/// header). It looks at a record before any of its bytes are fed, with a reader of
/// its own (`source`), and checks only what the crate leaves unchecked; on anything
/// else it cannot follow (a record running past the file, the footer) it stops
/// walking and leaves the file to the crate, which reports it.
pub(crate) struct ChunkGuard<R> {
    source: R,
    /// Where `source` stands.
    position: u64,
    size: u64,
    /// The next top-level record to look at; `None` once walking stopped.
    next_record_at: Option<u64>,
    damaged: Option<DamagedChunk>,
}

impl<R: Read + Seek> ChunkGuard<R> {
    /// A guard over a file of `size` bytes, starting after the magic.
    pub(crate) fn new(source: R, size: u64) -> Self {
        ChunkGuard {
            source,
            position: 0,
            size,
            next_record_at: Some(MAGIC_BYTES),
            damaged: None,
        }
    }

    /// How many of the `want` bytes from offset `at` may be fed to the reader: all of
    /// them, unless a damaged chunk starts among them, then those before it. `Err`
    /// when the reader has everything before the damaged chunk (`at` is its start).
    pub(crate) fn allowed(&mut self, at: u64, want: u64) -> Result<u64, DamagedChunk> {
        let end = at.saturating_add(want);
        while self.damaged.is_none() {
            let Some(record_at) = self.next_record_at.filter(|r| *r < end) else {
                break;
            };
            // An unreadable file (`Err`) stops the walk: the feeding reader reports it.
            self.next_record_at = self.look_at(record_at).ok().flatten();
        }
        match &self.damaged {
            Some(d) if d.chunk_at <= at => Err(d.clone()),
            Some(d) if d.chunk_at < end => Ok(d.chunk_at - at),
            _ => Ok(want),
        }
    }

    /// Reads `buf.len()` bytes at `offset`; false when the file ends first.
    fn read_at(&mut self, offset: u64, buf: &mut [u8]) -> std::io::Result<bool> {
        if offset.saturating_add(buf.len() as u64) > self.size {
            return Ok(false);
        }
        // Relative seeks keep a buffered reader's buffer: the heads read are close.
        let delta = i64::try_from(i128::from(offset) - i128::from(self.position))
            .map_err(|_| std::io::Error::other("seek beyond i64"))?;
        self.source.seek_relative(delta)?;
        self.source.read_exact(buf)?;
        self.position = offset + buf.len() as u64;
        Ok(true)
    }

    fn u64_at(&mut self, offset: u64) -> std::io::Result<Option<u64>> {
        let mut b = [0u8; 8];
        Ok(self.read_at(offset, &mut b)?.then(|| u64::from_le_bytes(b)))
    }

    /// Looks at the top-level record at `record_at`: the next record's offset, or
    /// `None` to stop walking. A damaged chunk is kept in `self.damaged`.
    fn look_at(&mut self, record_at: u64) -> std::io::Result<Option<u64>> {
        let mut head = [0u8; RECORD_HEAD_BYTES as usize];
        if !self.read_at(record_at, &mut head)? {
            return Ok(None);
        }
        let len = u64::from_le_bytes(head[1..].try_into().unwrap_or_default());
        let body_at = record_at + RECORD_HEAD_BYTES;
        // The walk goes on after a record that ends within the file.
        let next = body_at.checked_add(len).filter(|e| *e <= self.size);
        match head[0] {
            op::FOOTER => Ok(None),
            // Even a chunk claiming more than the file holds: the crate reads its
            // records as far as they go (a truncated file) before it misses the rest.
            op::CHUNK => {
                if let Some(why) = self.chunk_damage(body_at, len)? {
                    self.damaged = Some(DamagedChunk {
                        chunk_at: record_at,
                        why,
                    });
                }
                Ok(next)
            }
            _ => Ok(next),
        }
    }

    /// Why the chunk whose body (of `len` bytes) starts at `body_at` would overflow
    /// the crate's count of its records, if it would. A chunk the crate refuses by
    /// itself (header past the body, records field past the body, compressed) passes.
    fn chunk_damage(&mut self, body_at: u64, len: u64) -> std::io::Result<Option<String>> {
        if len < CHUNK_FIXED_BYTES + 8 {
            return Ok(None);
        }
        let mut fixed = [0u8; CHUNK_FIXED_BYTES as usize];
        if !self.read_at(body_at, &mut fixed)? {
            return Ok(None);
        }
        let compression_len = u64::from(u32::from_le_bytes(
            fixed[28..32].try_into().unwrap_or_default(),
        ));
        if compression_len != 0 {
            return Ok(None); // a compressed chunk: the crate bounds its decompression
        }
        let header_bytes = CHUNK_FIXED_BYTES + 8;
        let Some(records_len) = self.u64_at(body_at + CHUNK_FIXED_BYTES)? else {
            return Ok(None);
        };
        if records_len > len - header_bytes {
            return Ok(None); // the crate refuses it (the records field runs past the chunk)
        }
        let records_at = body_at + header_bytes;
        let mut left = records_len;
        let mut at = records_at;
        while left > 0 {
            if left < RECORD_HEAD_BYTES {
                return Ok(Some(format!(
                    "the last {left} bytes of its records field (from byte {at}) are too few for a record's 9-byte head"
                )));
            }
            let Some(inner_len) = self.u64_at(at + 1)? else {
                return Ok(None);
            };
            if inner_len > left - RECORD_HEAD_BYTES {
                return Ok(Some(format!(
                    "the record at byte {at} inside it claims {inner_len} bytes, and {} are left in the chunk's records",
                    left - RECORD_HEAD_BYTES
                )));
            }
            at += RECORD_HEAD_BYTES + inner_len;
            left -= RECORD_HEAD_BYTES + inner_len;
        }
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn string(s: &[u8]) -> Vec<u8> {
        let mut v = (s.len() as u32).to_le_bytes().to_vec();
        v.extend_from_slice(s);
        v
    }

    fn channel(topic_len: u32, topic: &[u8]) -> Vec<u8> {
        let mut body = vec![1, 0, 1, 0];
        body.extend_from_slice(&topic_len.to_le_bytes());
        body.extend_from_slice(topic);
        body.extend(string(b"cdr"));
        let map = [string(b"offered_qos_profiles"), string(b"")].concat();
        body.extend_from_slice(&(map.len() as u32).to_le_bytes());
        body.extend(map);
        body
    }

    #[test]
    fn a_string_longer_than_its_record_is_refused() {
        assert_eq!(record_fits(op::CHANNEL, &channel(4, b"/rig")), Ok(()));
        let e = record_fits(op::CHANNEL, &channel(1_412_395_877, b"/rig")).unwrap_err();
        assert!(e.contains("string's length"), "{e}");
        // A metadata map whose value runs past the end.
        let mut body = channel(4, b"/rig");
        let n = body.len();
        body[n - 4..].copy_from_slice(&1000u32.to_le_bytes());
        assert!(record_fits(op::CHANNEL, &body).is_err());
        // Truncated anywhere: refused or (a message body) left to the crate.
        let whole = channel(4, b"/rig");
        for cut in 0..whole.len() {
            assert!(
                record_fits(op::CHANNEL, &whole[..cut]).is_err(),
                "cut at {cut}"
            );
        }
    }

    /// Magic, then one Chunk record whose records field is `records`, compressed by
    /// `compression`, then a Data End record.
    fn file_with_chunk(compression: &[u8], records: &[u8]) -> Vec<u8> {
        let mut body = vec![0u8; 8 + 8 + 8 + 4];
        body.extend(string(compression));
        body.extend_from_slice(&(records.len() as u64).to_le_bytes());
        body.extend_from_slice(records);
        let mut file = mcap::MAGIC.to_vec();
        file.push(op::CHUNK);
        file.extend_from_slice(&(body.len() as u64).to_le_bytes());
        file.extend(body);
        file.push(0x0F);
        file.extend_from_slice(&4u64.to_le_bytes());
        file.extend_from_slice(&[0; 4]);
        file
    }

    fn inner_record(opcode: u8, body_len: u64, body: &[u8]) -> Vec<u8> {
        let mut r = vec![opcode];
        r.extend_from_slice(&body_len.to_le_bytes());
        r.extend_from_slice(body);
        r
    }

    fn guard_of(file: &[u8]) -> ChunkGuard<std::io::Cursor<&[u8]>> {
        ChunkGuard::new(std::io::Cursor::new(file), file.len() as u64)
    }

    #[test]
    fn the_chunk_guard_stops_the_feed_before_a_chunk_whose_records_overrun_it() {
        // A Schema-like record of 4 bytes, then an empty record claiming `second_len`.
        let two_records = |second_len: u64| {
            [
                inner_record(0x03, 4, &[1, 2, 3, 4]),
                inner_record(0x05, second_len, &[]),
            ]
            .concat()
        };
        let good = two_records(0);
        let file = file_with_chunk(b"", &good);
        let mut g = guard_of(&file);
        assert_eq!(g.allowed(0, 8), Ok(8));
        assert_eq!(
            g.allowed(8, file.len() as u64 - 8),
            Ok(file.len() as u64 - 8)
        );

        // The second record claims one byte more than is left.
        let over = two_records(1);
        let file = file_with_chunk(b"", &over);
        let mut g = guard_of(&file);
        assert_eq!(g.allowed(0, 8), Ok(8));
        let e = g.allowed(8, 100).unwrap_err();
        assert_eq!(e.chunk_at, 8);
        assert!(
            e.why.contains("claims 1 bytes, and 0 are left"),
            "{}",
            e.why
        );
        // Asked from before the chunk: the bytes before it, then the refusal.
        let mut g = guard_of(&file);
        assert_eq!(g.allowed(0, 100), Ok(8));
        assert!(g.allowed(8, 92).is_err());

        // Fewer bytes left than a record head.
        let short = [inner_record(0x03, 0, &[]), vec![0x05, 0, 0]].concat();
        let file = file_with_chunk(b"", &short);
        let mut g = guard_of(&file);
        assert_eq!(g.allowed(0, 1000), Ok(8));
        let e = g.allowed(8, 1000).unwrap_err();
        assert!(
            e.why.contains("too few for a record's 9-byte head"),
            "{}",
            e.why
        );
        // The same bytes in a compressed chunk are the decompressor's to bound.
        let file = file_with_chunk(b"zstd", &short);
        assert_eq!(
            guard_of(&file).allowed(0, file.len() as u64),
            Ok(file.len() as u64)
        );
        // A chunk cut before its records: the crate reports the missing bytes.
        let mut file = file_with_chunk(b"", &over);
        file.truncate(20);
        assert_eq!(guard_of(&file).allowed(0, 20), Ok(20));
        // A chunk claiming more than the file holds, whose records (all present)
        // overrun their field: refused as well (the fuzzer's finding 7 is such a file).
        let mut file = file_with_chunk(b"", &short);
        file.truncate(file.len() - 13); // no Data End
        file[9..17].copy_from_slice(&5981u64.to_le_bytes());
        let mut g = guard_of(&file);
        assert_eq!(g.allowed(0, 1000), Ok(8));
        assert!(g.allowed(8, 1000).is_err());
    }

    /// The footer is taken by its opcode, as the crate's summary reader takes it
    /// (fuzz finding 8): a damaged summary is found whatever the footer's length
    /// field says; a summary starting inside the footer, or holding a chunk, is not
    /// used.
    #[test]
    fn a_summary_is_checked_whatever_the_footer_length_says() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
        let bytes = std::fs::read(root.join("tests/data/steady.mcap")).unwrap();
        let fits = |b: &[u8]| summary_fits(&mut std::io::Cursor::new(b), b.len() as u64).unwrap();
        assert!(fits(&bytes));
        let footer_at = bytes.len() - 8 - FOOTER_RECORD_BYTES as usize;
        let summary_start =
            u64::from_le_bytes(bytes[footer_at + 9..footer_at + 17].try_into().unwrap()) as usize;
        assert_eq!(
            bytes[summary_start],
            op::SCHEMA,
            "the summary starts with a Schema"
        );
        let mut b = bytes.clone();
        b[footer_at + 1..footer_at + 9].copy_from_slice(&296_352_743_444u64.to_le_bytes());
        assert!(fits(&b), "an odd footer length alone damages nothing");
        // The schema's name claims 2 GB.
        let name_len_at = summary_start + 9 + 2;
        b[name_len_at..name_len_at + 4].copy_from_slice(&0x7fff_ffffu32.to_le_bytes());
        assert!(!fits(&b));
        // The summary starting inside the footer.
        let mut b = bytes.clone();
        b[footer_at + 9..footer_at + 17].copy_from_slice(&(footer_at as u64 + 3).to_le_bytes());
        assert!(!fits(&b));
        // A Chunk record in the summary.
        let mut b = bytes.clone();
        b[summary_start] = op::CHUNK;
        assert!(!fits(&b));
    }

    #[test]
    fn an_attachment_without_room_for_its_crc_is_refused() {
        let mut body = vec![0u8; 16];
        body.extend(string(b"a.txt"));
        body.extend(string(b"text/plain"));
        body.extend_from_slice(&0u64.to_le_bytes());
        assert!(record_fits(op::ATTACHMENT, &body).is_err());
        body.extend_from_slice(&0u32.to_le_bytes());
        assert_eq!(record_fits(op::ATTACHMENT, &body), Ok(()));
    }

    #[test]
    fn every_record_of_the_bundled_bags_fits_and_their_summaries_pass() {
        use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader};
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data");
        let mut files = 0;
        let mut stack = vec![root];
        while let Some(dir) = stack.pop() {
            for entry in std::fs::read_dir(&dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    stack.push(path);
                    continue;
                }
                if path.extension().is_none_or(|e| e != "mcap") {
                    continue;
                }
                let bytes = std::fs::read(&path).unwrap();
                let mut file = std::io::Cursor::new(&bytes);
                assert!(
                    summary_fits(&mut file, bytes.len() as u64).unwrap(),
                    "{path:?}"
                );
                let mut reader = LinearReader::new();
                let mut rest = &bytes[..];
                while let Some(event) = reader.next_event() {
                    match event {
                        Ok(LinearReadEvent::ReadRequest(need)) => {
                            let n = need.min(rest.len());
                            reader.insert(n).copy_from_slice(&rest[..n]);
                            reader.notify_read(n);
                            rest = &rest[n..];
                        }
                        Ok(LinearReadEvent::Record { opcode, data }) => {
                            assert_eq!(record_fits(opcode, data), Ok(()), "{path:?} {opcode}");
                        }
                        // Damaged test bags end early; what came before was checked.
                        Err(_) => break,
                    }
                }
                files += 1;
            }
        }
        assert!(files >= 5, "{files} MCAP files under tests/data");
    }
}
