//! Reading one rosbag2 MCAP file: topics (from the summary, or a linear scan
//! when the summary is missing or broken) and messages (always a linear scan
//! of the records, so a truncated tail or a bad index loses nothing before
//! the damage). Chunk CRCs are checked before a chunk's messages are used.
//!
//! Messages stream: when the summary has chunk indexes, the file is read
//! record by record and a message is handed on as soon as no chunk still
//! unread can hold an earlier one (from the chunks' start times), so memory
//! stays at about a chunk however long the bag. Without a summary (a
//! truncated or damaged file, or an unchunked one) the whole file is read
//! and sorted, which is what salvaging needs anyway.
//!
//! Bounds: a record is buffered only as far as the file holds it, so a length
//! field beyond the end of the file allocates nothing beyond the file. A chunk's
//! decompressed content is allocated as its header claims, up to max(file size,
//! 64 MiB) (`MIN_RECORD_LIMIT_BYTES`), one chunk at a time. Every record is
//! checked by [`super::mcap_check`] before the crate parses it (the crate reserves
//! a string's claimed length before reading it). Past that, memory is
//! the messages held: about a chunk's when streaming, all of them (decompressed)
//! when the file is read whole.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

use super::mcap_check;
use super::qos;
use super::reader::{RawMessage, TopicInfo};
use super::BagError;

/// Largest record or decompressed chunk accepted beyond the file size. A
/// corrupt length field must not make the reader allocate more than this.
const MIN_RECORD_LIMIT_BYTES: usize = 64 * 1024 * 1024;

struct ChannelInfo {
    topic: Arc<str>,
    type_name: Arc<str>,
    message_encoding: String,
    qos_text: Option<String>,
    message_count: u64,
}

#[derive(Default)]
struct Scan {
    schemas: BTreeMap<u16, Arc<str>>,
    channels: BTreeMap<u16, ChannelInfo>,
    messages: Vec<RawMessage>,
    error: Option<BagError>,
    profile: Option<String>,
    message_count: u64,
    last_log_time_ns: Option<i64>,
}

impl Scan {
    /// Where the reading stopped: messages so far, the last log time, byte `at` of `total`.
    fn reached(&self, at: u64, total: u64) -> String {
        let last = self
            .last_log_time_ns
            .map_or(String::new(), |t| format!(", last log time {t} ns"));
        format!(
            "reading records after {} messages{last} (read {at} of {total} bytes)",
            self.message_count
        )
    }

    /// The error of a record that could not be read at byte `at` of `total`.
    fn mcap_error(&self, path: &Path, source: mcap::McapError, at: u64, total: u64) -> BagError {
        BagError::Mcap {
            path: path.to_path_buf(),
            what: self.reached(at, total),
            source,
        }
    }

    /// A record [`mcap_check::record_fits`] refused (`why`).
    fn damaged_record(&self, path: &Path, opcode: u8, why: &str, at: u64, total: u64) -> BagError {
        let name = mcap_check::record_name(opcode);
        BagError::invalid(
            path,
            format!(
                "{}: a damaged {name} record (opcode {opcode:#04x}): {why}",
                self.reached(at, total)
            ),
        )
    }

    /// A chunk [`mcap_check::ChunkGuard`] refused; nothing of it was read.
    fn damaged_chunk(
        &self,
        path: &Path,
        damaged: &mcap_check::DamagedChunk,
        total: u64,
    ) -> BagError {
        BagError::invalid(
            path,
            format!(
                "{}: a damaged Chunk record at byte {}: {} (none of its messages is used)",
                self.reached(damaged.chunk_at, total),
                damaged.chunk_at,
                damaged.why
            ),
        )
    }

