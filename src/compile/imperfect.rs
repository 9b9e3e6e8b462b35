//! The imperfect machine, compiled: each amplifier's offset, each
//! integrator's drift and capacitor error, each multiplier's and function
//! generator's error, drawn once from the seed, and band-limited output
//! noise that is a smooth, pure function of (seed, element, time), so a run
//! is reproducible and the step loop draws nothing.
//!
//! The noise of an amplifier is a sum of [`NOISE_LINES`] sinusoids, their
//! frequencies spread over the band `(0, 1/(2·noise_interval))` and shared
//! by the whole machine, their phases the amplifier's own:
//!
//! `n(t) = σ·√(2/K) · Σₖ (cos φₖ · sin ωₖt + sin φₖ · cos ωₖt)`
//!
//! Each line has the power `σ²/K`, so the noise's mean square over a run is
//! σ² for every amplifier, whatever its phases. Unlike noise interpolated
//! between grid values, this is infinitely differentiable: the adaptive
//! stepper sees a smooth right-hand side and takes steps of the size the
//! problem needs (a piecewise-linear noise put a kink into every grid
//! interval, which the error estimate rejected step after step).
//!
//! The sum is *evaluated* by a quintic spline on knots `j·Δ`,
//! [`KNOTS_PER_INTERVAL`] to a noise interval: at each knot one control
//! point per amplifier, the sum of its lines each scaled by the spline's
//! gain `λₖ` so that the spline passes through the sum at every knot (the
//! `K` sines and cosines once for every amplifier, with the polynomial
//! [`sin_cos`], so the values do not depend on the platform's `libm`), and
//! at any time the B-spline's weights of the six control points about it,
//! six products per amplifier ([`Imperfect::fill_noise`]) where the sum
//! took 24. Control points are kept in a small ring in the evaluator's
//! workspace ([`Knots`]) and computed only when a pass reaches a new cell.
//! The spline is still a pure function of (seed, element, time), C⁴,
//! within 7·10⁻⁹ V of the line sum on the named machine (against its
//! 5·10⁻⁴ V rms), and its bounds are the lines' times
//! [`Imperfect::knot_factor`].

use crate::patch::Imperfections;

/// SplitMix64's output function (Steele, Lea & Flood, "Fast splittable
/// pseudorandom number generators", OOPSLA 2014): a bijective mix of 64 bits,
/// used here as a hash of (seed, stream, index).
#[inline]
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The hash of `(seed, stream, index)`.
#[inline]
fn hash(seed: u64, stream: u64, index: i64) -> u64 {
    mix(seed ^ mix(stream.wrapping_mul(0xD6E8_FEB8_6659_FD93) ^ mix(index as u64)))
}

/// A standard normal deviate determined by `(seed, stream, index)`:
/// Box–Muller on two 32-bit uniforms of one hash.
#[inline]
pub fn gaussian(seed: u64, stream: u64, index: i64) -> f64 {
    let h = hash(seed, stream, index);
    // uniforms in (0, 1]: never 0, so the logarithm is finite
    let u1 = ((h >> 32) as f64 + 1.0) / 4_294_967_296.0;
    let u2 = ((h & 0xFFFF_FFFF) as f64) / 4_294_967_296.0;
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A uniform deviate in [0, 1) determined by `(seed, stream, index)`.
#[inline]
pub fn uniform(seed: u64, stream: u64, index: i64) -> f64 {
    (hash(seed, stream, index) >> 11) as f64 / 9_007_199_254_740_992.0
}

/// Streams of the draws, kept apart so that adding one kind of
/// imperfection does not change another's values.
const OFFSET: u64 = 1;
const DRIFT: u64 = 2;
const MUL_GAIN: u64 = 3;
const MUL_BIAS: u64 = 4;
const NOISE_PHASE: u64 = 5;
const NOISE_FREQ: u64 = 6;
const CAPACITOR: u64 = 7;
const FN_GAIN: u64 = 8;
const FN_BIAS: u64 = 9;
const MUL_CURVE: u64 = 10;

/// Sinusoids per amplifier's noise (a multiple of 4 and of 3: the lanes
/// and the unrolled loop of [`Imperfect::fill_noise`]). Twelve lines make a noise whose
/// amplitude distribution is close to normal (the sum of 12 sinusoids of
/// random phase has a kurtosis of 3 − 1/8 against a normal's 3), at the
/// cost of 12 sines and cosines per pass for the whole machine.
pub const NOISE_LINES: usize = 12;
const _: () = assert!(NOISE_LINES % 4 == 0 && NOISE_LINES % 3 == 0);

/// The degree of the spline the noise is evaluated by: quintic, so the
/// noise is C⁴ and a pass costs `DEGREE + 1` products per amplifier. What
/// decides is how smooth the noise is, not how close to the line sum: the
/// eighth-order step control resolves every jump in a derivative the
/// right-hand side has. On the copying run on the named machine (seed 0;
/// the line sum itself: 25 292 steps, 2 rejected), a cubic Hermite
/// interpolant of the sum and its slope (C¹, within 3·10⁻⁸ V) took 33 943
/// steps (95 rejected) at 8 knots an interval, 25 541 at 16 and 25 283 at
/// 32, where its knots (two sums each) cost as much as the sum did; a cubic
/// spline (C²) 63 477 at 4 knots and 33 973 at 8; the quintic 25 802 at 2,
/// 25 355 at 3 and 25 296 (1 rejected) at 4.
pub const DEGREE: usize = 5;

/// Knots per noise interval: the spacing `Δ = noise_interval / 4` of the
/// spline's knots, `ωΔ ≤ π/4` on the band's top line (see [`DEGREE`] for
/// the choice).
pub const KNOTS_PER_INTERVAL: f64 = 4.0;

/// Knots kept in a workspace's ring: a cell needs `DEGREE + 1` control
/// points, a step of the named machine spans about two cells (2 ms
/// against Δ = 1.25 ms), and going back to a step's start (a rejection,
/// event location) must find them still there.
pub const RING: usize = 16;
const _: () = assert!(DEGREE % 2 == 1 && DEGREE < 8 && RING >= 2 * (DEGREE + 1));

/// Noisy slots per block of [`Imperfect::fill_noise`]'s sum: sixteen
/// accumulators, one per slot, that stay in four AVX registers (eight of
/// SSE2's) while the block's lines are added.
const BLOCK: usize = 16;

/// Amplifiers a vector of the spline's sum (an AVX register's doubles).
const LANES: usize = 4;
const _: () = assert!(BLOCK % LANES == 0);

/// The entries of one group of [`Knots::data`]: the ring, then its first
/// `DEGREE` entries again (a cell's control points never wrap).
const SPAN: usize = RING + DEGREE;

/// A 64-bit key of an element's id (FNV-1a, Fowler–Noll–Vo), so that an
/// amplifier's draws depend on its name, not on its position: adding or
/// removing another element changes nobody else's offset or noise.
pub fn key(id: &str) -> u64 {
    let mut h: u64 = 0xCBF2_9CE4_8422_2325;
    for b in id.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01B3);
    }
    h
}

/// π/2 in three parts (Cody & Waite): the first two have 33 significant
/// bits, so q·P1 and q·P2 are exact for |q| < 2²⁰ and nearly so beyond.
const P1: f64 = 1.570_796_326_734_125_614_166_259_765_625;
const P2: f64 = 6.077_100_506_303_966e-11;
const P3: f64 = 2.022_266_248_795_950_6e-21;

/// The Taylor coefficients of `sin r / r = 1 − r²/3! + r⁴/5! − …` in `r²`,
/// lowest first.
const SIN: [f64; 8] = [
    1.0,
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5040.0,
    1.0 / 362_880.0,
    -1.0 / 39_916_800.0,
    1.0 / 6_227_020_800.0,
    -1.0 / 1_307_674_368_000.0,
];

/// The Taylor coefficients of `cos r = 1 − r²/2! + r⁴/4! − …` in `r²`.
const COS: [f64; 9] = [
    1.0,
    -0.5,
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40_320.0,
    -1.0 / 3_628_800.0,
    1.0 / 479_001_600.0,
    -1.0 / 87_178_291_200.0,
    1.0 / 20_922_789_888_000.0,
];

