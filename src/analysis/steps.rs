//! Were a run's steps inside its integration method's stability region for
//! the patch's modes?
//!
//! An explicit Runge–Kutta method multiplies a mode `e^{λt}` by its
//! stability function `R(hλ)` per step of `h`. The error estimate of an
//! embedded pair such as Dormand–Prince 5(4) is asymptotically right only
//! for small `hλ`: at a loose tolerance the step grows until it is limited
//! by `max_step` or by the estimate, and an undamped oscillator (a sine
//! generator) at `h·ω = 2` is amplified by `|R(2i)| = 1.032` per step while
//! the estimate stays within tolerance (its relative size does not change as
//! the amplitude grows). Scipy's `solve_ivp(method="RK45")` does the same
//! (`docs/speed.md`). Such a run is silently wrong unless something looks:
//! [`check`] linearises the patch at its initial state (switches frozen, as
//! `anacomp stability`), evaluates `|R(hλ)|` of every mode at the run's
//! longest step from the method's own tableau, and reports the modes that
//! the steps amplified beyond their true growth `|e^{hλ}|` (at least 1).
//!
//! Inside the region the opposite happens too: DP5 damps an undamped mode
//! by `1 − |R(iy)|` a step (2.5·10⁻⁵ at `y = 0.9`), well within each step's
//! tolerance, and over 11 000 steps the thesis's patch's cutting-force sine
//! at `rtol = 1e-3` keeps 76 % of its amplitude (measured: 0.7605). A mode
//! that should keep at least half its amplitude over the run is reported
//! when the steps leave less than [`DAMPING_LIMIT`] of it.
//!
//! Either is reported when its effect over the whole run, if every step had
//! been the longest, passes [`GROWTH_LIMIT`] or [`DAMPING_LIMIT`]: the worst
//! case of what the run could have done to the mode. The linearisation is
//! taken at the start only; a mode that appears later (another switch
//! state) is not seen.

use super::{stability, state_at, AnalysisError};
use crate::compile::Program;
use crate::exec::tableau::{dp, RK4_WEIGHTS};
use crate::exec::{Record, RunPlan};
use crate::patch::Method;
use nalgebra::Complex;

/// Worst-case growth over a run (the per-step excess amplification raised
/// to the number of steps) above which a mode is reported: 1 % of its
/// amplitude, the size of a trace's error a user would notice on a plot.
pub const GROWTH_LIMIT: f64 = 1.01;

/// The same for damping: a mode that should keep at least half its
/// amplitude over the run (an undamped sine generator keeps all of it) is
/// reported when the steps leave less than this fraction of what it should
/// keep.
pub const DAMPING_LIMIT: f64 = 0.99;

/// What the steps did to a mode beyond its true behaviour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Effect {
    /// Amplified: `|R(hλ)| > max(1, |e^{hλ}|)`, outside the stability region.
    Grows,
    /// Damped a mode that persists (`|R(hλ)| < |e^{hλ}|`): inside the region,
    /// but the amplitude is lost step by step (an error test passed each
    /// step; the loss is the sum of the local errors).
    Damps,
}

/// A mode the run's steps changed beyond its true growth or decay.
#[derive(Debug, Clone, PartialEq)]
pub struct Departure {
    /// Grown or damped.
    pub effect: Effect,
    /// The eigenvalue, per problem second.
    pub lambda: Complex<f64>,
    /// The integrators of the block the mode belongs to.
    pub integrators: Vec<String>,
    /// The longest step, computer seconds.
    pub step: f64,
    /// `|R(hλ)|` at that step (λ per computer second).
    pub amplification: f64,
    /// `|e^{hλ}|`, the true growth per step.
    pub exact: f64,
    /// The worst case over the run, every step as long as the longest:
    /// `(|R| / max(1, |e^{hλ}|))^steps` for [`Effect::Grows`],
    /// `(|R| / |e^{hλ}|)^steps` for [`Effect::Damps`] (`∞` if it overflows).
    pub run_factor: f64,
    /// The longest step (computer seconds) that keeps the mode honest: for
    /// growth, `|R(hλ)| ≤ max(1, |e^{hλ}|)`; for damping, a run of the same
    /// length in such steps keeping [`DAMPING_LIMIT`] of the amplitude.
    pub stable_step: f64,
}

impl Departure {
    /// How far the run's steps took the mode from its true course: the
    /// magnitude of `ln(run_factor)`, so that ×2 and ×½ count alike.
    pub fn size(&self) -> f64 {
        self.run_factor.ln().abs()
    }

    /// What the steps did to the mode, in words: "amplify it up to ×4.6",
    /// "leave 75.9 % of its amplitude".
    pub fn effect_text(&self) -> String {
        match self.effect {
            Effect::Grows if self.run_factor.is_finite() && self.run_factor < 1e6 => {
                format!(
                    "amplify it up to ×{:.3} beyond its true course",
                    self.run_factor
                )
            }
            Effect::Grows => "amplify it without bound".into(),
            Effect::Damps => format!(
                "leave {:.1} % of its true amplitude",
                100.0 * self.run_factor
            ),
        }
    }
}

