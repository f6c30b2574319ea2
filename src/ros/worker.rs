//! The engine thread and its ordered input queue.
//!
//! Owns: [`InputQueue`] — the speed and load samples in arrival order, every
//! one kept, bounded by `input_queue_depth` (beyond it the oldest sample is
//! dropped and counted), with the periodic tick kept only once when nothing
//! arrived since the last one — and [`Worker`], the thread that takes what
//! is queued, calls the [`MonitorPort`] once per item in order and sends each
//! output back as soon as it exists. The DDS side never waits on the engine.
//!
//! Why every sample and not the latest: the engine is a function of its
//! sample sequence (see docs/decisions/monitor-0002-determinism.md). Handing
//! it every sample makes the live node's alerts those of an offline replay
//! whatever the CPU load, and a bad sample that arrives during a solve is
//! still seen and counted. The engine's own rate limit (by sample stamps)
//! bounds the solves per second, so the queue drains between them; samples
//! are dropped only when the engine stays behind for depth / input rate.
//!
//! Critical-speed searches run on a thread of their own (`critical-search`), one at
//! a time, when the port hands out a runner ([`MonitorPort::detach_searches`]): a
//! search at a new load takes up to seconds on a fine model, and the samples behind
//! it must not wait. The result comes back through the same queue, in arrival order
//! among the samples, so when it arrives before the next sample the port judges the
//! sample that asked for it exactly as an inline search would (the replay's way);
//! when a sample comes first, the worker has the port judge the waiting sample
//! with what it has ([`MonitorPort::release_held`]) before handing the new one in.
//!
//! A panic inside the port is caught: the worker reports
//! [`WorkerEvent::Failed`] and stops calling the port (its state may be
//! broken); the node stays up and reports ERROR in `/diagnostics`.
//!
//! Must not: touch DDS.

use std::collections::VecDeque;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use tokio::sync::mpsc::UnboundedSender;

use crate::monitor::engine::{SearchRequest, SearchResult};
use crate::session::port::SearchRunner;
use crate::session::{MonitorPort, PortOutput, PortStatus};

/// One queued input.
#[derive(Clone, Debug, PartialEq)]
pub enum Input {
    /// `(stamp_ns, speed_rpm)`.
    Speed(i64, f64),
    /// `(stamp_ns, load_nm)`.
    Load(i64, f64),
    /// Periodic tick at `now_ns`.
    Tick(i64),
    /// A detached search ended (its result, and how long it took in s).
    SearchDone(Box<SearchResult>, f64),
}

impl Input {
    /// A speed or load sample (what the depth bounds and the drop policy counts).
    fn is_sample(&self) -> bool {
        matches!(self, Input::Speed(..) | Input::Load(..))
    }
}

struct Pending {
    items: VecDeque<Input>,
    closed: bool,
}

/// Counters shared by the queue, the worker and the node.
#[derive(Debug, Default)]
pub struct WorkerStats {
    /// Speed samples dropped because the queue was full.
    pub dropped_speed: AtomicU64,
    /// Load samples dropped because the queue was full.
    pub dropped_load: AtomicU64,
    /// Most samples ever waiting at once.
    pub queue_depth_max: AtomicU64,
    /// Port calls made.
    pub port_calls: AtomicU64,
    /// Longest port call, µs.
    pub port_call_max_us: AtomicU64,
    /// Last port call, µs.
    pub port_call_last_us: AtomicU64,
}

/// Ordered, bounded queue between the node and the worker.
pub struct InputQueue {
    pending: Mutex<Pending>,
    ready: Condvar,
    stats: Arc<WorkerStats>,
    depth: usize,
}

