//! What the embedded pairs share: the tolerances, the starting step, the
//! choice of the next step and its control after an attempt. A method
//! brings its stages and its error estimate; the step size is decided
//! here, once.
//!
//! On a noisy machine the controller remembers (`docs/executor.md`, "The
//! step control under noise"): the noise's lines put into the error
//! estimate an oscillation at up to twice the band's top frequency, so an
//! attempt's error says little about the next one's. The next step is the
//! smallest of those the attempts of the last [`NOISE_MEMORY`] noise
//! intervals allowed, not the one the last attempt allowed. And a state's
//! error is weighed against its mean magnitude over that memory where it is
//! momentarily smaller ([`Adaptive::weight`]): the noise swings a small
//! state through zero, where `rtol·|x|` alone would ask for the integrated
//! noise to an accuracy the state never needed a moment before. On any
//! machine a step cut short to stop at a time (a relay's delayed switch)
//! does not shrink the next one.

use super::{Restart, State};
use crate::exec::{Rhs, RunError};

/// The controller's constants of one method.
#[derive(Debug, Clone, Copy)]
pub struct StepControl {
    /// The safety factor on the optimal step.
    pub safety: f64,
    /// The step's largest shrink after an attempt.
    pub fac_min: f64,
    /// Its largest growth.
    pub fac_max: f64,
    /// The exponent of the error, `1/(q + 1)` for the order `q` of the
    /// estimate that sets the step (also the starting step's).
    pub exponent: f64,
    /// The weight of the previous accepted step's error in the next step
    /// (a PI controller, Hairer's "Lund" stabilisation; 0: the error of the
    /// last attempt alone, an I controller).
    pub beta: f64,
    /// How much of `beta` the error's exponent gives up, so that the two
    /// exponents together keep the controller's order: Hairer's 0.75 in
    /// DOPRI5, 0.2 in DOP853.
    pub beta_share: f64,
}

/// On a noisy machine, the span of the controller's memory in noise
/// intervals, and of the mean magnitude a state's error is weighed against.
/// The error estimate follows the noise's fastest lines: its magnitude
/// crests every half period of the top line (at most one
/// `noise_interval`), and the crests' heights beat with the neighbouring
/// lines, `1/(band/K)` ≈ 24 noise intervals apart. Measured on the copying
/// run on seeds 0–7 of the named machine (`docs/executor.md`): memories of
/// 2, 5, 10, 20 and 40 intervals take 212 330, 213 500, 214 771, 217 630
/// and 217 007 steps together and 4 764, 979, 101, 14 and 6 rejected steps
/// (the ideal run: 16 254 and 54 each); from 10 on every seed is within
/// half the ideal's rejections, 20 within a tenth.
pub const NOISE_MEMORY: f64 = 20.0;

/// Attempts the memory holds at most (a fixed ring: the step loop
/// allocates nothing): more than the ~50 steps of 2 ms in
/// [`NOISE_MEMORY`] noise intervals of the named machine.
const MEMORY_SLOTS: usize = 64;

/// The previous error a PI controller starts from (Hairer's `facold`
/// before the first step) and the least it remembers: an attempt with
/// next to no error must not let the following step grow without bound.
const ERR_OLD_START: f64 = 1e-4;

/// The step-size state of an adaptive method.
#[derive(Debug)]
pub struct Adaptive {
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    max_step: f64,
    /// The next step's size; 0 until the first step is chosen.
    h: f64,
    /// Whether the last attempt was rejected (the step then must not grow).
    last_rejected: bool,
    /// The last accepted step's scaled error, at least 1e-4 (Hairer's
    /// `facold`; read only with a PI controller, `beta > 0`).
    err_old: f64,
    control: StepControl,
    /// The step the last `choose` planned, before cutting it to its target
    /// (0: not cut).
    planned: f64,
    /// The span of the memory, computer seconds (0: none, an ideal machine).
    window: f64,
    /// The memory: per recent attempt not cut short, its start time and the
    /// step its error allowed, `h·err^(−exponent)` (a ring).
    allowed: [(f64, f64); MEMORY_SLOTS],
    next_slot: usize,
    /// On a noisy machine, per state, the integral of its magnitude over
    /// the previous and the current half of the memory (empty: an ideal
    /// machine, or before the first step).
    magnitude: Vec<[f64; 2]>,
    /// Those halves' lengths, computer seconds.
    spans: [f64; 2],
    /// Where the current half began, and the time last added to it.
    half_start: f64,
    last_t: f64,
    /// Per state, its mean magnitude over the two halves: the least scale
    /// its error is weighed against.
    mean: Vec<f64>,
}