/// `|R(z)|`, the stability function of `method` at `z = hλ`, from the
/// tableau the executor steps with: the stages of `y' = λy` from `y = 1`.
pub fn amplification(method: &Method, z: Complex<f64>) -> f64 {
    let one = Complex::new(1.0, 0.0);
    match method {
        Method::Rk4 { .. } => {
            // stages at c = 1/2, 1/2, 1 on the previous stage's slope
            let k1 = one;
            let k2 = one + z * 0.5 * k1;
            let k3 = one + z * 0.5 * k2;
            let k4 = one + z * k3;
            let w = RK4_WEIGHTS;
            (one + z * (w[0] * k1 + w[1] * k2 + w[2] * k3 + w[3] * k4)).norm()
        }
        Method::DormandPrince { .. } => {
            // g_i = 1 + z Σ_j a_ij g_j for the six stages; the seventh row of
            // `A` is the solution's weights b
            let mut g = [Complex::new(0.0, 0.0); 7];
            for i in 0..7 {
                let mut s = Complex::new(0.0, 0.0);
                for (j, gj) in g.iter().enumerate().take(i) {
                    s += dp::A[i][j] * gj;
                }
                g[i] = one + z * s;
            }
            g[6].norm()
        }
        Method::Dop853 { .. } => {
            // the same over the twelve stages; row 13 of `A` is `b`
            let a = crate::exec::stepper::dop853::tab::A;
            let mut g = [Complex::new(0.0, 0.0); 13];
            for i in 0..13 {
                let mut s = Complex::new(0.0, 0.0);
                for &(j, aij) in a[i] {
                    s += aij * g[j];
                }
                g[i] = one + z * s;
            }
            g[12].norm()
        }
    }
}

/// The modes of `prog` at its initial state that `record`'s steps, all
/// taken as its longest, would have grown beyond [`GROWTH_LIMIT`] or
/// damped below [`DAMPING_LIMIT`] of their true course over the run, worst
/// first (empty if none, or if the record took no step).
///
/// # Errors
/// The initial state cannot be found or linearised.
pub fn check(
    prog: &Program,
    plan: &RunPlan,
    record: &Record,
) -> Result<Vec<Departure>, AnalysisError> {
    let h = record.largest_step;
    let steps = record.stats.steps as f64;
    if h <= 0.0 || prog.n_states() == 0 {
        return Ok(Vec::new());
    }
    let method = &plan.settings.method;
    let op = state_at(prog, plan, 0.0)?;
    let s = stability(prog, &op)?;
    let ts = s.time_scale;
    // an oscillator integrated exactly (`run.exact_linear`) is no mode the
    // steps change
    let exact = match (plan.settings.exact_linear, method) {
        (true, Method::DormandPrince { .. }) => crate::exec::stepper::Exact::find(prog),
        _ => None,
    };
    let mut out = Vec::new();
    for m in &s.modes {
        let states = &s.blocks[m.block].states;
        if let Some(e) = &exact {
            if states.iter().all(|&k| e.is_exact(k)) {
                continue;
            }
        }
        let lc = m.lambda / ts; // per computer second
        let true_step = |k: f64| (k * lc.re).exp();
        let amp = amplification(method, lc * h);
        let (effect, run_factor) = if amp > true_step(h).max(1.0) {
            let f = (steps * (amp / true_step(h).max(1.0)).ln()).exp();
            if f <= GROWTH_LIMIT {
                continue;
            }
            (Effect::Grows, f)
        } else if amp < true_step(h) && (steps * h * lc.re).exp() >= 0.5 {
            let f = (steps * (amp / true_step(h)).ln()).exp();
            if f >= DAMPING_LIMIT {
                continue;
            }
            (Effect::Damps, f)
        } else {
            continue;
        };
        // bisect for the longest honest step below h (honest near 0); a
        // run of the same length takes steps·h/k steps of k
        let honest = |k: f64| {
            let a = amplification(method, lc * k);
            match effect {
                Effect::Grows => a <= true_step(k).max(1.0),
                Effect::Damps => (steps * h / k * (a / true_step(k)).ln()).exp() >= DAMPING_LIMIT,
            }
        };
        let (mut lo, mut hi) = (0.0, h);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if honest(mid) {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        out.push(Departure {
            effect,
            lambda: m.lambda,
            integrators: s.blocks[m.block].names.clone(),
            step: h,
            amplification: amp,
            exact: true_step(h),
            run_factor,
            stable_step: lo,
        });
    }
    // the largest departure first (a factor 2 and a factor 1/2 alike)
    out.sort_by(|a, b| b.size().total_cmp(&a.size()));
    // a complex pair is one mode: keep the upper half-plane's
    out.dedup_by(|a, b| a.lambda.re == b.lambda.re && a.lambda.im == -b.lambda.im);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_tableaus_give_the_known_stability_polynomials() {
        let dpm = Method::DormandPrince {
            rtol: 1e-6,
            atol: 1e-9,
            max_step: None,
            beta: 0.0,
        };
        let rk4 = Method::Rk4 { step: 1e-3 };
        for z in [
            Complex::new(-1.0, 0.0),
            Complex::new(0.0, 2.0),
            Complex::new(-2.5, 1.5),
            Complex::new(0.3, -0.7),
        ] {
            // Dormand–Prince 5(4): the Taylor polynomial of degree 5 plus z⁶/600
            // (Hairer, Nørsett & Wanner, §IV.2); RK4: the Taylor polynomial of degree 4
            let mut taylor = Complex::new(0.0, 0.0);
            let mut term = Complex::new(1.0, 0.0);
            let mut t4 = Complex::new(0.0, 0.0);
            for k in 0..=5 {
                if k <= 4 {
                    t4 += term;
                }
                taylor += term;
                term = term * z / (k as f64 + 1.0);
            }
            let want = (taylor + z.powi(6) / 600.0).norm();
            assert!((amplification(&dpm, z) - want).abs() < 1e-13 * want.max(1.0));
            assert!((amplification(&rk4, z) - t4.norm()).abs() < 1e-13);
        }
        // the sine generator of the thesis's patch at its loose-tolerance step
        let a = amplification(&dpm, Complex::new(0.0, 2.0));
        assert!((a - 1.031_848_395).abs() < 1e-8, "{a}");
    }
}
