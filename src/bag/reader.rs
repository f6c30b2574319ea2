//! Opening rosbag2 bags and reading their raw messages.
//!
//! Owns: finding the storage files of a bag (a single `.mcap` or `.db3`
//! file, or a bag directory with `metadata.yaml`), listing its topics, and
//! one iterator of raw CDR messages in log-time order across all files.
//! Damaged files do not stop the reading early: the iterator yields every
//! message that could be read and ends with the errors, each naming the file.
//!
//! Memory: a chunked MCAP file with a summary streams (about a chunk at a
//! time), a damaged or unindexed one is read whole; sqlite3 files are read in
//! pages. Does not decode payloads.
//!
//! rosbag2's own zstd compression: in `file` mode each listed storage file
//! (`*_0.mcap.zstd`) is decompressed, streaming, into a temporary directory
//! the bag holds while it or one of its iterators lives; a damaged `.zstd`
//! keeps what decompressed and reports the error after its messages. In
//! `message` mode each payload is decompressed as it is read.
//!
//! Bounds: a payload decompresses to at most [`MAX_PAYLOAD_BYTES`] (256 MiB; a
//! 64 KiB zstd frame can claim gigabytes); one beyond is skipped and reported like
//! a damaged one. A file-compressed storage file is decompressed to the temporary
//! directory in full, as rosbag2 does. The storage readers state their own bounds.

use std::collections::{BTreeMap, HashSet, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use super::metadata::{self, BagMetadata};
use super::qos::QosProfile;
use super::schema::TypeName;
use super::{mcap_file, sqlite_file, BagError};

/// One recorded message, payload undecoded.
#[derive(Debug, Clone, PartialEq)]
pub struct RawMessage {
    /// Topic name, e.g. `/rig/shaft_speed`.
    pub topic: Arc<str>,
    /// Message type, `pkg/msg/Type`.
    pub type_name: Arc<str>,
    /// Log (receive) time, ns since the epoch: what players pace on.
    pub log_time_ns: i64,
    /// Serialized payload (CDR with its 4-byte encapsulation header).
    pub data: Vec<u8>,
}

/// Storage format of one bag file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StorageKind {
    /// MCAP (`.mcap`).
    Mcap,
    /// SQLite 3 (`.db3`).
    Sqlite3,
}

/// One topic of a bag.
#[derive(Debug, Clone, PartialEq)]
pub struct TopicInfo {
    /// Topic name.
    pub name: String,
    /// Message type, `pkg/msg/Type`.
    pub type_name: String,
    /// Serialization format, normally `cdr`.
    pub serialization_format: String,
    /// Messages of this topic that the files' indexes (or a scan of a file
    /// without one) count.
    pub message_count: u64,
    /// QoS offered by each recorded publisher (empty when not recorded).
    pub offered_qos: Vec<QosProfile>,
}

/// A topic a [`TypeFilter`] leaves out because its type is not known.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SkippedTopic {
    /// Topic name.
    pub name: String,
    /// Its (unknown) message type.
    pub type_name: String,
    /// Messages that will be skipped.
    pub message_count: u64,
}

/// A storage file of a bag.
#[derive(Debug, Clone)]
pub(crate) struct StorageFile {
    pub path: PathBuf,
    pub kind: StorageKind,
    /// Why decompressing it stopped early (file compression): the
    /// compressed file and the reason. What came out is read, then this is
    /// reported.
    pub damage: Option<(PathBuf, String)>,
}

/// An opened bag: its files and topics. Cheap to hold; messages are read by
/// [`Bag::messages`].
#[derive(Debug, Clone)]
pub struct Bag {
    path: PathBuf,
    files: Vec<StorageFile>,
    topics: Vec<TopicInfo>,
    metadata: Option<BagMetadata>,
    /// Decompressed storage files of a file-compressed bag.
    scratch: Option<Arc<tempfile::TempDir>>,
    /// Payloads are zstd-compressed one by one (compression mode `message`).
    message_compressed: bool,
}

/// Decompresses `source` (zstd) to `target`, streaming. `Err` after a partial
/// write keeps what was written.
fn decompress_file(source: &Path, target: &Path) -> Result<(), (PathBuf, String)> {
    decompress_file_inner(source, target).map_err(|e| (source.to_path_buf(), e.to_string()))
}

