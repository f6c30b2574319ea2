//! Reading one rosbag2 sqlite3 (`.db3`) file, schema versions 1 to 4:
//! tables `topics` and `messages` (and `message_definitions` from schema 4,
//! not needed for reading). Messages come in pages, `ORDER BY timestamp, id`,
//! so a damaged page ends the reading after every row before it.
//!
//! Bounds: a page holds at most 2048 rows or `PAGE_BYTES` (8 MiB) of payloads,
//! whichever comes first (plus the row that crosses it); a single payload is as
//! large as SQLite reads it from the file's pages (at most its 1 GB blob limit).

use std::collections::{HashMap, VecDeque};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use rusqlite::{Connection, OpenFlags};

use super::qos;
use super::reader::{RawMessage, TopicInfo};
use super::BagError;

/// Rows fetched per query while streaming messages.
const PAGE_ROWS: i64 = 2048;

/// A page ends early once its payloads reach this many bytes (large messages:
/// 2048 camera frames would be gigabytes).
const PAGE_BYTES: usize = 8 << 20;

fn open(path: &Path) -> Result<Connection, BagError> {
    Connection::open_with_flags(
        path,
        OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX,
    )
    .map_err(|source| BagError::Sqlite {
        path: path.to_path_buf(),
        what: "opening read-only".into(),
        source,
    })
}

fn sql_error(path: &Path, what: &str) -> impl Fn(rusqlite::Error) -> BagError {
    let path = path.to_path_buf();
    let what = what.to_string();
    move |source| BagError::Sqlite {
        path: path.clone(),
        what: what.clone(),
        source,
    }
}

/// Schema version from the `schema` table (schema 3+), else guessed from
/// the columns of `topics` (2 with QoS, 1 without).
fn schema_version(conn: &Connection, path: &Path) -> Result<i64, BagError> {
    let has_schema_table: bool = conn
        .query_row(
            "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = 'schema'",
            [],
            |row| row.get::<_, i64>(0),
        )
        .map(|n| n > 0)
        .map_err(sql_error(
            path,
            "reading sqlite_master (is this an SQLite bag?)",
        ))?;
    if has_schema_table {
        return conn
            .query_row("SELECT MAX(schema_version) FROM schema", [], |row| {
                row.get::<_, Option<i64>>(0)
            })
            .map(|v| v.unwrap_or(3))
            .map_err(sql_error(path, "reading table schema"));
    }
    if topic_columns(conn, path)?
        .iter()
        .any(|c| c == "offered_qos_profiles")
    {
        Ok(2)
    } else {
        Ok(1)
    }
}

fn topic_columns(conn: &Connection, path: &Path) -> Result<Vec<String>, BagError> {
    let mut stmt = conn
        .prepare("PRAGMA table_info(topics)")
        .map_err(sql_error(path, "reading the columns of table topics"))?;
    let cols = stmt
        .query_map([], |row| row.get::<_, String>(1))
        .map_err(sql_error(path, "reading the columns of table topics"))?
        .collect::<Result<Vec<_>, _>>()
        .map_err(sql_error(path, "reading the columns of table topics"))?;
    Ok(cols)
}

struct TopicRow {
    id: i64,
    info: TopicInfo,
}

