//! Runtime choice of the widest vector unit for the hot loops. Each kernel is written once as an
//! `#[inline(always)]` function; a `#[target_feature(enable = "avx2")]` wrapper compiles it a second time
//! with AVX2, and the caller picks that copy when [`has_avx2`] says the CPU has it. Fused multiply-add is
//! not enabled (and Rust never contracts `a * b + c` by itself), so both copies give bit-identical results.

use std::sync::OnceLock;

/// True when the AVX2 copies can run on this CPU.
pub fn has_avx2() -> bool {
    static AVX2: OnceLock<bool> = OnceLock::new();
    *AVX2.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            std::arch::is_x86_feature_detected!("avx2")
        }
        #[cfg(not(target_arch = "x86_64"))]
        {
            false
        }
    })
}
