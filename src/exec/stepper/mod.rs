//! The integration methods behind one interface, one file each: a new
//! method is a new file here and one arm in [`for_method`].
//!
//! A stepper owns its stage buffers and its step-size control; the
//! executor owns the current point ([`State`]) and asks the stepper for a
//! step from it, for the step's end, and for points inside the step (its
//! continuous extension, where events are located and samples taken).
//! Within a step every switch is frozen in its mode, so the right-hand side
//! is smooth and each method keeps its order.

mod adaptive;
pub mod dop853;
mod dormand_prince;
pub mod exact;
mod lanes;
mod rk4;

pub use dop853::Dop853;
pub use dormand_prince::DormandPrince;
pub use exact::Exact;
pub use rk4::Rk4;

use super::{Rhs, RunError};
use crate::compile::Program;
use crate::patch::{Method, RunSettings};

/// A point of the run: the state and its rates.
#[derive(Debug, Clone)]
pub struct State {
    /// The integrator outputs, in [`Program::integrators`] order.
    pub x: Vec<f64>,
    /// Their rates at `x`.
    pub f: Vec<f64>,
}

impl State {
    /// A zero state of `n` integrators.
    pub fn new(n: usize) -> Self {
        State {
            x: vec![0.0; n],
            f: vec![0.0; n],
        }
    }
}

/// Why the stepper's memory of past steps is cut.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Restart {
    /// A reset to the initial conditions: the step size is chosen afresh.
    Reset,
    /// A change of the computer's mode: the step size is chosen afresh.
    Mode,
    /// A step cut short by an event: that must not shrink the next one, and
    /// a fixed-step method restarts its equal steps from the event.
    Event,
}

/// An integration method.
pub trait Stepper: std::fmt::Debug {
    /// Whether the method lands on every record time (a fixed-step method
    /// with equal steps between them) instead of interpolating samples.
    fn lands_on_samples(&self) -> bool;

    /// The next step from `cur` at `rhs.t` towards `target` (not beyond
    /// it): its length and its end time. May evaluate (a starting step
    /// size); it then leaves the workspace and `cur.f` as they were.
    ///
    /// # Errors
    /// A step that shrank below the resolution of time, or an evaluation's.
    fn choose(
        &mut self,
        rhs: &mut Rhs,
        cur: &mut State,
        target: f64,
    ) -> Result<(f64, f64), RunError>;

    /// Attempt a step of `h` from `cur`. When it is accepted the step's end
    /// is held (see [`Stepper::accept`]) and the workspace holds its full
    /// evaluation (signals, guards). Returns whether it was accepted.
    ///
    /// # Errors
    /// An evaluation's, or a step size that underflowed after a rejection.
    fn try_step(&mut self, rhs: &mut Rhs, cur: &State, h: f64) -> Result<bool, RunError>;

    /// Make the end of the accepted step the current point (buffers are
    /// swapped, nothing is copied or allocated).
    fn accept(&mut self, cur: &mut State);

    /// The state at fraction `theta` of the last step of length `h` from
    /// `cur`, into `out`.
    ///
    /// # Errors
    /// An evaluation's (a method whose extension evaluates).
    fn interpolate(
        &mut self,
        rhs: &mut Rhs,
        cur: &State,
        theta: f64,
        h: f64,
        out: &mut [f64],
    ) -> Result<(), RunError>;

    /// Forget what past steps taught (see [`Restart`]).
    fn restart(&mut self, why: Restart);

    /// The oscillators the method integrates exactly (`run.exact_linear`).
    fn exact(&self) -> Option<&Exact> {
        None
    }
}

/// The stepper of the run settings `s` for `prog`.
///
/// # Errors
/// A non-positive step, tolerance or largest step.
pub fn for_method(
    s: &RunSettings,
    prog: &Program,
    positive: impl Fn(f64, &str) -> Result<(), RunError>,
) -> Result<Box<dyn Stepper>, RunError> {
    let n = prog.n_states();
    if s.exact_linear && !matches!(s.method, Method::DormandPrince { .. }) {
        return Err(RunError::Settings(
            "run.exact_linear needs method DormandPrince (the 5(4) pair): the other methods \
             integrate every state by their stages"
                .into(),
        ));
    }
    Ok(match s.method {
        Method::Rk4 { step } => {
            positive(step, "the RK4 step")?;
            Box::new(Rk4::new(step, n))
        }
        Method::DormandPrince {
            rtol,
            atol,
            max_step,
            beta,
        } => {
            let m = adaptive(s, &positive, rtol, atol, max_step, beta)?;
            let exact = if s.exact_linear {
                Exact::find(prog)
            } else {
                None
            };
            Box::new(
                DormandPrince::new(rtol, atol, m, n)
                    .with_exact(exact)
                    .with_beta(beta),
            )
        }
        Method::Dop853 {
            rtol,
            atol,
            max_step,
            beta,
        } => {
            let m = adaptive(s, &positive, rtol, atol, max_step, beta)?;
            Box::new(Dop853::new(rtol, atol, m, n).with_beta(beta))
        }
    })
}

/// An adaptive method's tolerances and step control's `beta` checked, and
/// its largest step: the patch's or the record interval (a relay on a
/// noisy machine is looked at inside a long step instead: `Events::locate`).
fn adaptive(
    s: &RunSettings,
    positive: &impl Fn(f64, &str) -> Result<(), RunError>,
    rtol: f64,
    atol: f64,
    max_step: Option<f64>,
    beta: f64,
) -> Result<f64, RunError> {
    positive(rtol, "rtol")?;
    positive(atol, "atol")?;
    if !crate::patch::BETA_RANGE.contains(&beta) {
        return Err(RunError::Settings(format!(
            "the step control's beta must be within 0 to 0.2 (0: the last attempt's error \
             alone), not {beta}"
        )));
    }
    let m = max_step.unwrap_or(s.record_interval);
    positive(m, "max_step")?;
    Ok(m)
}