fn decompress_file_inner(source: &Path, target: &Path) -> Result<(), BagError> {
    let input = std::fs::File::open(source)
        .map_err(|e| BagError::io(source, "opening the compressed storage file", e))?;
    let mut output = std::io::BufWriter::new(
        std::fs::File::create(target)
            .map_err(|e| BagError::io(target, "creating the decompressed storage file", e))?,
    );
    let result = zstd::stream::copy_decode(std::io::BufReader::new(input), &mut output);
    use std::io::Write;
    let flushed = output.flush();
    result.map_err(|e| {
        BagError::invalid(
            source,
            format!("zstd decompression failed ({e}); the messages before the damage are read"),
        )
    })?;
    flushed.map_err(|e| BagError::io(target, "writing the decompressed storage file", e))
}

/// Largest payload a `message`-compressed bag's message may decompress to.
pub const MAX_PAYLOAD_BYTES: usize = 256 << 20;

/// One zstd-compressed payload, decompressed, if it stays within `limit` bytes.
fn decompress_payload(data: &[u8], limit: usize) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut out = Vec::new();
    zstd::stream::Decoder::new(data)?
        .take(limit as u64 + 1)
        .read_to_end(&mut out)?;
    if out.len() > limit {
        return Err(std::io::Error::other(format!(
            "it decompresses to more than {limit} bytes"
        )));
    }
    Ok(out)
}

const MCAP_MAGIC: &[u8] = &[0x89, b'M', b'C', b'A', b'P', 0x30, b'\r', b'\n'];
const SQLITE_MAGIC: &[u8] = b"SQLite format 3\0";

fn kind_of_file(path: &Path) -> Result<StorageKind, BagError> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("mcap") => return Ok(StorageKind::Mcap),
        Some("db3") => return Ok(StorageKind::Sqlite3),
        Some("zstd") | Some("lz4") => return Err(BagError::invalid(
            path,
            "a compressed storage file on its own: open its bag directory (with metadata.yaml), \
                 or decompress the file first",
        )),
        _ => {}
    }
    let mut head = [0u8; 16];
    let n = {
        use std::io::Read;
        let mut f = std::fs::File::open(path).map_err(|e| BagError::io(path, "opening", e))?;
        f.read(&mut head)
            .map_err(|e| BagError::io(path, "reading", e))?
    };
    if head[..n].starts_with(MCAP_MAGIC) {
        Ok(StorageKind::Mcap)
    } else if head[..n].starts_with(SQLITE_MAGIC) {
        Ok(StorageKind::Sqlite3)
    } else {
        Err(BagError::invalid(
            path,
            "neither an MCAP nor an SQLite file (no .mcap/.db3 extension, unknown magic bytes)",
        ))
    }
}

impl Bag {
    /// Opens a bag: a `.mcap` file, a `.db3` file, or a bag directory (with
    /// `metadata.yaml`, or else the `.mcap`/`.db3` files in it).
    ///
    /// Fails only when the bag cannot be identified or its files cannot be
    /// opened; damage further in is reported by [`Bag::messages`] after the
    /// messages before it.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, BagError> {
        let path = path.as_ref().to_path_buf();
        let meta =
            std::fs::metadata(&path).map_err(|e| BagError::io(&path, "opening the bag", e))?;
        let (files, metadata, scratch) = if meta.is_dir() {
            Self::directory_files(&path)?
        } else {
            let kind = kind_of_file(&path)?;
            (
                vec![StorageFile {
                    path: path.clone(),
                    kind,
                    damage: None,
                }],
                None,
                None,
            )
        };
        let message_compressed = metadata
            .as_ref()
            .is_some_and(|m| m.compression_mode.eq_ignore_ascii_case("message"));

