//! The one error type of the bag layer. Every variant names the file and
//! what was being done (record, topic, table), then the reason.

use std::path::PathBuf;

use super::cdr::CdrError;
use super::schema::SchemaError;

/// An error reading or writing a bag.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    /// Opening, reading or writing a file failed.
    #[error("{}: {what}: {source}", path.display())]
    Io {
        /// File or directory concerned.
        path: PathBuf,
        /// What was being done.
        what: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The MCAP library rejected a record (damaged, truncated, unsupported).
    #[error("{}: {what}: {source}", path.display())]
    Mcap {
        /// MCAP file.
        path: PathBuf,
        /// Which record or step, with the position reached.
        what: String,
        /// The MCAP error.
        #[source]
        source: mcap::McapError,
    },
    /// SQLite failed on a `.db3` file (damaged, locked, wrong schema).
    #[error("{}: {what}: {source}", path.display())]
    Sqlite {
        /// `.db3` file.
        path: PathBuf,
        /// Which table or query.
        what: String,
        /// The SQLite error.
        #[source]
        source: rusqlite::Error,
    },
    /// The content is well formed for its library but not a valid rosbag2
    /// bag (bad metadata.yaml, unknown channel, missing file, ...).
    #[error("{}: {what}", path.display())]
    Invalid {
        /// File concerned.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// A message did not encode as CDR.
    #[error("{}: topic {topic}: {source}", path.display())]
    Cdr {
        /// Bag file being written.
        path: PathBuf,
        /// Topic of the message.
        topic: String,
        /// The CDR error.
        #[source]
        source: CdrError,
    },
    /// A topic's message type has no usable definition.
    #[error("{}: topic {topic}: {source}", path.display())]
    Schema {
        /// Bag file being written.
        path: PathBuf,
        /// Topic concerned.
        topic: String,
        /// The registry error.
        #[source]
        source: SchemaError,
    },
}

impl BagError {
    /// The file or directory the error is about.
    pub fn path(&self) -> &std::path::Path {
        match self {
            BagError::Io { path, .. }
            | BagError::Mcap { path, .. }
            | BagError::Sqlite { path, .. }
            | BagError::Invalid { path, .. }
            | BagError::Cdr { path, .. }
            | BagError::Schema { path, .. } => path,
        }
    }

    pub(crate) fn invalid(path: impl Into<PathBuf>, what: impl Into<String>) -> Self {
        BagError::Invalid {
            path: path.into(),
            what: what.into(),
        }
    }

    pub(crate) fn io(
        path: impl Into<PathBuf>,
        what: impl Into<String>,
        source: std::io::Error,
    ) -> Self {
        BagError::Io {
            path: path.into(),
            what: what.into(),
            source,
        }
    }
}