/// `(sin x, cos x)` to about 1 ulp for |x| below 10⁹, by a Cody–Waite
/// reduction to |r| ≤ π/4 and the Taylor polynomials of degree 15 and 16
/// (their truncation error at π/4 is below 2·10⁻¹⁸), each by Horner's rule
/// from its highest coefficient. Deterministic on every platform (plain
/// additions and multiplications), and smooth: the quadrants join to
/// rounding, so the noise built from it has no kinks. [`sin_cos_avx`] is
/// the same arithmetic on four lanes.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    let q = (x * std::f64::consts::FRAC_2_PI).round();
    let r = ((x - q * P1) - q * P2) - q * P3;
    let r2 = r * r;
    let horner = |c: &[f64]| {
        let (&top, rest) = c.split_last().expect("coefficients");
        rest.iter().rev().fold(top, |p, &k| k + r2 * p)
    };
    let s = r * horner(&SIN);
    let c = horner(&COS);
    // the quadrant q mod 4 as two selects (negations are exact): 0 (s, c),
    // 1 (c, −s), 2 (−s, −c), 3 (−c, s); branch-free, so a loop of them
    // vectorises
    let (odd, high) = quadrant(q);
    let (s, c) = if odd { (c, -s) } else { (s, c) };
    if high {
        (-s, -c)
    } else {
        (s, c)
    }
}

/// Of the quadrant `q mod 4` (`q` an integer, |q| < 2⁵³): whether it is
/// odd and whether it is 2 or 3. In floating point (`q − 4⌊q/4⌋`, every
/// step exact), so that four lanes of it are four lanes of AVX, as
/// [`sin_cos_avx`] has it.
#[inline(always)]
fn quadrant(q: f64) -> (bool, bool) {
    let m = q - 4.0 * (q * 0.25).floor();
    (m == 1.0 || m == 3.0, m >= 2.0)
}

/// [`sin_cos`] on four lanes: the same operations in the same order, so
/// each lane is [`sin_cos`]'s value to the bit: `round` as [`round_avx`],
/// `q mod 4` as [`quadrant`], the selects as blends.
///
/// # Safety
/// The processor must have AVX.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn sin_cos_avx(
    x: std::arch::x86_64::__m256d,
) -> (std::arch::x86_64::__m256d, std::arch::x86_64::__m256d) {
    use std::arch::x86_64::*;
    let k = |v: f64| _mm256_set1_pd(v);
    let neg = k(-0.0);
    let q = round_avx(_mm256_mul_pd(x, k(std::f64::consts::FRAC_2_PI)));
    let r = _mm256_sub_pd(x, _mm256_mul_pd(q, k(P1)));
    let r = _mm256_sub_pd(r, _mm256_mul_pd(q, k(P2)));
    let r = _mm256_sub_pd(r, _mm256_mul_pd(q, k(P3)));
    let r2 = _mm256_mul_pd(r, r);
    let horner = |c: &[f64]| {
        let (&top, rest) = c.split_last().expect("coefficients");
        rest.iter()
            .rev()
            .fold(k(top), |p, &c| _mm256_add_pd(k(c), _mm256_mul_pd(r2, p)))
    };
    let s = _mm256_mul_pd(r, horner(&SIN));
    let c = horner(&COS);
    let m = _mm256_sub_pd(
        q,
        _mm256_mul_pd(k(4.0), _mm256_floor_pd(_mm256_mul_pd(q, k(0.25)))),
    );
    let odd = _mm256_or_pd(
        _mm256_cmp_pd::<_CMP_EQ_OQ>(m, k(1.0)),
        _mm256_cmp_pd::<_CMP_EQ_OQ>(m, k(3.0)),
    );
    let high = _mm256_cmp_pd::<_CMP_GE_OQ>(m, k(2.0));
    let (s, c) = (
        _mm256_blendv_pd(s, c, odd),
        _mm256_blendv_pd(c, _mm256_xor_pd(s, neg), odd),
    );
    (
        _mm256_blendv_pd(s, _mm256_xor_pd(s, neg), high),
        _mm256_blendv_pd(c, _mm256_xor_pd(c, neg), high),
    )
}

/// `f64::round` on four lanes, as LLVM lowers it for SSE4.1: add the
/// largest double below ½ with `y`'s sign, then truncate (half away from
/// zero; exact for every double, since the sum rounds up to the next
/// integer exactly when `y`'s fraction is at least ½).
///
/// # Safety
/// The processor must have AVX.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn round_avx(y: std::arch::x86_64::__m256d) -> std::arch::x86_64::__m256d {
    use std::arch::x86_64::*;
    let sign = _mm256_and_pd(y, _mm256_set1_pd(-0.0));
    let half = _mm256_or_pd(sign, _mm256_set1_pd(0.499_999_999_999_999_94));
    _mm256_round_pd::<{ _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC }>(_mm256_add_pd(y, half))
}

/// The coefficient a pot set to `setting` gives on the imperfect machine
/// `im`, its wiper loaded by `load` gain-1 inputs: the setting rounded to
/// the pot's resolution; then, unless the pots were set under load
/// (`pot_set`), pulled down by the load. A pot of resistance `R` whose wiper
/// sits at `k·R` from ground is a source of `k·V` behind `k(1 − k)·R`; into
/// a load `R_L` it gives `k·V / (1 + k(1 − k)·R/R_L)` (Thévenin; Pease,
/// "What's all this analog computing stuff, anyhow?", part 4, Electronic
/// Design 2003: a pot loaded by its own resistance needs "63 %" for half
/// gain, the formula's 0.618). Setting the pot under load, as the operator
/// does (EAI TR-20 Operator's Reference Manual, "Attenuators"), removes
/// that error: the dial is turned until the loaded wiper reads the setting.
pub fn pot_coefficient(im: &Imperfections, setting: f64, load: f64) -> f64 {
    let k = if im.pot_resolution > 0.0 {
        (setting / im.pot_resolution).round() * im.pot_resolution
    } else {
        setting
    };
    if im.pot_set {
        k
    } else {
        k / (1.0 + im.pot_loading * load * k * (1.0 - k))
    }
}

/// The compiled imperfections of one program.
#[derive(Debug, Clone, PartialEq)]
pub struct Imperfect {
    /// Output offset per slot (0 for passive elements), volts.
    pub offset: Vec<f64>,
    /// Drift per state, volts per computer second.
    pub drift: Vec<f64>,
    /// Per state: the integrator's gain, `1 + ε` with ε its capacitor's
    /// relative error (a capacitor `1 − ε` too small integrates `1/(1−ε)`
    /// too fast; to first order the same).
    pub gain: Vec<f64>,
    /// Per slot: the gain error of its function generator, `1 + g` (1 for
    /// every other slot); its offset is in `offset`.
    pub scale: Vec<f64>,
    /// Per slot: a multiplier's square-law coefficient `c`, an output error
    /// of `c·(x² + y²)/ref` (0 for every other slot).
    pub curve: Vec<f64>,
    /// RMS output noise, volts.
    pub noise: f64,
    /// The noise's band is `(0, 1/(2·noise_interval)]`, computer seconds.
    pub noise_interval: f64,
    /// Comparator hysteresis, volts.
    pub hysteresis: f64,
    /// A comparator's switching delay, computer seconds.
    pub comparator_delay: f64,
    /// The seed.
    pub seed: u64,
    /// Per slot, the key of its element's id.
    pub keys: Vec<u64>,
    /// The noise lines' angular frequencies (rad per computer second),
    /// shared by every amplifier.
    pub omega: [f64; NOISE_LINES],
    /// The slots whose outputs are noisy (the amplifiers), in order.
    pub noisy: Vec<u32>,
    /// Per noisy slot, its lines' coefficients `(of sin, of cos)`, volts:
    /// `NOISE_LINES` pairs for each entry of `noisy`.
    pub lines: Vec<(f64, f64)>,
    /// The knot spacing `Δ = noise_interval / KNOTS_PER_INTERVAL`, seconds.
    pub knot: f64,
    /// Per line, the spline's gain `λₖ = 1/B̂(ωₖΔ)` ([`spline_gain`]): the
    /// control points are the lines' sum with each line scaled by it.
    pub lambda: [f64; NOISE_LINES],
    /// The weights of a cell's `DEGREE + 1` control points as polynomials
    /// in the place `s` in the cell, lowest power first ([`bspline`]).
    weights: [[f64; DEGREE + 1]; DEGREE + 1],
    /// `weights` by power, the control points' coefficients of `sᶦ` in
    /// lanes (zeros past the last): Horner's rule on two AVX vectors.
    by_power: [[f64; 8]; DEGREE + 1],
    /// Per slot, the index of its entry in `noisy` (`u32::MAX`: none).
    noise_index: Vec<u32>,
    /// `lines` times `lambda`, laid out for the control points: per block
    /// of [`BLOCK`] entries of `noisy`, per line, the block's coefficients
    /// of the sine, then those of the cosine (zeros past the last entry).
    blocks: Vec<f64>,
}

