//! The fuzzers' committed inputs as ordinary tests: every file of
//! `fuzz/corpus/<target>/` (the minimised corpus) and `fuzz/artifacts/<target>/`
//! (the inputs that found a bug, each fixed) goes through the entry function its
//! fuzz target calls (`fuzz/entry.rs`, included here), on the stable toolchain, no
//! fuzzer needed. Each call must return without a panic within [`LIMIT`] and
//! allocate no block larger than [`LARGEST_BLOCK`] (the fuzzers'
//! `-malloc_limit_mb`). The allocation bounds the parsers state are checked here
//! too, on inputs made for them.
//! Decision record: `docs/decisions/test-0001-fuzzing.md`.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

#[path = "../../fuzz/entry.rs"]
mod entry;

/// Longest one input may take here. The fuzzers ran with `-timeout=1` (1 s per
/// input, optimised build with AddressSanitizer); the test profile is slower and CI
/// machines are shared, hence the margin.
const LIMIT: Duration = Duration::from_secs(3);

/// Largest single allocation one input may make (the fuzzers' `-malloc_limit_mb=128`).
const LARGEST_BLOCK: usize = 128 << 20;

/// The system allocator, noting per thread the largest block asked for and the
/// most bytes live at once (this binary's allocator: the other tests only pay a
/// few thread-local additions).
struct Tracking;

thread_local! {
    static LARGEST: Cell<usize> = const { Cell::new(0) };
    static LIVE: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

// SAFETY: every call is passed on to the system allocator unchanged.
unsafe impl GlobalAlloc for Tracking {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size(), layout.size() as isize);
        unsafe { System.alloc(layout) }
    }
    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        note(layout.size(), layout.size() as isize);
        unsafe { System.alloc_zeroed(layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size, new_size as isize - layout.size() as isize);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        note(0, -(layout.size() as isize));
        unsafe { System.dealloc(ptr, layout) }
    }
}

fn note(block: usize, change: isize) {
    // `try_with`: no record while the thread's locals are torn down.
    let _ = LARGEST.try_with(|l| l.set(l.get().max(block)));
    let _ = LIVE.try_with(|live| {
        live.set(live.get() + change);
        let _ = PEAK.try_with(|p| p.set(p.get().max(live.get())));
    });
}

#[global_allocator]
static ALLOCATOR: Tracking = Tracking;

/// What `f` allocated on this thread: its largest block and the most bytes it
/// had live at once (beyond what was live before).
struct Allocated {
    largest_block: usize,
    peak_bytes: usize,
}

fn allocated_by(f: impl FnOnce()) -> Allocated {
    let base = LIVE.with(Cell::get);
    LARGEST.with(|l| l.set(0));
    PEAK.with(|p| p.set(base));
    f();
    Allocated {
        largest_block: LARGEST.with(Cell::get),
        peak_bytes: (PEAK.with(Cell::get) - base).max(0) as usize,
    }
}

fn fuzz_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fuzz")
}

fn files_in(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut files: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

#[test]
fn every_committed_fuzz_input_runs_clean_and_in_time() {
    // The engine is built once per process (as in the fuzzer), outside the timing.
    entry::engine_warm_up();
    let mut failures = Vec::new();
    let mut slowest = (Duration::ZERO, PathBuf::new());
    for (name, run) in entry::TARGETS {
        let corpus = files_in(&fuzz_dir().join("corpus").join(name));
        assert!(!corpus.is_empty(), "fuzz/corpus/{name} holds no input");
        let artifacts = files_in(&fuzz_dir().join("artifacts").join(name));
        for file in corpus.iter().chain(&artifacts) {
            let data = std::fs::read(file).expect("read a fuzz input");
            let start = Instant::now();
            let mut outcome = Ok(());
            let used = allocated_by(|| outcome = std::panic::catch_unwind(|| run(&data)));
            let took = start.elapsed();
            let shown = file.strip_prefix(fuzz_dir()).unwrap_or(file).display();
            if outcome.is_err() {
                failures.push(format!("{shown}: panicked"));
            } else if took > LIMIT {
                failures.push(format!("{shown}: took {took:?} (limit {LIMIT:?})"));
            } else if used.largest_block > LARGEST_BLOCK {
                let block = used.largest_block;
                failures.push(format!("{shown}: allocated a block of {block} bytes"));
            }
            if took > slowest.0 {
                slowest = (took, file.clone());
            }
        }
    }
    println!("slowest input: {:?} ({})", slowest.0, slowest.1.display());
    assert!(
        failures.is_empty(),
        "fuzz inputs failing:\n{}",
        failures.join("\n")
    );
}

/// A small chunked bag with a summary (so it is read streaming), uncompressed.
fn chunked_bag(dir: &Path) -> Vec<u8> {
    use geared_rotor_monitor::bag::{BagWriter, QosProfile, WriterOptions};
    use geared_rotor_monitor::msgs::Float64;
    let path = dir.join("chunked.mcap");
    let options = WriterOptions {
        chunk_size_bytes: 512,
        compress: false,
    };
    let mut w = BagWriter::create_file_with_options(&path, options).expect("create");
    let qos = [QosProfile::reliable_volatile(10)];
    let topic = w
        .add_topic("/rig/shaft_speed", "std_msgs/msg/Float64", &qos)
        .expect("topic");
    for k in 0..40 {
        w.write(topic, 1_000 + k, &Float64 { data: k as f64 })
            .expect("write");
    }
    w.finish().expect("finish");
    std::fs::read(&path).expect("read back")
}

#[test]
fn an_mcap_record_length_beyond_the_file_allocates_no_more_than_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let mut bytes = chunked_bag(dir.path());
    // Magic (8), then the header record: opcode (1), length (8), content.
    let header_len = u64::from_le_bytes(bytes[9..17].try_into().expect("8 bytes")) as usize;
    let chunk = 8 + 9 + header_len;
    assert_eq!(
        bytes[chunk], 0x06,
        "the first record after the header is a chunk"
    );
    // The chunk claims 50 MB; the summary at the end still indexes the real chunks.
    bytes[chunk + 1..chunk + 9].copy_from_slice(&50_000_000u64.to_le_bytes());
    let path = dir.path().join("long_record.mcap");
    std::fs::write(&path, &bytes).expect("write");
    let mut errors = 0;
    let block = allocated_by(|| {
        let bag = geared_rotor_monitor::bag::Bag::open(&path).expect("opens from its summary");
        errors = bag.messages().filter(Result::is_err).count();
    })
    .largest_block;
    assert_eq!(errors, 1, "the damage is reported");
    assert!(
        block <= bytes.len().max(1 << 16),
        "a {} byte file made the reader allocate a block of {block} bytes",
        bytes.len()
    );
}

