//! Floquet multipliers of a periodic system (thesis §3.3).
//!
//! For `x' = f(x, t)` with `f` periodic of period `T`, the monodromy matrix
//! is the state transition matrix over one period from the identity,
//! `Φ(T) = ∂x(T)/∂x(0)`; its eigenvalues are the Floquet multipliers, and
//! the solution is stable when every multiplier lies inside the unit circle
//! (§3.3: "the eigenvalues of [D] are distinct and less than 1 in modulus";
//! repeated ones are allowed here, as for any matrix power).
//!
//! Here `Φ(T)` is built column by column from `2m` perturbed runs of the
//! patch itself (central differences, `x0 ± h_j e_j`), each a tight
//! Dormand–Prince run over one period with the executor's events and
//! sliding modes, in parallel (rayon). The time dependence of a patch is
//! in its states (a sine generator): those signal generators
//! ([`super::structure`]) are not perturbed and not part of `Φ`, so `Φ` is
//! the monodromy of the system they drive, started at the generators'
//! phase in `x0`.

use super::linearise::{generator_states, OperatingPoint, FD_FLOOR};
use super::spectrum::{eigenvalues, Verdict};
use super::start::final_state;
use super::AnalysisError;
use crate::compile::Program;
use crate::patch::{Method, RunSettings};
use nalgebra::{Complex, DMatrix};
use rayon::prelude::*;

/// Default relative tolerance of the perturbed runs: `10⁻¹¹`, four orders
/// above `ε·10⁴` (the accumulated rounding of ~10⁴ steps), so each run's
/// error is `~10⁻¹¹` relative.
pub const RTOL: f64 = 1e-11;

/// Default relative perturbation: `10⁻⁴`. The central difference's
/// truncation error is `O(h²) ≈ 10⁻⁸` relative for a smooth flow, and the
/// runs' error divided by `h` is `≈ 10⁻⁷`: both well inside
/// [`MULTIPLIER_TOL`].
pub const REL_STEP: f64 = 1e-4;

/// A multiplier within this distance of the unit circle is marginal: ten
/// times the `≈ 10⁻⁷` accuracy of the columns of `Φ` (see [`REL_STEP`]).
pub const MULTIPLIER_TOL: f64 = 1e-6;

/// How to compute the monodromy matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct FloquetOptions {
    /// Relative tolerance of the Dormand–Prince runs.
    pub rtol: f64,
    /// Relative perturbation of each state (of `max(|x_j|, 10⁻³·reference)`).
    pub rel_step: f64,
    /// The states to perturb (the monodromy's rows and columns); `None`:
    /// every state except the signal generators'.
    pub states: Option<Vec<usize>>,
}

impl Default for FloquetOptions {
    fn default() -> Self {
        FloquetOptions {
            rtol: RTOL,
            rel_step: REL_STEP,
            states: None,
        }
    }
}

/// The monodromy matrix and its multipliers.
#[derive(Debug, Clone)]
pub struct Floquet {
    /// The period (computer seconds).
    pub period: f64,
    /// The perturbed states (indices) and their ids.
    pub states: Vec<usize>,
    /// Their integrators' ids.
    pub names: Vec<String>,
    /// `Φ(T)` over those states.
    pub monodromy: DMatrix<f64>,
    /// Its eigenvalues, largest modulus first.
    pub multipliers: Vec<Complex<f64>>,
    /// `det Φ(T)`; by Liouville's formula `exp ∫ tr A dt` (§3.3).
    pub det: f64,
    /// The characteristic exponents `ln μ / T` per problem second
    /// (principal logarithm), to set beside the eigenvalues of a
    /// linearisation.
    pub exponents: Vec<Complex<f64>>,
    /// Over the multipliers: stable when all are inside the unit circle by
    /// more than [`MULTIPLIER_TOL`].
    pub verdict: Verdict,
    /// Number of runs made.
    pub runs: usize,
}

/// The verdict on multipliers with marginal tolerance `tol` on `|μ| − 1`.
pub fn multiplier_verdict(mu: &[Complex<f64>], tol: f64) -> Verdict {
    let mut v = Verdict::Stable;
    for m in mu {
        let r = m.norm();
        if r > 1.0 + tol {
            return Verdict::Unstable;
        }
        if r >= 1.0 - tol {
            v = Verdict::Marginal;
        }
    }
    v
}

