//! Damaged bags: copies of the test bags truncated or corrupted at runtime.
//! Every readable message comes first, then an error naming the file; no
//! input bytes make the reader panic.

use std::path::{Path, PathBuf};

use geared_rotor_monitor::bag::{
    read_all, Bag, BagError, BagWriter, QosProfile, RawMessage, WriterOptions,
};
use proptest::prelude::*;

fn data(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn original(name: &str) -> (Vec<u8>, Vec<RawMessage>) {
    let bytes = std::fs::read(data(name)).expect("test bag");
    let (messages, error) = read_all(data(name));
    assert!(error.is_none(), "{name}: {error:?}");
    (bytes, messages)
}

fn write_copy(dir: &Path, name: &str, bytes: &[u8]) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, bytes).expect("write copy");
    path
}

/// The messages read are the first ones of the original, in order.
fn assert_prefix(read: &[RawMessage], full: &[RawMessage]) {
    assert!(read.len() <= full.len());
    assert_eq!(read, &full[..read.len()]);
}

fn assert_names_file(err: &BagError, file_name: &str) {
    let text = err.to_string();
    assert!(
        text.contains(file_name),
        "error does not name {file_name}: {text}"
    );
}

#[test]
fn truncated_mcap_keeps_earlier_messages() {
    // steady.mcap holds one uncompressed chunk; runup.mcap zstd chunks.
    for name in ["steady.mcap", "runup/runup.mcap"] {
        let (bytes, full) = original(name);
        let dir = tempfile::tempdir().expect("tempdir");
        let mut last_count = 0;
        for percent in [10usize, 25, 50, 75, 90, 99] {
            let cut = bytes.len() * percent / 100;
            let path = write_copy(dir.path(), &format!("cut_{percent}.mcap"), &bytes[..cut]);
            let (messages, error) = read_all(&path);
            let error = error.unwrap_or_else(|| panic!("{name} cut at {percent}%: no error"));
            assert_names_file(&error, &format!("cut_{percent}.mcap"));
            assert!(
                error
                    .to_string()
                    .contains("ended in the middle of a record"),
                "{error}"
            );
            assert_prefix(&messages, &full);
            assert!(
                messages.len() >= last_count,
                "{name}: fewer messages at {percent}%"
            );
            last_count = messages.len();
            if percent >= 50 && name == "steady.mcap" {
                // Uncompressed: roughly the share of the file that is left.
                assert!(
                    messages.len() * 100 >= full.len() * (percent - 10),
                    "{name} at {percent}%: {} of {}",
                    messages.len(),
                    full.len()
                );
            }
        }
        assert!(
            last_count > full.len() / 2,
            "{name}: {last_count} of {}",
            full.len()
        );
    }
}

#[test]
fn truncated_in_summary_keeps_every_message() {
    let (bytes, full) = original("steady.mcap");
    let dir = tempfile::tempdir().expect("tempdir");
    // Cut off the footer and end magic only.
    let path = write_copy(dir.path(), "no_footer.mcap", &bytes[..bytes.len() - 20]);
    let bag = Bag::open(&path).expect("opens without a footer");
    // No summary: topics come from a scan.
    assert_eq!(
        bag.topic("/rig/shaft_speed").map(|t| t.message_count),
        Some(3001)
    );
    let (messages, error) = bag.read_all();
    assert_eq!(messages, full);
    assert_names_file(&error.expect("an error"), "no_footer.mcap");
}

#[derive(serde::Serialize)]
struct Float64 {
    data: f64,
}

#[test]
fn corrupted_chunk_is_an_error_after_the_good_chunks() {
    // rosbags writes chunk CRCs of 0 (unchecked); ours has them. Small
    // uncompressed chunks so the damage hits one chunk of many.
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("crc.mcap");
    let options = WriterOptions {
        chunk_size_bytes: 4096,
        compress: false,
    };
    let mut writer = BagWriter::create_file_with_options(&path, options).expect("create");
    let topic = writer
        .add_topic(
            "/rig/shaft_speed",
            "std_msgs/msg/Float64",
            &[QosProfile::reliable_volatile(10)],
        )
        .expect("topic");
    for k in 0..2000i64 {
        writer
            .write(
                topic,
                1_000_000_000 + k * 20_000_000,
                &Float64 { data: k as f64 },
            )
            .expect("write");
    }
    writer.finish().expect("finish");
    let (mut bytes, full) = {
        let (messages, error) = read_all(&path);
        assert!(error.is_none(), "{error:?}");
        (std::fs::read(&path).expect("read"), messages)
    };
    // Flip a byte of the payload of message 1000 (data = 1000.0).
    let needle = 1000.0f64.to_le_bytes();
    let at = bytes
        .windows(needle.len())
        .position(|w| w == needle)
        .expect("payload of message 1000");
    bytes[at + 7] ^= 0x01;
    let damaged = write_copy(dir.path(), "flipped.mcap", &bytes);
    let (messages, error) = read_all(&damaged);
    let error = error.expect("CRC error");
    assert_names_file(&error, "flipped.mcap");
    assert!(error.to_string().contains("CRC"), "{error}");
    // The chunks before the damaged one are delivered, the damaged one is not.
    assert_prefix(&messages, &full);
    assert!(messages.len() > full.len() / 4, "{}", messages.len());
    assert!(messages.len() < full.len() * 3 / 4, "{}", messages.len());
}

