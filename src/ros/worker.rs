//! The engine thread and its coalescing input queue.
//!
//! Owns: [`CoalescingQueue`] — at most one pending speed, one pending load
//! and one pending tick; a newer sample replaces an unprocessed older one
//! and the replaced ones are counted — and [`Worker`], the thread that takes
//! what is pending, calls the [`MonitorPort`] and sends its outputs back.
//! So however fast samples arrive and however slow a solve is, nothing
//! backlogs and the DDS side never waits on the engine.
//!
//! A panic inside the port is caught: the worker reports
//! [`WorkerEvent::Failed`] and stops calling the port (its state may be
//! broken); the node stays up and reports ERROR in `/diagnostics`.
//!
//! Must not: touch DDS.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use tokio::sync::mpsc::UnboundedSender;

use super::port::{MonitorPort, PortOutput};

#[derive(Default)]
struct Pending {
    speed: Option<(i64, f64)>,
    load: Option<(i64, f64)>,
    tick: Option<i64>,
    closed: bool,
}

/// What the worker takes in one go.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Batch {
    /// Latest `(stamp_ns, speed_rpm)`.
    pub speed: Option<(i64, f64)>,
    /// Latest `(stamp_ns, load_nm)`.
    pub load: Option<(i64, f64)>,
    /// Latest tick `now_ns`.
    pub tick: Option<i64>,
}

/// Counters shared by the queue, the worker and the node.
#[derive(Debug, Default)]
pub struct WorkerStats {
    /// Speed samples replaced before the port saw them.
    pub coalesced_speed: AtomicU64,
    /// Load samples replaced before the port saw them.
    pub coalesced_load: AtomicU64,
    /// Port calls made.
    pub port_calls: AtomicU64,
    /// Longest port call, µs.
    pub port_call_max_us: AtomicU64,
    /// Last port call, µs.
    pub port_call_last_us: AtomicU64,
}

/// Latest-value queue between the node and the worker.
#[derive(Default)]
pub struct CoalescingQueue {
    pending: Mutex<Pending>,
    ready: Condvar,
    stats: Arc<WorkerStats>,
}

impl CoalescingQueue {
    /// An empty queue counting into `stats`.
    pub fn new(stats: Arc<WorkerStats>) -> CoalescingQueue {
        CoalescingQueue {
            pending: Mutex::new(Pending::default()),
            ready: Condvar::new(),
            stats,
        }
    }

    fn lock(&self) -> MutexGuard<'_, Pending> {
        // A poisoned lock only means a thread panicked holding it; the
        // pending values are plain data and still consistent.
        self.pending.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Queues a speed, replacing (and counting) an unprocessed one.
    pub fn push_speed(&self, stamp_ns: i64, speed_rpm: f64) {
        let mut p = self.lock();
        if p.speed.replace((stamp_ns, speed_rpm)).is_some() {
            self.stats.coalesced_speed.fetch_add(1, Ordering::Relaxed);
        }
        self.ready.notify_one();
    }

    /// Queues a load, replacing (and counting) an unprocessed one.
    pub fn push_load(&self, stamp_ns: i64, load_nm: f64) {
        let mut p = self.lock();
        if p.load.replace((stamp_ns, load_nm)).is_some() {
            self.stats.coalesced_load.fetch_add(1, Ordering::Relaxed);
        }
        self.ready.notify_one();
    }

    /// Queues a tick, replacing an unprocessed one (not counted).
    pub fn push_tick(&self, now_ns: i64) {
        self.lock().tick = Some(now_ns);
        self.ready.notify_one();
    }

    /// No more input: the worker finishes what is pending and stops.
    pub fn close(&self) {
        self.lock().closed = true;
        self.ready.notify_all();
    }

