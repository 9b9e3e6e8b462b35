//! Linear, autonomous oscillators integrated exactly (`run.exact_linear`).
//!
//! A sine generator is two integrators whose inputs come, through summers,
//! inverters and pots, only from each other and the references:
//! `x' = A x + b` with a constant 2×2 `A` whose eigenvalues are `μ ± iω`.
//! Its solution from `x0` is, with the equilibrium `x* = −A⁻¹ b` and
//! `y = x − x*`,
//!
//! ```text
//! y(τ) = e^{μτ} [cos ωτ · y0 + (sin ωτ / ω) (A − μ I) y0]
//! ```
//!
//! exact to rounding at any `τ`. A Runge–Kutta method instead follows it
//! with its stability function, which damps or amplifies it once `ωh` is
//! of order one (the copying patch's cutting-force sine bounds the step at
//! loose tolerances so, `docs/speed.md`, "Eighth round"). With the setting
//! the stepper sets such a pair's states from this solution at every stage
//! point, at the step's end and in its continuous extension, and leaves
//! them out of its error norm: the rest of the patch sees the exact sine.

use crate::compile::imperfect::sin_cos;
use crate::compile::{Op, Program};

/// One oscillator: its two states and the constants of its solution.
#[derive(Debug, Clone, PartialEq)]
struct Pair {
    /// The states (indices into the state vector).
    i: usize,
    j: usize,
    /// `A − μ I`, row-major.
    m: [f64; 4],
    mu: f64,
    omega: f64,
    /// `1/ω`.
    inv_omega: f64,
    /// The equilibrium `x*`.
    rest: [f64; 2],
}

/// The patch's exactly integrated oscillators.
#[derive(Debug, Clone, PartialEq)]
pub struct Exact {
    pairs: Vec<Pair>,
    /// Per state: 0 for an oscillator's, 1 for every other (the error
    /// norm's factor).
    pub mask: Vec<f64>,
}

/// An amplifier whose output is an affine function of one oscillator's
/// states alone (the oscillator's integrators, and the summers, inverters
/// and pots between them): `d0 + d·x`. Its crests are known in closed form
/// ([`Exact::crests`]), so nothing needs to look for them.
#[derive(Debug, Clone, PartialEq)]
pub struct Crest {
    /// The amplifier (its index in [`Program::amplifiers`]).
    pub amp: usize,
    /// The oscillator (an index into [`Exact`]'s pairs).
    pair: usize,
    d: [f64; 2],
    d0: f64,
}

/// Each slot's value as an affine function of the states, where it is one:
/// `coef[0..n]` on the states, `coef[n]` the constant.
fn affine(prog: &Program) -> Vec<Option<Vec<f64>>> {
    let n = prog.n_states();
    let mut lin: Vec<Option<Vec<f64>>> = vec![None; prog.names().len()];
    let unit = |k: usize| {
        let mut v = vec![0.0; n + 1];
        v[k] = 1.0;
        v
    };
    let r = prog.reference();
    lin[0] = Some(unit(n).into_iter().map(|c| c * r).collect());
    lin[1] = Some(unit(n).into_iter().map(|c| -c * r).collect());
    for (k, s) in prog.integrators().iter().enumerate() {
        lin[s.out as usize] = Some(unit(k));
    }
    for op in prog.ops() {
        let v = match *op {
            Op::Sum { terms, .. } => {
                let mut acc = Some(vec![0.0; n + 1]);
                for t in prog.terms(terms) {
                    acc = match (acc, &lin[t.slot as usize]) {
                        (Some(mut a), Some(l)) => {
                            a.iter_mut().zip(l).for_each(|(a, l)| *a -= t.gain * l);
                            Some(a)
                        }
                        _ => None,
                    };
                }
                acc
            }
            Op::Scale { input, k, .. } => lin[input as usize]
                .as_ref()
                .map(|l| l.iter().map(|l| k * l).collect()),
            _ => None,
        };
        lin[op.out() as usize] = v;
    }
    lin
}