/// The control points of a run's noise: a ring of [`RING`] knots, each
/// tagged by its index `j` on the grid, with every noisy amplifier's
/// control point there. Owned by the evaluator's workspace (the
/// [`Imperfect`] stays immutable and shared across threads); a control
/// point depends only on its knot, so a run is the same whichever ones it
/// had to compute again.
#[derive(Debug, Clone, PartialEq)]
pub struct Knots {
    /// Per entry, the knot's index (`i64::MIN`: empty).
    tag: [i64; RING],
    /// The control points by group of [`LANES`] entries of `noisy`: per
    /// group, [`SPAN`] entries of `LANES` values, the ring's `RING` then
    /// its first `DEGREE` again, so that a cell's `DEGREE + 1` control
    /// points are consecutive from one base (zeros past the last amplifier).
    data: Vec<f64>,
    /// One knot's control points as [`Imperfect::control_points`] makes
    /// them, by the index in `noisy`, before they go into `data`.
    fresh: Vec<f64>,
    /// The noisy slots rounded up to whole blocks.
    stride: usize,
    /// The cell of the last fill (`i64::MIN`: none) and where its first
    /// control point starts in each group of `data`: a cell's passes look
    /// them up once.
    cell: i64,
    base: usize,
}

impl Knots {
    /// An empty ring for a machine without noise.
    pub fn none() -> Self {
        Knots {
            tag: [i64::MIN; RING],
            data: Vec::new(),
            fresh: Vec::new(),
            stride: 0,
            cell: i64::MIN,
            base: 0,
        }
    }
}

/// The centred cardinal B-spline of degree [`DEGREE`] on a cell: the
/// weights of the control points `j − (DEGREE − 1)/2 … j + (DEGREE + 1)/2`
/// at `u = j + s`, as polynomials in `s` ∈ [0, 1) (lowest power first).
/// From the truncated powers, `β(x) = Σₖ (−1)ᵏ·C(p+1, k)·(x + (p+1)/2 −
/// k)₊ᵖ / p!` (de Boor, "A Practical Guide to Splines", ch. IX): every
/// coefficient before the division an integer below 2⁵³, so each weight's
/// coefficients are exact but for the one division by p!.
fn bspline() -> [[f64; DEGREE + 1]; DEGREE + 1] {
    let p = DEGREE as i64;
    let binom = |n: i64, k: i64| (0..k).fold(1i64, |c, i| c * (n - i) / (i + 1));
    let fact = (1..=p).product::<i64>() as f64;
    let mut w = [[0.0; DEGREE + 1]; DEGREE + 1];
    for (m, w) in w.iter_mut().enumerate() {
        // the weight of control point m is β(s + (p−1)/2 − m): its truncated
        // powers are (s + p − m − k)₊ᵖ, nonzero on [0, 1) where p − m − k ≥ 0
        for (i, w) in w.iter_mut().enumerate() {
            let mut c = 0i64;
            for k in 0..=(p - m as i64) {
                let n = p - m as i64 - k;
                let sign = if k % 2 == 0 { 1 } else { -1 };
                c += sign * binom(p + 1, k) * binom(p, i as i64) * n.pow((p - i as i64) as u32);
            }
            *w = c as f64 / fact;
        }
    }
    w
}

/// The spline's gain on a line of `θ = ωΔ` radians a knot: `1/B̂(θ)`, with
/// `B̂(θ) = Σₘ β(m)·cos mθ` the B-spline's symbol (its values at the
/// knots, `w[m][0]`). Control points `λ·f(jΔ)` of a sinusoid `f` make the
/// spline interpolate it at every knot: the spline of `e^{iωt}` at knot `l`
/// is `λ·e^{iωlΔ}·Σₘ β(m)e^{−imθ}` (Schoenberg's cardinal interpolation;
/// β is even).
fn spline_gain(weights: &[[f64; DEGREE + 1]; DEGREE + 1], theta: f64) -> f64 {
    let half = (DEGREE as i64 - 1) / 2;
    let symbol: f64 = weights
        .iter()
        .enumerate()
        .map(|(m, w)| w[0] * sin_cos((half - m as i64) as f64 * theta).1)
        .sum();
    1.0 / symbol
}

/// `lines` (`NOISE_LINES` pairs per noisy slot, `n` slots) in blocks, as
/// [`Imperfect`]'s `blocks`.
fn blocked(lines: &[(f64, f64)], n: usize) -> Vec<f64> {
    let row = 2 * BLOCK;
    let mut v = vec![0.0; n.div_ceil(BLOCK) * NOISE_LINES * row];
    for (j, coef) in lines.chunks_exact(NOISE_LINES).enumerate().take(n) {
        let (b, l) = (j / BLOCK, j % BLOCK);
        for (k, &(a, c)) in coef.iter().enumerate() {
            let base = (b * NOISE_LINES + k) * row;
            v[base + l] = a;
            v[base + BLOCK + l] = c;
        }
    }
    v
}

impl Imperfect {
    /// Draw the imperfections for the amplifier slots `amps`, given every
    /// slot's name, and for the integrators at slots `states`.
    pub fn draw(im: &Imperfections, names: &[String], amps: &[u32], states: &[u32]) -> Self {
        let keys: Vec<u64> = names.iter().map(|n| key(n)).collect();
        let mut offset = vec![0.0; names.len()];
        for &a in amps {
            offset[a as usize] = im.offset * gaussian(im.seed, OFFSET, keys[a as usize] as i64);
        }
        let drift = states
            .iter()
            .map(|&s| im.drift * gaussian(im.seed, DRIFT, keys[s as usize] as i64))
            .collect();
        let gain = states
            .iter()
            .map(|&s| {
                1.0 + im.capacitor_tolerance * gaussian(im.seed, CAPACITOR, keys[s as usize] as i64)
            })
            .collect();
        // the lines stratified over the band, one at a random place in the
        // middle half of each of K equal sub-bands: the spectrum is flat on
        // average, no line is slower than band/(4K) and no two are closer
        // than band/(2K), so a run of a few seconds averages every line and
        // every cross term
        let band = std::f64::consts::PI / im.noise_interval;
        let mut omega = [0.0; NOISE_LINES];
        for (k, w) in omega.iter_mut().enumerate() {
            let u = uniform(im.seed, NOISE_FREQ, k as i64);
            *w = band * (k as f64 + 0.25 + 0.5 * u) / NOISE_LINES as f64;
        }
        let amp = im.noise * (2.0 / NOISE_LINES as f64).sqrt();
        let mut noisy = Vec::new();
        let mut lines = Vec::new();
        let mut noise_index = vec![u32::MAX; names.len()];
        if im.noise > 0.0 {
            for &a in amps {
                noise_index[a as usize] = noisy.len() as u32;
                noisy.push(a);
                let stream = NOISE_PHASE ^ keys[a as usize];
                for k in 0..NOISE_LINES {
                    let phi = std::f64::consts::TAU * uniform(im.seed, stream, k as i64);
                    let (s, c) = sin_cos(phi);
                    lines.push((amp * c, amp * s));
                }
            }
        }
        let knot = im.noise_interval / KNOTS_PER_INTERVAL;
        let weights = bspline();
        let lambda = omega.map(|w| spline_gain(&weights, w * knot));
        let scaled: Vec<(f64, f64)> = lines
            .chunks_exact(NOISE_LINES)
            .flat_map(|coef| coef.iter().zip(lambda).map(|(&(a, b), l)| (l * a, l * b)))
            .collect();
        let blocks = blocked(&scaled, noisy.len());
        Imperfect {
            blocks,
            knot,
            lambda,
            weights,
            by_power: std::array::from_fn(|i| {
                std::array::from_fn(|m| weights.get(m).map_or(0.0, |w| w[i]))
            }),
            offset,
            drift,
            gain,
            scale: vec![1.0; names.len()],
            curve: vec![0.0; names.len()],
            noise: im.noise,
            noise_interval: im.noise_interval,
            hysteresis: im.hysteresis,
            comparator_delay: im.comparator_delay,
            seed: im.seed,
            keys,
            omega,
            noisy,
            lines,
            noise_index,
        }
    }