    /// Takes in one record: schemas and channels are remembered, a message is
    /// counted and, with `keep_data`, returned.
    fn record(
        &mut self,
        path: &Path,
        record: Record<'_>,
        keep_data: bool,
    ) -> Result<Option<RawMessage>, BagError> {
        match record {
            Record::Header(h) => self.profile = Some(h.profile),
            Record::Schema { header, .. } => {
                self.schemas
                    .insert(header.id, Arc::from(header.name.as_str()));
            }
            Record::Channel(c) => {
                if self.channels.contains_key(&c.id) {
                    return Ok(None); // the summary repeats the channels
                }
                let type_name = self
                    .schemas
                    .get(&c.schema_id)
                    .cloned()
                    .unwrap_or_else(|| Arc::from(""));
                self.channels.insert(
                    c.id,
                    ChannelInfo {
                        topic: Arc::from(c.topic.as_str()),
                        type_name,
                        message_encoding: c.message_encoding,
                        qos_text: c.metadata.get("offered_qos_profiles").cloned(),
                        message_count: 0,
                    },
                );
            }
            Record::Message { header, data } => {
                let Some(channel) = self.channels.get_mut(&header.channel_id) else {
                    return Err(BagError::invalid(
                        path,
                        format!(
                            "message {} (sequence {}) is on channel {} that no channel record defines",
                            self.message_count, header.sequence, header.channel_id
                        ),
                    ));
                };
                let Ok(log_time_ns) = i64::try_from(header.log_time) else {
                    return Err(BagError::invalid(
                        path,
                        format!(
                            "message {} on {}: log time {} ns is beyond year 2262",
                            self.message_count, channel.topic, header.log_time
                        ),
                    ));
                };
                channel.message_count += 1;
                self.message_count += 1;
                self.last_log_time_ns = Some(log_time_ns);
                if keep_data {
                    return Ok(Some(RawMessage {
                        topic: channel.topic.clone(),
                        type_name: channel.type_name.clone(),
                        log_time_ns,
                        data: data.into_owned(),
                    }));
                }
            }
            _ => {}
        }
        Ok(None)
    }
}

fn read_file(path: &Path) -> Result<Vec<u8>, BagError> {
    std::fs::read(path).map_err(|e| BagError::io(path, "reading the MCAP file", e))
}

/// Scans the records of `bytes`; stops at the first error and keeps it.
/// With `keep_data` false only counts messages.
///
/// First with every chunk's CRC checked before its messages are used, so a
/// corrupted chunk gives no messages. If that ends because the file ends in
/// the middle of a record (truncated file), scans again without the
/// pre-check: the bytes present are the original ones, and the complete
/// records of the cut chunk are kept.
fn scan(path: &Path, bytes: &[u8], keep_data: bool) -> Scan {
    let checked = scan_with(path, bytes, keep_data, true);
    let truncated = matches!(
        &checked.error,
        Some(BagError::Mcap {
            source: mcap::McapError::UnexpectedEof,
            ..
        })
    );
    if !truncated {
        return checked;
    }
    let salvaged = scan_with(path, bytes, keep_data, false);
    let count = |s: &Scan| s.channels.values().map(|c| c.message_count).sum::<u64>();
    if count(&salvaged) >= count(&checked) {
        salvaged
    } else {
        checked
    }
}

/// [`scan_into`], shielded: the mcap crate's linear reader can panic on some corrupt
/// inputs (an arithmetic overflow on a damaged chunk length, found by the no-panic
/// property test). A panic there becomes an error naming the file, and the messages
/// read before it are kept.
fn scan_with(path: &Path, bytes: &[u8], keep_data: bool, precheck_chunks: bool) -> Scan {
    let mut out = Scan::default();
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        scan_into(&mut out, path, bytes, keep_data, precheck_chunks)
    }));
    if outcome.is_err() {
        let count: u64 = out.channels.values().map(|c| c.message_count).sum();
        out.error = Some(BagError::invalid(
            path,
            format!("the MCAP data is corrupt after {count} messages (the record parser gave up)"),
        ));
    }
    out
}

