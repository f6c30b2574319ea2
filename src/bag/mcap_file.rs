//! Reading one rosbag2 MCAP file: topics (from the summary, or a linear scan
//! when the summary is missing or broken) and messages (always a linear scan
//! of the records, so a truncated tail or a bad index loses nothing before
//! the damage). Chunk CRCs are checked before a chunk's messages are used.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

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
    let mut message_count: u64 = 0;
    let mut last_log_time_ns: Option<i64> = None;
    let position = |remaining: &[u8]| bytes.len() - remaining.len();
    let context = |count: u64, last: Option<i64>, at: usize| {
        let last = last.map_or(String::new(), |t| format!(", last log time {t} ns"));
        format!(
            "reading records after {count} messages{last} (read {at} of {} bytes)",
            bytes.len()
        )
    };
    while let Some(event) = reader.next_event() {
        let record = match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let n = need.min(remaining.len());
                reader.insert(n).copy_from_slice(&remaining[..n]);
                reader.notify_read(n);
                remaining = &remaining[n..];
                continue;
            }
            Ok(LinearReadEvent::Record { opcode, data }) => mcap::parse_record(opcode, data),
            Err(e) => Err(e),
        };
        let record = match record {
            Ok(r) => r,
            Err(source) => {
                out.error = Some(BagError::Mcap {
                    path: path.to_path_buf(),
                    what: context(message_count, last_log_time_ns, position(remaining)),
                    source,
                });
                break;
            }
        };
        match record {
            Record::Header(h) => out.profile = Some(h.profile),
            Record::Schema { header, .. } => {
                out.schemas
                    .insert(header.id, Arc::from(header.name.as_str()));
            }
            Record::Channel(c) => {
                if out.channels.contains_key(&c.id) {
                    continue; // the summary repeats the channels
                }
                let type_name = out
                    .schemas
                    .get(&c.schema_id)
                    .cloned()
                    .unwrap_or_else(|| Arc::from(""));
                out.channels.insert(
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
                let Some(channel) = out.channels.get_mut(&header.channel_id) else {
                    out.error = Some(BagError::invalid(
                        path,
                        format!(
                            "message {} (sequence {}) is on channel {} that no channel record defines",
                            message_count, header.sequence, header.channel_id
                        ),
                    ));
                    break;
                };
                let Ok(log_time_ns) = i64::try_from(header.log_time) else {
                    out.error = Some(BagError::invalid(
                        path,
                        format!(
                            "message {} on {}: log time {} ns is beyond year 2262",
                            message_count, channel.topic, header.log_time
                        ),
                    ));
                    break;
                };
                channel.message_count += 1;
                message_count += 1;
                last_log_time_ns = Some(log_time_ns);
                if keep_data {
                    out.messages.push(RawMessage {
                        topic: channel.topic.clone(),
                        type_name: channel.type_name.clone(),
                        log_time_ns,
                        data: data.into_owned(),
                    });
                }
            }
            _ => {}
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
    let bytes = read_file(path)?;
    if !bytes.starts_with(mcap::MAGIC) {
        return Err(BagError::invalid(
            path,
            "not an MCAP file (bad magic bytes at the start)",
        ));
    }
    // A corrupt summary section can make the mcap crate panic; then fall back to the
    // linear scan below, which reports what is wrong.
    let summary = std::panic::catch_unwind(|| mcap::Summary::read(&bytes)).ok();
    if let Some(Ok(Some(summary))) = summary {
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
    let s = scan(path, &bytes, false);
    if let Some(e) = &s.error {
        tracing::warn!("{e}; topics list what could be read");
    }
    Ok(topics_from(&s, path))
}

/// Messages of one MCAP file in log-time order (stable: file order on ties),
/// then its error if it is damaged. Reads the file on the first `next`.
pub(crate) fn messages(path: PathBuf) -> impl Iterator<Item = Result<RawMessage, BagError>> + Send {
    let mut loaded: Option<std::vec::IntoIter<Result<RawMessage, BagError>>> = None;
    std::iter::from_fn(move || {
        let items = loaded.get_or_insert_with(|| {
            let mut items: Vec<Result<RawMessage, BagError>> = Vec::new();
            match read_file(&path) {
                Err(e) => items.push(Err(e)),
                Ok(bytes) => {
                    let mut s = scan(&path, &bytes, true);
                    if let Some(profile) = &s.profile {
                        if profile != "ros2" {
                            tracing::warn!(
                                "{}: MCAP profile is `{profile}`, not `ros2`",
                                path.display()
                            );
                        }
                    }
                    s.messages.sort_by_key(|m| m.log_time_ns);
                    items.extend(s.messages.into_iter().map(Ok));
                    items.extend(s.error.map(Err));
                }
            }
            items.into_iter()
        });
        items.next()
    })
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
}
