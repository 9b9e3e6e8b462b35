//! Overload tracking: each amplifier's peak, and on a scaled patch when and
//! for how long it was overloaded (the machine's overload lamps).
//!
//! A real machine's amplifier output is continuous, and so is its overload
//! lamp: a crest that falls between two steps is still a crest. So the
//! peaks are read at every point the run evaluates on its trajectory (the
//! steps' ends, events, samples), and inside a step where a crest could top
//! an amplifier's peak: the parabola through the amplifier's last three
//! points (the previous step's start, this step's start and end) says
//! where its crest lies and how high it could be; when that is inside the
//! step and could reach the peak, the crest is located on the stepper's
//! continuous extension by successive parabolic interpolation, each probe a
//! full evaluation there ([`Overloads::crests`]). An output's history
//! runs across events where it is continuous; the first step after an
//! output jumped (at a switch) has no parabola yet and is read at its
//! ends.

use super::record::{Overload, Peak, Record};
use super::stepper::{State, Stepper};
use super::{Rhs, RunError};

/// Probes inside one step at most (besides its two ends), over all its
/// amplifiers' crests: a bound on the work a step can cost, so that the
/// probe store is allocated once.
const MAX_PROBES: usize = 24;

/// Probes one crest may take, and of them the probes towards an end (a
/// crest the parabola placed inside that turns out to be at the step's
/// end, already read there).
const CREST_PROBES: usize = 8;
const END_PROBES: usize = 2;

/// A crest is taken as located when the parabola through the three best
/// probes promises no more than this, relative to the crest: far below the
/// step's own error (the extension of DOP853 is of order 7, at the
/// tolerances the patches use ~1e-10 relative). A run at a looser `rtol`
/// locates its crests to a tenth of it ([`Overloads::new`]), still below
/// the error of the trajectory they lie on.
const CREST_TOL: f64 = 1e-9;

/// A crest the parabola (with its uncertainty) puts no more than this,
/// relative to the reference, above the peak is not looked for: the peak
/// then stays within this of the true one, far below the four digits of an
/// amplitude table. Without it every crest of a steady oscillation, tied
/// with the peak to rounding, is located (the sine generator: 685 crests,
/// 2 740 evaluations). A run at a looser `rtol` skips crests within `rtol`
/// of the reference ([`Overloads::new`]): its trajectory, and so every
/// peak read on it, is good to about that, and locating a crest more
/// finely than the curve it lies on buys nothing.
const SKIP_TOL: f64 = 1e-7;

/// The amplifiers' peaks and overloads so far, one entry per amplifier in
/// each vector (held side by side: the test every output takes every step
/// is one pass over a few contiguous vectors, [`Overloads::track`]).
#[derive(Debug)]
pub struct Overloads {
    /// The amplifiers' output slots, the largest of them, and the width
    /// the passes over them take ([`Width::detect`]).
    slots: Vec<u32>,
    top: usize,
    lanes: Width,
    /// A crest no higher than this above an output's peak, relative to
    /// the reference, is not looked for: the larger of [`SKIP_TOL`] and
    /// the run's `rtol`.
    skip: f64,
    /// A crest is located to this, relative to it: the larger of
    /// [`CREST_TOL`] and a tenth of the run's `rtol`.
    crest_tol: f64,
    /// The outputs at the point being taken in (scratch).
    now: Vec<f64>,
    /// Each output at the last three points of the trajectory since it
    /// last jumped, oldest first (at [`Overloads::times`]); `known` of them.
    hist: [Vec<f64>; 3],
    known: Vec<u8>,
    /// The fewest and the most points any output's history holds (the
    /// least and greatest of `known`): with two or more in every history,
    /// the common case, a step's pass needs no test of `known`
    /// ([`Overloads::track_steady`]).
    least: u8,
    most: u8,
    /// The largest change of each output over one step so far: a crest
    /// stands above its step's higher end by a fraction of the changes
    /// around it, so an output below its peak by more than twice this
    /// has no crest to look at (the one test most outputs take a step).
    change: Vec<f64>,
    /// In the step just taken: each output's peak before it plus the skip
    /// tolerance, and the outputs the bounds let hold a crest above that,
    /// in amplifier order ([`Parabola::crest`] decides).
    above: Vec<f64>,
    maybe: Vec<usize>,
    peak: Vec<f64>,
    peak_t: Vec<f64>,
    /// When each amplifier was first overloaded, and for how long in all.
    first: Vec<Option<f64>>,
    over: Vec<f64>,
    /// In the step just taken: the outputs with a crest that could top
    /// their peak, in amplifier order, with the crest's sign and the
    /// fraction of the step the parabola puts it at.
    flagged: Vec<(usize, f64, f64)>,
    /// The times of the histories' points, oldest first (every output is
    /// taken in at the same points).
    times: [f64; 3],
    /// The points of the current step read so far: fractions, and per
    /// point every amplifier's output (`probe_values[k * n + i]`).
    probe_theta: Vec<f64>,
    probe_values: Vec<f64>,
    /// The amplifiers whose crests the executor takes in closed form
    /// ([`Overloads::offer`]: an exactly integrated oscillator's outputs),
    /// never flagged.
    closed: Vec<bool>,
    /// Whether any is.
    any_closed: bool,
}

/// The ideal machine's overload: an output beyond the reference (by more
/// than rounding: an output sitting on it is not one).
#[inline]
fn ideal_limit(rhs: &Rhs) -> f64 {
    rhs.prog.reference() * (1.0 + 1e-12)
}

/// Whether the amplifier on `slot` is overloaded in the last evaluation
/// (on a scaled patch): an ideal machine computes on past the reference,
/// so beyond it (to rounding) is the overload; a realistic one holds its
/// amplifiers on the reference, so there the overload is the limit acting
/// ([`crate::compile::Workspace::clipped`]), not an output sitting exactly
/// on the reference, as the utilisation counts it.
#[inline]
fn overloaded(rhs: &Rhs, slot: u32) -> bool {
    if rhs.prog.realistic() {
        rhs.ws.clipped[slot as usize]
    } else {
        rhs.ws.sig[slot as usize].abs() > ideal_limit(rhs)
    }
}

/// Points inside the step just taken, on the stepper's continuous
/// extension: the state there, evaluated.
pub struct Inside<'a, 'p> {
    /// The right-hand side, at the step's start (`rhs.t`).
    pub rhs: &'a mut Rhs<'p>,
    /// The stepper that took the step.
    pub stepper: &'a mut dyn Stepper,
    /// The step's start.
    pub cur: &'a State,
    /// Scratch for the point inside.
    pub at: &'a mut State,
    /// The step's length.
    pub h: f64,
}

impl<'p> Inside<'_, 'p> {
    /// Evaluate at fraction `theta` of the step; the workspace then holds
    /// the signals there.
    fn eval(&mut self, theta: f64) -> Result<&Rhs<'p>, RunError> {
        let (h, t) = (self.h, self.rhs.t + theta * self.h);
        self.stepper
            .interpolate(self.rhs, self.cur, theta, h, &mut self.at.x)?;
        // the signals only: nothing reads a probe's guards
        self.rhs.eval_rates(t, &self.at.x, &mut self.at.f)?;
        Ok(self.rhs)
    }
}

