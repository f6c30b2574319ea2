//! Critical-speed searches run ahead of the samples that need them.
//!
//! Owns: [`SearchAhead`], a thread that runs an engine's
//! [`crate::monitor::engine::Engine::planned_searches`] on a copy of its physics
//! while the port's thread goes on with the samples before them, and
//! [`AheadAnalyzer`], the engine's analyzer wrapped so that a search asked for
//! (load, window, band and orders equal to the bit) answers with the result run
//! ahead, waiting for it if it is still running, and otherwise runs inline as
//! before. A search is a function of its request alone, so every output is the
//! one the engine gives without this; only the time a sample waits changes. The
//! offline replay uses it (it reads a bag's loads before playing it); on the
//! 42-node model its searches are most of a run-up's replay and the port's
//! thread leaves one of two cores idle meanwhile.
//!
//! Must not: decide which searches the engine needs (the engine plans them),
//! change any result, or leave a caller waiting on a search that will not end:
//! a search that panics, or one given up when the port is dropped, is marked
//! abandoned and runs inline instead.

use std::sync::{Arc, Condvar, Mutex, MutexGuard};
use std::thread::JoinHandle;

use crate::monitor::analyzer::{
    Analyzer, AnalyzerError, CriticalCrossing, ModalSnapshot, Order, Search,
};
use crate::monitor::engine::SearchRequest;

/// What the engine asks a search for, compared bit for bit.
#[derive(Clone, Debug, PartialEq)]
struct Key {
    load: u64,
    hi: u64,
    band: u64,
    orders: Vec<(String, u64)>,
}

impl Key {
    fn new(load_nm: f64, hi_rpm: f64, band_hz: f64, orders: &[Order]) -> Key {
        Key {
            load: load_nm.to_bits(),
            hi: hi_rpm.to_bits(),
            band: band_hz.to_bits(),
            orders: orders
                .iter()
                .map(|o| (o.name.clone(), o.per_rev.to_bits()))
                .collect(),
        }
    }

    fn of(request: &SearchRequest) -> Key {
        Key::new(
            request.load_nm,
            request.hi_rpm,
            request.band_hz,
            &request.orders,
        )
    }
}

enum Slot {
    Running,
    Done(Result<Search, AnalyzerError>),
    /// Will not be answered ahead (given up or panicked): run it inline.
    Abandoned,
}

#[derive(Default)]
struct State {
    slots: Vec<(Key, Slot)>,
    stop: bool,
}

/// The results run ahead, shared by the thread and the wrapped analyzer.
#[derive(Default)]
struct Shared {
    state: Mutex<State>,
    changed: Condvar,
}

impl Shared {
    fn lock(&self) -> MutexGuard<'_, State> {
        // A poisoned lock only means a search panicked while holding it: the state
        // itself (a list of slots) is always consistent.
        self.state.lock().unwrap_or_else(|e| e.into_inner())
    }
}

/// The engine's analyzer, answering the searches run ahead.
pub struct AheadAnalyzer {
    inner: Box<dyn Analyzer>,
    shared: Arc<Shared>,
}

impl AheadAnalyzer {
    /// `inner`, and the handle a [`SearchAhead`] feeds it through.
    pub fn wrap(inner: Box<dyn Analyzer>) -> (AheadAnalyzer, AheadHandle) {
        let shared = Arc::new(Shared::default());
        (
            AheadAnalyzer {
                inner,
                shared: shared.clone(),
            },
            AheadHandle { shared },
        )
    }

    /// The result run ahead for `key`, waiting while it runs; None when there is
    /// none (never planned, or abandoned).
    fn answer(&self, key: &Key) -> Option<Result<Search, AnalyzerError>> {
        let mut state = self.shared.lock();
        loop {
            match state.slots.iter().find(|(k, _)| k == key).map(|(_, s)| s) {
                None | Some(Slot::Abandoned) => return None,
                Some(Slot::Done(result)) => return Some(result.clone()),
                Some(Slot::Running) => {
                    state = self
                        .shared
                        .changed
                        .wait(state)
                        .unwrap_or_else(|e| e.into_inner());
                }
            }
        }
    }
}

impl Analyzer for AheadAnalyzer {
    fn orders(&self) -> Vec<Order> {
        self.inner.orders()
    }

    fn solve(
        &mut self,
        speed_rpm: f64,
        load_nm: f64,
        mode_count: usize,
    ) -> Result<ModalSnapshot, AnalyzerError> {
        self.inner.solve(speed_rpm, load_nm, mode_count)
    }

    fn critical_speeds(
        &mut self,
        load_nm: f64,
        hi_rpm: f64,
        band_hz: f64,
        orders: &[Order],
    ) -> Result<Search, AnalyzerError> {
        match self.answer(&Key::new(load_nm, hi_rpm, band_hz, orders)) {
            Some(result) => result,
            None => self.inner.critical_speeds(load_nm, hi_rpm, band_hz, orders),
        }
    }