    /// A multiplier's static error for the element `id`: its relative gain
    /// error and its output offset (volts).
    pub fn multiplier(im: &Imperfections, id: &str, reference: f64) -> (f64, f64) {
        let k = key(id) as i64;
        let g = im.multiplier_error * gaussian(im.seed, MUL_GAIN, k);
        let b = im.multiplier_error * reference * gaussian(im.seed, MUL_BIAS, k);
        (g, b)
    }

    /// The coefficient `c` of a multiplier's nonlinearity, an output error
    /// of `c·(x² + y²)/ref` volts: a quarter-square multiplier forms
    /// `((x + y)² − (x − y)²)/(4·ref)`, and squaring networks whose gains
    /// differ by `±δ` leave `δ·(x² + y²)/(2·ref)` of the squares in the
    /// product, nothing at zero inputs and `δ·ref` at full scale.
    /// `multiplier_nonlinearity` is the rms of `c`.
    pub fn multiplier_curve(im: &Imperfections, id: &str) -> f64 {
        im.multiplier_nonlinearity * gaussian(im.seed, MUL_CURVE, key(id) as i64)
    }

    /// A function generator's static error for the element `id`: its
    /// relative gain error and its output offset (volts), each of rms
    /// `function_error` (× reference for the offset).
    pub fn function(im: &Imperfections, id: &str, reference: f64) -> (f64, f64) {
        let k = key(id) as i64;
        let g = im.function_error * gaussian(im.seed, FN_GAIN, k);
        let b = im.function_error * reference * gaussian(im.seed, FN_BIAS, k);
        (g, b)
    }

    /// An empty ring of control points for this machine's noise (a
    /// workspace's).
    pub fn knots(&self) -> Knots {
        let stride = self.noisy.len().div_ceil(BLOCK) * BLOCK;
        Knots {
            data: vec![0.0; SPAN * stride],
            fresh: vec![0.0; stride],
            stride,
            ..Knots::none()
        }
    }

    /// The cell of `t` on the knot grid, `j = ⌊t/Δ⌋`, and the place in it,
    /// `s = t/Δ − j` in [0, 1] (the subtraction exact for `t ≥ 0`; just
    /// below a knot below 0 it may round to 1, where the spline is the
    /// next cell's at 0). The floor by truncation, without a call to the
    /// library's `floor`.
    #[inline]
    fn cell(&self, t: f64) -> (i64, f64) {
        let u = t / self.knot;
        let j = u as i64;
        let j = if (j as f64) > u { j - 1 } else { j };
        (j, u - j as f64)
    }

    /// The first of the control points of cell `j`.
    #[inline]
    fn first(j: i64) -> i64 {
        j - (DEGREE as i64 - 1) / 2
    }

    /// The weights of a cell's control points at `s`, each by Horner's rule
    /// from its highest power.
    #[inline(always)]
    fn cell_weights(&self, s: f64) -> [f64; DEGREE + 1] {
        self.weights
            .map(|c| c.iter().rev().fold(0.0, |p, &k| k + s * p))
    }

    /// Each line's bound on the spline relative to the line's own: its gain
    /// `λₖ` (`lambda`). The spline of a line `ρ·sin ωt` is `Σⱼ cⱼ·β(t/Δ −
    /// j)` with `|cⱼ| ≤ λρ`; the B-spline is nonnegative and sums to 1, so
    /// the spline is at most `λρ`; its second derivative is the spline of
    /// degree `DEGREE − 2` of the control points' second differences over
    /// `Δ²` (de Boor, ch. X), at most `λρ·4 sin²(ωΔ/2)/Δ² ≤ λρω²`. The
    /// spline is linear in the lines, so the factor carries through every
    /// sum the bounds of [`line_bounds`] make. On the named machine's top
    /// line, `ωΔ ≈ π/4`: 17 % more.
    pub fn knot_factor(&self) -> [f64; NOISE_LINES] {
        self.lambda
    }

    /// Every noisy slot's noise at time `t` into `out` (indexed by slot;
    /// other slots are left alone): the spline of degree [`DEGREE`] through
    /// the control points of `t`'s cell, taken from the ring `knots` or
    /// computed into it ([`Imperfect::knots`]; a new one costs one sine and
    /// cosine per line for the whole machine and `2·NOISE_LINES` products
    /// per amplifier, in AVX when the processor has it), then `DEGREE + 1`
    /// products per amplifier. The control points are line sums added in
    /// line order and the spline one fixed sum, with plain multiplications
    /// and additions (no fused multiply-add), so the value is
    /// [`Imperfect::noise_at`]'s to the bit on every processor, whichever
    /// control points the ring held.
    ///
    /// # Panics
    /// If `out` is shorter than the program's slots, or `knots` is not this
    /// machine's ring.
    #[inline]
    pub fn fill_noise(&self, t: f64, knots: &mut Knots, out: &mut [f64]) {
        self.fill_noise_on(t, knots, out, true);
    }

    /// [`Imperfect::fill_noise`], in AVX if `avx` and the processor has it,
    /// else portably.
    #[inline(always)]
    fn fill_noise_on(&self, t: f64, knots: &mut Knots, out: &mut [f64], avx: bool) {
        if self.noisy.is_empty() {
            return;
        }
        // every noisy slot is below `noise_index.len()` (`draw` indexed it)
        assert!(
            out.len() >= self.noise_index.len(),
            "a noise buffer too short"
        );
        let n = knots.stride;
        assert!(
            n * 2 * NOISE_LINES == self.blocks.len()
                && knots.data.len() == SPAN * n
                && knots.fresh.len() == n,
            "a ring of control points of another machine"
        );
        let avx = avx && has_avx();
        let (j, s) = self.cell(t);
        if knots.cell != j {
            self.cell_entries(j, knots, avx);
        }
        let base = knots.base;
        #[cfg(target_arch = "x86_64")]
        if avx {
            // SAFETY: the processor has AVX (`has_avx`), `base` is below
            // `RING·LANES`, so a cell's entries end within each group of
            // `SPAN·LANES` values, `data` holds `n/LANES` groups, `n` covers
            // `noisy` in whole blocks, and `out` covers every noisy slot
            // (asserted above)
            unsafe { self.spline_avx(s, base, &knots.data, out) };
            return;
        }
        let w = self.cell_weights(s);
        for (i, &slot) in self.noisy.iter().enumerate() {
            let at = (i / LANES) * SPAN * LANES + base + i % LANES;
            out[slot as usize] = spline(&w, |m| knots.data[at + m * LANES]);
        }
    }

    /// Cell `j`'s control points into the ring where they are not there
    /// already, and where they start (`knots.base`).
    #[inline(never)]
    fn cell_entries(&self, j: i64, knots: &mut Knots, avx: bool) {
        let first = Self::first(j);
        let e = first.rem_euclid(RING as i64) as usize;
        for m in 0..=DEGREE {
            let (k, e) = (first + m as i64, (e + m) % RING);
            if knots.tag[e] != k {
                self.control_points(k, &mut knots.fresh, avx);
                for (g, group) in knots.data.chunks_exact_mut(SPAN * LANES).enumerate() {
                    let fresh = &knots.fresh[g * LANES..(g + 1) * LANES];
                    group[e * LANES..(e + 1) * LANES].copy_from_slice(fresh);
                    if e < DEGREE {
                        let e = e + RING;
                        group[e * LANES..(e + 1) * LANES].copy_from_slice(fresh);
                    }
                }
                knots.tag[e] = k;
            }
        }
        knots.cell = j;
        knots.base = e * LANES;
    }