/// The vertex of the parabola through `(a, ga), (b, gb), (c, gc)`
/// (`a < b < c`), and the parabola's value there.
fn vertex(a: f64, ga: f64, b: f64, gb: f64, c: f64, gc: f64) -> Option<(f64, f64)> {
    let d1 = (gb - ga) / (b - a);
    let d2 = (gc - gb) / (c - b);
    let curv = (d2 - d1) / (c - a);
    // a maximum needs a parabola opening down (NaN: points that coincide)
    if curv.is_nan() || curv >= 0.0 {
        return None;
    }
    // q(x) = gb + d2·(x − b) + curv·(x − b)(x − c)
    let x = 0.5 * (b + c) - d2 / (2.0 * curv);
    let q = gb + d2 * (x - b) + curv * (x - b) * (x - c);
    Some((x, q))
}

/// The widest packed operations the processor offers the passes over the
/// outputs, found once per run (`is_x86_feature_detected!`): AVX's four
/// lanes, else SSE2's two (part of x86-64), else one at a time. Every
/// width computes each output with the same operations in the same order,
/// so the peaks, changes and crests are the same to the bit on any of
/// them (`the_wide_passes_are_the_one_output_pass`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub(super) enum Width {
    One,
    Two,
    Four,
}

impl Width {
    /// The widest this processor has.
    pub(super) fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx") {
                Width::Four
            } else {
                Width::Two
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        Width::One
    }
}

/// What a pass over the amplifiers' outputs reads: the signals, the
/// outputs' slots, the reference's limit, the point's time on the run's
/// clock, and the width to take them at (four lanes only where every
/// slot was checked to lie within the signals, [`pass`]).
struct Pass<'a> {
    sig: &'a [f64],
    slots: &'a [u32],
    limit: f64,
    t: f64,
    lanes: Width,
}

/// The pass over `slots` (the largest of them `top`) at `t` of the
/// repetition, in `lanes` where the signals cover `top` (else two lanes,
/// whose reads are checked: a short workspace panics as the one-at-a-time
/// pass would).
fn pass<'a>(rhs: &'a Rhs, slots: &'a [u32], top: usize, lanes: Width, t: f64) -> Pass<'a> {
    let sig = &rhs.ws.sig[..];
    let lanes = if lanes == Width::Four && top >= sig.len() {
        Width::Two
    } else {
        lanes
    };
    Pass {
        sig,
        slots,
        limit: ideal_limit(rhs),
        t: rhs.offset + t,
        lanes,
    }
}

impl Pass<'_> {
    /// Output `i`.
    #[inline(always)]
    fn read(&self, i: usize) -> f64 {
        self.sig[self.slots[i] as usize]
    }

    /// Outputs `i` and `i + 1`, packed (`i` in the low lane).
    #[cfg(target_arch = "x86_64")]
    #[inline(always)]
    fn read2(&self, i: usize) -> std::arch::x86_64::__m128d {
        // SAFETY: SSE2 is part of x86-64
        #[allow(unused_unsafe)]
        unsafe {
            std::arch::x86_64::_mm_set_pd(self.read(i + 1), self.read(i))
        }
    }

    /// Outputs `i` to `i + 3`, packed (`i` in the lowest lane), unchecked.
    ///
    /// # Safety
    /// The processor must have AVX, `i + 3` must be below the slots'
    /// length, and every slot below the signals' ([`pass`] checked it for
    /// [`Width::Four`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    #[inline]
    unsafe fn read4(&self, i: usize) -> std::arch::x86_64::__m256d {
        let at = |l: usize| {
            *self
                .sig
                .get_unchecked(*self.slots.get_unchecked(i + l) as usize)
        };
        std::arch::x86_64::_mm256_set_pd(at(3), at(2), at(1), at(0))
    }

    /// Whether an output is beyond the reference (the test of
    /// [`overloaded`] on an ideal machine), four lanes at a time where
    /// the pass has them: the screen of the overload lamps.
    fn any_beyond(&self) -> bool {
        let n = self.slots.len();
        #[cfg_attr(not(target_arch = "x86_64"), allow(unused_mut))]
        let mut i = 0;
        #[cfg(target_arch = "x86_64")]
        if self.lanes == Width::Four {
            // SAFETY: the processor has AVX and the signals cover every
            // slot (`Width::Four`, [`pass`])
            let (beyond, done) = unsafe { self.any_beyond_avx() };
            if beyond {
                return true;
            }
            i = done;
        }
        (i..n).any(|i| self.read(i).abs() > self.limit)
    }

    /// [`Pass::any_beyond`] on the outputs four at a time: whether one
    /// is, and how many were looked at.
    ///
    /// # Safety
    /// As [`Pass::read4`].
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn any_beyond_avx(&self) -> (bool, usize) {
        use std::arch::x86_64::*;
        let quads = self.slots.len() / 4 * 4;
        let (sign, limit) = (_mm256_set1_pd(-0.0), _mm256_set1_pd(self.limit));
        let mut over = _mm256_setzero_pd();
        for i in (0..quads).step_by(4) {
            let v = _mm256_andnot_pd(sign, self.read4(i));
            over = _mm256_or_pd(over, _mm256_cmp_pd::<_CMP_GT_OQ>(v, limit));
        }
        (_mm256_movemask_pd(over) != 0, quads)
    }
}

/// Whether an output `s` (`b` and `a` the two points before it) within
/// its change's bound of its peak (`hi + 2c ≥ top`, the peak before plus
/// the skip tolerance) could hold a crest above `top` by the parabola
/// through the three points, as [`Parabola::crest`]'s first test: `q` the
/// parabola's divisions (`1/(tb − ta)`, `1/h`, `1/(tc − ta)`), `h` the
/// step. NaN divisions (no parabola) pass nothing.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn may_crest(s: f64, b: f64, a: f64, hi: f64, c: f64, top: f64, q: [f64; 3], h: f64) -> bool {
    let curv = ((s - b) * q[1] - (b - a) * q[0]) * q[2];
    let reach = b.abs().max(s.abs()) + 2.0 * curv.abs() * h * h;
    hi + 2.0 * c >= top && !(reach.is_nan() || reach < top || curv == 0.0)
}

/// The pass of [`Overloads::track_steady`]: the outputs at the new point
/// into `now`, each output's largest change, whether it could hold a crest
/// above its peak (into `maybe`, with `above`, its peak before plus the
/// skip tolerance; or, in the four-lane pass with every history full,
/// straight into `flagged`, [`Parabola::crest`] taken lane-wise), its
/// peak, and whether one is beyond the reference.
struct Steady<'a> {
    read: Pass<'a>,
    skip: f64,
    /// The parabola through the histories and the new point, its
    /// divisions (`1/(tb − ta)`, `1/h`, `1/(tc − ta)`) and the step.
    p: &'a Parabola,
    q: [f64; 3],
    h: f64,
    now: &'a mut [f64],
    /// The histories' three points before the new one, oldest first, and
    /// whether every history holds three (`known == 3` throughout).
    oldest: &'a [f64],
    first: &'a [f64],
    last: &'a [f64],
    full: bool,
    change: &'a mut [f64],
    peak: &'a mut [f64],
    peak_t: &'a mut [f64],
    above: &'a mut [f64],
    maybe: &'a mut Vec<usize>,
    flagged: &'a mut Vec<(usize, f64, f64)>,
    beyond: bool,
}