impl Exact {
    /// The oscillators of `prog`, or `None` if it has none. Only on the
    /// ideal machine: a saturating amplifier is not linear, and the
    /// imperfect machine's offsets, drift and noise make no block
    /// autonomous.
    pub fn find(prog: &Program) -> Option<Exact> {
        if prog.realistic() || prog.imperfect().is_some() {
            return None;
        }
        let n = prog.n_states();
        let lin = affine(prog);
        // each integrator's rate, where it is affine: −Σ gain·input
        let rates: Vec<Option<Vec<f64>>> = prog
            .integrators()
            .iter()
            .map(|s| {
                let mut acc = vec![0.0; n + 1];
                for t in prog.terms(s.terms) {
                    let l = lin[t.slot as usize].as_ref()?;
                    acc.iter_mut().zip(l).for_each(|(a, l)| *a -= t.gain * l);
                }
                Some(acc)
            })
            .collect();
        let deps = |k: usize| -> Option<Vec<usize>> {
            let r = rates[k].as_ref()?;
            Some((0..n).filter(|&q| r[q] != 0.0).collect())
        };
        let mut pairs = Vec::new();
        let mut taken = vec![false; n];
        for i in 0..n {
            for j in i + 1..n {
                if taken[i] || taken[j] {
                    continue;
                }
                let (Some(di), Some(dj)) = (deps(i), deps(j)) else {
                    continue;
                };
                let closed = di.iter().chain(&dj).all(|&q| q == i || q == j);
                // both states feed the pair (else it is no oscillator)
                if !closed || !di.contains(&j) || !dj.contains(&i) {
                    continue;
                }
                let (ri, rj) = (rates[i].as_ref()?, rates[j].as_ref()?);
                let a = [ri[i], ri[j], rj[i], rj[j]];
                let b = [ri[n], rj[n]];
                if let Some(p) = Pair::new(i, j, a, b) {
                    taken[i] = true;
                    taken[j] = true;
                    pairs.push(p);
                }
            }
        }
        if pairs.is_empty() {
            return None;
        }
        let mask = (0..n).map(|k| if taken[k] { 0.0 } else { 1.0 }).collect();
        Some(Exact { pairs, mask })
    }

    /// Of `prog`'s amplifiers, those whose output is an affine function of
    /// one oscillator's states alone (and not a constant).
    pub fn crests_of(&self, prog: &Program) -> Vec<Crest> {
        let n = prog.n_states();
        let lin = affine(prog);
        let mut out = Vec::new();
        for (amp, &slot) in prog.amplifiers().iter().enumerate() {
            let Some(l) = &lin[slot as usize] else {
                continue;
            };
            for (pair, p) in self.pairs.iter().enumerate() {
                let only = (0..n).all(|q| q == p.i || q == p.j || l[q] == 0.0);
                let d = [l[p.i], l[p.j]];
                if only && d != [0.0, 0.0] {
                    out.push(Crest {
                        amp,
                        pair,
                        d,
                        d0: l[n],
                    });
                }
            }
        }
        out
    }

