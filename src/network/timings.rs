//! Seconds spent in each part of the network's registration.

use std::time::Instant;

use serde::Serialize;

/// Seconds spent in each stage.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Timings {
    pub indices: f64,
    pub image_encoder: f64,
    pub point_encoder: f64,
    pub fusion: f64,
    pub overlap: f64,
    pub correspondence_kabsch: f64,
}

/// Runs `f`, adding its seconds to `slot`.
pub fn timed<T>(slot: &mut f64, f: impl FnOnce() -> T) -> T {
    let t0 = Instant::now();
    let out = f();
    *slot += t0.elapsed().as_secs_f64();
    out
}