impl Steady<'_> {
    /// Every output, at the pass's width.
    fn run(&mut self) {
        let n = self.now.len();
        #[cfg_attr(not(target_arch = "x86_64"), allow(unused_mut))]
        let mut i = 0;
        #[cfg(target_arch = "x86_64")]
        {
            if self.read.lanes == Width::Four {
                // SAFETY: the processor has AVX and the signals cover
                // every slot (`Width::Four`, [`pass`])
                i = unsafe { self.quads() };
            }
            if self.read.lanes != Width::One {
                i = self.pairs(i);
            }
        }
        for i in i..n {
            self.one(i);
        }
    }

    /// Output `i`, as written.
    #[inline(always)]
    fn one(&mut self, i: usize) {
        let (s, b) = (self.read.read(i), self.last[i]);
        self.now[i] = s;
        let d = (s - b).abs();
        let c = if d > self.change[i] {
            d
        } else {
            self.change[i]
        };
        self.change[i] = c;
        let (bv, v) = (b.abs(), s.abs());
        let hi = if bv > v { bv } else { v };
        let top = self.peak[i] + self.skip;
        self.above[i] = top;
        if may_crest(s, b, self.first[i], hi, c, top, self.q, self.h) {
            self.maybe.push(i);
        }
        self.beyond |= v > self.read.limit;
        see(&mut self.peak[i], &mut self.peak_t[i], s, self.read.t);
    }

    /// The outputs from `from` two at a time in packed SSE2 operations, as
    /// many pairs as are left; returns where the pairs end.
    #[cfg(target_arch = "x86_64")]
    fn pairs(&mut self, from: usize) -> usize {
        use std::arch::x86_64::*;
        let end = from + (self.now.len() - from) / 2 * 2;
        let (q, h, skip, t) = (self.q, self.h, self.skip, self.read.t);
        for i in (from..end).step_by(2) {
            // SAFETY: SSE2 is part of x86-64; every load and store is of
            // lanes `i` and `i + 1 < n` of a slice of length `n`.
            unsafe {
                let k = |v: f64| _mm_set1_pd(v);
                let abs = |x: __m128d| _mm_andnot_pd(k(-0.0), x);
                let s = self.read.read2(i);
                _mm_storeu_pd(self.now.as_mut_ptr().add(i), s);
                let b = _mm_loadu_pd(self.last.as_ptr().add(i));
                let d = abs(_mm_sub_pd(s, b));
                // `if d > c { d } else { c }`, as `max_pd` is
                let c = _mm_max_pd(d, _mm_loadu_pd(self.change.as_ptr().add(i)));
                _mm_storeu_pd(self.change.as_mut_ptr().add(i), c);
                let v = abs(s);
                let hi = _mm_max_pd(abs(b), v);
                let pk = _mm_loadu_pd(self.peak.as_ptr().add(i));
                let top = _mm_add_pd(pk, k(skip));
                let near = _mm_cmpge_pd(_mm_add_pd(hi, _mm_mul_pd(k(2.0), c)), top);
                if _mm_movemask_pd(near) != 0 {
                    _mm_storeu_pd(self.above.as_mut_ptr().add(i), top);
                    // `may_crest`, lane-wise: the same `curv`, and a
                    // `reach` that is `may_crest`'s but where an output
                    // is NaN (then NaN, and let through: `crest` decides)
                    let a = _mm_loadu_pd(self.first.as_ptr().add(i));
                    let curv = _mm_mul_pd(
                        _mm_sub_pd(
                            _mm_mul_pd(_mm_sub_pd(s, b), k(q[1])),
                            _mm_mul_pd(_mm_sub_pd(b, a), k(q[0])),
                        ),
                        k(q[2]),
                    );
                    let bend = _mm_mul_pd(_mm_mul_pd(_mm_mul_pd(k(2.0), abs(curv)), k(h)), k(h));
                    let reach = _mm_add_pd(hi, bend);
                    let m = _mm_and_pd(
                        near,
                        _mm_and_pd(_mm_cmpnlt_pd(reach, top), _mm_cmpneq_pd(curv, k(0.0))),
                    );
                    let m = _mm_movemask_pd(m);
                    self.maybe
                        .extend((0..2).filter(|l| m >> l & 1 == 1).map(|l| i + l));
                }
                // the peaks, after the tests (which are against the peaks
                // before): `if v > pk { v } else { pk }`
                let higher = _mm_movemask_pd(_mm_cmpgt_pd(v, pk));
                if higher != 0 {
                    _mm_storeu_pd(self.peak.as_mut_ptr().add(i), _mm_max_pd(v, pk));
                    for l in (0..2).filter(|l| higher >> l & 1 == 1) {
                        self.peak_t[i + l] = t;
                    }
                }
                self.beyond |= _mm_movemask_pd(_mm_cmpgt_pd(v, k(self.read.limit))) != 0;
            }
        }
        end
    }

    /// The outputs four at a time in packed AVX operations, as many
    /// quadruples as there are; returns where they end. The pass
    /// [`Steady::pairs`] takes, four lanes wide, with one test for the
    /// common case (no output within its change's bound of its peak, no
    /// new peak) and the beyond test's masks gathered over the whole pass.
    /// With every history full, the crests of a quadruple that passes the
    /// bound are tested lane-wise as [`Parabola::crest`] tests them, and
    /// flagged in amplifier order.
    ///
    /// # Safety
    /// As [`Pass::read4`].
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn quads(&mut self) -> usize {
        use std::arch::x86_64::*;
        let quads = self.now.len() / 4 * 4;
        let (q, h, skip, t) = (self.q, self.h, self.skip, self.read.t);
        let k = |v: f64| _mm256_set1_pd(v);
        let abs = |x: __m256d| _mm256_andnot_pd(k(-0.0), x);
        let mut over = _mm256_setzero_pd();
        for i in (0..quads).step_by(4) {
            let s = self.read.read4(i);
            _mm256_storeu_pd(self.now.as_mut_ptr().add(i), s);
            let b = _mm256_loadu_pd(self.last.as_ptr().add(i));
            let d = abs(_mm256_sub_pd(s, b));
            // `if d > c { d } else { c }`, as `max_pd` is
            let c = _mm256_max_pd(d, _mm256_loadu_pd(self.change.as_ptr().add(i)));
            _mm256_storeu_pd(self.change.as_mut_ptr().add(i), c);
            let v = abs(s);
            let hi = _mm256_max_pd(abs(b), v);
            let pk = _mm256_loadu_pd(self.peak.as_ptr().add(i));
            let top = _mm256_add_pd(pk, k(skip));
            let near =
                _mm256_cmp_pd::<_CMP_GE_OQ>(_mm256_add_pd(hi, _mm256_mul_pd(k(2.0), c)), top);
            let higher = _mm256_cmp_pd::<_CMP_GT_OQ>(v, pk);
            over = _mm256_or_pd(over, _mm256_cmp_pd::<_CMP_GT_OQ>(v, k(self.read.limit)));
            if _mm256_movemask_pd(_mm256_or_pd(near, higher)) == 0 {
                continue;
            }
            if _mm256_movemask_pd(near) != 0 {
                // `may_crest`, lane-wise: the same `curv`, and a `reach`
                // that is `may_crest`'s but where an output is NaN (then
                // NaN, and let through: `crest` decides)
                let a = _mm256_loadu_pd(self.first.as_ptr().add(i));
                let d2 = _mm256_mul_pd(_mm256_sub_pd(s, b), k(q[1]));
                let d1 = _mm256_mul_pd(_mm256_sub_pd(b, a), k(q[0]));
                let curv = _mm256_mul_pd(_mm256_sub_pd(d2, d1), k(q[2]));
                let bend =
                    _mm256_mul_pd(_mm256_mul_pd(_mm256_mul_pd(k(2.0), abs(curv)), k(h)), k(h));
                let reach = _mm256_add_pd(hi, bend);
                let may = _mm256_and_pd(
                    near,
                    _mm256_and_pd(
                        _mm256_cmp_pd::<_CMP_NLT_UQ>(reach, top),
                        _mm256_cmp_pd::<_CMP_NEQ_UQ>(curv, k(0.0)),
                    ),
                );
                let m = _mm256_movemask_pd(may);
                if m != 0 && !self.full {
                    _mm256_storeu_pd(self.above.as_mut_ptr().add(i), top);
                    self.maybe
                        .extend((0..4).filter(|l| m >> l & 1 == 1).map(|l| i + l));
                } else if m != 0 {
                    self.crests(i, m, [s, b, a, top, d2, d1, curv, reach]);
                }
            }
            // the peaks, after the tests (which are against the peaks
            // before): `if v > pk { v } else { pk }`
            let up = _mm256_movemask_pd(higher);
            if up != 0 {
                _mm256_storeu_pd(self.peak.as_mut_ptr().add(i), _mm256_max_pd(v, pk));
                for l in (0..4).filter(|l| up >> l & 1 == 1) {
                    self.peak_t[i + l] = t;
                }
            }
        }
        self.beyond |= _mm256_movemask_pd(over) != 0;
        quads
    }

    /// [`Parabola::crest`] on the lanes `m` of quadruple `i` (every
    /// history full): the same operations in the same order on each lane,
    /// the crests it finds flagged. `v` holds the quadruple's outputs
    /// `s`, their last two points `b` and `a`, the peaks before plus the
    /// skip (`top`), and `crest`'s `d2`, `d1`, `curv` and `reach` (computed
    /// with `max_pd`, which is `f64::max` unless an output is NaN: such a
    /// lane is left to `crest` itself).
    ///
    /// # Safety
    /// The processor must have AVX, and `i + 3` must be below the outputs'
    /// number.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    #[inline]
    unsafe fn crests(&mut self, i: usize, m: i32, v: [std::arch::x86_64::__m256d; 8]) {
        use std::arch::x86_64::*;
        let [s, b, a, top, d2, d1, curv, reach] = v;
        let p = self.p;
        let (h, k) = (p.h, |v: f64| _mm256_set1_pd(v));
        let abs = |x: __m256d| _mm256_andnot_pd(k(-0.0), x);
        // `crest`'s tests, each a lane's mask of passing
        let reaches = _mm256_and_pd(
            _mm256_cmp_pd::<_CMP_GE_OQ>(reach, top),
            _mm256_cmp_pd::<_CMP_NEQ_UQ>(curv, k(0.0)),
        );
        let x = _mm256_sub_pd(
            k(0.5),
            _mm256_mul_pd(_mm256_div_pd(d2, _mm256_mul_pd(k(2.0), curv)), k(p.inv_h)),
        );
        let inside = _mm256_and_pd(
            _mm256_cmp_pd::<_CMP_GE_OQ>(x, k(0.0)),
            _mm256_cmp_pd::<_CMP_LE_OQ>(x, k(1.0)),
        );
        // the lanes left to decide: a vertex inside the step, or a NaN
        // output (decided by `crest` itself); most lanes stop here
        let nan = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_UNORD_Q>(s, b));
        let todo = m & (_mm256_movemask_pd(_mm256_and_pd(reaches, inside)) | nan);
        if todo == 0 {
            return;
        }
        let xh = _mm256_mul_pd(x, k(h));
        let q = _mm256_add_pd(
            _mm256_add_pd(b, _mm256_mul_pd(_mm256_mul_pd(d2, x), k(h))),
            _mm256_mul_pd(
                _mm256_mul_pd(
                    _mm256_mul_pd(_mm256_mul_pd(curv, x), _mm256_sub_pd(x, k(1.0))),
                    k(h),
                ),
                k(h),
            ),
        );
        let crest = _mm256_cmp_pd::<_CMP_NGE_UQ>(_mm256_mul_pd(q, curv), k(0.0));
        let o = _mm256_loadu_pd(self.oldest.as_ptr().add(i));
        let d0 = _mm256_mul_pd(_mm256_sub_pd(a, o), k(p.inv_0a));
        let curv0 = _mm256_mul_pd(_mm256_sub_pd(d1, d0), k(p.inv_0b));
        let d3 = _mm256_mul_pd(_mm256_sub_pd(curv, curv0), k(p.inv_0c));
        let w = _mm256_mul_pd(
            _mm256_mul_pd(_mm256_add_pd(k(p.ab), xh), xh),
            _mm256_mul_pd(_mm256_sub_pd(x, k(1.0)), k(h)),
        );
        let high = _mm256_add_pd(abs(q), _mm256_mul_pd(k(2.0), abs(_mm256_mul_pd(d3, w))));
        let tops = _mm256_cmp_pd::<_CMP_NLE_UQ>(high, top);
        let pass = _mm256_and_pd(_mm256_and_pd(reaches, inside), _mm256_and_pd(crest, tops));
        let pass = _mm256_movemask_pd(pass);
        let lanes = |v: __m256d| {
            let mut out = [0.0; 4];
            _mm256_storeu_pd(out.as_mut_ptr(), v);
            out
        };
        let (qs, xs) = (lanes(q), lanes(x));
        // the lanes of `todo`, lowest first (amplifier order)
        let mut left = todo;
        while left != 0 {
            let l = left.trailing_zeros() as usize;
            left &= left - 1;
            let j = i + l;
            if nan >> l & 1 == 1 {
                let hist = [self.oldest[j], self.first[j], self.last[j]];
                if let Some(f) = p.crest(lanes(top)[l], &hist, 3, self.now[j]) {
                    self.flagged.push((j, f.0, f.1));
                }
            } else if pass >> l & 1 == 1 {
                self.flagged.push((j, qs[l].signum(), xs[l]));
            }
        }
    }
}

