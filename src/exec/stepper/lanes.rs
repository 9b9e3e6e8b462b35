//! Two states' values side by side, the steppers' sums taken two states at
//! a time: one SSE2 register on x86_64 (`mulpd`, `addpd`), a pair of
//! scalars elsewhere. Each lane is the IEEE operation on its own values
//! (no fused multiply-add, no reassociation), so a sum taken by lanes has
//! the bits of the same sum taken state by state.
//!
//! Written with the intrinsics because LLVM, given the plain pairs, sees a
//! loop over blocks of states and vectorises it across blocks (gathering
//! one lane from each of two blocks, and scattering back) instead of
//! keeping a block's two lanes in one register.

/// One block of two values in memory.
pub type Pair = [f64; 2];

#[cfg(target_arch = "x86_64")]
mod imp {
    use super::Pair;
    use std::arch::x86_64::{
        __m128d, _mm_add_pd, _mm_and_pd, _mm_andnot_pd, _mm_cmpunord_pd, _mm_div_pd, _mm_loadu_pd,
        _mm_max_pd, _mm_mul_pd, _mm_or_pd, _mm_set1_pd, _mm_setzero_pd, _mm_storeu_pd, _mm_sub_pd,
    };

    /// Two lanes in a register.
    #[derive(Debug, Clone, Copy)]
    pub struct Lanes(__m128d);

