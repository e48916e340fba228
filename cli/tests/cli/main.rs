//! The CLI's integration tests, one binary: they run the built `quadraster` binary
//! (and its server) as a user would. `serve_browser` needs chromium, so a plain
//! `cargo test` lists it as ignored and `.ci/run` runs it: see its module docs.

#[path = "../../../tests/common/mod.rs"]
mod common;
#[path = "../../../tests/common/serve.rs"]
mod serve;

mod cli_errors;
mod cli_render;
mod hostile_cli;
mod serve_api;
mod serve_browser;
mod specular_study;
mod wgsl_scene;
mod wgsl_trace;
