//! One function compiled per x86-64 instruction set, the widest the CPU has picked at run
//! time: what lets the kernel's and the NLL's plain loops use AVX-512 where it exists
//! without giving other CPUs other bits.

/// Compiles `$body` (an `#[inline(always)]` function) once per instruction set and
/// picks the widest the CPU has at run time. The bodies' only fused multiply-adds are
/// explicit `mul_add`s (correctly rounded everywhere) and the compiler never contracts
/// the others, so every version gives the same bits. Attributes (a doc comment) and a
/// visibility before the name go on the picking function.
macro_rules! multiversion {
    ($(#[$meta:meta])* $vis:vis $name:ident => $body:ident ($($arg:ident: $ty:ty),* $(,)?)) => {
        $(#[$meta])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name($($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx512f")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn wide($($arg: $ty),*) { $body($($arg),*) }
                #[target_feature(enable = "avx2,fma")]
                #[allow(clippy::too_many_arguments)]
                unsafe fn narrow($($arg: $ty),*) { $body($($arg),*) }
                if std::arch::is_x86_feature_detected!("avx512f") {
                    // SAFETY: the CPU has the features `wide` was compiled for.
                    return unsafe { wide($($arg),*) };
                }
                if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
                    // SAFETY: as above, for `narrow`.
                    return unsafe { narrow($($arg),*) };
                }
            }
            $body($($arg),*)
        }
    };
}

pub(crate) use multiversion;