fn topic_rows(conn: &Connection, path: &Path) -> Result<Vec<TopicRow>, BagError> {
    let version = schema_version(conn, path)?;
    let columns = topic_columns(conn, path)?;
    if columns.is_empty() {
        return Err(BagError::invalid(
            path,
            "no table topics: not a rosbag2 sqlite3 bag",
        ));
    }
    let has_qos = columns.iter().any(|c| c == "offered_qos_profiles");
    let sql = if has_qos {
        "SELECT id, name, type, serialization_format, offered_qos_profiles FROM topics ORDER BY id"
    } else {
        "SELECT id, name, type, serialization_format, '' FROM topics ORDER BY id"
    };
    let what = format!("reading table topics (schema version {version})");
    let mut stmt = conn.prepare(sql).map_err(sql_error(path, &what))?;
    let rows = stmt
        .query_map([], |row| {
            Ok((
                row.get::<_, i64>(0)?,
                row.get::<_, String>(1)?,
                row.get::<_, String>(2)?,
                row.get::<_, String>(3)?,
                row.get::<_, Option<String>>(4)?,
            ))
        })
        .map_err(sql_error(path, &what))?
        .collect::<Result<Vec<_>, _>>()
        .map_err(sql_error(path, &what))?;
    Ok(rows
        .into_iter()
        .map(|(id, name, type_name, serialization_format, qos_text)| {
            let offered_qos = match qos::parse_offered_qos_str(qos_text.as_deref().unwrap_or("")) {
                Ok(q) => q,
                Err(e) => {
                    tracing::warn!("{}: topic {name}: {e}; QoS ignored", path.display());
                    Vec::new()
                }
            };
            TopicRow {
                id,
                info: TopicInfo {
                    name,
                    type_name,
                    serialization_format,
                    message_count: 0,
                    offered_qos,
                },
            }
        })
        .collect())
}

/// Topics of a `.db3` file with their message counts. Counting stops at a
/// damaged page (what is before it is counted; the error shows when reading).
pub(crate) fn topics(path: &Path) -> Result<Vec<TopicInfo>, BagError> {
    let conn = open(path)?;
    let mut rows = topic_rows(&conn, path)?;
    let mut counts: HashMap<i64, u64> = HashMap::new();
    let counted = (|| -> rusqlite::Result<()> {
        let mut stmt = conn.prepare("SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id")?;
        let mut q = stmt.query([])?;
        while let Some(row) = q.next()? {
            counts.insert(row.get(0)?, row.get::<_, i64>(1)?.max(0).unsigned_abs());
        }
        Ok(())
    })();
    if let Err(e) = counted {
        // Damaged table: count row by row up to the damage.
        tracing::warn!(
            "{}: counting messages: {e}; counting what is readable",
            path.display()
        );
        counts.clear();
        let _ = (|| -> rusqlite::Result<()> {
            let mut stmt = conn.prepare("SELECT topic_id FROM messages")?;
            let mut q = stmt.query([])?;
            while let Some(row) = q.next()? {
                *counts.entry(row.get(0)?).or_insert(0) += 1;
            }
            Ok(())
        })();
    }
    for r in &mut rows {
        r.info.message_count = counts.get(&r.id).copied().unwrap_or(0);
    }
    Ok(rows.into_iter().map(|r| r.info).collect())
}

struct Stream {
    path: PathBuf,
    conn: Option<Connection>,
    topics: HashMap<i64, (Arc<str>, Arc<str>)>,
    after: (i64, i64),
    page: VecDeque<RawMessage>,
    pending_error: Option<BagError>,
    done: bool,
    started: bool,
}

impl Stream {
    /// The stream of `path`'s messages, nothing read yet.
    fn new(path: PathBuf) -> Stream {
        Stream {
            path,
            conn: None,
            topics: HashMap::new(),
            after: (i64::MIN, i64::MIN),
            page: VecDeque::new(),
            pending_error: None,
            done: false,
            started: false,
        }
    }

    fn start(&mut self) -> Result<(), BagError> {
        let conn = open(&self.path)?;
        for r in topic_rows(&conn, &self.path)? {
            self.topics.insert(
                r.id,
                (
                    Arc::from(r.info.name.as_str()),
                    Arc::from(r.info.type_name.as_str()),
                ),
            );
        }
        self.conn = Some(conn);
        Ok(())
    }

