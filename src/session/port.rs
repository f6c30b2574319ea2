//! The boundary between the ROS shell and the monitor engine.
//!
//! Owns: [`MonitorPort`], the small synchronous interface the node drives,
//! and [`PortOutput`], what one call produces. The real engine implements
//! the port elsewhere; tests implement fake ports. The node calls the port
//! from one dedicated thread (see `worker.rs`), never from the DDS or async
//! side, so an implementation may take milliseconds per call and needs no
//! locking.
//!
//! Time: every `stamp_ns`/`now_ns` is ROS time in nanoseconds since the
//! epoch — the message's header stamp when it has one (JointState,
//! WrenchStamped), else the node clock at receipt; `on_tick` gets the node
//! clock. The port must not read a clock itself, so a replayed bag gives the
//! same outputs as the live run.
//!
//! Input checking: the node passes every decoded value as is (NaN, negative,
//! absurd included); validating and counting bad values is the port's job.
//! The node only drops what it cannot decode or where the named joint is
//! missing, and counts those itself.
//!
//! Searches off the port's thread: a port may hand out a [`SearchRunner`]
//! ([`MonitorPort::detach_searches`]); from then on a call that needs a critical-speed
//! search leaves a [`SearchRequest`] ([`MonitorPort::take_search_request`]) for the
//! caller to run there, whose [`SearchResult`] comes back through
//! [`MonitorPort::on_search_done`]. The sample that asked waits (the port is
//! *holding*) until then or until the caller releases it
//! ([`MonitorPort::release_held`]) because a newer input came first.
//!
//! Must not: contain DDS types; only our message structs cross it.

use crate::monitor::engine::{SearchRequest, SearchResult};
use crate::msgs::{CriticalSpeedAlerts, CriticalSpeedMargins, ModalState};

/// What one port call produced; `None` fields are not published.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PortOutput {
    /// New modes after a solve → `modal_state`.
    pub modal_state: Option<ModalState>,
    /// New margins → `critical_speed_margins` and the per-order `/diagnostics`.
    pub margins: Option<CriticalSpeedMargins>,
    /// The alert state when any pair changed level → `critical_speed_alerts`
    /// (transient-local, so report the whole state, not only the changes).
    pub alerts: Option<CriticalSpeedAlerts>,
}

impl PortOutput {
    /// Nothing to publish.
    pub fn is_empty(&self) -> bool {
        self.modal_state.is_none() && self.margins.is_none() && self.alerts.is_none()
    }
}

/// The closest the operating point came to one critical speed of an order (or, with
/// `mode_index` = no mode, the order's coverage pair) over every assessment, thinned
/// margins messages or not.
#[derive(Clone, Debug, PartialEq)]
pub struct ClosestApproach {
    /// Order name.
    pub order: String,
    /// Mode index of the critical speed (`u32::MAX` for coverage).
    pub mode_index: u32,
    /// The critical speed then, rpm.
    pub critical_speed_rpm: f64,
    /// Signed margin of smallest magnitude, % (+Inf while none was finite).
    pub speed_margin_percent: f64,
    /// Required margin then, %.
    pub required_margin_percent: f64,
    /// Stamp of that assessment, ns.
    pub stamp_ns: i64,
    /// Speed then, rpm.
    pub speed_rpm: f64,
    /// Worst level the pair reached over the run (`LEVEL_*`).
    pub worst_level: u8,
    /// `EXCITATION_*` of the crossing at the closest approach.
    pub excitation: u8,
    /// Its severity over the reference then (NaN when unknown).
    pub severity_ratio: f64,
    /// Its severity in words then (empty when unknown).
    pub severity: String,
}

/// The port's part of the node status, after each tick.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PortStatus {
    /// Key/values, every one a number (counters, times, 0/1 flags), for dashboards.
    pub values: Vec<(String, String)>,
    /// Problems in words (why the last solve or search failed), for the status message.
    pub problems: Vec<String>,
}

