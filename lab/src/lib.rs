//! The lab: what measures the renderer, above it and apart from it.
//!
//! Supersampled references, error metrics, the specular antialiasing studies (speed
//! against accuracy, temporal stability), camera paths, charts and the machine's peak
//! FP32 throughput. Everything here calls the renderer through its public frame API
//! ([`quadraster::render::Renderer`]); no
//! module outside `lab` imports one inside it (`tests/library/module_graph.rs` checks), so the
//! lab can be removed without touching the pipeline.

pub mod camera_path;
pub mod chart;
pub mod metrics;
pub mod peak;
pub mod reference;
pub mod study;
