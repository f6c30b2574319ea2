//! Who feeds an input topic.
//!
//! Owns: [`InputSources`], the writers whose samples reach one input (by the writer
//! GID each sample carries) and the rule for more than one of them; [`OtherType`],
//! publishers discovery shows on an input topic with another type; the text and
//! keys they put in the node status.
//!
//! Two writers feeding one input (a bag played on the rig's domain while the rig
//! runs, a second rig in the same namespace) interleave two machines' speeds: any
//! verdict on the mix is meaningless. While more than one writer has fed the input
//! within the window (`stale_timeout_s`), the node status is WARN and names them;
//! `multiple_publishers` decides what reaches the engine: `keep_first` (the samples of
//! the writer that fed it first, until that one is silent for the window) or
//! `refuse` (none while more than one feeds it, so the speed goes STALE). Refused
//! samples are counted as `dropped_<input>_other_source`.
//!
//! Must not: touch DDS (the node hands in GIDs, times and discovery results), so the
//! rule is tested without a network.

use std::collections::BTreeMap;

use crate::params::MultiplePublishers;

/// A DDS writer GID (16 bytes: 12 of participant prefix, 4 of entity id).
pub type Gid = [u8; 16];

/// `prefix.entity` in hex, as DDS tools print a GUID.
pub fn gid_text(gid: &Gid) -> String {
    let hex = |b: &[u8]| b.iter().map(|x| format!("{x:02x}")).collect::<String>();
    format!("{}.{}", hex(&gid[..12]), hex(&gid[12..]))
}

/// The DDS type name of a ROS type name: `pkg/msg/Name` → `pkg::msg::dds_::Name_`.
pub fn dds_type_name(ros_type: &str) -> String {
    match ros_type.rsplit_once('/') {
        Some((pkg_msg, name)) => format!("{}::dds_::{name}_", pkg_msg.replace('/', "::")),
        None => ros_type.to_string(),
    }
}

/// The ROS type name of a DDS type name (inverse of [`dds_type_name`]; other names
/// are returned as they are).
pub fn ros_type_name(dds_type: &str) -> String {
    match dds_type.split_once("::dds_::") {
        Some((pkg_msg, name)) => {
            format!(
                "{}/{}",
                pkg_msg.replace("::", "/"),
                name.trim_end_matches('_')
            )
        }
        None => dds_type.to_string(),
    }
}

/// The DDS topic name of a resolved ROS topic name: `/rig/shaft_speed` →
/// `rt/rig/shaft_speed`.
pub fn dds_topic_name(ros_topic: &str) -> String {
    format!("rt{ros_topic}")
}

#[derive(Clone, Debug)]
struct Writer {
    gid: Gid,
    last_ns: i64,
}

/// The writers feeding one input and the `multiple_publishers` rule.
#[derive(Clone, Debug)]
pub struct InputSources {
    policy: MultiplePublishers,
    window_ns: i64,
    /// Writers heard within the window, in order of their first sample.
    writers: Vec<Writer>,
    /// The writer whose samples are used under `keep_first`.
    kept: Option<Gid>,
    /// Samples refused.
    refused: u64,
    /// When more than one writer was last feeding (node time ns), and which.
    last_multiple: Option<(i64, Vec<Gid>)>,
}

impl InputSources {
    /// `window_s`: a writer silent this long no longer counts as feeding.
    pub fn new(policy: MultiplePublishers, window_s: f64) -> InputSources {
        InputSources {
            policy,
            window_ns: (window_s * 1e9).round() as i64,
            writers: Vec::new(),
            kept: None,
            refused: 0,
            last_multiple: None,
        }
    }