    fn required_margin_percent(&self, critical: &CriticalCrossing, above: bool) -> f64 {
        self.inner.required_margin_percent(critical, above)
    }

    fn envelope_rpm(&self) -> (f64, f64) {
        self.inner.envelope_rpm()
    }

    fn rated_load_nm(&self) -> Option<f64> {
        self.inner.rated_load_nm()
    }

    fn searcher(&self) -> Option<Box<dyn Analyzer>> {
        self.inner.searcher()
    }
}

/// Where searches run ahead are handed to an [`AheadAnalyzer`].
pub struct AheadHandle {
    shared: Arc<Shared>,
}

/// The thread running searches ahead; dropping it gives up the searches not
/// started and waits for the one running (at most one search's time).
pub struct SearchAhead {
    shared: Arc<Shared>,
    thread: Option<JoinHandle<()>>,
}

impl SearchAhead {
    /// Runs `requests` one after the other on `searcher`, each result handed to the
    /// analyzer behind `handle` (None when there is nothing to run).
    pub fn start(
        handle: &AheadHandle,
        mut searcher: Box<dyn Analyzer>,
        requests: Vec<SearchRequest>,
    ) -> Option<SearchAhead> {
        if requests.is_empty() {
            return None;
        }
        let shared = handle.shared.clone();
        {
            let mut state = shared.lock();
            state.stop = false;
            for r in &requests {
                let key = Key::of(r);
                if !state.slots.iter().any(|(k, _)| *k == key) {
                    state.slots.push((key, Slot::Running));
                }
            }
        }
        let worker = shared.clone();
        let thread = std::thread::Builder::new()
            .name("search-ahead".into())
            .spawn(move || {
                // Marks what this thread will not answer, also when a search panics
                // (the guard runs while unwinding), so no caller waits for it.
                struct Abandon<'a>(&'a Shared, Vec<Key>);
                impl Drop for Abandon<'_> {
                    fn drop(&mut self) {
                        let mut state = self.0.lock();
                        for (k, s) in state.slots.iter_mut() {
                            if matches!(s, Slot::Running) && self.1.contains(k) {
                                *s = Slot::Abandoned;
                            }
                        }
                        drop(state);
                        self.0.changed.notify_all();
                    }
                }
                let keys: Vec<Key> = requests.iter().map(Key::of).collect();
                let _abandon = Abandon(&worker, keys);
                for request in &requests {
                    if worker.lock().stop {
                        break;
                    }
                    let result = request.run(&mut *searcher);
                    let key = Key::of(request);
                    let mut state = worker.lock();
                    if let Some((_, slot)) = state.slots.iter_mut().find(|(k, _)| *k == key) {
                        if matches!(slot, Slot::Running) {
                            *slot = Slot::Done(result);
                        }
                    }
                    drop(state);
                    worker.changed.notify_all();
                }
            });
        match thread {
            Ok(thread) => Some(SearchAhead {
                shared,
                thread: Some(thread),
            }),
            Err(_) => {
                // No thread: every search runs inline, as without.
                let mut state = shared.lock();
                for (_, s) in state.slots.iter_mut() {
                    if matches!(s, Slot::Running) {
                        *s = Slot::Abandoned;
                    }
                }
                None
            }
        }
    }
}

