//! Run-time choice of AVX2 code for the engine's kernels.
//!
//! The workspace builds for `x86-64-v3` (`.cargo/config.toml`), where AVX2 is known at compile
//! time and the check below folds away: the choice matters only in a build for the x86-64
//! baseline (`RUSTFLAGS="-C target-cpu=x86-64"`), where it still runs these kernels as AVX2 on a
//! processor that has it.

/// Defines a function whose body runs compiled for AVX2 when the processor has it, and as
/// compiled for the baseline otherwise. The body is inlined into both paths, which perform the
/// same operations and give the same bits.
///
/// ```
/// granmix_grid::avx2_dispatch!(
///     /// Sums `v` into `out`.
///     fn sum(v: &[f64], out: &mut f64) {
///         *out = v.iter().sum();
///     }
/// );
/// let mut s = 0.0;
/// sum(&[1.0, 2.0, 3.0], &mut s);
/// assert_eq!(s, 6.0);
/// ```
#[macro_export]
macro_rules! avx2_dispatch {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $body:block) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) {
            #[inline(always)]
            fn body($($arg: $ty),*) $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                fn avx2($($arg: $ty),*) {
                    body($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the processor supports AVX2 (checked just above), the only
                    // requirement of calling a function compiled with
                    // `target_feature(enable = "avx2")`.
                    #[allow(unsafe_code)]
                    unsafe {
                        avx2($($arg),*)
                    };
                    return;
                }
            }
            body($($arg),*)
        }
    };
}