fn scan_into(out: &mut Scan, path: &Path, bytes: &[u8], keep_data: bool, precheck_chunks: bool) {
    let limit = bytes.len().max(MIN_RECORD_LIMIT_BYTES);
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_prevalidate_chunk_crcs(precheck_chunks)
            .with_record_length_limit(limit),
    );
    let mut remaining = bytes;
    let total = bytes.len() as u64;
    let mut guard = mcap_check::ChunkGuard::new(std::io::Cursor::new(bytes), total);
    while let Some(event) = reader.next_event() {
        let at = (bytes.len() - remaining.len()) as u64;
        let record = match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let n = match guard.allowed(at, need.min(remaining.len()) as u64) {
                    // At most `need`, a usize.
                    Ok(n) => n as usize,
                    Err(damaged) => {
                        out.error = Some(out.damaged_chunk(path, &damaged, total));
                        break;
                    }
                };
                reader.insert(n).copy_from_slice(&remaining[..n]);
                reader.notify_read(n);
                remaining = &remaining[n..];
                continue;
            }
            Ok(LinearReadEvent::Record { opcode, data }) => {
                match mcap_check::record_fits(opcode, data) {
                    Ok(()) => mcap::parse_record(opcode, data)
                        .map_err(|source| out.mcap_error(path, source, at, total)),
                    Err(why) => Err(out.damaged_record(path, opcode, why, at, total)),
                }
            }
            Err(e) => Err(out.mcap_error(path, e, at, total)),
        };
        let taken = record.and_then(|r| out.record(path, r, keep_data));
        match taken {
            Ok(Some(message)) => out.messages.push(message),
            Ok(None) => {}
            Err(e) => {
                out.error = Some(e);
                break;
            }
        }
    }
}

fn topics_from(scan: &Scan, path: &Path) -> Vec<TopicInfo> {
    let mut topics: Vec<TopicInfo> = Vec::new();
    for c in scan.channels.values() {
        let offered_qos = match c.qos_text.as_deref().map(qos::parse_offered_qos_str) {
            None => Vec::new(),
            Some(Ok(q)) => q,
            Some(Err(e)) => {
                tracing::warn!("{}: topic {}: {e}; QoS ignored", path.display(), c.topic);
                Vec::new()
            }
        };
        match topics
            .iter_mut()
            .find(|t| *t.name == *c.topic && *t.type_name == *c.type_name)
        {
            Some(t) => t.message_count += c.message_count,
            None => topics.push(TopicInfo {
                name: c.topic.to_string(),
                type_name: c.type_name.to_string(),
                serialization_format: c.message_encoding.clone(),
                message_count: c.message_count,
                offered_qos,
            }),
        }
    }
    topics
}

/// Topics of an MCAP file, with counts from its statistics record or, when
/// the summary is missing or broken, from a scan (counting what is readable).
pub(crate) fn topics(path: &Path) -> Result<Vec<TopicInfo>, BagError> {
    {
        use std::io::Read;
        let mut magic = [0u8; 8];
        let mut file = std::fs::File::open(path)
            .map_err(|e| BagError::io(path, "opening the MCAP file", e))?;
        let n = file
            .read(&mut magic)
            .map_err(|e| BagError::io(path, "reading the MCAP file", e))?;
        if !magic[..n].starts_with(mcap::MAGIC) {
            return Err(BagError::invalid(
                path,
                "not an MCAP file (bad magic bytes at the start)",
            ));
        }
    }
    // From the summary alone when it has statistics: a large bag is not read.
    if let Some(summary) = read_summary(path)? {
        if let Some(stats) = &summary.stats {
            let mut s = Scan::default();
            for (id, schema) in &summary.schemas {
                s.schemas.insert(*id, Arc::from(schema.name.as_str()));
            }
            let mut ids: Vec<_> = summary.channels.keys().copied().collect();
            ids.sort_unstable();
            for id in ids {
                let Some(c) = summary.channels.get(&id) else {
                    continue;
                };
                s.channels.insert(
                    id,
                    ChannelInfo {
                        topic: Arc::from(c.topic.as_str()),
                        type_name: c
                            .schema
                            .as_ref()
                            .map_or_else(|| Arc::from(""), |sc| Arc::from(sc.name.as_str())),
                        message_encoding: c.message_encoding.clone(),
                        qos_text: c.metadata.get("offered_qos_profiles").cloned(),
                        message_count: stats.channel_message_counts.get(&id).copied().unwrap_or(0),
                    },
                );
            }
            return Ok(topics_from(&s, path));
        }
    }
    let bytes = read_file(path)?;
    let mut s = scan(path, &bytes, false);
    match s.error.take() {
        // Nothing readable: the damage is the answer, not an empty topic list.
        Some(e) if s.channels.is_empty() => Err(e),
        Some(e) => {
            tracing::warn!("{e}; topics list what could be read");
            Ok(topics_from(&s, path))
        }
        None => Ok(topics_from(&s, path)),
    }
}