    /// The spline's sum in AVX at `s`: the weights by Horner's rule in two
    /// vectors (each lane as [`Imperfect::cell_weights`] has it), then four
    /// amplifiers a vector, each lane as [`spline`] adds it, the control
    /// points `LANES` values apart from one pointer per group.
    ///
    /// # Safety
    /// The processor must have AVX; `data` must hold a group of
    /// `SPAN·LANES` values for every `LANES` noisy slots, `base + (DEGREE +
    /// 1)·LANES` at most a group's length, and `out` must cover every noisy
    /// slot.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn spline_avx(&self, s: f64, base: usize, data: &[f64], out: &mut [f64]) {
        use std::arch::x86_64::*;
        let sv = _mm256_set1_pd(s);
        let (mut lo, mut hi) = (_mm256_setzero_pd(), _mm256_setzero_pd());
        for c in self.by_power.iter().rev() {
            // as `cell_weights`: k + s·p
            lo = _mm256_add_pd(_mm256_loadu_pd(c.as_ptr()), _mm256_mul_pd(sv, lo));
            hi = _mm256_add_pd(_mm256_loadu_pd(c.as_ptr().add(4)), _mm256_mul_pd(sv, hi));
        }
        let mut ws = [0.0; 8];
        _mm256_storeu_pd(ws.as_mut_ptr(), lo);
        _mm256_storeu_pd(ws.as_mut_ptr().add(4), hi);
        let w: [__m256d; DEGREE + 1] = std::array::from_fn(|m| _mm256_broadcast_sd(&ws[m]));
        let o = out.as_mut_ptr();
        let sum = |q: usize| {
            let p = data.as_ptr().add(q * SPAN * LANES + base);
            let mut acc = _mm256_mul_pd(w[0], _mm256_loadu_pd(p));
            for (m, w) in w.iter().enumerate().skip(1) {
                let c = _mm256_loadu_pd(p.add(m * LANES));
                acc = _mm256_add_pd(acc, _mm256_mul_pd(*w, c));
            }
            acc
        };
        let four = self.noisy.chunks_exact(LANES);
        let rest = four.remainder();
        let q = self.noisy.len() / LANES;
        for (q, four) in four.enumerate() {
            let acc = sum(q);
            let (lo, hi) = (_mm256_castpd256_pd128(acc), _mm256_extractf128_pd::<1>(acc));
            _mm_storel_pd(o.add(four[0] as usize), lo);
            _mm_storeh_pd(o.add(four[1] as usize), lo);
            _mm_storel_pd(o.add(four[2] as usize), hi);
            _mm_storeh_pd(o.add(four[3] as usize), hi);
        }
        if !rest.is_empty() {
            let mut v = [0.0; LANES];
            _mm256_storeu_pd(v.as_mut_ptr(), sum(q));
            for (&slot, v) in rest.iter().zip(v) {
                *o.add(slot as usize) = v;
            }
        }
    }

    /// Knot `j`'s control points into `c` (by the index in `noisy`; `c`
    /// the noisy slots rounded up to whole blocks).
    #[inline(never)]
    fn control_points(&self, j: i64, c: &mut [f64], avx: bool) {
        let t = self.knot_time(j);
        #[cfg(target_arch = "x86_64")]
        if avx {
            assert_eq!(c.len() * 2 * NOISE_LINES, self.blocks.len());
            // SAFETY: the processor has AVX (the caller's `has_avx`), and
            // `c` covers every block (asserted above)
            unsafe { self.control_points_avx(t, c) };
            return;
        }
        let _ = avx;
        let basis = self.basis(t);
        for (q, c) in c.iter_mut().enumerate().take(self.noisy.len()) {
            *c = self.control_point(q, &basis);
        }
    }

    /// [`Imperfect::control_points`] in AVX: the sines and cosines four
    /// lines at a time, four accumulators of four lanes per block, the
    /// lines' sines and cosines broadcast from memory, the coefficients
    /// read from memory by the multiplications.
    ///
    /// # Safety
    /// The processor must have AVX, and `c` must cover every block.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn control_points_avx(&self, t: f64, c: &mut [f64]) {
        use std::arch::x86_64::*;
        const VECS: usize = BLOCK / LANES;
        let (mut sin, mut cos) = ([0.0; NOISE_LINES], [0.0; NOISE_LINES]);
        let tv = _mm256_set1_pd(t);
        for j in (0..NOISE_LINES).step_by(LANES) {
            let w = _mm256_loadu_pd(self.omega.as_ptr().add(j));
            let (s, c) = sin_cos_avx(_mm256_mul_pd(w, tv));
            _mm256_storeu_pd(sin.as_mut_ptr().add(j), s);
            _mm256_storeu_pd(cos.as_mut_ptr().add(j), c);
        }
        let row = 2 * BLOCK;
        for (b, coef) in self.blocks.chunks_exact(NOISE_LINES * row).enumerate() {
            let mut acc = [_mm256_setzero_pd(); VECS];
            let mut line = |k: usize| {
                let s = _mm256_broadcast_sd(&sin[k]);
                let c = _mm256_broadcast_sd(&cos[k]);
                let line = &coef[k * row..(k + 1) * row];
                for (v, acc) in acc.iter_mut().enumerate() {
                    // as `line_sum`: acc + (a·sin + b·cos)
                    let a = _mm256_loadu_pd(line.as_ptr().add(v * LANES));
                    let b = _mm256_loadu_pd(line.as_ptr().add(BLOCK + v * LANES));
                    let p = _mm256_add_pd(_mm256_mul_pd(a, s), _mm256_mul_pd(b, c));
                    *acc = _mm256_add_pd(*acc, p);
                }
            };
            // three lines a pass: the loop's count and jump on a quarter of
            // them (in line order, as every line is)
            for k in (0..NOISE_LINES).step_by(3) {
                line(k);
                line(k + 1);
                line(k + 2);
            }
            // SAFETY (the stores): the caller's `c` covers every block
            for (v, acc) in acc.iter().enumerate() {
                _mm256_storeu_pd(c.as_mut_ptr().add(b * BLOCK + v * LANES), *acc);
            }
        }
    }

    /// The control point of the `q`-th noisy slot at the knot whose lines'
    /// sines and cosines are `basis`: the line sum of its lines times
    /// `lambda`, read from `blocks`.
    #[inline]
    fn control_point(&self, q: usize, basis: &[(f64, f64); NOISE_LINES]) -> f64 {
        let row = 2 * BLOCK;
        let (b, l) = (q / BLOCK, q % BLOCK);
        let block = &self.blocks[b * NOISE_LINES * row..(b + 1) * NOISE_LINES * row];
        block
            .chunks_exact(row)
            .zip(basis)
            .fold(0.0, |acc, (line, &(s, c))| {
                acc + (line[l] * s + line[BLOCK + l] * c)
            })
    }

    /// The noise on `slot`'s output at time `t` (0 for a slot without
    /// noise): the value [`Imperfect::fill_noise`] gives, to the bit (its
    /// control points computed afresh, by the same sums in the same order).
    pub fn noise_at(&self, slot: u32, t: f64) -> f64 {
        let (_, s) = self.cell(t);
        self.spline_at(slot, t, &self.cell_weights(s))
    }

    /// The noise's time derivative on `slot` at `t` (volts per second):
    /// the spline's, the noise [`Imperfect::fill_noise`] gives.
    pub fn noise_rate(&self, slot: u32, t: f64) -> f64 {
        let (_, s) = self.cell(t);
        self.spline_at(slot, t, &self.rate_weights(s, 1)) / self.knot
    }

    /// The `order`-th derivatives in `s` of a cell's weights at `s`.
    fn rate_weights(&self, s: f64, order: usize) -> [f64; DEGREE + 1] {
        self.weights.map(|c| {
            (order..=DEGREE).rev().fold(0.0, |p, i| {
                let falling = (i + 1 - order..=i).product::<usize>() as f64;
                falling * c[i] + s * p
            })
        })
    }

    /// `slot`'s control points about `t` summed with the weights `w`.
    fn spline_at(&self, slot: u32, t: f64, w: &[f64; DEGREE + 1]) -> f64 {
        let Some(q) = self
            .noise_index
            .get(slot as usize)
            .filter(|&&q| q != u32::MAX)
        else {
            return 0.0;
        };
        let (j, _) = self.cell(t);
        let c: [f64; DEGREE + 1] = std::array::from_fn(|m| {
            let basis = self.basis(self.knot_time(Self::first(j) + m as i64));
            self.control_point(*q as usize, &basis)
        });
        spline(w, |m| c[m])
    }

    /// The exact sum of `slot`'s lines at `t`, the function the spline
    /// follows (0 for a slot without noise).
    pub fn line_sum_at(&self, slot: u32, t: f64) -> f64 {
        self.lines_of(slot)
            .map_or(0.0, |coef| line_sum(coef, &self.basis(t)))
    }

    /// The time of knot `j`, `j·Δ`.
    #[inline]
    fn knot_time(&self, j: i64) -> f64 {
        j as f64 * self.knot
    }

    /// The sines and cosines of every line at `t`.
    #[inline]
    fn basis(&self, t: f64) -> [(f64, f64); NOISE_LINES] {
        self.omega.map(|w| sin_cos(w * t))
    }

    /// `slot`'s lines' coefficients, if its output is noisy.
    fn lines_of(&self, slot: u32) -> Option<&[(f64, f64)]> {
        let &i = self.noise_index.get(slot as usize)?;
        let i = (i != u32::MAX).then_some(i as usize * NOISE_LINES)?;
        Some(&self.lines[i..i + NOISE_LINES])
    }

    /// Whether `slot`'s output is noisy (an amplifier's, noise on).
    pub fn is_noisy(&self, slot: u32) -> bool {
        self.lines_of(slot).is_some()
    }

    /// The amplitude of each of a noisy output's lines, `σ·√(2/K)` volts.
    pub fn line_amplitude(&self) -> f64 {
        self.noise * (2.0 / NOISE_LINES as f64).sqrt()
    }
}