    /// A sample of writer `gid` arrived at node time `now_ns`: true when it may reach
    /// the engine.
    pub fn admit(&mut self, gid: Gid, now_ns: i64) -> bool {
        let window = self.window_ns;
        self.writers
            .retain(|w| w.gid == gid || now_ns.saturating_sub(w.last_ns) <= window);
        match self.writers.iter_mut().find(|w| w.gid == gid) {
            Some(w) => w.last_ns = now_ns,
            None => self.writers.push(Writer {
                gid,
                last_ns: now_ns,
            }),
        }
        if !self
            .kept
            .is_some_and(|k| self.writers.iter().any(|w| w.gid == k))
        {
            // The kept writer went silent for the window (or none yet): the oldest
            // writer still feeding takes over.
            self.kept = self.writers.first().map(|w| w.gid);
        }
        let multiple = self.writers.len() > 1;
        if multiple {
            let gids = self.writers.iter().map(|w| w.gid).collect();
            self.last_multiple = Some((now_ns, gids));
        }
        let admitted = match self.policy {
            MultiplePublishers::KeepFirst => self.kept == Some(gid),
            MultiplePublishers::Refuse => !multiple,
        };
        if !admitted {
            self.refused += 1;
        }
        admitted
    }

    /// Writers heard within the window at `now_ns`.
    pub fn feeding(&self, now_ns: i64) -> impl Iterator<Item = &Gid> {
        (self.writers.iter())
            .filter(move |w| now_ns.saturating_sub(w.last_ns) <= self.window_ns)
            .map(|w| &w.gid)
    }

    /// Samples refused so far.
    pub fn refused(&self) -> u64 {
        self.refused
    }

    /// The WARN text while more than one writer feeds the input (within the window
    /// of the last time they did); `name` gives a writer's node where known.
    pub fn warning(
        &self,
        input: &str,
        now_ns: i64,
        name: &dyn Fn(&Gid) -> Option<String>,
    ) -> Option<String> {
        let (t, gids) = self.last_multiple.as_ref()?;
        if now_ns.saturating_sub(*t) > self.window_ns {
            return None;
        }
        let list = gids
            .iter()
            .map(|g| {
                let mut notes: Vec<String> = name(g).into_iter().collect();
                if self.policy == MultiplePublishers::KeepFirst && self.kept == Some(*g) {
                    notes.push("kept".into());
                }
                if notes.is_empty() {
                    gid_text(g)
                } else {
                    format!("{} ({})", gid_text(g), notes.join(", "))
                }
            })
            .collect::<Vec<_>>()
            .join(", ");
        let action = match self.policy {
            MultiplePublishers::KeepFirst => "using the first one only",
            MultiplePublishers::Refuse => "using none of them",
        };
        Some(format!(
            "{} writers feed {input} ({list}): {action} (multiple_publishers: {})",
            gids.len(),
            self.policy.as_str()
        ))
    }
}

/// A publisher discovered on an input topic with a type other than the configured one:
/// its samples never reach the node (DDS does not match them), so it is reported.
#[derive(Clone, Debug, PartialEq)]
pub struct OtherType {
    pub gid: Gid,
    /// ROS type name.
    pub type_name: String,
    /// Node name, where discovery gives it.
    pub node: Option<String>,
}

impl OtherType {
    /// `gid type [node]`.
    pub fn text(&self) -> String {
        match &self.node {
            Some(n) => format!("{} {} ({n})", gid_text(&self.gid), self.type_name),
            None => format!("{} {}", gid_text(&self.gid), self.type_name),
        }
    }
}