/// Messages of one MCAP file in log-time order (stable: file order on ties),
/// then its error if it is damaged. Opens the file on the first `next`:
/// streaming when the summary indexes the chunks, else read whole.
pub(crate) fn messages(path: PathBuf) -> impl Iterator<Item = Result<RawMessage, BagError>> + Send {
    let mut source: Option<Box<dyn Iterator<Item = Result<RawMessage, BagError>> + Send>> = None;
    std::iter::from_fn(move || {
        source
            .get_or_insert_with(|| match Stream::open(&path) {
                Ok(Some(stream)) => Box::new(stream),
                Ok(None) => Box::new(whole_file_messages(&path)),
                Err(e) => Box::new(std::iter::once(Err(e))),
            })
            .next()
    })
}

fn warn_profile(path: &Path, profile: Option<&str>) {
    if let Some(profile) = profile {
        if profile != "ros2" {
            tracing::warn!(
                "{}: MCAP profile is `{profile}`, not `ros2`",
                path.display()
            );
        }
    }
}

/// The whole file read and scanned at once, messages sorted.
fn whole_file_messages(path: &Path) -> std::vec::IntoIter<Result<RawMessage, BagError>> {
    let mut items: Vec<Result<RawMessage, BagError>> = Vec::new();
    match read_file(path) {
        Err(e) => items.push(Err(e)),
        Ok(bytes) => {
            let mut s = scan(path, &bytes, true);
            warn_profile(path, s.profile.as_deref());
            s.messages.sort_by_key(|m| m.log_time_ns);
            items.extend(s.messages.into_iter().map(Ok));
            items.extend(s.error.map(Err));
        }
    }
    items.into_iter()
}

/// Reads the summary section with seeks, without reading the data section.
/// `None` when there is none or it cannot be read (the caller then scans).
fn read_summary(path: &Path) -> Result<Option<mcap::Summary>, BagError> {
    use mcap::sans_io::summary_reader::{SummaryReadEvent, SummaryReader, SummaryReaderOptions};
    use std::io::{Read, Seek};
    let io = |what: &'static str| move |e| BagError::io(path, what, e);
    let mut file = std::fs::File::open(path).map_err(io("opening the MCAP file"))?;
    let size = file
        .metadata()
        .map_err(io("reading the MCAP file's size"))?
        .len();
    let limit = usize::try_from(size)
        .unwrap_or(usize::MAX)
        .max(MIN_RECORD_LIMIT_BYTES);
    // The summary reader parses its records without a hook in between: they are
    // checked first, and a summary with a damaged record is not used.
    match mcap_check::summary_fits(&mut file, size) {
        Ok(true) => {}
        Ok(false) | Err(_) => return Ok(None),
    }
    file.rewind().map_err(io("seeking the MCAP file"))?;
    // The summary reader can panic on corrupt input; a failure here only means
    // "no usable summary": the linear scan then says what is wrong.
    let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut reader = SummaryReader::new_with_options(
            SummaryReaderOptions::default()
                .with_file_size(size)
                .with_record_length_limit(limit),
        );
        while let Some(event) = reader.next_event() {
            match event {
                Ok(SummaryReadEvent::ReadRequest(need)) => {
                    let n = file.read(reader.insert(need)).ok()?;
                    reader.notify_read(n);
                }
                Ok(SummaryReadEvent::SeekRequest(to)) => {
                    let at = file.seek(to).ok()?;
                    reader.notify_seeked(at);
                }
                Err(_) => return None,
            }
        }
        reader.finish()
    }));
    Ok(outcome.ok().flatten())
}