/// The pass of [`Overloads::see_at`]: the outputs into `now`, their peaks,
/// and whether one is beyond the reference.
struct Seen<'a> {
    read: Pass<'a>,
    now: &'a mut [f64],
    peak: &'a mut [f64],
    peak_t: &'a mut [f64],
    beyond: bool,
}

impl Seen<'_> {
    /// Every output, at the pass's width.
    fn run(&mut self) {
        let n = self.now.len();
        #[cfg_attr(not(target_arch = "x86_64"), allow(unused_mut))]
        let mut i = 0;
        #[cfg(target_arch = "x86_64")]
        {
            if self.read.lanes == Width::Four {
                // SAFETY: the processor has AVX and the signals cover
                // every slot (`Width::Four`, [`pass`])
                i = unsafe { self.quads() };
            }
            if self.read.lanes != Width::One {
                i = self.pairs(i);
            }
        }
        for i in i..n {
            let s = self.read.read(i);
            self.now[i] = s;
            self.beyond |= s.abs() > self.read.limit;
            see(&mut self.peak[i], &mut self.peak_t[i], s, self.read.t);
        }
    }

    /// The outputs from `from` two at a time (SSE2), as many pairs as
    /// are left; returns where the pairs end.
    #[cfg(target_arch = "x86_64")]
    fn pairs(&mut self, from: usize) -> usize {
        use std::arch::x86_64::*;
        let end = from + (self.now.len() - from) / 2 * 2;
        for i in (from..end).step_by(2) {
            // SAFETY: SSE2 is part of x86-64; every load and store is of
            // lanes `i` and `i + 1 < n` of a slice of length `n`.
            unsafe {
                let s = self.read.read2(i);
                _mm_storeu_pd(self.now.as_mut_ptr().add(i), s);
                let v = _mm_andnot_pd(_mm_set1_pd(-0.0), s);
                let pk = _mm_loadu_pd(self.peak.as_ptr().add(i));
                let higher = _mm_movemask_pd(_mm_cmpgt_pd(v, pk));
                let over = _mm_cmpgt_pd(v, _mm_set1_pd(self.read.limit));
                self.beyond |= _mm_movemask_pd(over) != 0;
                if higher != 0 {
                    _mm_storeu_pd(self.peak.as_mut_ptr().add(i), _mm_max_pd(v, pk));
                    for l in (0..2).filter(|l| higher >> l & 1 == 1) {
                        self.peak_t[i + l] = self.read.t;
                    }
                }
            }
        }
        end
    }

    /// The outputs four at a time (AVX), as many quadruples as there are;
    /// returns where they end.
    ///
    /// # Safety
    /// As [`Pass::read4`].
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn quads(&mut self) -> usize {
        use std::arch::x86_64::*;
        let quads = self.now.len() / 4 * 4;
        let (sign, limit) = (_mm256_set1_pd(-0.0), _mm256_set1_pd(self.read.limit));
        let mut over = _mm256_setzero_pd();
        for i in (0..quads).step_by(4) {
            let s = self.read.read4(i);
            _mm256_storeu_pd(self.now.as_mut_ptr().add(i), s);
            let v = _mm256_andnot_pd(sign, s);
            let pk = _mm256_loadu_pd(self.peak.as_ptr().add(i));
            over = _mm256_or_pd(over, _mm256_cmp_pd::<_CMP_GT_OQ>(v, limit));
            let up = _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(v, pk));
            if up != 0 {
                _mm256_storeu_pd(self.peak.as_mut_ptr().add(i), _mm256_max_pd(v, pk));
                for l in (0..4).filter(|l| up >> l & 1 == 1) {
                    self.peak_t[i + l] = self.read.t;
                }
            }
        }
        self.beyond |= _mm256_movemask_pd(over) != 0;
        quads
    }
}