impl Adaptive {
    /// Tolerances `rtol`, `atol`, largest step `max_step` and the method's
    /// controller constants.
    pub fn new(rtol: f64, atol: f64, max_step: f64, control: StepControl) -> Self {
        Adaptive {
            rtol,
            atol,
            max_step,
            h: 0.0,
            last_rejected: false,
            err_old: ERR_OLD_START,
            control,
            planned: 0.0,
            window: 0.0,
            allowed: [(f64::NEG_INFINITY, f64::INFINITY); MEMORY_SLOTS],
            next_slot: 0,
            magnitude: Vec::new(),
            spans: [0.0; 2],
            half_start: 0.0,
            last_t: 0.0,
            mean: Vec::new(),
        }
    }

    /// The step control's weight of the previous accepted step's error
    /// (see [`StepControl::beta`]).
    pub fn set_beta(&mut self, beta: f64) {
        self.control.beta = beta;
    }

    /// The scale state `i`'s error is measured against over a step from
    /// `x0` to `x1`: `atol + rtol·max(|x0|, |x1|)` (Hairer's), where on a
    /// noisy machine the magnitude is at least the state's mean magnitude
    /// over the memory. A state the noise swings through zero keeps the
    /// scale it had; the ideal machine's weights are unchanged to the bit.
    #[inline]
    pub fn weight(&self, i: usize, x0: f64, x1: f64) -> f64 {
        let m = x0.abs().max(x1.abs());
        match self.mean.get(i) {
            Some(&mean) => self.atol + self.rtol * m.max(mean),
            None => self.atol + self.rtol * m,
        }
    }

    /// The states' mean magnitudes [`Adaptive::weight`] reads: one per
    /// state on a noisy machine, none on an ideal one (or before a step).
    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    /// On a noisy machine, add the state `x` at `t` (a step's start) to
    /// the states' magnitudes over the memory, and update their means.
    fn note(&mut self, t: f64, x: &[f64]) {
        if self.magnitude.len() != x.len() {
            // the first step of a stretch (sized once: the same states)
            self.magnitude.resize(x.len(), [0.0; 2]);
            self.mean.resize(x.len(), 0.0);
            (self.half_start, self.last_t) = (t, t);
            return;
        }
        let dt = t - self.last_t;
        if dt <= 0.0 {
            return; // a retry from the same point
        }
        if t - self.half_start > 0.5 * self.window {
            for m in &mut self.magnitude {
                *m = [m[1], 0.0];
            }
            self.spans = [self.spans[1], 0.0];
            self.half_start = self.last_t;
        }
        self.spans[1] += dt;
        let span = self.spans[0] + self.spans[1];
        for ((m, mean), v) in self.magnitude.iter_mut().zip(&mut self.mean).zip(x) {
            m[1] += v.abs() * dt;
            *mean = (m[0] + m[1]) / span;
        }
        self.last_t = t;
    }

    /// The next step from `cur` at `rhs.t` towards `target` (see
    /// [`super::Stepper::choose`]); the first one is chosen with `end` and
    /// `scratch` as working space.
    pub fn choose(
        &mut self,
        rhs: &mut Rhs,
        cur: &mut State,
        target: f64,
        end: &mut State,
        scratch: &mut [f64],
    ) -> Result<(f64, f64), RunError> {
        let rest = target - rhs.t;
        if self.h == 0.0 {
            self.h = self.initial_step(rhs, cur, end, scratch)?;
            self.window = rhs
                .prog
                .imperfect()
                .filter(|im| im.noise > 0.0)
                .map_or(0.0, |im| NOISE_MEMORY * im.noise_interval);
        }
        if self.window > 0.0 {
            self.note(rhs.t, &cur.x);
        }
        let h = self.h.min(self.max_step);
        if h < 1e-14 * rhs.t.abs().max(1e-3) {
            return Err(RunError::StepTooSmall { t: rhs.now(), h });
        }
        self.planned = if rest < h { h } else { 0.0 };
        // avoid a sliver before the target
        Ok(if h >= rest || rest - h < 0.01 * h {
            (rest, target)
        } else {
            (h, rhs.t + h)
        })
    }