/// Whether the processor has AVX (never, off x86-64).
#[inline]
fn has_avx() -> bool {
    #[cfg(target_arch = "x86_64")]
    return std::arch::is_x86_feature_detected!("avx");
    #[cfg(not(target_arch = "x86_64"))]
    false
}

/// The spline's value from a cell's weights and its control points `c(m)`:
/// `Σₘ wₘ·c(m)`, added in order.
#[inline(always)]
fn spline(w: &[f64; DEGREE + 1], c: impl Fn(usize) -> f64) -> f64 {
    (1..=DEGREE).fold(w[0] * c(0), |acc, m| acc + w[m] * c(m))
}

/// `Σₖ aₖ·sin ωₖt + bₖ·cos ωₖt` from the lines' coefficients and sines and
/// cosines, added in line order.
#[inline(always)]
fn line_sum(coef: &[(f64, f64)], basis: &[(f64, f64); NOISE_LINES]) -> f64 {
    coef.iter()
        .zip(basis)
        .fold(0.0, |acc, (&(a, b), &(s, c))| acc + (a * s + b * c))
}

/// The bound on each noise line of the sum over `terms`, `Σ |gain|·ρ`,
/// from the slots' bounds `rho` ([`line_bounds`]).
pub fn terms_bound(
    prog: &super::Program,
    rho: &[[f64; NOISE_LINES]],
    terms: super::program::TableRange,
) -> [f64; NOISE_LINES] {
    let mut v = [0.0; NOISE_LINES];
    for t in prog.terms(terms) {
        for (v, r) in v.iter_mut().zip(&rho[t.slot as usize]) {
            *v += t.gain.abs() * r;
        }
    }
    v
}