        // (name, type) -> topic, in order of first appearance.
        let mut topics: Vec<TopicInfo> = Vec::new();
        for file in &files {
            let file_topics = match file.kind {
                StorageKind::Mcap => mcap_file::topics(&file.path)?,
                StorageKind::Sqlite3 => sqlite_file::topics(&file.path)?,
            };
            for t in file_topics {
                match topics
                    .iter_mut()
                    .find(|k| k.name == t.name && k.type_name == t.type_name)
                {
                    Some(known) => {
                        known.message_count += t.message_count;
                        if known.offered_qos.is_empty() {
                            known.offered_qos = t.offered_qos;
                        }
                    }
                    None => topics.push(t),
                }
            }
        }
        // Storage without QoS (old files): take metadata.yaml's.
        if let Some(m) = &metadata {
            for t in topics.iter_mut().filter(|t| t.offered_qos.is_empty()) {
                if let Some(mt) = m
                    .topics
                    .iter()
                    .find(|mt| mt.name == t.name && mt.type_name == t.type_name)
                {
                    t.offered_qos = mt.offered_qos.clone();
                }
            }
        }
        Ok(Self {
            path,
            files,
            topics,
            metadata,
            scratch,
            message_compressed,
        })
    }

    #[allow(clippy::type_complexity)]
    fn directory_files(
        dir: &Path,
    ) -> Result<
        (
            Vec<StorageFile>,
            Option<BagMetadata>,
            Option<Arc<tempfile::TempDir>>,
        ),
        BagError,
    > {
        if dir.join("metadata.yaml").is_file() {
            let meta = metadata::read_metadata(dir)?;
            let meta_path = dir.join("metadata.yaml");
            let mode = meta.compression_mode.to_ascii_lowercase();
            let file_compressed = mode == "file";
            if (file_compressed || mode == "message")
                && !meta.compression_format.eq_ignore_ascii_case("zstd")
            {
                return Err(BagError::invalid(
                    meta_path,
                    format!(
                        "compression format {:?} (mode {}) is not supported; rosbag2 writes zstd",
                        meta.compression_format, meta.compression_mode
                    ),
                ));
            }
            if !(mode.is_empty() || mode == "none" || file_compressed || mode == "message") {
                return Err(BagError::invalid(
                    meta_path,
                    format!("unknown compression mode {}", meta.compression_mode),
                ));
            }
            let scratch = if file_compressed {
                Some(Arc::new(tempfile::tempdir().map_err(|e| {
                    BagError::io(dir, "creating a directory for the decompressed files", e)
                })?))
            } else {
                None
            };
            if meta.relative_file_paths.is_empty() {
                return Err(BagError::invalid(meta_path, "relative_file_paths is empty"));
            }
            let mut files = Vec::new();
            for rel in &meta.relative_file_paths {
                // Some rosbag2 versions wrote the paths with the bag directory in front.
                let direct = dir.join(rel);
                let path = if direct.is_file() {
                    direct
                } else {
                    match Path::new(rel).file_name().map(|n| dir.join(n)) {
                        Some(p) if p.is_file() => p,
                        _ => {
                            return Err(BagError::invalid(
                                &meta_path,
                                format!("listed storage file {rel} does not exist"),
                            ))
                        }
                    }
                };
                let (path, damage) = match &scratch {
                    Some(scratch) => {
                        let name = path
                            .file_name()
                            .map(|n| n.to_string_lossy().to_string())
                            .unwrap_or_default();
                        let inner = name.strip_suffix(".zstd").unwrap_or(&name).to_string();
                        let target = scratch.path().join(&inner);
                        let damage = decompress_file(&path, &target).err();
                        (target, damage)
                    }
                    None => (path, None),
                };
                let kind = match path.extension().and_then(|e| e.to_str()) {
                    Some("mcap") => StorageKind::Mcap,
                    Some("db3") => StorageKind::Sqlite3,
                    _ => match meta.storage_identifier.as_str() {
                        "mcap" => StorageKind::Mcap,
                        "sqlite3" => StorageKind::Sqlite3,
                        _ => kind_of_file(&path)?,
                    },
                };
                files.push(StorageFile { path, kind, damage });
            }
            Ok((files, Some(meta), scratch))
        } else {
            let entries = std::fs::read_dir(dir)
                .map_err(|e| BagError::io(dir, "listing the bag directory", e))?;
            let mut files = Vec::new();
            for entry in entries {
                let entry = entry.map_err(|e| BagError::io(dir, "listing the bag directory", e))?;
                let path = entry.path();
                let kind = match path.extension().and_then(|e| e.to_str()) {
                    Some("mcap") => StorageKind::Mcap,
                    Some("db3") => StorageKind::Sqlite3,
                    _ => continue,
                };
                files.push(StorageFile {
                    path,
                    kind,
                    damage: None,
                });
            }
            files.sort_by(|a, b| a.path.cmp(&b.path));
            if files.is_empty() {
                return Err(BagError::invalid(
                    dir,
                    "not a bag: no metadata.yaml and no .mcap or .db3 file",
                ));
            }
            Ok((files, None, None))
        }
    }

    /// The path given to [`Bag::open`].
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Storage files in the order listed.
    pub fn storage_files(&self) -> impl Iterator<Item = (&Path, StorageKind)> {
        self.files.iter().map(|f| (f.path.as_path(), f.kind))
    }

    /// Topics in order of first appearance.
    pub fn topics(&self) -> &[TopicInfo] {
        &self.topics
    }

    /// The topic of this name, if any (the first, should a name carry two types).
    pub fn topic(&self, name: &str) -> Option<&TopicInfo> {
        self.topics.iter().find(|t| t.name == name)
    }

    /// metadata.yaml of a bag directory.
    pub fn metadata(&self) -> Option<&BagMetadata> {
        self.metadata.as_ref()
    }

    /// All messages in log-time order across files (ties: file order, then
    /// order in the file); the errors of damaged files come last.
    pub fn messages(&self) -> Messages {
        Messages::new(self, None)
    }

    /// Like [`Bag::messages`], restricted to the topics `filter` keeps.
    pub fn filtered_messages(&self, filter: &TypeFilter) -> Messages {
        Messages::new(self, Some(filter.kept.clone()))
    }

    /// Reads every message; returns them and the first error (further errors
    /// are logged).
    pub fn read_all(&self) -> (Vec<RawMessage>, Option<BagError>) {
        collect(self.messages())
    }
}