impl Overloads {
    /// Nothing seen yet, for `amplifiers` (output slots), on a run whose
    /// method keeps to the relative tolerance `rtol` (0: a fixed step,
    /// none): a crest is looked for where it could top a peak by the
    /// larger of [`SKIP_TOL`] and `rtol` of the reference, and located to
    /// the larger of [`CREST_TOL`] and `rtol / 10` of its height. At the
    /// bundled patches' `rtol` (1e-8 and tighter) those are the constants.
    pub fn new(amplifiers: &[u32], rtol: f64) -> Self {
        let n = amplifiers.len();
        Overloads {
            skip: SKIP_TOL.max(rtol),
            crest_tol: CREST_TOL.max(0.1 * rtol),
            slots: amplifiers.to_vec(),
            top: amplifiers.iter().max().map_or(0, |&s| s as usize),
            lanes: Width::detect(),
            now: vec![0.0; n],
            hist: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            known: vec![0; n],
            least: 0,
            most: 0,
            change: vec![0.0; n],
            above: vec![0.0; n],
            maybe: Vec::with_capacity(n),
            peak: vec![0.0; n],
            peak_t: vec![0.0; n],
            first: vec![None; n],
            over: vec![0.0; n],
            flagged: Vec::with_capacity(n),
            times: [f64::NEG_INFINITY; 3],
            probe_theta: Vec::with_capacity(MAX_PROBES + 2),
            probe_values: Vec::with_capacity((MAX_PROBES + 2) * n),
            closed: vec![false; n],
            any_closed: false,
        }
    }

    /// The outputs of the last evaluation into `now`, and on a scaled patch
    /// the first overload and the time over (the stretch `dt` before `t`)
    /// of each amplifier overloaded there.
    fn take_in(&mut self, rhs: &Rhs, t: f64, dt: f64) {
        self.gather(rhs);
        if !self.any_overloaded(rhs) {
            return;
        }
        for (i, &slot) in self.slots.iter().enumerate() {
            if overloaded(rhs, slot) {
                self.first[i].get_or_insert(rhs.offset + t);
                self.over[i] += dt;
            }
        }
    }

    /// The outputs in `now`, seen at `t` on the run's clock.
    fn see_now(&mut self, t: f64) {
        see_all(&self.now, &mut self.peak, &mut self.peak_t, t);
    }

    /// Take in the last evaluation, the end of a step or an event at time
    /// `t` of the repetition: the stretch from the current point's time to
    /// `t` counts as overloaded for an amplifier overloaded there. Returns
    /// whether a crest that could top an amplifier's peak may lie between
    /// the current point and `t` ([`Overloads::crests`] looks for it).
    pub fn track(&mut self, rhs: &Rhs, t: f64) -> bool {
        self.flagged.clear();
        if self.least >= 2 && t > self.times[2] {
            self.track_steady(rhs, t);
        } else {
            self.track_any(rhs, t);
        }
        if self.any_closed {
            // the closed forms' crests are the executor's (both passes
            // flag, the steady one lane-wise without `flag`)
            let closed = &self.closed;
            self.flagged.retain(|f| !closed[f.0]);
        }
        !self.flagged.is_empty()
    }

    /// [`Overloads::track`] for any histories: the first points after a
    /// jump, and the same point again.
    fn track_any(&mut self, rhs: &Rhs, t: f64) {
        self.take_in(rhs, t, t - rhs.t);
        // the same point again (a repetition's start after its reset)
        if t <= self.times[2] {
            for ((h, k), &s) in self.hist[2].iter_mut().zip(&mut self.known).zip(&self.now) {
                *h = s;
                *k = (*k).max(1);
            }
            self.count_known();
            self.see_now(rhs.offset + t);
            return;
        }
        let skip = self.skip * rhs.prog.reference();
        let t_run = rhs.offset + t;
        // the histories share their times: the parabola's divisions once
        let most = self.most;
        let p = (most >= 2).then(|| Parabola::new(&self.times, most, t));
        // one pass over the outputs side by side, without branches: each
        // output's largest change, whether it could hold a crest above its
        // peak (the change's bound, then the parabola's: the first test of
        // `Parabola::crest`, taken here for every output at once), and its
        // peak
        let n = self.slots.len();
        let now = &self.now[..n];
        let [_, h1, h2] = &self.hist;
        let (first, last) = (&h1[..n], &h2[..n]);
        let known = &self.known[..n];
        let change = &mut self.change[..n];
        let peak = &mut self.peak[..n];
        let peak_t = &mut self.peak_t[..n];
        let above = &mut self.above[..n];
        let maybe = &mut self.maybe;
        maybe.clear();
        // (no parabola: no output has two points yet, and none may pass)
        let q = p
            .as_ref()
            .map_or([f64::NAN; 3], |p| [p.inv_ab, p.inv_h, p.inv_ac]);
        let h = p.as_ref().map_or(f64::NAN, |p| p.h);
        for i in 0..n {
            // (comparisons, not `f64::max`: no NaN to carry here)
            let (s, b) = (now[i], last[i]);
            let d = (s - b).abs();
            let c = if known[i] >= 1 && d > change[i] {
                d
            } else {
                change[i]
            };
            change[i] = c;
            let (bv, v) = (b.abs(), s.abs());
            let hi = if bv > v { bv } else { v };
            let top = peak[i] + skip;
            above[i] = top;
            if known[i] >= 2 && may_crest(s, b, first[i], hi, c, top, q, h) {
                maybe.push(i);
            }
            // the peak, after the test (which is against the peak before)
            let higher = v > peak[i];
            peak[i] = if higher { v } else { peak[i] };
            peak_t[i] = if higher { t_run } else { peak_t[i] };
        }
        if let Some(p) = p {
            self.flag(&p);
        }
        for k in &mut self.known {
            *k = (*k + 1).min(3);
        }
        self.count_known();
        self.move_on(t);
    }

