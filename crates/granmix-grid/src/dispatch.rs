//! Run-time choice of AVX2 code for the engine's kernels.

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

/// The processor features this build was compiled to require and this processor lacks, by name
/// (empty where it has them all). The workspace builds for `x86-64-v3` (`.cargo/config.toml`);
/// a program calls this first thing, so that a processor without AVX2 gets an error that says
/// how to rebuild instead of an illegal-instruction crash.
pub fn missing_cpu_features() -> Vec<&'static str> {
    #[allow(unused_mut)]
    let mut missing = Vec::new();
    #[cfg(all(target_arch = "x86_64", target_feature = "avx2"))]
    if !std::arch::is_x86_feature_detected!("avx2") {
        missing.push("avx2");
    }
    #[cfg(all(target_arch = "x86_64", target_feature = "fma"))]
    if !std::arch::is_x86_feature_detected!("fma") {
        missing.push("fma");
    }
    missing
}

/// [`missing_cpu_features`] as an error message that gives the fix, or `None`.
pub fn cpu_check() -> Option<String> {
    let missing = missing_cpu_features();
    (!missing.is_empty()).then(|| {
        format!(
            "this build of granmix needs the processor features {} (it was compiled for x86-64-v3, see \
             .cargo/config.toml), which this processor lacks; rebuild it for the baseline with \
             RUSTFLAGS=\"-C target-cpu=x86-64\" cargo build --release",
            missing.join(", ")
        )
    })
}