/// A message waiting for its turn, ordered by (log time, file order).
struct Waiting(RawMessage, u64);

impl PartialEq for Waiting {
    fn eq(&self, other: &Self) -> bool {
        (self.0.log_time_ns, self.1) == (other.0.log_time_ns, other.1)
    }
}
impl Eq for Waiting {}
impl PartialOrd for Waiting {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Waiting {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        (self.0.log_time_ns, self.1).cmp(&(other.0.log_time_ns, other.1))
    }
}

/// What one reader event gave.
enum Event {
    /// Bytes were read; records of the bytes before this offset are all out.
    Requested(u64),
    /// A record, and the message if it was one.
    Record(Option<RawMessage>),
}

/// Streaming reader of a chunked MCAP file with a summary.
struct Stream {
    path: PathBuf,
    file: std::io::BufReader<std::fs::File>,
    size: u64,
    reader: LinearReader,
    state: Scan,
    /// Bytes handed to the reader.
    fed: u64,
    /// Looks at each record before its bytes are fed (a reader of its own).
    guard: mcap_check::ChunkGuard<std::io::BufReader<std::fs::File>>,
    /// Chunk end offsets, ascending, and the earliest message start time of
    /// the chunks from each one on.
    chunk_ends: Vec<u64>,
    later_start_ns: Vec<i64>,
    waiting: std::collections::BinaryHeap<std::cmp::Reverse<Waiting>>,
    /// Messages up to this log time can go: no unread chunk starts earlier.
    release_ns: i64,
    sequence: u64,
    done: bool,
}