    /// [`Overloads::track`] in the common case, every output with two
    /// points or more and a new point: the same tests and peaks as
    /// [`Overloads::track_any`], the outputs read straight from the
    /// signals and taken four at a time in packed AVX operations where the
    /// processor has them, else two at a time in SSE2 (on x86-64; one at a
    /// time elsewhere, [`Width`]), without a branch per output: only a
    /// group with an output within its change's bound of its peak or
    /// above it leaves the common case, the parabola's bound (`may_crest`)
    /// is taken only for a group with an output within that bound, and
    /// only a group with a new peak stores it.
    fn track_steady(&mut self, rhs: &Rhs, t: f64) {
        let p = Parabola::new(&self.times, self.most, t);
        let n = self.slots.len();
        let [oldest, first, last] = &self.hist;
        self.maybe.clear();
        let mut steady = Steady {
            read: pass(rhs, &self.slots[..n], self.top, self.lanes, t),
            skip: self.skip * rhs.prog.reference(),
            p: &p,
            q: [p.inv_ab, p.inv_h, p.inv_ac],
            h: p.h,
            now: &mut self.now[..n],
            oldest: &oldest[..n],
            first: &first[..n],
            last: &last[..n],
            full: self.least >= 3,
            change: &mut self.change[..n],
            peak: &mut self.peak[..n],
            peak_t: &mut self.peak_t[..n],
            above: &mut self.above[..n],
            maybe: &mut self.maybe,
            flagged: &mut self.flagged,
            beyond: false,
        };
        steady.run();
        let beyond = steady.beyond;
        self.flag(&p);
        // the stretch over, for the amplifiers overloaded at `t` (as
        // `take_in`, whose test on an ideal machine `beyond` took)
        let prog = rhs.prog;
        if prog.scaled() && (prog.realistic() || beyond) {
            for (i, &slot) in self.slots.iter().enumerate() {
                if overloaded(rhs, slot) {
                    self.first[i].get_or_insert(rhs.offset + t);
                    self.over[i] += t - rhs.t;
                }
            }
        }
        if self.least < 3 {
            for k in &mut self.known {
                *k = (*k + 1).min(3);
            }
        }
        self.least = (self.least + 1).min(3);
        self.most = (self.most + 1).min(3);
        self.move_on(t);
    }

    /// The outputs in `maybe` whose crest the parabola `p` puts inside the
    /// step and above `above` ([`Parabola::crest`]), flagged, in order.
    fn flag(&mut self, p: &Parabola) {
        let [h0, h1, h2] = &self.hist;
        for &i in &self.maybe {
            let hist = [h0[i], h1[i], h2[i]];
            if let Some((sign, x)) = p.crest(self.above[i], &hist, self.known[i], self.now[i]) {
                self.flagged.push((i, sign, x));
            }
        }
    }

    /// The histories move on a point, to the one in `now` at `t`: the
    /// oldest buffer takes the new one.
    fn move_on(&mut self, t: f64) {
        self.hist.swap(0, 1);
        self.hist.swap(1, 2);
        std::mem::swap(&mut self.hist[2], &mut self.now);
        self.times = [self.times[1], self.times[2], t];
    }

    /// `least` and `most` from `known`.
    fn count_known(&mut self) {
        self.least = self.known.iter().copied().min().unwrap_or(0);
        self.most = self.known.iter().copied().max().unwrap_or(0);
    }

    /// After a switch (or a reset, a change of mode) at `t`: the evaluation
    /// after it is read for the peaks, and an output that jumped there
    /// starts its history again from it (one that did not, every output
    /// upstream of the switch, keeps its parabola across the event).
    pub fn restart(&mut self, rhs: &Rhs, t: f64) {
        // a point not taken in before starts every history again
        let new = t != self.times[2];
        self.times[2] = t;
        self.flagged.clear();
        self.gather(rhs);
        self.see_now(rhs.offset + t);
        for ((h, k), &s) in self.hist[2].iter_mut().zip(&mut self.known).zip(&self.now) {
            if new || *k == 0 || *h != s {
                *k = 1;
                *h = s;
            }
        }
        self.count_known();
    }

    /// Amplifier `i`'s crests come from [`Overloads::offer`]: none is
    /// looked for.
    pub fn close(&mut self, i: usize) {
        self.closed[i] = true;
        self.any_closed = true;
    }

    /// Whether `value` would top amplifier `i`'s peak (a crest that does
    /// not is no first overload either: a peak beyond the reference was
    /// one when it was taken).
    pub fn tops(&self, i: usize, value: f64) -> bool {
        value.abs() > self.peak[i]
    }

    /// A crest of amplifier `i` from a closed form, `value` at `t` of the
    /// repetition: for its peak and its first overload (an ideal machine:
    /// beyond the reference).
    pub fn offer(&mut self, rhs: &Rhs, i: usize, value: f64, t: f64) {
        let t = rhs.offset + t;
        see(&mut self.peak[i], &mut self.peak_t[i], value, t);
        if rhs.prog.scaled() && value.abs() > ideal_limit(rhs) {
            self.first[i].get_or_insert(t);
        }
    }

    /// Take in the last evaluation, a point on the trajectory inside a
    /// step (a sample), for the peaks and the first overload.
    pub fn look(&mut self, rhs: &Rhs, t: f64) {
        self.see_at(rhs, t);
    }

    /// The last evaluation, at `t` inside a step: the peaks and the first
    /// overloads (no time over: that is counted at the steps' ends). Leaves
    /// the outputs in `now`.
    ///
    /// One pass reads the outputs from the signals, four at a time in
    /// packed AVX operations or two in SSE2 ([`Width`]): their peaks, and
    /// on an ideal machine whether one is beyond the reference (the test
    /// of [`Overloads::any_overloaded`]); only a group with a new peak
    /// stores it.
    fn see_at(&mut self, rhs: &Rhs, t: f64) {
        let n = self.slots.len();
        let mut seen = Seen {
            read: pass(rhs, &self.slots[..n], self.top, self.lanes, t),
            now: &mut self.now[..n],
            peak: &mut self.peak[..n],
            peak_t: &mut self.peak_t[..n],
            beyond: false,
        };
        seen.run();
        let (beyond, t_run) = (seen.beyond, seen.read.t);
        let prog = rhs.prog;
        if prog.scaled() && (prog.realistic() || beyond) {
            for (i, &slot) in self.slots.iter().enumerate() {
                if self.first[i].is_none() && overloaded(rhs, slot) {
                    self.first[i] = Some(t_run);
                }
            }
        }
    }

