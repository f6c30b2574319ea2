//! The node's detached critical-speed searches (run off the engine's thread, the result
//! handed back before the next sample) against the inline engine `replay` runs, on the
//! real physics: the bundled rig, the 42-node rig and a generated gearbox, a run-up from
//! standstill through the envelope and back down to 0 rpm at three loads. Every
//! assessment equal after every sample (Debug text: every number exactly, NaN = NaN).

use geared_rotor_monitor::fem::System;
use geared_rotor_monitor::monitor::engine::{Engine, SearchResult};
use geared_rotor_monitor::monitor::EngineConfig;

use crate::common::system_of;

const MS: i64 = 1_000_000;

fn detached_equals_inline(system: System) {
    let mut inline = Engine::new(system.clone(), EngineConfig::default()).expect("engine");
    let mut detached = Engine::new(system, EngineConfig::default()).expect("engine");
    let mut searcher = detached.detach_searches().expect("a searcher");
    let (_, top) = inline.envelope_rpm();
    let mut t = 0i64;
    let mut searches = 0;
    for load in [100.0, 400.0, 700.0] {
        t += 10 * MS;
        inline.on_load(t, load);
        detached.on_load(t, load);
        // 0 → 1.1 × top → 0 rpm in 41 steps, 100 ms apart.
        for k in 0..=40 {
            let x = if k <= 20 { k } else { 40 - k } as f64 / 20.0;
            let speed = 1.1 * top * x;
            t += 100 * MS;
            let a = inline.on_speed(t, speed);
            let mut b = detached.on_speed(t, speed);
            if let Some(request) = detached.take_search_request() {
                searches += 1;
                let done = detached.complete_search(SearchResult {
                    id: request.id,
                    result: request.run(&mut *searcher),
                });
                b.searched = done.searched;
                b.assessed = done.assessed;
                b.alerts_changed = done.alerts_changed;
                b.search_requested = false;
            }
            assert_eq!(a, b, "at {speed:.0} rpm, {load} N·m");
            assert_eq!(
                format!("{:?}", inline.assessment()),
                format!("{:?}", detached.assessment()),
                "at {speed:.0} rpm, {load} N·m"
            );
        }
    }
    assert!(searches >= 3, "{searches} detached searches");
    assert_eq!(inline.counters(), detached.counters());
}

#[test]
fn detached_searches_equal_inline_on_the_bundled_rig() {
    detached_equals_inline(system_of("config/double_helical_rig.yaml"));
}

#[test]
fn detached_searches_equal_inline_on_the_42_node_rig() {
    detached_equals_inline(system_of("config/double_helical_rig_fine.yaml"));
}

#[test]
fn detached_searches_equal_inline_on_a_generated_gearbox() {
    detached_equals_inline(crate::gearbox::gearbox(1));
}