/// Per slot, per noise line, a bound on the amplitude of that line in the
/// slot's noise: its amplifier's own line (times [`Imperfect::knot_factor`],
/// the bound on the line's spline) plus what reaches it from noisy
/// amplifiers upstream. Every amplifier's noise is a sum of the same
/// lines, so through the linear elements the noise on any slot is such a
/// sum too, each line's amplitude at most `Σ |gain| ·` its inputs' (the
/// triangle inequality; the phases could line up). A summer, an inverter
/// and a pot pass `Σ |gain|·ρ` of their inputs; a relay's contact the
/// larger of its two signals' (sliding, a mix of them); an integrator
/// `(1 + ε)·Σ |gain|·ρₖ/ωₖ` of its input's line `k` (the integral of
/// `ρ·sin ωt` is `ρ/ω` in amplitude) of the noise its inputs see along
/// algebraic paths. Noise integrated twice (an integrator behind an
/// integrator, or around a loop of them) is not counted: its lines are
/// `ρ/ω²` and smaller, and what comes round a loop is the loop's own
/// response, the smooth motion the step control resolves as on the ideal
/// machine (followed as lines, a loop gaining `≥ ωₖ` makes the bound grow
/// without end though the loop is stable). Multipliers, dividers,
/// function generators, limiters and the other switches pass only their
/// own amplifier's noise: their inputs' noise is scaled by a signal the
/// bound does not know (`docs/executor.md`).
pub fn line_bounds(prog: &super::Program, im: &Imperfect) -> Vec<[f64; NOISE_LINES]> {
    use super::program::{Op, SwitchKind};
    // an amplifier's own lines, as interpolated on the knots
    let factor = im.knot_factor();
    let own = |slot: u32| {
        let a = if im.is_noisy(slot) {
            im.line_amplitude()
        } else {
            0.0
        };
        factor.map(|f| a * f)
    };
    let n = prog.names().len();
    let mut rho: Vec<[f64; NOISE_LINES]> = (0..n as u32).map(own).collect();
    let through = |rho: &[[f64; NOISE_LINES]], terms| terms_bound(prog, rho, terms);
    // the algebraic noise first (the integrators' outputs their own), then
    // once more with the integrators' integral of it
    for pass in 0..2 {
        for (i, integ) in prog.integrators().iter().enumerate().filter(|_| pass == 1) {
            let input = through(&rho, integ.terms);
            let g = im.gain.get(i).map_or(1.0, |g| g.abs());
            let mut v = own(integ.out);
            for ((v, x), w) in v.iter_mut().zip(input).zip(&im.omega) {
                *v += g * x / w;
            }
            rho[integ.out as usize] = v;
        }
        for op in prog.ops() {
            let (out, passed) = match *op {
                Op::Sum { out, terms } => (out, through(&rho, terms)),
                Op::Scale { out, input, k } => (out, rho[input as usize].map(|r| k.abs() * r)),
                Op::Switched { out, switch } => match prog.switches()[switch as usize].kind {
                    SwitchKind::Comparator { hi, lo, .. } => {
                        let (h, l) = (rho[hi as usize], rho[lo as usize]);
                        (out, std::array::from_fn(|k| h[k].max(l[k])))
                    }
                    _ => continue,
                },
                _ => continue,
            };
            let s = im.scale.get(out as usize).map_or(1.0, |s| s.abs());
            let mut v = own(out);
            for (v, p) in v.iter_mut().zip(passed) {
                *v += s * p;
            }
            rho[out as usize] = v;
        }
    }
    rho
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaussian_has_unit_variance_and_zero_mean() {
        let n = 200_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for i in 0..n {
            let g = gaussian(42, 7, i);
            s += g;
            s2 += g * g;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        // standard errors: 1/√n = 0.0022 for the mean, √(2/n) = 0.0032 for
        // the variance; five of them
        assert!(mean.abs() < 0.011, "{mean}");
        assert!((var - 1.0).abs() < 0.016, "{var}");
    }

    #[test]
    fn sin_cos_matches_the_library_and_joins_its_quadrants() {
        // the library's sin and cos (correctly rounded or nearly) as the
        // reference: within a few ulps up to 10⁶ rad, the arguments a run
        // of 10⁵ computer seconds at 1.6 kHz produces
        let mut worst = 0.0f64;
        for i in 0..200_000 {
            let x = (i as f64 - 100_000.0) * 10.000_000_7;
            let (s, c) = sin_cos(x);
            worst = worst.max((s - x.sin()).abs()).max((c - x.cos()).abs());
        }
        assert!(worst < 1e-15, "{worst:e}");
        // at a quadrant boundary the two polynomials give the same value
        let q = std::f64::consts::FRAC_PI_4;
        let (a, b) = (sin_cos(q * (1.0 - 1e-15)), sin_cos(q * (1.0 + 1e-15)));
        // (the arguments differ by 1.6e-15: the values by as much, plus an ulp)
        assert!((a.0 - b.0).abs() < 4e-15 && (a.1 - b.1).abs() < 4e-15);
    }

    #[cfg(target_arch = "x86_64")]
    #[test]
    fn the_four_lane_sin_cos_is_the_scalar_one_to_the_bit() {
        use std::arch::x86_64::*;
        if !std::arch::is_x86_feature_detected!("avx") {
            return;
        }
        let lanes = |f: unsafe fn(__m256d) -> __m256d, x: [f64; 4]| {
            let mut y = [0.0; 4];
            // SAFETY: the processor has AVX (checked above)
            unsafe { _mm256_storeu_pd(y.as_mut_ptr(), f(_mm256_loadu_pd(x.as_ptr()))) };
            y
        };
        // the rounding: halves of both signs (where truncation and the
        // other roundings part), the doubles beside them, 2⁵¹…2⁵³ (where
        // the fraction has one bit or none), zeros, infinities
        let mut ys = vec![0.0, -0.0, f64::INFINITY, f64::NEG_INFINITY, 2f64.powi(60)];
        for k in -2000..2000 {
            let h = k as f64 + 0.5;
            ys.extend([h, h.next_up(), h.next_down(), k as f64]);
        }
        for e in 50..54 {
            let b = 2f64.powi(e);
            ys.extend([b + 0.5, b + 1.5, -(b + 0.5), b.next_down(), b + 1.0]);
        }
        for y in ys.chunks(4).filter(|c| c.len() == 4) {
            let y = [y[0], y[1], y[2], y[3]];
            let r = lanes(|v| unsafe { round_avx(v) }, y);
            for (a, b) in y.iter().zip(r) {
                assert_eq!(a.round().to_bits(), b.to_bits(), "round({a:e})");
            }
        }
        // the sines and cosines: across quadrants, both signs, out to the
        // 10⁸ rad a long run reaches, and at multiples of π/4
        let mut xs: Vec<f64> = (0..40_000)
            .map(|i| (i as f64 - 20_000.0) * 2_513.274_123_1 + 0.37 * (i % 7) as f64)
            .collect();
        xs.extend((-400..400).map(|i| i as f64 * std::f64::consts::FRAC_PI_4));
        for x in xs.chunks_exact(4) {
            let x = [x[0], x[1], x[2], x[3]];
            let s = lanes(|v| unsafe { sin_cos_avx(v).0 }, x);
            let c = lanes(|v| unsafe { sin_cos_avx(v).1 }, x);
            for i in 0..4 {
                let (ss, cc) = sin_cos(x[i]);
                assert_eq!(ss.to_bits(), s[i].to_bits(), "sin({:e})", x[i]);
                assert_eq!(cc.to_bits(), c[i].to_bits(), "cos({:e})", x[i]);
            }
        }
    }

    #[test]
    fn draws_are_reproducible_and_seed_dependent() {
        assert_eq!(gaussian(1, 2, 3).to_bits(), gaussian(1, 2, 3).to_bits());
        assert_ne!(gaussian(1, 2, 3), gaussian(2, 2, 3));
        assert_ne!(gaussian(1, 2, 3), gaussian(1, 3, 3));
        let im = Imperfections::eai680(9);
        let names: Vec<String> = ["+REF", "-REF", "A", "P", "B"].map(String::from).to_vec();
        let a = Imperfect::draw(&im, &names, &[2, 4], &[2]);
        assert_eq!(a, Imperfect::draw(&im, &names, &[2, 4], &[2]));
        assert_eq!(a.offset[3], 0.0, "passive slots have no offset");
        assert!(a.offset[2] != 0.0 && a.offset[4] != 0.0);
        // draws follow the name, not the position
        let moved: Vec<String> = ["+REF", "-REF", "X", "B", "A"].map(String::from).to_vec();
        let b = Imperfect::draw(&im, &moved, &[4, 3], &[4]);
        assert_eq!(a.offset[2], b.offset[4]);
        assert_eq!(a.offset[4], b.offset[3]);
        assert_eq!(a.drift[0], b.drift[0]);
        assert_eq!(a.gain[0], b.gain[0]);
        for t in [0.0, 0.37, 12.5] {
            assert_eq!(a.noise_at(2, t), b.noise_at(4, t));
            assert_eq!(a.noise_at(4, t), b.noise_at(3, t));
        }
        assert_eq!(a.noise_at(3, 1.0), 0.0, "passive slots have no noise");
    }

    #[test]
    fn the_blocked_noise_is_each_amplifiers_spline_to_the_bit() {
        // 37 amplifiers: two full blocks and a part one; passive slots between
        let names: Vec<String> = (0..82).map(|i| format!("E{i}")).collect();
        let amps: Vec<u32> = (2..82).filter(|i| i % 2 == 0).take(37).collect();
        let p = Imperfect::draw(&Imperfections::eai680(4), &names, &amps, &[]);
        let (mut out, mut plain) = (vec![f64::NAN; 82], vec![f64::NAN; 82]);
        let (mut ring, mut plain_ring) = (p.knots(), p.knots());
        // times as a run visits them: forward in stages, back to a step's
        // start (a rejection, event location), and jumps past the ring's
        // knots (a new run's start, a reset), before zero too
        let times = (0..500).map(|j| {
            let t = j as f64 * 0.000_237 - 0.01;
            match j % 7 {
                3 => t - 0.002,
                5 => t + 0.031 * (j % 3) as f64,
                _ => t,
            }
        });
        for t in times {
            p.fill_noise(t, &mut ring, &mut out);
            // the portable knots, whatever `fill_noise` chose
            p.fill_noise_on(t, &mut plain_ring, &mut plain, false);
            for slot in 0..82u32 {
                let o = out[slot as usize];
                if amps.contains(&slot) {
                    assert_eq!(
                        o.to_bits(),
                        p.noise_at(slot, t).to_bits(),
                        "slot {slot}, t {t}"
                    );
                    assert_eq!(o.to_bits(), plain[slot as usize].to_bits());
                    assert!(o != 0.0);
                } else {
                    assert!(o.is_nan(), "a passive slot is left alone");
                }
            }
        }
    }

    /// The spline's error on a line of `θ = ωΔ` radians a knot, in its
    /// `power`-th derivative, relative to `ρ·(1/Δ)^power` of the line:
    /// by Poisson's summation the spline of `e^{iθu}` (`u = t/Δ`) is
    /// `λ·Σₘ β̂(θ + 2πm)·e^{i(θ+2πm)u}`, `β̂(ξ) = (sin(ξ/2)/(ξ/2))^(p+1)` the
    /// B-spline's Fourier transform, so it is the line times `g = λβ̂(θ)`
    /// plus aliases at `θ + 2πm`, and its error is at most
    /// `|1 − g|·θ^power + λ·Σ_{m≠0} β̂(θ + 2πm)·|θ + 2πm|^power` (the
    /// aliases' phases lined up; 200 aliases, the rest below 10⁻¹⁶ of it).
    fn spline_error(theta: f64, power: i32) -> f64 {
        let lambda = spline_gain(&bspline(), theta);
        let hat = |x: f64| ((0.5 * x).sin() / (0.5 * x)).powi(DEGREE as i32 + 1);
        let aliases: f64 = (1..=100)
            .flat_map(|m| [m as f64, -m as f64])
            .map(|m| {
                let x = theta + std::f64::consts::TAU * m;
                hat(x) * x.abs().powi(power)
            })
            .sum();
        (1.0 - lambda * hat(theta)).abs() * theta.powi(power) + lambda * aliases
    }

    #[test]
    fn the_spline_noise_is_within_its_alias_bound_of_the_line_sum() {
        // on the named machine (Δ = 1.25 ms, lines of a = 2.04e-4 V to
        // 628 rad/s, ωΔ ≤ π/4) the bound Σₖ a·E(ωₖΔ) of `spline_error`: the
        // top line's error is about 2·(θ/(2π − θ))⁶ ≈ 1.7e-5 of it at
        // θ = π/4, the bound over the lines 6.6e-9 V against the 5e-4 V
        // rms; measured 6.2e-9 V (in 2 s of three amplifiers the top lines'
        // aliases come near lining up): the spline's error, not a rounding
        // (1e-19 V), and the grid the one the bound is for
        let im = Imperfections::eai680(0);
        let names: Vec<String> = ["+REF", "-REF", "A", "B", "C"].map(String::from).to_vec();
        let p = Imperfect::draw(&im, &names, &[2, 3, 4], &[]);
        let a = p.line_amplitude();
        let bound: f64 = p
            .omega
            .iter()
            .map(|w| a * spline_error(w * p.knot, 0))
            .sum();
        let mut worst = 0.0f64;
        for j in 0..200_000 {
            let t = j as f64 * 1.01e-5;
            for slot in 2..5 {
                worst = worst.max((p.noise_at(slot, t) - p.line_sum_at(slot, t)).abs());
            }
        }
        assert!(
            worst <= bound && worst > bound / 2.0,
            "{worst:e} vs {bound:e}"
        );
    }

    #[test]
    fn a_lines_spline_stays_within_the_knot_factor() {
        // one line sin(θu + φ) (u = t/Δ, θ = ωΔ), its control points
        // λ·sin(θj + φ): sampled over the phase and the cell, the spline S
        // and S'' stay within λ of the line's 1 and θ²
        // (`Imperfect::knot_factor`); and it interpolates the line at the
        // knots
        let names: Vec<String> = ["+REF", "-REF", "A"].map(String::from).to_vec();
        let p = Imperfect::draw(&Imperfections::eai680(0), &names, &[2], &[]);
        for theta in [0.05, 0.3, std::f64::consts::FRAC_PI_4, 1.5] {
            let lambda = spline_gain(&p.weights, theta);
            let (mut top, mut top2) = (0.0f64, 0.0f64);
            for k in 0..360 {
                let phi = k as f64 * std::f64::consts::TAU / 360.0;
                let c = |m: usize| {
                    lambda * (theta * (Imperfect::first(0) + m as i64) as f64 + phi).sin()
                };
                let at0 = spline(&p.cell_weights(0.0), c);
                assert!((at0 - phi.sin()).abs() < 1e-14, "θ {theta}: {at0}");
                for i in 0..=200 {
                    let s = i as f64 / 200.0;
                    top = top.max(spline(&p.cell_weights(s), c).abs());
                    let s2 = spline(&p.rate_weights(s, 2), c) / (theta * theta);
                    top2 = top2.max(s2.abs());
                }
            }
            let close = lambda * (1.0 + 1e-13);
            assert!(
                top <= close && top2 <= close,
                "θ {theta}: {top}, {top2} vs {lambda}"
            );
            assert!(lambda > 1.0 && top > 1.0 - 1e-9, "θ {theta}: {top}");
        }
        // the machine's factor is this gain at Δ = noise_interval/4
        for (f, w) in p.knot_factor().iter().zip(p.omega) {
            let theta = w * p.noise_interval / KNOTS_PER_INTERVAL;
            assert_eq!(*f, spline_gain(&p.weights, theta));
            assert!(theta <= std::f64::consts::FRAC_PI_4 && *f < 1.17);
        }
    }

    #[test]
    fn the_noise_rate_is_the_splines_and_near_the_lines() {
        // the spline's derivative: a central difference of the noise (h far
        // inside a cell, the spline a quintic there) is off by h²/6·|S'''|,
        // |S'''| ≤ Σₖ λₖ·a·ωₖ³ (third differences, as S'' in
        // `Imperfect::knot_factor`), and the rounding (1e-19 V over 2.5e-6 s);
        // the lines' derivative within Σₖ a·E₁(ωₖΔ)/Δ (`spline_error`)
        let names: Vec<String> = ["+REF", "-REF", "A"].map(String::from).to_vec();
        let p = Imperfect::draw(&Imperfections::eai680(5), &names, &[2], &[]);
        let a = p.line_amplitude();
        let third: f64 = p
            .omega
            .iter()
            .zip(p.lambda)
            .map(|(w, l)| l * a * w.powi(3))
            .sum();
        let bound: f64 = p
            .omega
            .iter()
            .map(|w| a * spline_error(w * p.knot, 1))
            .sum::<f64>()
            / p.knot;
        let h = 1e-3 * p.knot;
        let mut worst = 0.0f64;
        for j in 0..4000 {
            let t = (j as f64 + 0.37) * p.knot * 0.93;
            let fd = (p.noise_at(2, t + h) - p.noise_at(2, t - h)) / (2.0 * h);
            let d = p.noise_rate(2, t);
            assert!(
                (fd - d).abs() < h * h / 6.0 * third + 1e-12,
                "{fd} vs {d} at {t}"
            );
            let exact: f64 = p
                .lines_of(2)
                .unwrap()
                .iter()
                .zip(p.omega)
                .map(|(&(a, b), w)| {
                    let (s, c) = sin_cos(w * t);
                    w * (a * c - b * s)
                })
                .sum();
            worst = worst.max((d - exact).abs());
        }
        // measured 1.37e-5 V/s against the bound's 1.68e-5
        assert!(
            worst <= bound && worst > bound / 2.0,
            "{worst:e} vs {bound:e}"
        );
    }

    #[test]
    fn noise_is_smooth_band_limited_and_of_its_rms() {
        let im = Imperfections {
            noise: 1e-3,
            ..Imperfections::eai680(3)
        };
        let names: Vec<String> = ["+REF", "-REF", "S", "T"].map(String::from).to_vec();
        let p = Imperfect::draw(&im, &names, &[2, 3], &[]);
        let band = std::f64::consts::PI / im.noise_interval;
        assert!(p.omega.iter().all(|&w| w > 0.0 && w <= band));
        // the time average of n² over many periods of the lowest line is
        // σ² = Σ (a² + b²)/2 exactly; sampled at 10 kHz for 20 s (the
        // lowest line, above 0, has some periods in 20 s; the residual
        // cross terms average to a few tenths of a percent)
        let (mut s2, mut st) = (0.0, 0.0);
        let n = 200_000;
        let (mut buf, mut ring) = (vec![0.0; 4], p.knots());
        for j in 0..n {
            let t = j as f64 * 1e-4;
            p.fill_noise(t, &mut ring, &mut buf);
            assert_eq!(buf[2], p.noise_at(2, t), "fill_noise and noise_at agree");
            s2 += buf[2] * buf[2];
            st += buf[2] * buf[3];
        }
        let rms = (s2 / n as f64).sqrt();
        assert!((rms / 1e-3 - 1.0).abs() < 0.02, "{rms}");
        // two amplifiers share the lines, not the phases: over a long run
        // their correlation is Σₖ (aₖa'ₖ + bₖb'ₖ)/2 / σ², which the samples
        // reproduce; over machines (seeds) it is 0 on average with the
        // spread 1/√(2K) of a mean of K cosines of uniform phases
        let exact = |p: &Imperfect| {
            let (a, b) = p.lines.split_at(NOISE_LINES);
            a.iter()
                .zip(b)
                .map(|(x, y)| (x.0 * y.0 + x.1 * y.1) / 2.0)
                .sum::<f64>()
                / (im.noise * im.noise)
        };
        let corr = st / s2;
        assert!((corr - exact(&p)).abs() < 0.02, "{corr} vs {}", exact(&p));
        let seeds = 400;
        let (mut m, mut m2) = (0.0, 0.0);
        for seed in 0..seeds {
            let q = Imperfect::draw(&Imperfections { seed, ..im.clone() }, &names, &[2, 3], &[]);
            let c = exact(&q);
            m += c;
            m2 += c * c;
        }
        let (m, sd) = (m / seeds as f64, (m2 / seeds as f64).sqrt());
        let expected = (1.0 / (2.0 * NOISE_LINES as f64)).sqrt();
        // standard errors over 400 seeds: 0.01 for the mean, 3.5 % for the
        // spread; four of them
        assert!(m.abs() < 0.04, "{m}");
        assert!((sd / expected - 1.0).abs() < 0.15, "{sd} vs {expected}");
        // smooth: the derivative is the sum of the lines' derivatives, and a
        // central difference agrees with it to O(h²)
        for t in [0.1, 1.234, 7.0] {
            let h = 1e-7;
            let fd = (p.noise_at(2, t + h) - p.noise_at(2, t - h)) / (2.0 * h);
            let d = p.noise_rate(2, t);
            assert!((fd - d).abs() < 1e-6 * d.abs().max(1.0), "{fd} vs {d}");
        }
    }
}