/// A machine file of one shaft of `elements` sections of `subdivide` elements each.
fn line_shaft(elements: usize, subdivide: usize) -> String {
    let sections: String = (0..elements)
        .map(|_| {
            format!(
                "      - {{ length_mm: 100, outer_diameter_mm: 200, subdivide: {subdivide} }}\n"
            )
        })
        .collect();
    format!(
        "name: line shaft\nreference_shaft: s\nmaterials:\n  steel: {{ youngs_modulus_pa: 2.1e11, \
         poisson_ratio: 0.3, density_kg_m3: 7800 }}\nshafts:\n  - name: s\n    material: steel\n    \
         elements:\n{sections}bearings:\n  - {{ name: a, at: {{ shaft: s, node: 0 }}, stiffness: \
         {{ x_x: 1.0e9, y_y: 1.0e9, z_z: 1.0e9 }} }}\noperating: {{ min_speed_rpm: 0, \
         max_continuous_speed_rpm: 1000, trip_speed_rpm: 1100 }}\n"
    )
}

#[test]
fn a_machine_file_of_more_than_max_nodes_is_refused_before_it_is_built() {
    use geared_rotor_monitor::model::{Model, MAX_NODES};
    // 7 KB of text asking for 100 001 nodes: 400 MB and a second to assemble before
    // the bound.
    let text = line_shaft(100, 1000);
    let mut result = None;
    let used = allocated_by(|| result = Some(Model::from_yaml_str(&text, Path::new("big.yaml"))));
    let e = result.and_then(Result::err).expect("refused").to_string();
    assert!(e.contains(&format!("more than {MAX_NODES} nodes")), "{e}");
    assert!(used.peak_bytes < 4 << 20, "{} bytes live", used.peak_bytes);
    // At the bound it loads.
    let model =
        Model::from_yaml_str(&line_shaft(9, 1000), Path::new("ok.yaml")).expect("9001 nodes");
    assert_eq!(model.node_count, 9001);
    let e = Model::from_yaml_str(&line_shaft(10, 1000), Path::new("over.yaml")).unwrap_err();
    assert!(
        e.to_string().contains("shafts[0].elements[9].subdivide"),
        "{e}"
    );
}

#[test]
fn a_yaml_alias_bomb_ends_at_the_budget() {
    use geared_rotor_monitor::yaml::{self, Value};
    // Seven levels of ten aliases of each level below, over `first` (anchor `a`).
    let names = ["a", "b", "c", "d", "e", "f", "g", "h"];
    let chain = |first: String| {
        let mut lines = vec![first];
        for w in names.windows(2) {
            let aliases = vec![format!("*{}", w[0]); 10].join(",");
            lines.push(format!("{}: &{} [{aliases}]", w[1], w[1]));
        }
        lines
    };
    // Eight levels of ten: 10⁸ nodes from 350 bytes.
    let mut lines = chain(r#"a: &a ["x","x","x","x","x","x","x","x","x","x"]"#.to_string());
    lines.push(format!("z: [{}]", ["*h"; 10].join(",")));
    let nodes = lines.join("\n");
    // An 8 KB string, aliased ten by ten: 8 GB of text from 8 KB.
    let text = chain(format!("a: &a \"{}\"", "x".repeat(8000))).join("\n");
    for (what, doc) in [("nodes", nodes), ("scalar text", text)] {
        let mut result = None;
        let start = Instant::now();
        let used = allocated_by(|| result = Some(yaml::from_str::<Value>(&doc)));
        let e = result.and_then(Result::err).expect("over the budget");
        assert!(e.to_string().contains("too large"), "{what}: {e}");
        // 50 000 nodes of a value tree, or 4 MiB of text and its copies.
        assert!(
            used.peak_bytes < 24 << 20,
            "{what}: {} bytes live",
            used.peak_bytes
        );
        assert!(start.elapsed() < LIMIT, "{what}: {:?}", start.elapsed());
        // Through the parsers that read these documents, the same.
        let params = format!(
            "geared_rotor_monitor:\n  ros__parameters:\n{}\n",
            doc.lines()
                .map(|l| format!("    {l}\n"))
                .collect::<String>()
        );
        assert!(geared_rotor_monitor::params::parse_params_text(
            Path::new("bomb.yaml"),
            &params,
            "/geared_rotor_monitor"
        )
        .is_err());
    }
}