    /// The outputs of the last evaluation into `now`.
    fn gather(&mut self, rhs: &Rhs) {
        let sig = &rhs.ws.sig;
        for (v, &slot) in self.now.iter_mut().zip(&self.slots) {
            *v = sig[slot as usize];
        }
    }

    /// Whether an amplifier may be overloaded in the last evaluation (its
    /// outputs in `now`): false on an unscaled patch, which has no machine
    /// limit, and on an ideal machine with no output beyond the reference
    /// (the comparison of [`overloaded`]); otherwise [`overloaded`] says
    /// which.
    fn any_overloaded(&self, rhs: &Rhs) -> bool {
        if !rhs.prog.scaled() {
            return false;
        }
        if rhs.prog.realistic() {
            return true;
        }
        let limit = ideal_limit(rhs);
        self.now.iter().any(|v| v.abs() > limit)
    }

    /// Locate the crests [`Overloads::track`] found possible in the step
    /// `inside` (from its start to the fraction `hi` of it, the point
    /// tracked last) and take their peaks. Leaves the workspace holding
    /// the last probe's evaluation.
    ///
    /// # Errors
    /// An evaluation's.
    pub fn crests(&mut self, inside: &mut Inside, hi: f64) -> Result<(), RunError> {
        let n = self.slots.len();
        self.probe_theta.clear();
        self.probe_values.clear();
        // the step's two ends, from the histories
        self.probe_theta.extend([0.0, hi]);
        self.probe_values.extend_from_slice(&self.hist[1]);
        self.probe_values.extend_from_slice(&self.hist[2]);
        for f in 0..self.flagged.len() {
            let (i, sign, guess) = self.flagged[f];
            let g = |k: usize, v: &[f64]| sign * v[k * n + i];
            let (mut probes, mut towards_end, mut guessed) = (0, 0, false);
            while probes < CREST_PROBES && self.probe_theta.len() < MAX_PROBES + 2 {
                // the best point so far, and its neighbours
                let th = &self.probe_theta;
                let v = &self.probe_values;
                let best = (0..th.len())
                    .max_by(|&j, &k| g(j, v).total_cmp(&g(k, v)))
                    .unwrap_or(0);
                let (tb, gb) = (th[best], g(best, v));
                let top = gb.max(self.peak[i]);
                let left = (0..th.len())
                    .filter(|&k| th[k] < tb)
                    .max_by(|&j, &k| th[j].total_cmp(&th[k]));
                let right = (0..th.len())
                    .filter(|&k| th[k] > tb)
                    .min_by(|&j, &k| th[j].total_cmp(&th[k]));
                let next = match (left, right) {
                    (Some(l), Some(r)) => {
                        let (ta, ga, tc, gc) = (th[l], g(l, v), th[r], g(r, v));
                        match vertex(ta, ga, tb, gb, tc, gc) {
                            // located, or unable to top the peak
                            Some((x, q)) if q > top * (1.0 + self.crest_tol) => {
                                // keep the probe strictly inside the bracket
                                let w = 1e-3 * (tc - ta);
                                x.clamp(ta + w, tc - w)
                            }
                            _ => break,
                        }
                    }
                    // the best is an end: look once at where the parabola
                    // puts this crest, then towards that end
                    (None, Some(r)) | (Some(r), None) => {
                        if !guessed {
                            guessed = true;
                            (guess * hi).clamp(0.05 * hi, 0.95 * hi)
                        } else if towards_end < END_PROBES {
                            towards_end += 1;
                            0.5 * (tb + th[r])
                        } else {
                            break;
                        }
                    }
                    (None, None) => break,
                };
                let t = inside.rhs.t + next * inside.h;
                let rhs = inside.eval(next)?;
                probes += 1;
                self.probe_theta.push(next);
                self.see_at(rhs, t);
                self.probe_values.extend_from_slice(&self.now);
            }
        }
        Ok(())
    }

    /// The overload lamps of the last evaluation, one per amplifier.
    /// On an ideal machine, the common case (no output beyond the
    /// reference) is one screen of the outputs at the passes' width, and
    /// the lamps are then all dark.
    pub fn lamps(&self, rhs: &Rhs, out: &mut [bool]) {
        let prog = rhs.prog;
        let n = out.len().min(self.slots.len());
        let dark = !prog.scaled()
            || !prog.realistic()
                && !pass(rhs, &self.slots[..n], self.top, self.lanes, 0.0).any_beyond();
        if dark {
            out[..n].fill(false);
            return;
        }
        for (l, &slot) in out.iter_mut().zip(&self.slots) {
            *l = overloaded(rhs, slot);
        }
    }

    /// Write the overloads and peaks into `record` (its utilisation is
    /// derived from the peaks: [`Record::utilisation`]).
    pub fn finish(&self, rhs: &Rhs, record: &mut Record) {
        let names = rhs.prog.names();
        let name = |i: usize| names[self.slots[i] as usize].clone();
        record.overloads = (0..self.slots.len())
            .filter_map(|i| {
                self.first[i].map(|first| Overload {
                    element: name(i),
                    first_time: first,
                    peak: self.peak[i],
                    peak_time: self.peak_t[i],
                    time_over: self.over[i],
                })
            })
            .collect();
        record.peaks = (0..self.slots.len())
            .map(|i| Peak {
                element: name(i),
                peak: self.peak[i],
                peak_time: self.peak_t[i],
            })
            .collect();
    }
}

/// An output `s` seen at `t` on the run's clock, against its `peak` (at
/// `peak_t`).
#[inline]
fn see(peak: &mut f64, peak_t: &mut f64, s: f64, t: f64) {
    let v = s.abs();
    if v > *peak {
        *peak = v;
        *peak_t = t;
    }
}

/// Every output of `now` seen at `t`, as [`see`].
#[inline]
fn see_all(now: &[f64], peak: &mut [f64], peak_t: &mut [f64], t: f64) {
    for ((p, pt), &s) in peak.iter_mut().zip(peak_t.iter_mut()).zip(now) {
        see(p, pt, s, t);
    }
}

/// The parabola through an output's last three points, at times `ta < tb
/// < tc` (the step just taken from `tb` to `tc`), and the point before
/// them at `t0`: its divisions, shared by every amplifier.
struct Parabola {
    h: f64,
    ab: f64,
    inv_ab: f64,
    inv_h: f64,
    inv_ac: f64,
    /// `1/(tb − t0)` and `1/(tc − t0)` (NaN: no point before `ta`).
    inv_0b: f64,
    inv_0c: f64,
    inv_0a: f64,
}

impl Parabola {
    /// From the times of a history of `known` points ending at `tb`
    /// (`times`, oldest first) and the new point's time `tc`.
    fn new(times: &[f64; 3], known: u8, tc: f64) -> Self {
        let (ta, tb) = (times[1], times[2]);
        let (inv_0a, inv_0b, inv_0c) = if known == 3 {
            let t0 = times[0];
            (1.0 / (ta - t0), 1.0 / (tb - t0), 1.0 / (tc - t0))
        } else {
            (f64::NAN, f64::NAN, f64::NAN)
        };
        Parabola {
            h: tc - tb,
            ab: tb - ta,
            inv_ab: 1.0 / (tb - ta),
            inv_h: 1.0 / (tc - tb),
            inv_ac: 1.0 / (tc - ta),
            inv_0a,
            inv_0b,
            inv_0c,
        }
    }