#[test]
fn truncated_db3_is_an_error_naming_the_file() {
    // SQLite needs pages from the end of the file (b-tree interior pages) to
    // walk the table at all, so a truncated .db3 usually yields nothing.
    let (bytes, full) = original("steady_sqlite3/steady_sqlite3.db3");
    let dir = tempfile::tempdir().expect("tempdir");
    for percent in [1usize, 30, 50, 75, 90] {
        let cut = bytes.len() * percent / 100;
        let path = write_copy(dir.path(), &format!("cut_{percent}.db3"), &bytes[..cut]);
        let (messages, error) = read_all(&path);
        let error = error.unwrap_or_else(|| panic!("db3 cut at {percent}%: no error"));
        assert_names_file(&error, &format!("cut_{percent}.db3"));
        assert_prefix(&messages, &full);
        assert!(messages.len() < full.len());
    }
}

#[test]
fn corrupted_db3_page_gives_prefix_and_error() {
    let (mut bytes, full) = original("steady_sqlite3/steady_sqlite3.db3");
    let page_size = usize::from(u16::from_be_bytes([bytes[16], bytes[17]]));
    assert_eq!(page_size, 4096);
    // Page 20 of 50 holds message rows from the middle of the run.
    let start = 19 * page_size;
    bytes[start..start + page_size].fill(0xa5);
    let dir = tempfile::tempdir().expect("tempdir");
    let path = write_copy(dir.path(), "bad_page.db3", &bytes);
    let (messages, error) = read_all(&path);
    let error = error.expect("malformed error");
    assert_names_file(&error, "bad_page.db3");
    assert!(error.to_string().contains("malformed"), "{error}");
    assert!(error.to_string().contains("table messages"), "{error}");
    assert_prefix(&messages, &full);
    assert!(
        messages.len() > 500 && messages.len() < full.len(),
        "{}",
        messages.len()
    );
}

#[test]
fn garbage_db3_is_an_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = write_copy(dir.path(), "garbage.db3", &[0x5a; 4096]);
    let (messages, error) = read_all(&path);
    assert!(messages.is_empty());
    assert_names_file(&error.expect("error"), "garbage.db3");
}

fn read_bytes_as(dir: &Path, name: &str, bytes: &[u8]) -> (usize, Option<BagError>) {
    let path = write_copy(dir, name, bytes);
    let (messages, error) = read_all(&path);
    (messages.len(), error)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(body in proptest::collection::vec(any::<u8>(), 0..2048), magic in any::<bool>()) {
        let dir = tempfile::tempdir().expect("tempdir");
        let mut bytes = Vec::new();
        if magic {
            bytes.extend_from_slice(&[0x89, b'M', b'C', b'A', b'P', 0x30, b'\r', b'\n']);
        }
        bytes.extend_from_slice(&body);
        let (_, error) = read_bytes_as(dir.path(), "random.mcap", &bytes);
        prop_assert!(error.is_some());
        let (_, error) = read_bytes_as(dir.path(), "random.db3", &bytes);
        prop_assert!(error.is_some());
    }

    #[test]
    fn damaged_real_bags_never_panic(cut_permille in 0usize..1000, flips in proptest::collection::vec((0usize..1_000_000, any::<u8>()), 0..4)) {
        let dir = tempfile::tempdir().expect("tempdir");
        for name in ["bad_samples.mcap", "runup/runup.mcap"] {
            let mut bytes = std::fs::read(data(name)).expect("test bag");
            for (at, x) in &flips {
                let i = at % bytes.len();
                bytes[i] ^= x;
            }
            let cut = bytes.len() * cut_permille / 1000;
            let (count, error) = read_bytes_as(dir.path(), "damaged.mcap", &bytes[..cut]);
            // A cut file is always reported; what was read came before the damage.
            prop_assert!(error.is_some(), "{} cut at {}‰ gave no error ({} messages)", name, cut_permille, count);
        }
    }
}