/// The publishers of `topic` (DDS name) in `discovered` — `(gid, topic, DDS type)` —
/// whose type is not `expected_dds_type`.
pub fn other_types<'a>(
    discovered: impl IntoIterator<Item = (Gid, &'a str, &'a str)>,
    topic: &str,
    expected_dds_type: &str,
    nodes: &BTreeMap<Gid, String>,
) -> Vec<OtherType> {
    let mut out: Vec<OtherType> = discovered
        .into_iter()
        .filter(|(_, t, ty)| *t == topic && *ty != expected_dds_type)
        .map(|(gid, _, ty)| OtherType {
            gid,
            type_name: ros_type_name(ty),
            node: nodes.get(&gid).cloned(),
        })
        .collect();
    out.sort_by_key(|o| o.gid);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: i64 = 1_000_000_000;

    fn gid(n: u8) -> Gid {
        let mut g = [0u8; 16];
        g[0] = n;
        g[15] = 3;
        g
    }

    #[test]
    fn type_and_topic_names_map_both_ways() {
        assert_eq!(
            dds_type_name("std_msgs/msg/Float64"),
            "std_msgs::msg::dds_::Float64_"
        );
        assert_eq!(
            ros_type_name("sensor_msgs::msg::dds_::JointState_"),
            "sensor_msgs/msg/JointState"
        );
        assert_eq!(ros_type_name("Custom"), "Custom");
        assert_eq!(dds_topic_name("/rig/shaft_speed"), "rt/rig/shaft_speed");
        assert_eq!(gid_text(&gid(1)), "010000000000000000000000.00000003");
    }

    #[test]
    fn one_writer_is_always_admitted_and_never_warned() {
        let mut s = InputSources::new(MultiplePublishers::KeepFirst, 2.0);
        for k in 0..100 {
            assert!(s.admit(gid(1), k * S / 100));
        }
        assert_eq!(s.refused(), 0);
        assert_eq!(s.warning("/shaft_speed", S, &|_| None), None);
    }

    #[test]
    fn keep_first_uses_the_first_writer_until_it_is_silent_for_the_window() {
        let mut s = InputSources::new(MultiplePublishers::KeepFirst, 2.0);
        assert!(s.admit(gid(1), 0));
        // A second writer interleaves: its samples are refused, the first one's used.
        for k in 1..=10 {
            assert!(!s.admit(gid(2), k * S / 10));
            assert!(s.admit(gid(1), k * S / 10 + 1));
        }
        assert_eq!(s.refused(), 10);
        let w = s
            .warning("/rig/shaft_speed", S, &|g| {
                (g[0] == 2).then(|| "/bag_player".into())
            })
            .expect("WARN while two feed the input");
        assert!(w.contains("2 writers feed /rig/shaft_speed"), "{w}");
        assert!(
            w.contains("010000000000000000000000.00000003 (kept)"),
            "{w}"
        );
        assert!(w.contains("(/bag_player)"), "{w}");
        assert!(w.contains("using the first one only"), "{w}");
        // The first writer stops; 2 s later the second one takes over.
        assert!(!s.admit(gid(2), 2 * S));
        assert!(s.admit(gid(2), 3 * S + 2));
        assert_eq!(s.feeding(3 * S + 2).count(), 1);
        // The warning lasts the window after the last time both fed it (2 s).
        assert!(s.warning("/rig/shaft_speed", 3 * S, &|_| None).is_some());
        assert_eq!(s.warning("/rig/shaft_speed", 4 * S + 1, &|_| None), None);
    }

    #[test]
    fn refuse_uses_nothing_while_two_writers_feed_the_input() {
        let mut s = InputSources::new(MultiplePublishers::Refuse, 1.0);
        assert!(s.admit(gid(1), 0));
        assert!(!s.admit(gid(2), S / 10));
        assert!(!s.admit(gid(1), S / 5));
        let w = s.warning("/shaft_speed", S / 5, &|_| None).expect("WARN");
        assert!(w.contains("using none of them"), "{w}");
        // Writer 2 goes quiet: after the window writer 1 alone is used again.
        assert!(!s.admit(gid(1), S));
        assert!(s.admit(gid(1), S + S / 5));
        assert_eq!(s.refused(), 3);
    }

    #[test]
    fn other_type_publishers_are_listed_with_their_node() {
        let nodes = BTreeMap::from([(gid(3), "/logger".to_string())]);
        let found = other_types(
            [
                (
                    gid(1),
                    "rt/rig/shaft_speed",
                    "std_msgs::msg::dds_::Float64_",
                ),
                (gid(3), "rt/rig/shaft_speed", "std_msgs::msg::dds_::String_"),
                (gid(4), "rt/rig/mesh_load", "std_msgs::msg::dds_::String_"),
            ],
            "rt/rig/shaft_speed",
            "std_msgs::msg::dds_::Float64_",
            &nodes,
        );
        assert_eq!(found.len(), 1);
        assert_eq!(
            found[0].text(),
            "030000000000000000000000.00000003 std_msgs/msg/String (/logger)"
        );
    }
}
