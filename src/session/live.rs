//! A replay watched as it runs: the [`LiveView`] a viewer (the Foxglove
//! dashboard) implements, how a replay starts one ([`LiveReplay`]), and the
//! pacing of messages to bag time scaled by a rate.
//!
//! Owns: the contract between `replay --live` and its viewer. Must not: know
//! the dashboard (it implements this) or DDS.

use super::monitor_session::OutputMirror;

/// A viewer of a replay as it runs (a dashboard): it mirrors every output and
/// may hold the replay until someone watches.
pub trait LiveView: OutputMirror {
    /// Returns when the viewer is ready for the first message (or gave up
    /// waiting; the replay then runs anyway).
    fn wait_ready(&self);
    /// The replay ended: deliver what is still pending.
    fn finish(&self);
}

/// Starts the live view once the replay knows its output namespace.
pub type StartLiveView = dyn Fn(&str) -> Result<Box<dyn LiveView>, String> + Send + Sync;

/// A replay paced for a viewer: [`LiveReplay::start`] gets the output
/// namespace; messages are processed at `rate` × bag time (0 = unpaced).
#[derive(Clone)]
pub struct LiveReplay {
    pub start: std::sync::Arc<StartLiveView>,
    /// Bag seconds per wall second; 0 = as fast as the CPU allows.
    pub rate: f64,
}

impl std::fmt::Debug for LiveReplay {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveReplay")
            .field("rate", &self.rate)
            .finish_non_exhaustive()
    }
}

/// Holds each message until its bag time, scaled by the rate, has passed on the
/// wall clock since the first one.
pub(crate) struct Pacer {
    rate: f64,
    origin: Option<(i64, std::time::Instant)>,
}

impl Pacer {
    /// A pacer at `rate` bag seconds per wall second (0: no waiting).
    pub(crate) fn new(rate: f64) -> Self {
        Self { rate, origin: None }
    }

    pub(crate) fn wait_until(&mut self, bag_ns: i64) {
        if self.rate <= 0.0 {
            return;
        }
        let (t0, wall0) = *self
            .origin
            .get_or_insert((bag_ns, std::time::Instant::now()));
        let due = wall0
            + std::time::Duration::from_secs_f64(
                (bag_ns.saturating_sub(t0) as f64 * 1e-9 / self.rate).max(0.0),
            );
        let now = std::time::Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
    }
}