fn collect(messages: Messages) -> (Vec<RawMessage>, Option<BagError>) {
    let mut out = Vec::new();
    let mut first_error = None;
    for item in messages {
        match item {
            Ok(m) => out.push(m),
            Err(e) if first_error.is_none() => first_error = Some(e),
            Err(e) => tracing::warn!("further bag error: {e}"),
        }
    }
    (out, first_error)
}

/// Opens the bag at `path` and reads every message: the messages that could
/// be read and the first error, if any (an open failure gives no messages).
pub fn read_all(path: impl AsRef<Path>) -> (Vec<RawMessage>, Option<BagError>) {
    match Bag::open(path) {
        Ok(bag) => bag.read_all(),
        Err(e) => (Vec::new(), Some(e)),
    }
}

type Source = Box<dyn Iterator<Item = Result<RawMessage, BagError>> + Send>;

struct SourceState {
    path: PathBuf,
    source: Source,
    head: Option<RawMessage>,
    done: bool,
}

/// Iterator over a bag's messages in log-time order; yields
/// `Err` items only at the end, after every readable message.
pub struct Messages {
    sources: Vec<SourceState>,
    started: bool,
    errors: VecDeque<BagError>,
    keep: Option<HashSet<(String, String)>>,
    message_compressed: bool,
    /// Keeps decompressed files alive while they are read.
    _scratch: Option<Arc<tempfile::TempDir>>,
}

impl Messages {
    fn new(bag: &Bag, keep: Option<HashSet<(String, String)>>) -> Self {
        let files = &bag.files;
        let errors = files
            .iter()
            .filter_map(|f| f.damage.as_ref())
            .map(|(path, why)| BagError::invalid(path, why.clone()))
            .collect();
        let sources = files
            .iter()
            .map(|f| {
                let source: Source = match f.kind {
                    StorageKind::Mcap => Box::new(mcap_file::messages(f.path.clone())),
                    StorageKind::Sqlite3 => Box::new(sqlite_file::messages(f.path.clone())),
                };
                SourceState {
                    path: f.path.clone(),
                    source,
                    head: None,
                    done: false,
                }
            })
            .collect();
        Self {
            sources,
            started: false,
            errors,
            keep,
            message_compressed: bag.message_compressed,
            _scratch: bag.scratch.clone(),
        }
    }