    // SAFETY (every block below): SSE2 is part of the x86_64 baseline, so
    // the instructions exist on every machine this code runs on; the loads
    // and stores go through a reference to a whole `Pair`.
    #[allow(unused_unsafe)]
    impl Lanes {
        /// Both lanes `0.0`.
        #[inline(always)]
        pub fn zero() -> Self {
            Lanes(unsafe { _mm_setzero_pd() })
        }
        /// Both lanes `v`.
        #[inline(always)]
        pub fn splat(v: f64) -> Self {
            Lanes(unsafe { _mm_set1_pd(v) })
        }
        /// The pair `p`.
        #[inline(always)]
        pub fn load(p: &Pair) -> Self {
            Lanes(unsafe { _mm_loadu_pd(p.as_ptr()) })
        }
        /// Into the pair `p`.
        #[inline(always)]
        pub fn store(self, p: &mut Pair) {
            unsafe { _mm_storeu_pd(p.as_mut_ptr(), self.0) }
        }
        /// Lane by lane `self + b`.
        #[inline(always)]
        pub fn add(self, b: Self) -> Self {
            Lanes(unsafe { _mm_add_pd(self.0, b.0) })
        }
        /// Lane by lane `self − b`.
        #[inline(always)]
        pub fn sub(self, b: Self) -> Self {
            Lanes(unsafe { _mm_sub_pd(self.0, b.0) })
        }
        /// Lane by lane `self · b`.
        #[inline(always)]
        pub fn mul(self, b: Self) -> Self {
            Lanes(unsafe { _mm_mul_pd(self.0, b.0) })
        }
        /// Lane by lane `self / b`.
        #[inline(always)]
        pub fn div(self, b: Self) -> Self {
            Lanes(unsafe { _mm_div_pd(self.0, b.0) })
        }
        /// Lane by lane `|self|` (the sign bit cleared).
        #[inline(always)]
        pub fn abs(self) -> Self {
            Lanes(unsafe { _mm_andnot_pd(_mm_set1_pd(-0.0), self.0) })
        }
        /// Lane by lane `self.max(b)` as `f64::max`: a NaN lane gives the
        /// other (`maxpd` gives `b` where either is NaN: where `b` is, take
        /// `self`).
        #[inline(always)]
        pub fn max(self, b: Self) -> Self {
            unsafe {
                let b_nan = _mm_cmpunord_pd(b.0, b.0);
                let m = _mm_max_pd(self.0, b.0);
                Lanes(_mm_or_pd(
                    _mm_and_pd(b_nan, self.0),
                    _mm_andnot_pd(b_nan, m),
                ))
            }
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod imp {
    use super::Pair;

    /// Two lanes.
    #[derive(Debug, Clone, Copy)]
    pub struct Lanes(Pair);

    impl Lanes {
        /// Both lanes `0.0`.
        #[inline(always)]
        pub fn zero() -> Self {
            Lanes([0.0; 2])
        }
        /// Both lanes `v`.
        #[inline(always)]
        pub fn splat(v: f64) -> Self {
            Lanes([v; 2])
        }
        /// The pair `p`.
        #[inline(always)]
        pub fn load(p: &Pair) -> Self {
            Lanes(*p)
        }
        /// Into the pair `p`.
        #[inline(always)]
        pub fn store(self, p: &mut Pair) {
            *p = self.0;
        }
        /// Lane by lane `self + b`.
        #[inline(always)]
        pub fn add(self, b: Self) -> Self {
            Lanes([self.0[0] + b.0[0], self.0[1] + b.0[1]])
        }
        /// Lane by lane `self − b`.
        #[inline(always)]
        pub fn sub(self, b: Self) -> Self {
            Lanes([self.0[0] - b.0[0], self.0[1] - b.0[1]])
        }
        /// Lane by lane `self · b`.
        #[inline(always)]
        pub fn mul(self, b: Self) -> Self {
            Lanes([self.0[0] * b.0[0], self.0[1] * b.0[1]])
        }
        /// Lane by lane `self / b`.
        #[inline(always)]
        pub fn div(self, b: Self) -> Self {
            Lanes([self.0[0] / b.0[0], self.0[1] / b.0[1]])
        }
        /// Lane by lane `|self|`.
        #[inline(always)]
        pub fn abs(self) -> Self {
            Lanes(self.0.map(f64::abs))
        }
        /// Lane by lane `self.max(b)` (`f64::max`).
        #[inline(always)]
        pub fn max(self, b: Self) -> Self {
            Lanes([self.0[0].max(b.0[0]), self.0[1].max(b.0[1])])
        }
    }
}

pub use imp::Lanes;

impl Lanes {
    /// The two lanes.
    #[inline(always)]
    pub fn pair(self) -> Pair {
        let mut p = [0.0; 2];
        self.store(&mut p);
        p
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every operation is the scalar one lane by lane, to the bit: signed
    /// zeros, subnormals, infinities and NaN included (a NaN's payload
    /// aside, only whether it is one). `max` of two zeros of either sign
    /// may be either (`f64::max` leaves it open; the error weights, its
    /// only use, are `atol + rtol·m` with `m ≥ 0` squared after a
    /// division, which no zero's sign reaches).
    #[test]
    fn lanes_are_the_scalar_operations() {
        let vals = [
            0.0,
            -0.0,
            1.0,
            -3.5,
            1e-310,
            -2.2250738585072014e-308,
            f64::MAX,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            0.1,
            std::f64::consts::PI,
            -7.0e15 + 0.3,
        ];
        let same = |a: f64, b: f64| (a.is_nan() && b.is_nan()) || a.to_bits() == b.to_bits();
        for &a0 in &vals {
            for &a1 in &vals {
                for &b0 in &vals {
                    let b1 = a0 * 0.75 - b0;
                    let (a, b) = (Lanes::load(&[a0, a1]), Lanes::load(&[b0, b1]));
                    let ops: [(Lanes, [f64; 2]); 5] = [
                        (a.add(b), [a0 + b0, a1 + b1]),
                        (a.sub(b), [a0 - b0, a1 - b1]),
                        (a.mul(b), [a0 * b0, a1 * b1]),
                        (a.div(b), [a0 / b0, a1 / b1]),
                        (a.abs(), [a0.abs(), a1.abs()]),
                    ];
                    for (got, want) in ops {
                        let got = got.pair();
                        assert!(same(got[0], want[0]) && same(got[1], want[1]));
                    }
                    // a NaN against a number gives the number, either way round
                    let max = a.max(b).pair();
                    let zeros = |x: f64, y: f64| x == 0.0 && y == 0.0;
                    for (got, x, y) in [(max[0], a0, b0), (max[1], a1, b1)] {
                        assert!(same(got, x.max(y)) || zeros(x, y) && got == 0.0);
                    }
                }
            }
            let s = Lanes::splat(a0).pair();
            assert!(same(s[0], a0) && same(s[1], a0));
        }
        let z = Lanes::zero().pair();
        assert_eq!(z.map(f64::to_bits), [0, 0]);
    }
}
