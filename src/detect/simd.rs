//! The detector's hot loops built twice, for the baseline CPU and with AVX2, the variant
//! chosen at run time. Both compute the same floats in the same order (AVX2 only widens the
//! vectors; FMA, which would round differently, is not enabled), so results are bit-identical.

use std::sync::atomic::{AtomicU8, Ordering};

/// 0: not yet decided, 1: baseline, 2: AVX2.
static MODE: AtomicU8 = AtomicU8::new(0);

/// Whether the AVX2 variants run: where the CPU has AVX2 (unless a test says otherwise).
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
#[inline]
pub(crate) fn avx2() -> bool {
    match MODE.load(Ordering::Relaxed) {
        0 => {
            let mode = if cpu_has_avx2() { 2 } else { 1 };
            MODE.store(mode, Ordering::Relaxed);
            mode == 2
        }
        mode => mode == 2,
    }
}

#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
fn cpu_has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx2");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// Runs `f` with the AVX2 variants (where the CPU has AVX2) or the baseline ones on every
/// thread. Tests calling this take turns; other tests see no difference, as both variants
/// give the same outputs.
#[cfg(test)]
pub(crate) fn with_avx2<R>(on: bool, f: impl FnOnce() -> R) -> R {
    static TURN: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _turn = TURN.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
    MODE.store(if on && cpu_has_avx2() { 2 } else { 1 }, Ordering::Relaxed);
    let result = f();
    MODE.store(0, Ordering::Relaxed);
    result
}

/// Defines `fn name(args) -> ret { body }` so that `body` is compiled twice, for the baseline
/// CPU and with AVX2, and each call runs the variant `avx2()` picks. Functions the body calls
/// join the AVX2 build only if they are `#[inline(always)]`.
macro_rules! avx2_dispatch {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn body($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                #[allow(unsafe_code)]
                unsafe fn with_avx2($($arg: $ty),*) $(-> $ret)? {
                    body($($arg),*)
                }
                if $crate::detect::simd::avx2() {
                    // SAFETY: `avx2()` is true only on a CPU with AVX2, `with_avx2`'s one
                    // requirement.
                    #[allow(unsafe_code)]
                    return unsafe { with_avx2($($arg),*) };
                }
            }
            body($($arg),*)
        }
    };
}
pub(crate) use avx2_dispatch;

#[cfg(test)]
mod tests {
    use super::*;

    avx2_dispatch! {
        fn sum_of_products(a: &[f32], b: &[f32]) -> f32 {
            a.iter().zip(b).fold(0.0, |s, (x, y)| s + x * y)
        }
    }

    #[test]
    fn both_variants_give_the_same_bits() {
        let a: Vec<f32> = (0..1001).map(|i| (i as f32 * 0.37).sin()).collect();
        let b: Vec<f32> = (0..1001).map(|i| (i as f32 * 0.11).cos() * 3.0).collect();
        let baseline = with_avx2(false, || {
            assert!(!avx2());
            sum_of_products(&a, &b)
        });
        let wide = with_avx2(true, || {
            assert_eq!(avx2(), cpu_has_avx2());
            sum_of_products(&a, &b)
        });
        assert_eq!(wide.to_bits(), baseline.to_bits());
    }
}