    fn advance(&mut self, index: usize) {
        let Some(state) = self.sources.get_mut(index) else {
            return;
        };
        while !state.done {
            match state.source.next() {
                Some(Ok(m)) => {
                    let wanted = self.keep.as_ref().is_none_or(|keep| {
                        keep.contains(&(m.topic.to_string(), m.type_name.to_string()))
                    });
                    if wanted {
                        state.head = Some(m);
                        return;
                    }
                }
                Some(Err(e)) => {
                    self.errors.push_back(e);
                    state.done = true;
                }
                None => state.done = true,
            }
        }
        state.head = None;
    }
}

impl Iterator for Messages {
    type Item = Result<RawMessage, BagError>;

    fn next(&mut self) -> Option<Self::Item> {
        if !self.started {
            self.started = true;
            for i in 0..self.sources.len() {
                self.advance(i);
            }
        }
        loop {
            let best = self
                .sources
                .iter()
                .enumerate()
                .filter_map(|(i, s)| s.head.as_ref().map(|m| (m.log_time_ns, i)))
                .min();
            let Some((_, i)) = best else {
                return self.errors.pop_front().map(Err);
            };
            let message = self.sources[i].head.take();
            self.advance(i);
            let Some(mut m) = message else {
                continue;
            };
            if !self.message_compressed {
                return Some(Ok(m));
            }
            match decompress_payload(&m.data, MAX_PAYLOAD_BYTES) {
                Ok(data) => {
                    m.data = data;
                    return Some(Ok(m));
                }
                // Reported after the readable messages, like every other damage.
                Err(e) => self.errors.push_back(BagError::invalid(
                    &self.sources[i].path,
                    format!(
                        "message on {} at {} ns: zstd decompression failed ({e}); skipped",
                        m.topic, m.log_time_ns
                    ),
                )),
            }
        }
    }
}

/// Splits a bag's topics into those whose type the caller knows and those
/// it does not, so unknown types can be skipped and reported.
#[derive(Debug, Clone, Default)]
pub struct TypeFilter {
    kept: HashSet<(String, String)>,
    skipped: Vec<SkippedTopic>,
}

fn normalized_type(name: &str) -> String {
    TypeName::parse(name)
        .map(|t| t.ros2_name())
        .unwrap_or_else(|_| name.to_string())
}

impl TypeFilter {
    /// Keeps the topics whose type is in `known_types` (either
    /// `pkg/msg/Type` or `pkg/Type`).
    pub fn new<'a>(topics: &[TopicInfo], known_types: impl IntoIterator<Item = &'a str>) -> Self {
        let known: HashSet<String> = known_types.into_iter().map(normalized_type).collect();
        let mut filter = Self::default();
        for t in topics {
            if known.contains(&normalized_type(&t.type_name)) {
                filter.kept.insert((t.name.clone(), t.type_name.clone()));
            } else {
                filter.skipped.push(SkippedTopic {
                    name: t.name.clone(),
                    type_name: t.type_name.clone(),
                    message_count: t.message_count,
                });
            }
        }
        filter
    }

    /// Whether messages of this message's topic and type are kept.
    pub fn accepts(&self, message: &RawMessage) -> bool {
        self.kept
            .contains(&(message.topic.to_string(), message.type_name.to_string()))
    }

    /// Topics left out, in the bag's topic order.
    pub fn skipped(&self) -> &[SkippedTopic] {
        &self.skipped
    }

    /// Names of the kept topics, sorted.
    pub fn kept_topics(&self) -> Vec<&str> {
        let names: BTreeMap<&str, ()> = self.kept.iter().map(|(n, _)| (n.as_str(), ())).collect();
        names.into_keys().collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;

    #[test]
    fn a_payload_decompresses_within_its_limit_only() {
        let small = zstd::encode_all(&[7u8; 1000][..], 3).unwrap();
        assert_eq!(decompress_payload(&small, 1000).unwrap(), vec![7u8; 1000]);
        // 4 MiB of zeros in a few hundred bytes: stopped at the limit, not read whole.
        let bomb = zstd::encode_all(std::io::repeat(0).take(4 << 20), 19).unwrap();
        assert!(bomb.len() < 1024, "{} bytes", bomb.len());
        let e = decompress_payload(&bomb, 1 << 20).unwrap_err();
        assert!(e.to_string().contains("more than 1048576 bytes"), "{e}");
        assert!(decompress_payload(b"not zstd", 1 << 20).is_err());
    }
}