/// Runs critical-speed searches away from the port's thread (one at a time).
pub trait SearchRunner: Send + 'static {
    /// The search; `elapsed_s` is how long it took (for the diagnostics only).
    fn run(&mut self, request: &SearchRequest) -> (SearchResult, f64);
}

/// The monitor engine as the node sees it. All calls come from one thread,
/// in time order of arrival (not necessarily of stamp).
pub trait MonitorPort: Send + 'static {
    /// Speed of the reference (input) shaft in rpm at `stamp_ns` (ROS time, ns).
    fn on_speed(&mut self, stamp_ns: i64, speed_rpm: f64) -> PortOutput;
    /// Input torque (mesh load) in N·m at `stamp_ns`.
    fn on_load(&mut self, stamp_ns: i64, load_nm: f64) -> PortOutput;
    /// Periodic call (≥ 10 Hz) so STALE and dwell timers advance without input.
    fn on_tick(&mut self, now_ns: i64) -> PortOutput;
    /// The port's part of the node's `/diagnostics` status (counters of rejected
    /// samples, solve failures, solve time...; the last failures in words). Called
    /// after each tick.
    fn diagnostics(&self) -> PortStatus;
    /// The closest approach to each critical speed over every assessment so far, by
    /// (order, mode index); `None` when the port does not track them (the replay
    /// then takes them from the margins messages it was given).
    fn closest_approaches(&self) -> Option<Vec<ClosestApproach>> {
        None
    }
    /// The loads the coming samples will bring, in order (an offline replay reads
    /// them from the bag first): a port may start their critical-speed searches now,
    /// off this thread, provided every output stays what it would be without.
    fn search_ahead(&mut self, _loads_nm: &[f64]) {}
    /// From now on, critical-speed searches are run by the caller with the returned
    /// runner, off this thread (see the module docs); None: the port searches inline.
    fn detach_searches(&mut self) -> Option<Box<dyn SearchRunner>> {
        None
    }
    /// The search the last call asked for, once.
    fn take_search_request(&mut self) -> Option<SearchRequest> {
        None
    }
    /// A search's result and how long it took, s: the held sample (if any) is judged.
    fn on_search_done(&mut self, _done: SearchResult, _elapsed_s: f64) -> PortOutput {
        PortOutput::default()
    }
    /// A sample waits for its search.
    fn holding(&self) -> bool {
        false
    }
    /// Judges the held sample now (a newer input came before its search ended).
    fn release_held(&mut self) -> PortOutput {
        PortOutput::default()
    }
}

impl<P: MonitorPort + ?Sized> MonitorPort for Box<P> {
    fn search_ahead(&mut self, loads_nm: &[f64]) {
        (**self).search_ahead(loads_nm)
    }
    fn on_speed(&mut self, stamp_ns: i64, speed_rpm: f64) -> PortOutput {
        (**self).on_speed(stamp_ns, speed_rpm)
    }
    fn on_load(&mut self, stamp_ns: i64, load_nm: f64) -> PortOutput {
        (**self).on_load(stamp_ns, load_nm)
    }
    fn on_tick(&mut self, now_ns: i64) -> PortOutput {
        (**self).on_tick(now_ns)
    }
    fn diagnostics(&self) -> PortStatus {
        (**self).diagnostics()
    }
    fn closest_approaches(&self) -> Option<Vec<ClosestApproach>> {
        (**self).closest_approaches()
    }
    fn detach_searches(&mut self) -> Option<Box<dyn SearchRunner>> {
        (**self).detach_searches()
    }
    fn take_search_request(&mut self) -> Option<SearchRequest> {
        (**self).take_search_request()
    }
    fn on_search_done(&mut self, done: SearchResult, elapsed_s: f64) -> PortOutput {
        (**self).on_search_done(done, elapsed_s)
    }
    fn holding(&self) -> bool {
        (**self).holding()
    }
    fn release_held(&mut self) -> PortOutput {
        (**self).release_held()
    }
}
