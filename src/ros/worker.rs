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

use crate::session::{MonitorPort, PortOutput, PortStatus};

/// One queued input.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Input {
    /// `(stamp_ns, speed_rpm)`.
    Speed(i64, f64),
    /// `(stamp_ns, load_nm)`.
    Load(i64, f64),
    /// Periodic tick at `now_ns`.
    Tick(i64),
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
        let samples = p
            .items
            .iter()
            .filter(|i| !matches!(i, Input::Tick(_)))
            .count();
        if samples >= self.depth {
            // Full: the oldest sample goes, and is counted, so the newest
            // state of the rig always gets in.
            if let Some(at) = p.items.iter().position(|i| !matches!(i, Input::Tick(_))) {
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

/// Calls the port for one input, timing the call; `Err` if the port panicked.
fn call_port(
    port: &mut dyn MonitorPort,
    input: Input,
    stats: &WorkerStats,
) -> Result<CallResult, String> {
    let start = Instant::now();
    let result = catch_unwind(AssertUnwindSafe(|| match input {
        Input::Speed(t, v) => (port.on_speed(t, v), None),
        Input::Load(t, v) => (port.on_load(t, v), None),
        Input::Tick(now) => (port.on_tick(now), Some(port.diagnostics())),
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
    pub fn spawn(
        mut port: Box<dyn MonitorPort>,
        queue_depth: usize,
        events: UnboundedSender<WorkerEvent>,
    ) -> std::io::Result<Worker> {
        let stats = Arc::new(WorkerStats::default());
        let queue = Arc::new(InputQueue::new(stats.clone(), queue_depth));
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
                    match call_port(&mut *port, input, &st) {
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
}