impl Stream {
    /// `Ok(None)` when the file has no usable chunk index (read it whole).
    fn open(path: &Path) -> Result<Option<Stream>, BagError> {
        let Some(summary) = read_summary(path)? else {
            return Ok(None);
        };
        if summary.chunk_indexes.is_empty() {
            return Ok(None);
        }
        let file = std::fs::File::open(path)
            .map_err(|e| BagError::io(path, "opening the MCAP file", e))?;
        let size = file
            .metadata()
            .map_err(|e| BagError::io(path, "reading the MCAP file's size", e))?
            .len();
        let mut chunks: Vec<(u64, i64)> = summary
            .chunk_indexes
            .iter()
            .map(|c| {
                (
                    c.chunk_start_offset.saturating_add(c.chunk_length),
                    i64::try_from(c.message_start_time).unwrap_or(i64::MAX),
                )
            })
            .collect();
        chunks.sort_unstable();
        let chunk_ends: Vec<u64> = chunks.iter().map(|c| c.0).collect();
        let mut later_start_ns = vec![i64::MAX; chunks.len()];
        let mut earliest = i64::MAX;
        for (i, c) in chunks.iter().enumerate().rev() {
            earliest = earliest.min(c.1);
            later_start_ns[i] = earliest;
        }
        let limit = usize::try_from(size)
            .unwrap_or(usize::MAX)
            .max(MIN_RECORD_LIMIT_BYTES);
        let reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_validate_chunk_crcs(true)
                .with_prevalidate_chunk_crcs(true)
                .with_record_length_limit(limit),
        );
        let guard_file = std::fs::File::open(path)
            .map_err(|e| BagError::io(path, "opening the MCAP file", e))?;
        let guard = mcap_check::ChunkGuard::new(
            std::io::BufReader::with_capacity(1 << 14, guard_file),
            size,
        );
        Ok(Some(Stream {
            path: path.to_path_buf(),
            file: std::io::BufReader::with_capacity(1 << 16, file),
            size,
            reader,
            state: Scan::default(),
            fed: 0,
            guard,
            chunk_ends,
            later_start_ns,
            waiting: std::collections::BinaryHeap::new(),
            release_ns: i64::MIN,
            sequence: 0,
            done: false,
        }))
    }

    /// At a read request every record of the bytes fed before it has been
    /// yielded (`yielded_up_to`), so only chunks ending beyond them can hold
    /// earlier messages. A chunk is fed whole before its first message.
    fn update_release(&mut self, yielded_up_to: u64) {
        let first_unread = self.chunk_ends.partition_point(|end| *end <= yielded_up_to);
        self.release_ns = self
            .later_start_ns
            .get(first_unread)
            .copied()
            .unwrap_or(i64::MAX);
    }

    fn fail(&mut self, error: BagError) {
        self.state.error.get_or_insert(error);
        self.done = true;
        self.release_ns = i64::MAX;
    }

    /// Advances the reader by one event; false when it has ended.
    fn step(&mut self) -> bool {
        use std::io::Read;
        let Stream {
            reader,
            state,
            file,
            fed,
            path,
            size,
            guard,
            ..
        } = self;
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            let event = reader.next_event()?;
            Some(match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    // Everything fed before this request has been yielded.
                    let yielded_up_to = *fed;
                    // Never more than the file still holds: the reader asks for what a
                    // record's length field claims, before any of it is there.
                    let left = usize::try_from(size.saturating_sub(*fed)).unwrap_or(usize::MAX);
                    let allowed = match guard.allowed(*fed, need.min(left) as u64) {
                        // At most `need`, a usize.
                        Ok(n) => n as usize,
                        Err(damaged) => {
                            return Some(Err(state.damaged_chunk(path, &damaged, *size)))
                        }
                    };
                    let buffer = reader.insert(allowed);
                    let mut n = 0;
                    while n < buffer.len() {
                        match file.read(&mut buffer[n..]) {
                            Ok(0) => break,
                            Ok(k) => n += k,
                            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                            Err(e) => {
                                return Some(Err(BagError::io(
                                    path.as_path(),
                                    "reading the MCAP file",
                                    e,
                                )))
                            }
                        }
                    }
                    reader.notify_read(n);
                    *fed += n as u64;
                    Ok(Event::Requested(yielded_up_to))
                }
                Ok(LinearReadEvent::Record { opcode, data }) => {
                    let at = *fed;
                    if let Err(why) = mcap_check::record_fits(opcode, data) {
                        return Some(Err(state.damaged_record(path, opcode, why, at, *size)));
                    }
                    match mcap::parse_record(opcode, data) {
                        Ok(record) => state.record(path, record, true).map(Event::Record),
                        Err(source) => Err(state.mcap_error(path, source, at, *size)),
                    }
                }
                Err(source) => Err(state.mcap_error(path, source, *fed, *size)),
            })
        }));
        match outcome {
            Ok(None) => {
                self.done = true;
                self.release_ns = i64::MAX;
                false
            }
            Ok(Some(Ok(Event::Requested(yielded_up_to)))) => {
                self.update_release(yielded_up_to);
                true
            }
            Ok(Some(Ok(Event::Record(None)))) => true,
            Ok(Some(Ok(Event::Record(Some(message))))) => {
                self.sequence += 1;
                self.waiting
                    .push(std::cmp::Reverse(Waiting(message, self.sequence)));
                true
            }
            Ok(Some(Err(e))) => {
                self.fail(e);
                false
            }
            Err(_) => {
                let count = self.state.message_count;
                let e = BagError::invalid(
                    &self.path,
                    format!(
                        "the MCAP data is corrupt after {count} messages (the record parser gave up)"
                    ),
                );
                self.fail(e);
                false
            }
        }
    }
}

