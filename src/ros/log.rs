//! Rate-limited warnings and errors, to `tracing` and the node's `/rosout`.
//!
//! Owns: [`RateLimiter`] (at most one message per kind per period; the next
//! one allowed says how many were suppressed) and [`NodeLog`], which sends
//! allowed messages to `/rosout` (ros2-client also forwards them to
//! `tracing`) or, with rosout disabled, to `tracing` alone.

use std::collections::HashMap;

use ros2_client::log::LogLevel;
use ros2_client::rosout::{NodeLoggingHandle, RosoutRaw};

/// At most one message per kind per `period_ns`.
#[derive(Debug)]
pub struct RateLimiter {
    period_ns: i64,
    kinds: HashMap<&'static str, (i64, u64)>,
}

impl RateLimiter {
    /// A limiter allowing one message per kind per `period_ns`.
    pub fn new(period_ns: i64) -> RateLimiter {
        RateLimiter {
            period_ns,
            kinds: HashMap::new(),
        }
    }

    /// `Some(suppressed)` when a message of `kind` may go out at `now_ns`
    /// (`suppressed` = how many were held back since the last one), else
    /// `None` (and the message is counted as suppressed).
    pub fn check(&mut self, kind: &'static str, now_ns: i64) -> Option<u64> {
        match self.kinds.get_mut(kind) {
            None => {
                self.kinds.insert(kind, (now_ns, 0));
                Some(0)
            }
            Some((last_ns, suppressed)) => {
                if now_ns.saturating_sub(*last_ns) >= self.period_ns {
                    let n = *suppressed;
                    *last_ns = now_ns;
                    *suppressed = 0;
                    Some(n)
                } else {
                    *suppressed += 1;
                    None
                }
            }
        }
    }
}

/// The node's logger for warnings and errors.
pub struct NodeLog {
    handle: NodeLoggingHandle,
    rosout: bool,
    limiter: RateLimiter,
}

impl NodeLog {
    /// Logs through `handle`; `rosout` false = `tracing` only.
    pub fn new(handle: NodeLoggingHandle, rosout: bool) -> NodeLog {
        NodeLog {
            handle,
            rosout,
            limiter: RateLimiter::new(1_000_000_000),
        }
    }

    /// A warning of `kind`, at most one per second.
    pub fn warn(&mut self, kind: &'static str, now_ns: i64, msg: &str) {
        self.emit(LogLevel::Warn, kind, now_ns, msg);
    }

    /// An error of `kind`, at most one per second.
    pub fn error(&mut self, kind: &'static str, now_ns: i64, msg: &str) {
        self.emit(LogLevel::Error, kind, now_ns, msg);
    }

    /// An info line, not limited (start-up and shutdown).
    pub fn info(&mut self, msg: &str) {
        if self.rosout {
            self.send(
                LogLevel::Info,
                ros2_client::builtin_interfaces::Time::now(),
                msg,
            );
        } else {
            tracing::info!("{msg}");
        }
    }

    fn emit(&mut self, level: LogLevel, kind: &'static str, now_ns: i64, msg: &str) {
        let Some(suppressed) = self.limiter.check(kind, now_ns) else {
            return;
        };
        let text = if suppressed > 0 {
            format!("{msg} ({suppressed} similar suppressed)")
        } else {
            msg.to_string()
        };
        if self.rosout {
            self.send(
                level,
                ros2_client::builtin_interfaces::Time::from_nanos(now_ns),
                &text,
            );
        } else if matches!(level, LogLevel::Error | LogLevel::Fatal) {
            tracing::error!("{text}");
        } else {
            tracing::warn!("{text}");
        }
    }

    fn send(&self, level: LogLevel, stamp: ros2_client::builtin_interfaces::Time, text: &str) {
        self.handle.rosout_raw(
            stamp,
            level,
            self.handle.base_name(),
            text,
            file!(),
            "geared_rotor_monitor::ros::node",
            line!(),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::RateLimiter;

    #[test]
    fn one_per_period_per_kind_with_suppressed_count() {
        let mut r = RateLimiter::new(1_000);
        assert_eq!(r.check("a", 0), Some(0));
        assert_eq!(r.check("a", 10), None);
        assert_eq!(r.check("a", 999), None);
        assert_eq!(r.check("b", 999), Some(0));
        assert_eq!(r.check("a", 1_000), Some(2));
        assert_eq!(r.check("a", 1_500), None);
        assert_eq!(r.check("a", 2_500), Some(1));
    }
}