    /// Hairer, Nørsett & Wanner §II.4, "starting step size" (their `hinit`).
    fn initial_step(
        &mut self,
        rhs: &mut Rhs,
        cur: &mut State,
        end: &mut State,
        scratch: &mut [f64],
    ) -> Result<f64, RunError> {
        let (rtol, atol, max_step) = (self.rtol, self.atol, self.max_step);
        let n = cur.x.len();
        if n == 0 {
            return Ok(max_step);
        }
        let norm = |v: &[f64], x: &[f64]| {
            (v.iter()
                .zip(x)
                .map(|(a, b)| (a / (atol + rtol * b.abs())).powi(2))
                .sum::<f64>()
                / n as f64)
                .sqrt()
        };
        let d0 = norm(&cur.x, &cur.x);
        let d1 = norm(&cur.f, &cur.x);
        let h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        let h0 = h0.min(max_step);
        for i in 0..n {
            end.x[i] = cur.x[i] + h0 * cur.f[i];
        }
        rhs.eval(rhs.t + h0, &end.x, &mut end.f)?;
        for ((s, e), c) in scratch[..n].iter_mut().zip(&end.f).zip(&cur.f) {
            *s = e - c;
        }
        let d2 = norm(&scratch[..n], &cur.x) / h0;
        let h1 = if d1.max(d2) <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / d1.max(d2)).powf(self.control.exponent)
        };
        // the trial evaluation changed the workspace: restore the start
        rhs.eval(rhs.t, &cur.x, &mut cur.f)?;
        Ok((100.0 * h0).min(h1).min(max_step))
    }

    /// After an attempt of `h` whose scaled error is `err`: whether it is
    /// accepted, and the next step's size.
    ///
    /// # Errors
    /// A rejected step whose successor shrank below the resolution of time.
    pub fn judge(&mut self, rhs: &Rhs, h: f64, err: f64) -> Result<bool, RunError> {
        let c = self.control;
        let accept = err <= 1.0 && err.is_finite();
        let mut fac = if err == 0.0 {
            c.fac_max
        } else if err.is_finite() && c.beta > 0.0 {
            // Hairer's DOPRI5 and DOP853: err^−(1/(q+1) − share·β) ·
            // err_old^β after an accepted attempt, the first factor alone
            // after a rejected one
            let fac = c.safety * err.powf(-(c.exponent - c.beta_share * c.beta));
            let fac = if accept {
                fac * self.err_old.powf(c.beta)
            } else {
                fac
            };
            fac.clamp(c.fac_min, c.fac_max)
        } else if err.is_finite() {
            (c.safety * err.powf(-c.exponent)).clamp(c.fac_min, c.fac_max)
        } else {
            c.fac_min
        };
        if self.window > 0.0 {
            fac = self.remember(rhs.t, h, err, fac);
        }
        if accept {
            let fac = if self.last_rejected {
                fac.min(1.0)
            } else {
                fac
            };
            // a step cut short to a stop (a relay's delayed switch, which
            // may come femtoseconds after another's) says little of the
            // step the problem allows: the planned one stands
            self.h = (h * fac).max(self.planned);
            self.last_rejected = false;
            self.err_old = err.max(ERR_OLD_START);
        } else {
            self.h = h * fac.min(1.0);
            self.last_rejected = true;
            if self.h < 1e-14 * rhs.t.abs().max(1e-3) {
                return Err(RunError::StepTooSmall {
                    t: rhs.now(),
                    h: self.h,
                });
            }
        }
        Ok(accept)
    }

    /// On a noisy machine: note the attempt of `h` from `t` with the error
    /// `err`, unless it was cut short, and return the step factor `fac`
    /// limited by the smallest step the remembered attempts allowed.
    fn remember(&mut self, t: f64, h: f64, err: f64, fac: f64) -> f64 {
        let c = self.control;
        if self.planned == 0.0 && err > 0.0 && err.is_finite() {
            self.allowed[self.next_slot] = (t, h * err.powf(-c.exponent));
            self.next_slot = (self.next_slot + 1) % MEMORY_SLOTS;
        }
        let since = t - self.window;
        let least = self
            .allowed
            .iter()
            .filter(|a| a.0 >= since)
            .fold(f64::INFINITY, |m, a| m.min(a.1));
        if least.is_finite() {
            fac.min((c.safety * least / h).max(c.fac_min))
        } else {
            fac
        }
    }

    /// Forget what past steps taught (see [`Restart`]).
    pub fn restart(&mut self, why: Restart) {
        match why {
            Restart::Reset => {
                self.h = 0.0;
                self.last_rejected = false;
                self.err_old = ERR_OLD_START;
                self.forget();
            }
            Restart::Mode => {
                self.h = 0.0;
                self.err_old = ERR_OLD_START;
                self.forget();
            }
            // a step cut short by an event must not shrink the next one
            Restart::Event => self.last_rejected = false,
        }
    }

    /// Empty the memory of past attempts.
    fn forget(&mut self) {
        self.allowed = [(f64::NEG_INFINITY, f64::INFINITY); MEMORY_SLOTS];
        self.magnitude.clear();
        self.mean.clear();
        self.spans = [0.0; 2];
    }
}