impl Iterator for Stream {
    type Item = Result<RawMessage, BagError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(std::cmp::Reverse(w)) = self.waiting.peek() {
                if w.0.log_time_ns <= self.release_ns {
                    return self.waiting.pop().map(|std::cmp::Reverse(w)| Ok(w.0));
                }
            }
            if self.done {
                if self.state.profile.is_some() {
                    warn_profile(&self.path, self.state.profile.take().as_deref());
                }
                return self.state.error.take().map(Err);
            }
            self.step();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        let path = Path::new("garbage.mcap");
        let mut bytes = mcap::MAGIC.to_vec();
        bytes.extend_from_slice(&[0x01, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x7f, 0, 0]);
        let s = scan(path, &bytes, true);
        assert!(s.messages.is_empty());
        let e = s.error.expect("an error");
        assert!(e.to_string().contains("garbage.mcap"), "{e}");
        let s = scan(path, b"not an mcap at all", true);
        assert!(s.error.is_some());
    }

    use crate::bag::{BagWriter, QosProfile, WriterOptions};
    use crate::msgs::Float64;

    /// A bag of `count` Float64 samples in small chunks; `time_of(k)` gives
    /// the log time of the k-th one written.
    fn small_chunk_bag(dir: &Path, count: i64, time_of: impl Fn(i64) -> i64) -> PathBuf {
        small_chunk_bag_with(dir, count, time_of, true)
    }

    fn small_chunk_bag_with(
        dir: &Path,
        count: i64,
        time_of: impl Fn(i64) -> i64,
        compress: bool,
    ) -> PathBuf {
        let path = dir.join("chunks.mcap");
        let mut w = BagWriter::create_file_with_options(
            &path,
            WriterOptions {
                chunk_size_bytes: 2048,
                compress,
            },
        )
        .unwrap();
        let topic = w
            .add_topic(
                "/rig/shaft_speed",
                "std_msgs/msg/Float64",
                &[QosProfile::reliable_volatile(10)],
            )
            .unwrap();
        for k in 0..count {
            w.write(topic, time_of(k), &Float64 { data: k as f64 })
                .unwrap();
        }
        w.finish().unwrap();
        path
    }

    fn payloads(messages: &[RawMessage]) -> Vec<(i64, f64)> {
        messages
            .iter()
            .map(|m| {
                let v: Float64 = crate::bag::cdr::decode(&m.data).unwrap();
                (m.log_time_ns, v.data)
            })
            .collect()
    }

    #[test]
    fn stream_holds_about_one_chunk_of_an_ordered_bag() {
        let dir = tempfile::tempdir().unwrap();
        let path = small_chunk_bag(dir.path(), 20_000, |k| 1_000_000_000 + k * 1_000_000);
        let mut stream = Stream::open(&path).unwrap().expect("a chunked bag streams");
        assert!(
            stream.chunk_ends.len() > 50,
            "{} chunks",
            stream.chunk_ends.len()
        );
        let mut read = Vec::new();
        let mut most_waiting = 0;
        while let Some(item) = stream.next() {
            most_waiting = most_waiting.max(stream.waiting.len());
            read.push(item.unwrap());
        }
        assert_eq!(read.len(), 20_000);
        let values = payloads(&read);
        assert!(values.iter().enumerate().all(|(k, v)| v.1 == k as f64));
        // 2 KiB chunks hold ~60 samples: the stream never holds more than two.
        assert!(most_waiting < 200, "held {most_waiting} messages at once");
    }

    #[test]
    fn stream_orders_overlapping_chunks_like_a_full_sort() {
        let dir = tempfile::tempdir().unwrap();
        // Written out of log-time order: a saw tooth whose teeth span many
        // chunks, so chunk time ranges overlap.
        let path = small_chunk_bag(dir.path(), 3000, |k| {
            1_000_000_000 + (k % 700) * 3_000_000 + (k / 700) * 1_000_000
        });
        let streamed: Vec<RawMessage> = Stream::open(&path)
            .unwrap()
            .expect("streams")
            .map(|m| m.unwrap())
            .collect();
        let whole: Vec<RawMessage> = whole_file_messages(&path).map(|m| m.unwrap()).collect();
        assert_eq!(streamed.len(), 3000);
        assert!(streamed
            .windows(2)
            .all(|w| w[0].log_time_ns <= w[1].log_time_ns));
        assert_eq!(payloads(&streamed), payloads(&whole));
    }

    /// Offsets of the top-level Chunk records of an MCAP file.
    fn chunk_offsets(bytes: &[u8]) -> Vec<usize> {
        let mut at = 8;
        let mut chunks = Vec::new();
        while at + 9 <= bytes.len() {
            let len = u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
            match bytes[at] {
                0x06 => chunks.push(at),
                0x02 => break,
                _ => {}
            }
            at += 9 + len;
        }
        chunks
    }

    /// An uncompressed chunk whose second record claims more bytes than its chunk
    /// holds (the `mcap` crate's overflow, fuzz finding 7), its CRC zeroed so no CRC
    /// check stops it first: both readers stop at that chunk with an error naming it,
    /// after every message of the chunks before it, in order, and nothing of it.
    #[test]
    fn a_record_running_past_its_uncompressed_chunk_ends_the_reading_at_that_chunk() {
        let dir = tempfile::tempdir().unwrap();
        let path = small_chunk_bag_with(dir.path(), 300, |k| k * 1_000_000, false);
        let mut bytes = std::fs::read(&path).unwrap();
        let chunks = chunk_offsets(&bytes);
        assert!(chunks.len() >= 4, "{} chunks", chunks.len());
        let c = chunks[2];
        // Body: start, end, uncompressed size, CRC (at +24), compression "" (+28),
        // records length (+32), records (+40).
        let body = c + 9;
        assert_eq!(&bytes[body + 28..body + 32], &[0, 0, 0, 0], "uncompressed");
        bytes[body + 24..body + 28].fill(0);
        let records_len = u64::from_le_bytes(bytes[body + 32..body + 40].try_into().unwrap());
        let first = body + 40;
        let first_len = u64::from_le_bytes(bytes[first + 1..first + 9].try_into().unwrap());
        let second = first + 9 + first_len as usize;
        let claimed = records_len; // more than is left after the first record
        bytes[second + 1..second + 9].copy_from_slice(&claimed.to_le_bytes());
        std::fs::write(&path, &bytes).unwrap();

        // Messages of the chunks before the damaged one.
        let messages_in = |chunk: usize| {
            let body = chunk + 9;
            let end = body
                + 40
                + u64::from_le_bytes(bytes[body + 32..body + 40].try_into().unwrap()) as usize;
            let (mut at, mut n) = (body + 40, 0);
            while at < end {
                n += usize::from(bytes[at] == 0x05);
                at += 9 + u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
            }
            n
        };
        let expected = messages_in(chunks[0]) + messages_in(chunks[1]);
        let whole = scan(&path, &bytes, true);
        let e = whole.error.as_ref().expect("an error").to_string();
        assert!(
            e.contains(&format!("damaged Chunk record at byte {c}")),
            "{e}"
        );
        assert!(e.contains("claims"), "{e}");
        let before: Vec<(i64, f64)> = payloads(&whole.messages);
        assert!(expected > 0);
        assert_eq!(
            before,
            (0..expected as i64)
                .map(|k| (k * 1_000_000, k as f64))
                .collect::<Vec<_>>()
        );

        let mut streamed = Vec::new();
        let mut error = None;
        for m in messages(path.clone()) {
            match m {
                Ok(m) => streamed.push(m),
                Err(e) => error = Some(e.to_string()),
            }
        }
        let e = error.expect("the stream ends with an error");
        assert!(
            e.contains(&format!("damaged Chunk record at byte {c}")),
            "{e}"
        );
        assert_eq!(payloads(&streamed), before);
    }
}