    /// Takes everything pending, waiting up to `timeout` for something.
    /// `Ok(None)` on timeout, `Err(())` once closed and drained.
    #[allow(clippy::result_unit_err)]
    pub fn take(&self, timeout: Duration) -> Result<Option<Batch>, ()> {
        let deadline = Instant::now() + timeout;
        let mut p = self.lock();
        loop {
            if p.speed.is_some() || p.load.is_some() || p.tick.is_some() {
                return Ok(Some(Batch {
                    speed: p.speed.take(),
                    load: p.load.take(),
                    tick: p.tick.take(),
                }));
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
    Diagnostics(Vec<(String, String)>),
    /// The port panicked; no more calls will be made.
    Failed(String),
}

/// The engine thread.
pub struct Worker {
    queue: Arc<CoalescingQueue>,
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

impl Worker {
    /// Starts the thread that owns `port`; outputs go to `events`.
    pub fn spawn(
        mut port: Box<dyn MonitorPort>,
        events: UnboundedSender<WorkerEvent>,
    ) -> std::io::Result<Worker> {
        let stats = Arc::new(WorkerStats::default());
        let queue = Arc::new(CoalescingQueue::new(stats.clone()));
        let q = queue.clone();
        let st = stats.clone();
        let handle = std::thread::Builder::new()
            .name("monitor-engine".into())
            .spawn(move || {
                let timed = |f: &mut dyn FnMut() -> PortOutput| {
                    let start = Instant::now();
                    let out = f();
                    let us = start.elapsed().as_micros().min(u64::MAX as u128) as u64;
                    st.port_calls.fetch_add(1, Ordering::Relaxed);
                    st.port_call_last_us.store(us, Ordering::Relaxed);
                    st.port_call_max_us.fetch_max(us, Ordering::Relaxed);
                    out
                };
                loop {
                    let batch = match q.take(Duration::from_millis(200)) {
                        Ok(Some(b)) => b,
                        Ok(None) => continue,
                        Err(()) => return,
                    };
                    let result = catch_unwind(AssertUnwindSafe(|| {
                        let mut outputs = Vec::new();
                        // Inputs in stamp order, then the tick.
                        let mut inputs: Vec<(i64, bool, f64)> = Vec::new();
                        if let Some((t, v)) = batch.speed {
                            inputs.push((t, true, v));
                        }
                        if let Some((t, v)) = batch.load {
                            inputs.push((t, false, v));
                        }
                        inputs.sort_by_key(|(t, _, _)| *t);
                        for (t, is_speed, v) in inputs {
                            let out = if is_speed {
                                timed(&mut || port.on_speed(t, v))
                            } else {
                                timed(&mut || port.on_load(t, v))
                            };
                            outputs.push(out);
                        }
                        let mut diag = None;
                        if let Some(now) = batch.tick {
                            outputs.push(timed(&mut || port.on_tick(now)));
                            diag = Some(port.diagnostics());
                        }
                        (outputs, diag)
                    }));
                    match result {
                        Ok((outputs, diag)) => {
                            for out in outputs.into_iter().filter(|o| !o.is_empty()) {
                                if events.send(WorkerEvent::Output(Box::new(out))).is_err() {
                                    return;
                                }
                            }
                            if let Some(d) = diag {
                                if events.send(WorkerEvent::Diagnostics(d)).is_err() {
                                    return;
                                }
                            }
                        }
                        Err(payload) => {
                            let _ = events.send(WorkerEvent::Failed(panic_text(&*payload)));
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
    pub fn queue(&self) -> &Arc<CoalescingQueue> {
        &self.queue
    }

    /// The shared counters.
    pub fn stats(&self) -> &Arc<WorkerStats> {
        &self.stats
    }

    /// Closes the queue and waits up to `timeout` for the thread (a solve in
    /// progress is not interrupted; after the timeout the thread is left to
    /// finish on its own). True when it ended in time.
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
    fn queue_keeps_latest_and_counts_the_rest() {
        let stats = Arc::new(WorkerStats::default());
        let q = CoalescingQueue::new(stats.clone());
        for i in 0..5 {
            q.push_speed(i, 100.0 * i as f64);
        }
        for i in 0..3 {
            q.push_load(10 + i, 1.0 * i as f64);
        }
        q.push_tick(7);
        q.push_tick(8);
        let b = q.take(Duration::from_millis(1)).unwrap().unwrap();
        assert_eq!(b.speed, Some((4, 400.0)));
        assert_eq!(b.load, Some((12, 2.0)));
        assert_eq!(b.tick, Some(8));
        assert_eq!(stats.coalesced_speed.load(Ordering::Relaxed), 4);
        assert_eq!(stats.coalesced_load.load(Ordering::Relaxed), 2);
        assert_eq!(q.take(Duration::from_millis(1)), Ok(None));
        q.close();
        assert_eq!(q.take(Duration::from_millis(1)), Err(()));
    }

    struct SlowPort {
        seen: Arc<Mutex<Vec<f64>>>,
    }

    impl MonitorPort for SlowPort {
        fn on_speed(&mut self, stamp_ns: i64, speed_rpm: f64) -> PortOutput {
            std::thread::sleep(Duration::from_millis(20));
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
        fn diagnostics(&self) -> Vec<(String, String)> {
            vec![("solves".into(), self.seen.lock().unwrap().len().to_string())]
        }
    }

    #[test]
    fn slow_port_sees_the_latest_and_never_backlogs() {
        let seen = Arc::new(Mutex::new(Vec::new()));
        let (tx, mut rx) = tokio::sync::mpsc::unbounded_channel();
        let worker = Worker::spawn(Box::new(SlowPort { seen: seen.clone() }), tx).unwrap();
        let start = Instant::now();
        for i in 1..=200 {
            worker.queue().push_speed(i, i as f64);
            std::thread::sleep(Duration::from_micros(500));
        }
        let push_time = start.elapsed();
        // Pushing never waited on the 20 ms solves.
        assert!(push_time < Duration::from_millis(1000), "{push_time:?}");
        // Wait for the last one to be processed.
        let deadline = Instant::now() + Duration::from_secs(5);
        while seen.lock().unwrap().last() != Some(&200.0) {
            assert!(
                Instant::now() < deadline,
                "last speed never reached the port"
            );
            std::thread::sleep(Duration::from_millis(5));
        }
        let calls = seen.lock().unwrap().len() as u64;
        let coalesced = worker.stats().coalesced_speed.load(Ordering::Relaxed);
        assert!(calls < 100, "calls {calls}");
        assert_eq!(calls + coalesced, 200);
        let mut outputs = 0;
        while let Ok(ev) = rx.try_recv() {
            if let WorkerEvent::Output(o) = ev {
                assert!(o.modal_state.is_some());
                outputs += 1;
            }
        }
        assert_eq!(outputs, calls);
        // A tick brings the port's diagnostics.
        worker.queue().push_tick(1);
        let ev = rx.blocking_recv().unwrap();
        assert!(
            matches!(ev, WorkerEvent::Diagnostics(ref d) if d[0].1 == calls.to_string()),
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
