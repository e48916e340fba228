//! quadraster's deferred path against its WGSL port (`crosscheck::deferred`).

use crosscheck::deferred::{self, DeferredGpu};
use crosscheck::gpu::GpuContext;

#[test]
fn deferred_agrees_with_wgpu() {
    let gpu = GpuContext::new().unwrap_or_else(|e| panic!("{e}"));
    let dgpu = DeferredGpu::new(&gpu).unwrap_or_else(|e| panic!("{e}"));
    let rows = deferred::rows(&gpu, &dgpu).unwrap();
    let mut failed = Vec::new();
    for r in &rows {
        eprintln!("{r:?}");
        failed.extend(r.failures());
    }
    assert!(failed.is_empty(), "disagreements:\n{}", failed.join("\n"));
}
