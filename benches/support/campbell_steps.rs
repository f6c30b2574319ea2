//! The in-band (damped frequency, ζ) of each speed step of a Campbell sweep, sorted by
//! frequency: the form in which a fast sweep is compared with the dense one, step by
//! step, in the benches and the physics tests.

use geared_rotor_monitor::analysis::Campbell;

/// `(frequency_hz, damping_ratio)` of every track present at each step, sorted.
pub fn in_band_steps(c: &Campbell) -> Vec<Vec<(f64, f64)>> {
    (0..c.speeds_rpm.len())
        .map(|k| {
            let mut step: Vec<(f64, f64)> = c
                .tracks
                .iter()
                .filter(|t| t.present(k))
                .map(|t| (t.frequencies_hz[k], t.damping_ratios[k]))
                .collect();
            step.sort_by(|a, b| a.0.total_cmp(&b.0));
            step
        })
        .collect()
}