impl InputQueue {
    /// An empty queue holding at most `depth` samples (at least 1), counting
    /// into `stats`.
    pub fn new(stats: Arc<WorkerStats>, depth: usize) -> InputQueue {
        InputQueue {
            pending: Mutex::new(Pending {
                items: VecDeque::new(),
                closed: false,
            }),
            ready: Condvar::new(),
            stats,
            depth: depth.max(1),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Pending> {
        // A poisoned lock only means a thread panicked holding it; the
        // queued values are plain data and still consistent.
        self.pending.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn push_sample(&self, input: Input) {
        let mut p = self.lock();
        let samples = p.items.iter().filter(|i| i.is_sample()).count();
        if samples >= self.depth {
            // Full: the oldest sample goes, and is counted, so the newest
            // state of the rig always gets in.
            if let Some(at) = p.items.iter().position(Input::is_sample) {
                match p.items.remove(at) {
                    Some(Input::Speed(..)) => {
                        self.stats.dropped_speed.fetch_add(1, Ordering::Relaxed);
                    }
                    Some(Input::Load(..)) => {
                        self.stats.dropped_load.fetch_add(1, Ordering::Relaxed);
                    }
                    _ => {}
                }
            }
        }
        p.items.push_back(input);
        let waiting = (samples + 1).min(self.depth) as u64;
        self.stats
            .queue_depth_max
            .fetch_max(waiting, Ordering::Relaxed);
        self.ready.notify_one();
    }

    /// Queues a speed sample.
    pub fn push_speed(&self, stamp_ns: i64, speed_rpm: f64) {
        self.push_sample(Input::Speed(stamp_ns, speed_rpm));
    }

    /// Queues a load sample.
    pub fn push_load(&self, stamp_ns: i64, load_nm: f64) {
        self.push_sample(Input::Load(stamp_ns, load_nm));
    }

    /// Queues a tick; one still waiting behind no newer sample is replaced,
    /// since only the latest time matters to the timers.
    pub fn push_tick(&self, now_ns: i64) {
        let mut p = self.lock();
        match p.items.back_mut() {
            Some(Input::Tick(t)) => *t = now_ns,
            _ => p.items.push_back(Input::Tick(now_ns)),
        }
        self.ready.notify_one();
    }

    /// A detached search's result: queued behind what arrived before it, never dropped.
    pub fn push_search_done(&self, done: SearchResult, elapsed_s: f64) {
        let mut p = self.lock();
        p.items
            .push_back(Input::SearchDone(Box::new(done), elapsed_s));
        self.ready.notify_one();
    }

    /// No more input: the worker finishes what is queued and stops.
    pub fn close(&self) {
        self.lock().closed = true;
        self.ready.notify_all();
    }

    /// Takes everything queued, in order, waiting up to `timeout` for
    /// something. `Ok(None)` on timeout, `Err(())` once closed and drained.
    #[allow(clippy::result_unit_err)]
    pub fn take(&self, timeout: Duration) -> Result<Option<Vec<Input>>, ()> {
        let deadline = Instant::now() + timeout;
        let mut p = self.lock();
        loop {
            if !p.items.is_empty() {
                return Ok(Some(p.items.drain(..).collect()));
            }
            if p.closed {
                return Err(());
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            p = match self.ready.wait_timeout(p, deadline - now) {
                Ok((guard, _)) => guard,
                Err(poisoned) => poisoned.into_inner().0,
            };
        }
    }
}

/// What the worker sends back.
#[derive(Debug)]
pub enum WorkerEvent {
    /// A non-empty output of one port call (boxed: it is large).
    Output(Box<PortOutput>),
    /// The port's diagnostics, after each tick.
    Diagnostics(PortStatus),
    /// The port panicked; no more calls will be made.
    Failed(String),
}

/// The engine thread.
pub struct Worker {
    queue: Arc<InputQueue>,
    stats: Arc<WorkerStats>,
    handle: Option<JoinHandle<()>>,
}

fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "non-text panic payload".to_string()
    }
}

/// What one port call gave: its output and, after a tick, the port's diagnostics.
type CallResult = (PortOutput, Option<PortStatus>);

/// One call of the port.
enum Call {
    /// Hand in a queued input.
    Input(Input),
    /// Judge the sample waiting for its search (a newer sample came first).
    Release,
}

/// Calls the port once, timing the call; `Err` if the port panicked.
fn call_port(
    port: &mut dyn MonitorPort,
    call: Call,
    stats: &WorkerStats,
) -> Result<CallResult, String> {
    let start = Instant::now();
    let result = catch_unwind(AssertUnwindSafe(|| match call {
        Call::Input(Input::Speed(t, v)) => (port.on_speed(t, v), None),
        Call::Input(Input::Load(t, v)) => (port.on_load(t, v), None),
        Call::Input(Input::Tick(now)) => (port.on_tick(now), Some(port.diagnostics())),
        Call::Input(Input::SearchDone(done, elapsed_s)) => {
            (port.on_search_done(*done, elapsed_s), None)
        }
        Call::Release => (port.release_held(), None),
    }));
    let us = start.elapsed().as_micros().min(u64::MAX as u128) as u64;
    stats.port_calls.fetch_add(1, Ordering::Relaxed);
    stats.port_call_last_us.store(us, Ordering::Relaxed);
    stats.port_call_max_us.fetch_max(us, Ordering::Relaxed);
    result.map_err(|payload| panic_text(&*payload))
}

impl Worker {
    /// Starts the thread that owns `port`, with room for `queue_depth`
    /// waiting samples; outputs go to `events`.
    /// When the port hands out a search runner, its searches run on a second thread
    /// (see the module docs).
    pub fn spawn(
        mut port: Box<dyn MonitorPort>,
        queue_depth: usize,
        events: UnboundedSender<WorkerEvent>,
    ) -> std::io::Result<Worker> {
        let stats = Arc::new(WorkerStats::default());
        let queue = Arc::new(InputQueue::new(stats.clone(), queue_depth));
        let searches = match port.detach_searches() {
            Some(runner) => Some(spawn_searcher(runner, queue.clone())?),
            None => None,
        };
        let q = queue.clone();
        let st = stats.clone();
        let handle = std::thread::Builder::new()
            .name("monitor-engine".into())
            .spawn(move || loop {
                let inputs = match q.take(Duration::from_millis(200)) {
                    Ok(Some(b)) => b,
                    Ok(None) => continue,
                    Err(()) => return,
                };
                for input in inputs {
                    // No allocation per sample: at most a release, then the input.
                    let release = (input.is_sample() && port.holding()).then_some(Call::Release);
                    for call in release.into_iter().chain([Call::Input(input)]) {
                        match call_port(&mut *port, call, &st) {
                            Ok((out, diag)) => {
                                if !out.is_empty()
                                    && events.send(WorkerEvent::Output(Box::new(out))).is_err()
                                {
                                    return;
                                }
                                if let Some(d) = diag {
                                    if events.send(WorkerEvent::Diagnostics(d)).is_err() {
                                        return;
                                    }
                                }
                            }
                            Err(why) => {
                                let _ = events.send(WorkerEvent::Failed(why));
                                return;
                            }
                        }
                        if let (Some(tx), Some(request)) = (&searches, port.take_search_request()) {
                            // The searcher ends only when this sender is dropped.
                            let _ = tx.send(request);
                        }
                    }
                }
            })?;
        Ok(Worker {
            queue,
            stats,
            handle: Some(handle),
        })
    }

    /// The input queue.
    pub fn queue(&self) -> &Arc<InputQueue> {
        &self.queue
    }

    /// The shared counters.
    pub fn stats(&self) -> &Arc<WorkerStats> {
        &self.stats
    }

    /// Closes the queue and waits up to `timeout` for the thread to process
    /// what is queued and end (a solve in progress is not interrupted; after
    /// the timeout the thread is left to finish on its own). True when it
    /// ended in time.
    pub fn stop(mut self, timeout: Duration) -> bool {
        self.queue.close();
        let deadline = Instant::now() + timeout;
        while let Some(h) = &self.handle {
            if h.is_finished() {
                if let Some(h) = self.handle.take() {
                    let _ = h.join();
                }
                return true;
            }
            if Instant::now() >= deadline {
                return false;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        true
    }
}

/// The `critical-search` thread: runs each request with `runner` and queues the
/// result. A panic in a search comes back as that search's error (the engine then
/// reports the load as not covered); the thread ends when the worker drops its sender.
fn spawn_searcher(
    mut runner: Box<dyn SearchRunner>,
    queue: Arc<InputQueue>,
) -> std::io::Result<std::sync::mpsc::Sender<SearchRequest>> {
    let (tx, rx) = std::sync::mpsc::channel::<SearchRequest>();
    std::thread::Builder::new()
        .name("critical-search".into())
        .spawn(move || {
            while let Ok(request) = rx.recv() {
                let start = Instant::now();
                let (done, elapsed_s) = catch_unwind(AssertUnwindSafe(|| runner.run(&request)))
                    .unwrap_or_else(|payload| {
                        let reason = format!("the search panicked: {}", panic_text(&*payload));
                        let error = crate::monitor::AnalyzerError::Search {
                            load_nm: request.load_nm,
                            hi_rpm: request.hi_rpm,
                            reason,
                        };
                        (
                            SearchResult {
                                id: request.id,
                                result: Err(error),
                            },
                            start.elapsed().as_secs_f64(),
                        )
                    });
                queue.push_search_done(done, elapsed_s);
            }
        })?;
    Ok(tx)
}

impl Drop for Worker {
    fn drop(&mut self) {
        self.queue.close();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::ModalState;

    #[test]
    fn queue_keeps_every_sample_in_order_and_coalesces_idle_ticks() {
        let stats = Arc::new(WorkerStats::default());
        let q = InputQueue::new(stats.clone(), 100);
        q.push_tick(1);
        q.push_tick(2);
        q.push_speed(10, 100.0);
        q.push_load(11, 5.0);
        q.push_speed(12, 200.0);
        q.push_tick(3);
        q.push_tick(4);
        let items = q.take(Duration::from_millis(1)).unwrap().unwrap();
        assert_eq!(
            items,
            vec![
                Input::Tick(2),
                Input::Speed(10, 100.0),
                Input::Load(11, 5.0),
                Input::Speed(12, 200.0),
                Input::Tick(4),
            ]
        );
        assert_eq!(stats.queue_depth_max.load(Ordering::Relaxed), 3);
        assert_eq!(stats.dropped_speed.load(Ordering::Relaxed), 0);
        assert_eq!(q.take(Duration::from_millis(1)), Ok(None));
        q.close();
        assert_eq!(q.take(Duration::from_millis(1)), Err(()));
    }

    #[test]
    fn full_queue_drops_the_oldest_samples_and_counts_them() {
        let stats = Arc::new(WorkerStats::default());
        let q = InputQueue::new(stats.clone(), 3);
        q.push_load(1, 1.0);
        q.push_tick(2);
        q.push_speed(3, 3.0);
        q.push_speed(4, 4.0);
        q.push_speed(5, 5.0);
        q.push_speed(6, 6.0);
        let items = q.take(Duration::from_millis(1)).unwrap().unwrap();
        assert_eq!(
            items,
            vec![
                Input::Tick(2),
                Input::Speed(4, 4.0),
                Input::Speed(5, 5.0),
                Input::Speed(6, 6.0),
            ]
        );
        assert_eq!(stats.dropped_load.load(Ordering::Relaxed), 1);
        assert_eq!(stats.dropped_speed.load(Ordering::Relaxed), 1);
        assert_eq!(stats.queue_depth_max.load(Ordering::Relaxed), 3);
    }

    struct SlowPort {
        seen: Arc<Mutex<Vec<f64>>>,
    }

    impl MonitorPort for SlowPort {
        fn on_speed(&mut self, stamp_ns: i64, speed_rpm: f64) -> PortOutput {
            // Every 20th sample costs like a solve.
            if stamp_ns % 20 == 0 {
                std::thread::sleep(Duration::from_millis(20));
            }
            self.seen.lock().unwrap().push(speed_rpm);
            PortOutput {
                modal_state: Some(ModalState {
                    speed_rpm,
                    header: crate::msgs::Header {
                        stamp: crate::msgs::Time::from_nanos(stamp_ns),
                        frame_id: String::new(),
                    },
                    ..Default::default()
                }),
                ..Default::default()
            }
        }
        fn on_load(&mut self, _: i64, _: f64) -> PortOutput {
            PortOutput::default()
        }
        fn on_tick(&mut self, now_ns: i64) -> PortOutput {
            if now_ns == 666 {
                panic!("tick of the beast");
            }
            PortOutput::default()
        }
        fn diagnostics(&self) -> PortStatus {
            PortStatus {
                values: vec![("calls".into(), self.seen.lock().unwrap().len().to_string())],
                problems: Vec::new(),
            }
        }
    }

    #[test]
    fn slow_port_sees_every_sample_in_order_and_pushing_never_waits() {
        let seen = Arc::new(Mutex::new(Vec::new()));
        let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel();
        let worker = Worker::spawn(Box::new(SlowPort { seen: seen.clone() }), 1000, tx).unwrap();
        let start = Instant::now();
        for i in 1..=200 {
            worker.queue().push_speed(i, i as f64);
        }
        // 200 pushes while the port needs ≥ 200 ms for them.
        let push_time = start.elapsed();
        assert!(push_time < Duration::from_millis(100), "{push_time:?}");
        let deadline = Instant::now() + Duration::from_secs(10);
        while seen.lock().unwrap().len() < 200 {
            assert!(Instant::now() < deadline, "port never saw all samples");
            std::thread::sleep(Duration::from_millis(5));
        }
        let expected: Vec<f64> = (1..=200).map(|i| i as f64).collect();
        assert_eq!(*seen.lock().unwrap(), expected);
        assert_eq!(worker.stats().dropped_speed.load(Ordering::Relaxed), 0);
        let mut stamps = Vec::new();
        while let Ok(ev) = rx.try_recv() {
            if let WorkerEvent::Output(o) = ev {
                stamps.push(o.modal_state.unwrap().header.stamp.to_nanos());
            }
        }
        assert_eq!(stamps, (1..=200).collect::<Vec<i64>>());
        // A tick brings the port's diagnostics.
        worker.queue().push_tick(1);
        let ev = rx.blocking_recv().unwrap();
        assert!(
            matches!(ev, WorkerEvent::Diagnostics(ref d) if d.values[0].1 == "200"),
            "{ev:?}"
        );
        // A panic is reported, then the worker stops.
        worker.queue().push_tick(666);
        let ev = rx.blocking_recv().unwrap();
        assert!(
            matches!(ev, WorkerEvent::Failed(ref m) if m.contains("beast")),
            "{ev:?}"
        );
        assert!(worker.stop(Duration::from_secs(1)));
    }

    /// An [`EnginePort`] over the synthetic engine whose detached searches each wait
    /// for a go from the test: the test decides whether a search ends before the next
    /// sample comes.
    struct GatedPort {
        inner: crate::session::EnginePort,
        go: Option<std::sync::mpsc::Receiver<()>>,
    }

    struct GatedRunner {
        inner: Box<dyn SearchRunner>,
        go: std::sync::mpsc::Receiver<()>,
    }

    impl SearchRunner for GatedRunner {
        fn run(&mut self, request: &SearchRequest) -> (SearchResult, f64) {
            let _ = self.go.recv();
            self.inner.run(request)
        }
    }

    impl MonitorPort for GatedPort {
        fn on_speed(&mut self, t: i64, v: f64) -> PortOutput {
            self.inner.on_speed(t, v)
        }
        fn on_load(&mut self, t: i64, v: f64) -> PortOutput {
            self.inner.on_load(t, v)
        }
        fn on_tick(&mut self, now: i64) -> PortOutput {
            self.inner.on_tick(now)
        }
        fn diagnostics(&self) -> PortStatus {
            self.inner.diagnostics()
        }
        fn detach_searches(&mut self) -> Option<Box<dyn SearchRunner>> {
            let inner = self.inner.detach_searches()?;
            let go = self.go.take()?;
            Some(Box::new(GatedRunner { inner, go }))
        }
        fn take_search_request(&mut self) -> Option<SearchRequest> {
            self.inner.take_search_request()
        }
        fn on_search_done(&mut self, done: SearchResult, elapsed_s: f64) -> PortOutput {
            self.inner.on_search_done(done, elapsed_s)
        }
        fn holding(&self) -> bool {
            self.inner.holding()
        }
        fn release_held(&mut self) -> PortOutput {
            self.inner.release_held()
        }
    }

    /// Every output of the worker until `until` holds for one, in order.
    fn outputs_until(
        rx: &mut tokio::sync::mpsc::UnboundedReceiver<WorkerEvent>,
        out: &mut Vec<PortOutput>,
        until: impl Fn(&PortOutput) -> bool,
    ) {
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            assert!(Instant::now() < deadline, "no such output: {out:?}");
            match rx.try_recv() {
                Ok(WorkerEvent::Output(o)) => {
                    let done = until(&o);
                    out.push(*o);
                    if done {
                        return;
                    }
                }
                Ok(_) => {}
                Err(_) => std::thread::sleep(Duration::from_millis(2)),
            }
        }
    }

    /// The outputs of a run, by topic, in order (a detached search splits one sample's
    /// outputs over two port calls: the modes at once, margins and alerts with the
    /// search).
    fn by_topic(
        outs: &[PortOutput],
    ) -> (
        Vec<ModalState>,
        Vec<crate::msgs::CriticalSpeedMargins>,
        Vec<crate::msgs::CriticalSpeedAlerts>,
    ) {
        (
            outs.iter().filter_map(|o| o.modal_state.clone()).collect(),
            outs.iter().filter_map(|o| o.margins.clone()).collect(),
            outs.iter().filter_map(|o| o.alerts.clone()).collect(),
        )
    }

    const MS: i64 = crate::monitor::tests::MS;
    const T0: i64 = crate::monitor::tests::T0;

    fn gated_worker() -> (
        Worker,
        std::sync::mpsc::Sender<()>,
        tokio::sync::mpsc::UnboundedReceiver<WorkerEvent>,
    ) {
        let (e, _) = crate::monitor::tests::engine();
        let (go_tx, go_rx) = std::sync::mpsc::channel();
        let port = GatedPort {
            inner: crate::session::EnginePort::new(e),
            go: Some(go_rx),
        };
        let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
        let worker = Worker::spawn(Box::new(port), 100, tx).expect("worker");
        (worker, go_tx, rx)
    }

    /// The search runs on its own thread: when it ends before the next sample, the
    /// node's outputs are the inline engine's (the replay's), message for message;
    /// when the next sample comes first, the waiting sample and those after it are
    /// published at once, marked pending and not covered (WARN), until it ends.
    #[test]
    fn a_detached_search_equals_inline_when_it_ends_in_time_and_says_so_when_not() {
        let samples: Vec<(i64, f64)> = (1..=6).map(|k| (T0 + k * MS, 2500.0 + k as f64)).collect();
        // Inline: the plain port, as the replay drives it.
        let (e, _) = crate::monitor::tests::engine();
        let mut inline = crate::session::EnginePort::new(e);
        let mut expected = vec![inline.on_load(T0, 400.0)];
        expected.extend(samples.iter().map(|&(t, v)| inline.on_speed(t, v)));

        // In time: the first sample's search is let go and its result waited for
        // before the next sample is queued.
        let (worker, go, mut rx) = gated_worker();
        let mut got = Vec::new();
        worker.queue().push_load(T0, 400.0);
        worker.queue().push_speed(samples[0].0, samples[0].1);
        outputs_until(&mut rx, &mut got, |o| o.modal_state.is_some());
        assert!(
            got.iter().all(|o| o.margins.is_none()),
            "the sample waits: {got:?}"
        );
        go.send(()).expect("go");
        outputs_until(&mut rx, &mut got, |o| o.margins.is_some());
        for &(t, v) in &samples[1..] {
            worker.queue().push_speed(t, v);
        }
        let last = samples[samples.len() - 1].0;
        outputs_until(&mut rx, &mut got, |o| {
            o.margins
                .as_ref()
                .is_some_and(|m| m.header.stamp.to_nanos() == last)
        });
        // Debug text: every number exactly, and NaN (no severity) equal to NaN.
        assert_eq!(
            format!("{:?}", by_topic(&got)),
            format!("{:?}", by_topic(&expected))
        );
        let (_, margins, _) = by_topic(&got);
        assert!(margins
            .iter()
            .all(|m| !m.critical_search_pending && m.critical_speeds_load_nm == 400.0));
        assert!(worker.stop(Duration::from_secs(5)));

        // Late: every sample is queued while the search waits; each is published,
        // pending, with no critical speed and no OK; the search's result then serves
        // the next sample.
        let (worker, go, mut rx) = gated_worker();
        let mut got = Vec::new();
        worker.queue().push_load(T0, 400.0);
        for &(t, v) in &samples[..5] {
            worker.queue().push_speed(t, v);
        }
        outputs_until(&mut rx, &mut got, |o| {
            o.margins
                .as_ref()
                .is_some_and(|m| m.header.stamp.to_nanos() == samples[4].0)
        });
        let (_, margins, _) = by_topic(&got);
        assert_eq!(margins.len(), 5, "every sample published: {margins:?}");
        for m in &margins {
            assert!(m.critical_search_pending && m.critical_speeds_load_nm.is_nan());
            assert_eq!(m.worst_level, crate::msgs::LEVEL_WARN);
            assert!(m
                .margins
                .iter()
                .all(|p| !p.has_critical_speed && p.level == crate::msgs::LEVEL_WARN));
        }
        go.send(()).expect("go");
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            let status = worker_diagnostics(&worker, &mut rx);
            if status
                .iter()
                .any(|(k, v)| k == "critical_search_running" && v == "0")
            {
                assert!(status
                    .iter()
                    .any(|(k, v)| k == "last_critical_search_load_nm" && v == "400.0"));
                assert!(status
                    .iter()
                    .any(|(k, v)| k == "samples_judged_before_their_search" && v == "1"));
                break;
            }
            assert!(
                Instant::now() < deadline,
                "the search never ended: {status:?}"
            );
        }
        worker.queue().push_speed(samples[5].0, samples[5].1);
        let mut after = Vec::new();
        outputs_until(&mut rx, &mut after, |o| o.margins.is_some());
        let m = after
            .iter()
            .find_map(|o| o.margins.clone())
            .expect("margins");
        assert!(!m.critical_search_pending && m.critical_speeds_load_nm == 400.0);
        assert!(m.margins.iter().any(|p| p.has_critical_speed));
        assert!(worker.stop(Duration::from_secs(5)));
    }

    /// The port's diagnostics, through a tick.
    fn worker_diagnostics(
        worker: &Worker,
        rx: &mut tokio::sync::mpsc::UnboundedReceiver<WorkerEvent>,
    ) -> Vec<(String, String)> {
        worker.queue().push_tick(T0);
        let deadline = Instant::now() + Duration::from_secs(20);
        loop {
            match rx.try_recv() {
                Ok(WorkerEvent::Diagnostics(d)) => return d.values,
                Ok(_) => {}
                Err(_) => {
                    assert!(Instant::now() < deadline, "no diagnostics");
                    std::thread::sleep(Duration::from_millis(2));
                }
            }
        }
    }
}
