//! Hot loops compiled twice: as the build's baseline target and for AVX2, the one the CPU has
//! chosen at run time. The wider code does the same operations in the same order (each lane its
//! own sum; Rust fuses no multiply-add unasked), so the results are the same bits on every
//! machine.

/// Defines `fn NAME(ARGS) [-> RET] BODY` so that it runs BODY compiled for AVX2 where the CPU has
/// it, and as the build's baseline otherwise (a free function; no generics).
macro_rules! avx2_where_present {
    ($(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block) => {
        $(#[$meta])*
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            fn body($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            {
                #[target_feature(enable = "avx2")]
                unsafe fn on_avx2($($arg: $ty),*) $(-> $ret)? {
                    body($($arg),*)
                }
                if std::arch::is_x86_feature_detected!("avx2") {
                    // SAFETY: the CPU has AVX2 (checked just above).
                    return unsafe { on_avx2($($arg),*) };
                }
            }
            body($($arg),*)
        }
    };
}

pub(crate) use avx2_where_present;

#[cfg(test)]
mod tests {
    avx2_where_present! {
        /// A sum of lanes, as the hot loops are.
        fn lane_sums(x: &[f32], y: &[f32]) -> [f32; 8] {
            let mut acc = [0f32; 8];
            for (a, b) in x.chunks_exact(8).zip(y.chunks_exact(8)) {
                for l in 0..8 {
                    acc[l] += a[l] * b[l];
                }
            }
            acc
        }
    }

    #[test]
    fn the_wide_build_sums_as_the_plain_loop_does() {
        let x: Vec<f32> = (0..800).map(|i| ((i * 37 % 101) as f32 - 50.0) / 7.0).collect();
        let y: Vec<f32> = (0..800).map(|i| ((i * 13 % 97) as f32 - 48.0) / 3.0).collect();
        let mut plain = [0f32; 8];
        for i in 0..800 {
            plain[i % 8] += x[i] * y[i];
        }
        assert_eq!(lane_sums(&x, &y).map(f32::to_bits), plain.map(f32::to_bits));
    }
}