    /// The crests of each of `list`'s outputs strictly inside `(0, span)`
    /// after the states `x0`, as `see(amp, value, tau)` with the crest's
    /// time `tau` computed only if `see` asks for it (a crest that tops no
    /// peak needs none). The output is `c + e^{μτ}(a cos ωτ + b sin ωτ)`
    /// (`c`, `a`, `b` from its coefficients, the oscillator's rest point
    /// and `x0`). Undamped (`μ = 0`, a sine generator) its crests are
    /// `c ± √(a² + b²)` at the angles of `±(a, b)`, inside the span if
    /// that angle is inside the arc `ωτ ∈ (0, ω·span)`: a cross product
    /// per end, no arctangent; each is given once, at its first time (a
    /// span longer than a period repeats it, the same value). Otherwise its extremes lie where
    /// `(μa + ωb) cos ωτ + (μb − ωa) sin ωτ = 0`, every `π/ω` from the
    /// angle of that sum.
    pub fn crests(
        &self,
        list: &[Crest],
        x0: &[f64],
        span: f64,
        mut see: impl FnMut(usize, f64, &dyn Fn() -> f64),
    ) {
        use std::f64::consts::{PI, TAU};
        // the arc's end, per oscillator: once while the list stays on one
        let mut arc = (usize::MAX, 0.0, 0.0);
        for c in list {
            let p = &self.pairs[c.pair];
            let (y0, y1) = (x0[p.i] - p.rest[0], x0[p.j] - p.rest[1]);
            let m = &p.m;
            let a = c.d[0] * y0 + c.d[1] * y1;
            let b =
                (c.d[0] * (m[0] * y0 + m[1] * y1) + c.d[1] * (m[2] * y0 + m[3] * y1)) * p.inv_omega;
            let base = c.d0 + c.d[0] * p.rest[0] + c.d[1] * p.rest[1];
            let end = p.omega * span;
            if p.mu == 0.0 {
                // (no overflow or underflow to guard against: volts)
                let r = (a * a + b * b).sqrt();
                if arc.0 != c.pair {
                    let (se, ce) = sin_cos(end);
                    arc = (c.pair, se, ce);
                }
                let (se, ce) = (arc.1, arc.2);
                for sign in [1.0, -1.0] {
                    let (u, v) = (sign * a, sign * b);
                    if in_arc(u, v, end, se, ce) {
                        let tau = || v.atan2(u).rem_euclid(TAU) * p.inv_omega;
                        see(c.amp, base + sign * r, &tau);
                    }
                }
                continue;
            }
            let phase = (p.mu * a + p.omega * b).atan2(p.omega * a - p.mu * b);
            let mut w = phase.rem_euclid(PI);
            while w < end {
                let tau = w * p.inv_omega;
                if tau > 0.0 {
                    let (s, co) = sin_cos(w);
                    let g = (p.mu * tau).exp();
                    see(c.amp, base + g * (a * co + b * s), &|| tau);
                }
                w += PI;
            }
        }
    }

    /// Whether state `k` is an exactly integrated oscillator's.
    pub fn is_exact(&self, k: usize) -> bool {
        self.mask[k] == 0.0
    }

    /// Set the oscillators' states in `out` to their values `tau` after
    /// `x0` (`tau` = 0 where the integrators do not integrate: IC, HOLD).
    pub fn set(&self, operate: bool, tau: f64, x0: &[f64], out: &mut [f64]) {
        for p in &self.pairs {
            let (a, b) = if operate {
                p.at(tau, x0[p.i], x0[p.j])
            } else {
                (x0[p.i], x0[p.j])
            };
            out[p.i] = a;
            out[p.j] = b;
        }
    }
}

/// Whether the angle of `(u, v)` (not both 0) lies in the arc `(0, end)`,
/// with `(se, ce)` the sine and cosine of `end`: for an arc up to `π`, the
/// vector is left of the arc's start and right of its end; for a longer
/// one, it is not in the rest of the circle (an arc shorter than `π`).
fn in_arc(u: f64, v: f64, end: f64, se: f64, ce: f64) -> bool {
    if end >= std::f64::consts::TAU {
        return u != 0.0 || v != 0.0;
    }
    let before_end = u * se - v * ce > 0.0;
    if end <= std::f64::consts::PI {
        v > 0.0 && before_end
    } else {
        v > 0.0 || before_end
    }
}

impl Pair {
    /// The pair `i`, `j` with `x' = A x + b`, if `A`'s eigenvalues are
    /// complex (an oscillator; its `ω` far above rounding).
    fn new(i: usize, j: usize, a: [f64; 4], b: [f64; 2]) -> Option<Pair> {
        let mu = 0.5 * (a[0] + a[3]);
        let half = 0.5 * (a[0] - a[3]);
        let disc = -(half * half + a[1] * a[2]);
        let scale = a.iter().fold(0.0, |m: f64, v| m.max(v.abs()));
        if disc.is_nan() || disc <= (1e-6 * scale).powi(2) {
            return None;
        }
        let omega = disc.sqrt();
        // x* = −A⁻¹ b (A is invertible: det = μ² + ω² > 0)
        let det = a[0] * a[3] - a[1] * a[2];
        let rest = [
            -(a[3] * b[0] - a[1] * b[1]) / det,
            -(-a[2] * b[0] + a[0] * b[1]) / det,
        ];
        Some(Pair {
            i,
            j,
            m: [a[0] - mu, a[1], a[2], a[3] - mu],
            mu,
            omega,
            inv_omega: 1.0 / omega,
            rest,
        })
    }