impl Drop for SearchAhead {
    fn drop(&mut self) {
        self.shared.lock().stop = true;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// Searches that say which load they were run at (in `covered_hz`), counted by
    /// who ran them; the searcher copy panics at `panic_at` N·m.
    struct Fake {
        calls: Arc<AtomicUsize>,
        panic_at: Option<f64>,
    }

    impl Analyzer for Fake {
        fn orders(&self) -> Vec<Order> {
            vec![order()]
        }
        fn solve(&mut self, _: f64, _: f64, _: usize) -> Result<ModalSnapshot, AnalyzerError> {
            unreachable!("no solve in these tests")
        }
        fn critical_speeds(
            &mut self,
            load_nm: f64,
            hi_rpm: f64,
            band_hz: f64,
            _orders: &[Order],
        ) -> Result<Search, AnalyzerError> {
            self.calls.fetch_add(1, Ordering::SeqCst);
            if self.panic_at == Some(load_nm) {
                panic!("search at {load_nm} N·m");
            }
            if load_nm < 0.0 {
                return Err(AnalyzerError::Search {
                    load_nm,
                    hi_rpm,
                    reason: "negative".into(),
                });
            }
            Ok(Search {
                criticals: Vec::new(),
                covered_hz: load_nm + band_hz,
            })
        }
        fn required_margin_percent(&self, _: &CriticalCrossing, _: bool) -> f64 {
            0.0
        }
        fn envelope_rpm(&self) -> (f64, f64) {
            (0.0, 1000.0)
        }
    }

    fn order() -> Order {
        Order {
            name: "mesh 1×".into(),
            per_rev: 31.0,
        }
    }

    fn request(load_nm: f64) -> SearchRequest {
        SearchRequest {
            id: 0,
            load_nm,
            hi_rpm: 1200.0,
            band_hz: 620.0,
            orders: vec![order()],
        }
    }

    /// The wrapped main analyzer, its handle and call counter, a searcher and its
    /// call counter.
    type Setup = (
        AheadAnalyzer,
        AheadHandle,
        Arc<AtomicUsize>,
        Box<dyn Analyzer>,
        Arc<AtomicUsize>,
    );

    fn setup(panic_at: Option<f64>) -> Setup {
        let (main_calls, ahead_calls) = (Arc::default(), Arc::<AtomicUsize>::default());
        let main = Fake {
            calls: Arc::clone(&main_calls),
            panic_at: None,
        };
        let searcher = Fake {
            calls: Arc::clone(&ahead_calls),
            panic_at,
        };
        let (analyzer, handle) = AheadAnalyzer::wrap(Box::new(main));
        (
            analyzer,
            handle,
            main_calls,
            Box::new(searcher),
            ahead_calls,
        )
    }

    fn ask(a: &mut AheadAnalyzer, r: &SearchRequest) -> Result<Search, AnalyzerError> {
        a.critical_speeds(r.load_nm, r.hi_rpm, r.band_hz, &r.orders)
    }

    #[test]
    fn a_search_run_ahead_answers_with_the_inline_result_and_others_run_inline() {
        let (mut a, handle, main_calls, searcher, ahead_calls) = setup(None);
        let planned = vec![request(100.0), request(-1.0)];
        let ahead = SearchAhead::start(&handle, searcher, planned.clone()).expect("started");
        for r in &planned {
            let inline = Fake {
                calls: Arc::default(),
                panic_at: None,
            }
            .critical_speeds(r.load_nm, r.hi_rpm, r.band_hz, &r.orders);
            assert_eq!(ask(&mut a, r), inline, "load {}", r.load_nm);
        }
        assert_eq!(main_calls.load(Ordering::SeqCst), 0, "answered ahead");
        assert_eq!(ahead_calls.load(Ordering::SeqCst), 2);
        // Asked twice: the same answer, still not run again.
        assert_eq!(ask(&mut a, &planned[0]).map(|s| s.covered_hz), Ok(720.0));
        // Not planned, or planned with another window: inline.
        assert_eq!(
            ask(&mut a, &request(300.0)).map(|s| s.covered_hz),
            Ok(920.0)
        );
        let mut other_window = request(100.0);
        other_window.hi_rpm = 1300.0;
        assert!(ask(&mut a, &other_window).is_ok());
        assert_eq!(main_calls.load(Ordering::SeqCst), 2);
        drop(ahead);
        assert_eq!(ahead_calls.load(Ordering::SeqCst), 2);
    }

    #[test]
    fn a_search_that_panics_ahead_runs_inline_and_nothing_waits_for_it() {
        let (mut a, handle, main_calls, searcher, _) = setup(Some(100.0));
        let ahead = SearchAhead::start(&handle, searcher, vec![request(100.0), request(200.0)])
            .expect("started");
        assert_eq!(
            ask(&mut a, &request(100.0)).map(|s| s.covered_hz),
            Ok(720.0)
        );
        // The thread ended at the panic: the search after it is abandoned too.
        assert_eq!(
            ask(&mut a, &request(200.0)).map(|s| s.covered_hz),
            Ok(820.0)
        );
        assert_eq!(main_calls.load(Ordering::SeqCst), 2, "both inline");
        drop(ahead);
    }

    #[test]
    fn searches_given_up_when_dropped_run_inline() {
        let (mut a, handle, main_calls, searcher, ahead_calls) = setup(None);
        let planned: Vec<SearchRequest> = (1..=50).map(|i| request(i as f64)).collect();
        drop(SearchAhead::start(&handle, searcher, planned.clone()));
        let ran_ahead = ahead_calls.load(Ordering::SeqCst);
        for r in &planned {
            assert_eq!(ask(&mut a, r).map(|s| s.covered_hz), Ok(r.load_nm + 620.0));
        }
        assert_eq!(
            main_calls.load(Ordering::SeqCst) + ran_ahead,
            planned.len(),
            "each search ran once, ahead or inline"
        );
        assert!(SearchAhead::start(
            &handle,
            Box::new(Fake {
                calls: Arc::default(),
                panic_at: None
            }),
            Vec::new()
        )
        .is_none());
    }
}