/// The monodromy matrix of `prog` over `period` computer seconds from the
/// state of `op`.
///
/// # Errors
/// A period that is not a positive number, bad options, a perturbed run
/// that fails, or as [`eigenvalues`].
///
/// # Complexity
/// `2m` runs of one period for `m` perturbed states.
pub fn monodromy(
    prog: &Program,
    op: &OperatingPoint,
    period: f64,
    opts: &FloquetOptions,
) -> Result<Floquet, AnalysisError> {
    if !(period.is_finite() && period > 0.0) {
        return Err(AnalysisError::Argument(format!(
            "the period must be a positive number of seconds, not {period}"
        )));
    }
    if !(opts.rtol > 0.0 && opts.rtol < 1.0 && opts.rel_step > 0.0 && opts.rel_step < 1.0) {
        return Err(AnalysisError::Argument(format!(
            "rtol {} and rel_step {} must lie in (0, 1)",
            opts.rtol, opts.rel_step
        )));
    }
    let n = prog.n_states();
    if op.x.len() != n {
        return Err(AnalysisError::Argument(
            "the operating point does not belong to this program".into(),
        ));
    }
    let states = match &opts.states {
        Some(s) => {
            if let Some(&bad) = s.iter().find(|&&i| i >= n) {
                return Err(AnalysisError::Argument(format!(
                    "state {bad} does not exist: the program has {n}"
                )));
            }
            let mut s = s.clone();
            s.sort_unstable();
            s.dedup();
            s
        }
        None => {
            let gens = generator_states(prog, op)?;
            (0..n).filter(|i| !gens.contains(i)).collect()
        }
    };
    let m = states.len();
    let floor = FD_FLOOR * prog.reference();
    let atol = opts.rtol * floor;
    let settings = RunSettings {
        method: Method::DormandPrince {
            rtol: opts.rtol,
            atol,
            // at least eight steps a period, so events are not stepped over
            max_step: Some(period / 8.0),
            beta: 0.0,
        },
        duration: period,
        record_interval: period,
        schedule: Vec::new(),
        repetitive: None,
        max_steps: None,
        exact_linear: false,
    };
    let steps: Vec<f64> = states
        .iter()
        .map(|&j| opts.rel_step * op.x[j].abs().max(floor))
        .collect();
    let jobs: Vec<(usize, f64)> = (0..m).flat_map(|c| [(c, 1.0), (c, -1.0)]).collect();
    let ends: Vec<Result<Vec<f64>, AnalysisError>> = jobs
        .par_iter()
        .map(|&(c, s)| {
            let mut x0 = op.x.clone();
            x0[states[c]] += s * steps[c];
            final_state(prog, Some(&x0), settings.clone())
        })
        .collect();
    let mut mono = DMatrix::zeros(m, m);
    for (k, end) in ends.into_iter().enumerate() {
        let (c, s) = jobs[k];
        let end = end?;
        for (r, &i) in states.iter().enumerate() {
            mono[(r, c)] += s * end[i] / (2.0 * steps[c]);
        }
    }
    let mut multipliers = eigenvalues(&mono)?;
    multipliers.sort_by(|a, b| b.norm().total_cmp(&a.norm()).then(b.im.total_cmp(&a.im)));
    let ts = if prog.time_scale() > 0.0 {
        prog.time_scale()
    } else {
        1.0
    };
    let t_problem = period / ts;
    let exponents = multipliers.iter().map(|mu| mu.ln() / t_problem).collect();
    let det = if m == 0 { 1.0 } else { mono.determinant() };
    Ok(Floquet {
        period,
        names: states
            .iter()
            .map(|&i| prog.names()[prog.integrators()[i].out as usize].clone())
            .collect(),
        states,
        verdict: multiplier_verdict(&multipliers, MULTIPLIER_TOL),
        monodromy: mono,
        multipliers,
        det,
        exponents,
        runs: jobs.len(),
    })
}