    /// Fetches the next page into `self.page`; an error is kept for after it.
    fn fetch(&mut self) {
        let Some(conn) = &self.conn else {
            self.done = true;
            return;
        };
        let what = format!(
            "reading table messages after timestamp {} ns, id {}",
            self.after.0, self.after.1
        );
        let path = self.path.clone();
        let mut rows: Vec<(i64, i64, i64, Vec<u8>)> = Vec::new();
        let mut full = false;
        let result = (|| -> rusqlite::Result<()> {
            let mut stmt = conn.prepare_cached(
                "SELECT id, topic_id, timestamp, data FROM messages \
                 WHERE timestamp > ?1 OR (timestamp = ?1 AND id > ?2) \
                 ORDER BY timestamp, id LIMIT ?3",
            )?;
            let mut q = stmt.query(rusqlite::params![self.after.0, self.after.1, PAGE_ROWS])?;
            let mut bytes = 0usize;
            while let Some(row) = q.next()? {
                let data: Vec<u8> = row.get(3)?;
                bytes = bytes.saturating_add(data.len());
                rows.push((row.get(0)?, row.get(1)?, row.get(2)?, data));
                if bytes >= PAGE_BYTES {
                    full = true;
                    break;
                }
            }
            Ok(())
        })();
        if rows.len() < PAGE_ROWS as usize && !full {
            self.done = true;
        }
        for (id, topic_id, timestamp, data) in rows {
            let Some((topic, type_name)) = self.topics.get(&topic_id) else {
                self.pending_error = Some(BagError::invalid(
                    &path,
                    format!("message id {id} refers to topic id {topic_id}, not in table topics"),
                ));
                self.done = true;
                return;
            };
            self.after = (timestamp, id);
            self.page.push_back(RawMessage {
                topic: topic.clone(),
                type_name: type_name.clone(),
                log_time_ns: timestamp,
                data,
            });
        }
        if let Err(source) = result {
            self.pending_error = Some(BagError::Sqlite { path, what, source });
            self.done = true;
        }
    }
}

impl Iterator for Stream {
    type Item = Result<RawMessage, BagError>;

    fn next(&mut self) -> Option<Self::Item> {
        if !self.started {
            self.started = true;
            if let Err(e) = self.start() {
                self.done = true;
                return Some(Err(e));
            }
        }
        loop {
            if let Some(m) = self.page.pop_front() {
                return Some(Ok(m));
            }
            if self.done {
                self.conn = None;
                return self.pending_error.take().map(Err);
            }
            self.fetch();
        }
    }
}

/// Messages of one `.db3` file in `ORDER BY timestamp, id`, then its error if
/// it is damaged. Opens the file on the first `next`.
pub(crate) fn messages(path: PathBuf) -> impl Iterator<Item = Result<RawMessage, BagError>> + Send {
    Stream::new(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A schema-1 bag (topics without QoS) of `count` payloads of `size` bytes.
    fn bag_of(path: &Path, count: i64, size: usize) {
        let conn = Connection::open(path).unwrap();
        conn.execute_batch(
            "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, \
             serialization_format TEXT NOT NULL);
             INSERT INTO topics VALUES (1, '/camera', 'sensor_msgs/msg/Image', 'cdr');
             CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, \
             timestamp INTEGER NOT NULL, data BLOB NOT NULL);",
        )
        .unwrap();
        for k in 0..count {
            conn.execute(
                "INSERT INTO messages (topic_id, timestamp, data) VALUES (1, ?1, zeroblob(?2))",
                rusqlite::params![1_000 + k, size as i64],
            )
            .unwrap();
        }
    }

    #[test]
    fn a_page_of_large_messages_stops_at_its_byte_bound() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("large.db3");
        let size = 1 << 20;
        bag_of(&path, 20, size);
        let mut stream = Stream::new(path.clone());
        stream.start().unwrap();
        stream.fetch();
        assert_eq!(
            stream.page.len(),
            PAGE_BYTES / size,
            "one page: 8 MiB of 1 MiB rows"
        );
        assert!(!stream.done, "a page cut by bytes is not the last");
        // Every message still comes, in order, once.
        let times: Vec<i64> = messages(path).map(|m| m.unwrap().log_time_ns).collect();
        assert_eq!(times, (1_000..1_020).collect::<Vec<_>>());
    }
}