    /// The pair's states `tau` after `(u, v)`. The sine and cosine are the
    /// polynomial [`sin_cos`] (about 1 ulp, a third of the library's
    /// `sincos` in instructions: one per stage point, the step's end and
    /// every point of its extension, ~40 000 in the peers' copying run).
    fn at(&self, tau: f64, u: f64, v: f64) -> (f64, f64) {
        let (y0, y1) = (u - self.rest[0], v - self.rest[1]);
        let (s, c) = sin_cos(self.omega * tau);
        let g = if self.mu == 0.0 {
            1.0
        } else {
            (self.mu * tau).exp()
        };
        let k = s * self.inv_omega;
        let m = &self.m;
        (
            self.rest[0] + g * (c * y0 + k * (m[0] * y0 + m[1] * y1)),
            self.rest[1] + g * (c * y1 + k * (m[2] * y0 + m[3] * y1)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `x' = 100 y, y' = −400 x` (the copying patch's sine loop): `ω` = 200,
    /// and from (0, 0.4) `x = 0.2 sin 200t`, `y = 0.4 cos 200t`, to rounding
    /// at any `τ` (1e-15 relative per unit of `ωτ` below 10⁴).
    #[test]
    fn the_sine_loop_is_a_rotation() {
        let p = Pair::new(0, 1, [0.0, 100.0, -400.0, 0.0], [0.0, 0.0]).expect("oscillator");
        assert_eq!(p.omega, 200.0);
        for tau in [1e-4, 0.007, 0.03, 1.0, 50.0] {
            let (x, y) = p.at(tau, 0.0, 0.4);
            let w = 200.0 * tau;
            assert!((x - 0.2 * w.sin()).abs() < 1e-15 * w.max(1.0), "{tau}: {x}");
            assert!((y - 0.4 * w.cos()).abs() < 1e-15 * w.max(1.0), "{tau}: {y}");
        }
    }

    /// The polynomial sine against the library's, densely: 20 000 times
    /// over 50 s (`ωτ` to 10⁴, the copying run's range), and the 5(4)
    /// stage fractions of steps up to 22 ms. Both take the sine of the same
    /// rounded `ωτ`, so they differ only by the two sines' errors (each
    /// about an ulp of 1, ≤ 2.2e-16, times the amplitude 0.4) and the
    /// products' rounding (an ulp of 0.4 each, 5.6e-17): within 4e-16 V.
    #[test]
    fn the_polynomial_sine_is_the_closed_form_to_rounding() {
        let p = Pair::new(0, 1, [0.0, 100.0, -400.0, 0.0], [0.0, 0.0]).expect("oscillator");
        let fractions = crate::exec::tableau::dp::C;
        let mut worst = 0.0f64;
        for k in 0..20_000 {
            let tau = k as f64 * 0.0025;
            for c in fractions {
                let tau = tau + c * 0.022 * (k % 7) as f64 / 6.0;
                let (x, y) = p.at(tau, 0.0, 0.4);
                let w = 200.0 * tau;
                worst = worst
                    .max((x - 0.2 * w.sin()).abs())
                    .max((y - 0.4 * w.cos()).abs());
            }
        }
        assert!(worst < 4e-16, "{worst:e}");
    }

    /// The crests in closed form against a dense scan of the solution
    /// itself: an output `0.3 + 2x − y` of an offset oscillator, damped
    /// (`μ` = −0.1) and not, over spans holding none, one and several
    /// extremes (and arcs either side of `π`). Each crest found is a local
    /// extreme of the scan (its value the solution's to 1e-12, and not
    /// below its neighbours 1e-4 away: a sampled neighbour of a crest is
    /// within `ω²·(1e-4)²/2·|amplitude|` ≈ 1e-8 of it, so the test allows
    /// 1e-12), and every interior extreme of the scan has a crest within
    /// 1e-4 of it.
    #[test]
    fn the_crests_are_the_extremes_of_the_solution() {
        for mu in [-0.1, 0.0] {
            let (a, b) = ([mu, 2.0, -2.0, mu], [1.0, 0.0]);
            let p = Pair::new(0, 1, a, b).expect("oscillator");
            let e = Exact {
                pairs: vec![p.clone()],
                mask: vec![0.0, 0.0],
            };
            let c = Crest {
                amp: 0,
                pair: 0,
                d: [2.0, -1.0],
                d0: 0.3,
            };
            let out = |tau: f64| {
                let (x, y) = p.at(tau, 1.5, -0.5);
                0.3 + 2.0 * x - y
            };
            for span in [0.3, 0.5, 1.2, 2.0, 2.9, 9.0] {
                let mut found = Vec::new();
                e.crests(std::slice::from_ref(&c), &[1.5, -0.5], span, |_, v, tau| {
                    found.push((tau(), v))
                });
                for &(tau, v) in &found {
                    assert!(tau > 0.0 && tau < span, "{mu} {span}: {tau}");
                    assert!((v - out(tau)).abs() < 1e-12, "{tau}: {v} {}", out(tau));
                    let (l, r) = (out(tau - 1e-4), out(tau + 1e-4));
                    let extreme = (v >= l.max(r) - 1e-12) || (v <= l.min(r) + 1e-12);
                    assert!(extreme, "{mu} {tau}: {l} {v} {r}");
                }
                let d = 1e-4;
                for k in 1..(span / d) as usize {
                    let (l, m, r) = (
                        out((k - 1) as f64 * d),
                        out(k as f64 * d),
                        out((k + 1) as f64 * d),
                    );
                    if (m > l && m > r) || (m < l && m < r) {
                        let tau = k as f64 * d;
                        // undamped, a crest comes once a span: every
                        // later one a period on is the same
                        let near = |f: &(f64, f64)| {
                            if mu == 0.0 {
                                // the period π
                                let off = (tau - f.0).rem_euclid(std::f64::consts::PI);
                                off <= d || std::f64::consts::PI - off <= d
                            } else {
                                (tau - f.0).abs() <= d
                            }
                        };
                        assert!(
                            found.iter().any(near),
                            "μ {mu}, span {span}: the extreme at {tau} is missing from {found:?}"
                        );
                    }
                }
                // one extreme every π/ω = 1.57 (undamped: each of the
                // two once)
                if span > 5.0 {
                    let least = if mu == 0.0 { 2 } else { 5 };
                    assert!(found.len() >= least, "{found:?}");
                }
            }
        }
    }

    /// A damped, offset oscillator `x' = −x + 2y + 1`, `y' = −2x − y`:
    /// `μ = −1`, `ω = 2`, rest at (0.2, −0.4); the solution checked against
    /// its own derivative (central difference, 1e-9) and its rest point.
    #[test]
    fn a_damped_offset_oscillator() {
        let (a, b) = ([-1.0, 2.0, -2.0, -1.0], [1.0, 0.0]);
        let p = Pair::new(0, 1, a, b).expect("oscillator");
        assert_eq!((p.mu, p.omega), (-1.0, 2.0));
        assert!((p.rest[0] - 0.2).abs() < 1e-15 && (p.rest[1] + 0.4).abs() < 1e-15);
        let (u, v) = (1.5, -0.5);
        let d = 1e-5;
        for tau in [0.1, 0.7, 3.0] {
            let (x, y) = p.at(tau, u, v);
            let (xp, yp) = p.at(tau + d, u, v);
            let (xm, ym) = p.at(tau - d, u, v);
            let (dx, dy) = ((xp - xm) / (2.0 * d), (yp - ym) / (2.0 * d));
            assert!((dx - (a[0] * x + a[1] * y + b[0])).abs() < 1e-9, "{tau}");
            assert!((dy - (a[2] * x + a[3] * y + b[1])).abs() < 1e-9, "{tau}");
        }
        let (x0, y0) = p.at(0.0, u, v);
        assert!((x0 - u).abs() < 1e-15 && (y0 - v).abs() < 1e-15);
    }

    /// Real eigenvalues (`x' = y, y' = x`) or a single integrator feeding
    /// itself is no oscillator: left to the stepper.
    #[test]
    fn real_eigenvalues_are_not_an_oscillator() {
        assert!(Pair::new(0, 1, [0.0, 1.0, 1.0, 0.0], [0.0, 0.0]).is_none());
        assert!(Pair::new(0, 1, [0.0, 0.0, 0.0, 0.0], [0.0, 0.0]).is_none());
    }
}