    /// Whether the parabola through the output's last two points (of
    /// `known` in `hist`) and `sc` puts a crest of `|s|` inside the step
    /// that could top `above`: the crest's sign and its fraction of the
    /// step.
    ///
    /// First a bound: the crest can stand above the higher end by at most
    /// `|s''|·h²/8`; the parabola's `s''` is taken with a factor 8 for
    /// safety. Past it, the parabola's crest counts with twice its
    /// uncertainty, the cubic's correction through the point before (its
    /// third divided difference times the node polynomial); without that
    /// point (just after a jump) the bound decides. A crest the parabola
    /// puts just outside the step lies in the neighbouring step, whose own
    /// parabola flags it; a window of half a step either side (2 × the
    /// evaluations spent on crests) gave the bundled copying patches' peaks
    /// to the same printed digits.
    #[inline]
    fn crest(&self, above: f64, hist: &[f64; 3], known: u8, sc: f64) -> Option<(f64, f64)> {
        let (sa, sb) = (hist[1], hist[2]);
        let h = self.h;
        let d1 = (sb - sa) * self.inv_ab;
        let d2 = (sc - sb) * self.inv_h;
        // half the second derivative
        let curv = (d2 - d1) * self.inv_ac;
        // the common case: an output far below its peak
        let reach = sb.abs().max(sc.abs()) + 2.0 * curv.abs() * h * h;
        if reach.is_nan() || reach < above || curv == 0.0 {
            return None;
        }
        // the vertex, as a fraction of the step from its start
        let x = 0.5 - d2 / (2.0 * curv) * self.inv_h;
        if !(0.0..=1.0).contains(&x) {
            return None;
        }
        let q = sb + d2 * x * h + curv * x * (x - 1.0) * h * h;
        // a crest of |s|: a maximum of s above zero or a minimum below
        if q * curv >= 0.0 {
            return None;
        }
        if known == 3 {
            let d0 = (sa - hist[0]) * self.inv_0a;
            let curv0 = (d1 - d0) * self.inv_0b;
            let d3 = (curv - curv0) * self.inv_0c;
            let w = (self.ab + x * h) * (x * h) * ((x - 1.0) * h);
            if q.abs() + 2.0 * (d3 * w).abs() <= above {
                return None;
            }
        }
        Some((q.signum(), x))
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::compile::compile;
    use crate::patch::io::load;
    use std::path::Path;

    /// A small deterministic generator (Knuth's MMIX LCG) of values in
    /// [0, 1), for signals here and guards in `events`' tests.
    pub(in crate::exec) struct Lcg(pub(in crate::exec) u64);

    impl Lcg {
        pub(in crate::exec) fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The widths this processor has, narrowest first.
    fn widths() -> Vec<Width> {
        let widest = Width::detect();
        [Width::One, Width::Two, Width::Four]
            .into_iter()
            .filter(|&l| l as u8 <= widest as u8)
            .collect()
    }

    /// `track` (the packed passes once every history has two points, at
    /// each width the processor has) and `track_any` (one output at a
    /// time, every test as written) give the same peaks, peak times,
    /// changes, overloads and flagged crests, to the bit, and so do
    /// `look` at a point inside each step (its packed pass against the
    /// one-output one) and the lamps (against `overloaded`), over
    /// oscillating outputs with steps of varying length, overloads, jumps
    /// at switches, amplifiers in numbers that leave each width's tail
    /// (48: twelve quadruples; 47: a pair and one left; 45: one left),
    /// a NaN output now and then, and a loose rtol (its wider skip).
    #[test]
    fn the_wide_passes_are_the_one_output_pass() {
        let (patch, _) = load(Path::new("patches/copying_scaled.ron")).expect("bundled patch");
        let prog = compile(&patch).expect("compiles");
        let mut rhs = Rhs::new(&prog);
        let reference = prog.reference();
        let all = prog.amplifiers();
        assert_eq!(all.len(), 48);
        #[cfg(target_arch = "x86_64")]
        assert_eq!(
            widths().len(),
            if std::arch::is_x86_feature_detected!("avx") {
                3
            } else {
                2
            }
        );
        // a fixed step (the constants) and a loose rtol (a wider skip):
        // both passes must read the run's skip, not the constant
        let cases = [
            (all, 0.0),
            (&all[..47], 0.0),
            (&all[..45], 0.0),
            (all, 1e-3),
        ];
        for ((amps, rtol), lanes) in cases
            .into_iter()
            .flat_map(|c| widths().into_iter().map(move |l| (c, l)))
        {
            let mut rng = Lcg(amps.len() as u64);
            let wave: Vec<(f64, f64, f64)> = amps
                .iter()
                .map(|_| {
                    let a = 1.3 * reference * rng.next();
                    (a, 5.0 + 100.0 * rng.next(), 6.0 * rng.next())
                })
                .collect();
            let (mut fast, mut slow) = (Overloads::new(amps, rtol), Overloads::new(amps, rtol));
            (fast.lanes, slow.lanes) = (lanes, Width::One);
            let (mut t, mut flagged, mut lit) = (0.0, 0, 0);
            let mut lamps = vec![false; amps.len()];
            let set = |rhs: &mut Rhs, t: f64, jump: f64| {
                for (&slot, &(a, w, ph)) in amps.iter().zip(&wave) {
                    rhs.ws.sig[slot as usize] = a * (w * t + ph).sin() + jump;
                }
            };
            set(&mut rhs, 0.0, 0.0);
            fast.restart(&rhs, 0.0);
            slow.restart(&rhs, 0.0);
            for k in 0..4000 {
                rhs.t = t;
                let tn = t + 1e-3 * (0.2 + rng.next());
                let jump = if k % 500 == 499 { 0.5 } else { 0.0 };
                set(&mut rhs, tn, jump);
                if k % 300 == 150 {
                    // a NaN now and then: the lanes left to `crest`
                    rhs.ws.sig[amps[k / 300 % amps.len()] as usize] = f64::NAN;
                }
                let f = fast.track(&rhs, tn);
                slow.flagged.clear();
                slow.track_any(&rhs, tn);
                assert_eq!(f, !slow.flagged.is_empty(), "step {k}");
                assert_eq!(fast.flagged, slow.flagged, "step {k}");
                flagged += fast.flagged.len();
                if jump != 0.0 {
                    fast.restart(&rhs, tn);
                    slow.restart(&rhs, tn);
                }
                // a point inside the step (a sample), and its lamps
                set(&mut rhs, 0.5 * (t + tn), jump);
                fast.look(&rhs, 0.5 * (t + tn));
                slow.look(&rhs, 0.5 * (t + tn));
                fast.lamps(&rhs, &mut lamps);
                for (&l, &slot) in lamps.iter().zip(amps) {
                    assert_eq!(l, overloaded(&rhs, slot), "step {k}");
                    lit += usize::from(l);
                }
                t = tn;
            }
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&fast.peak), bits(&slow.peak));
            assert_eq!(bits(&fast.peak_t), bits(&slow.peak_t));
            assert_eq!(bits(&fast.change), bits(&slow.change));
            assert_eq!(bits(&fast.over), bits(&slow.over));
            assert_eq!(fast.first, slow.first);
            // the comparison covered crests and overloads, not only the
            // common case (the wider skip passes over most crests: 27)
            let least = if rtol > 0.0 { 20 } else { 100 };
            assert!(flagged > least, "{flagged} crests flagged");
            assert!(fast.first.iter().any(Option::is_some));
            assert!(lit > 100, "{lit} lamps lit");
        }
    }
}
