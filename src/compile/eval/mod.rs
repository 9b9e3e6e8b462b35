//! Evaluating a program: the one evaluator.
//!
//! Every evaluation of a [`Program`] runs its [`Tape`] (`tape.rs` builds it
//! when the program is made, `run.rs` interprets it): one dense instruction
//! per element, every index checked once when the tape is built. The same
//! interpreter serves every machine, chosen by two compile-time flags: the
//! imperfect machine's errors and noise (`IMP`) and a realistic machine's
//! saturation (`SAT`). Around one pass of the tape:
//!
//! - a sliding comparator is two passes, one per side, weighted by
//!   Filippov's rule ([`Program::eval`]);
//! - high-gain amplifiers are solved by Newton's method over passes of the
//!   tape's instructions (`high_gain.rs`);
//! - the switches' guards and modes are in `switch.rs`, the imperfect
//!   machine's per-slot errors in `errors.rs`.
//!
//! Nothing here allocates, hashes or looks up a name while evaluating: the
//! caller owns the [`Workspace`].

mod errors;
mod fuse;
mod high_gain;
mod native;
mod run;
mod switch;
mod tape;
#[cfg(test)]
mod tests;

pub use switch::SwitchMode;
pub(super) use tape::Tape;

use super::imperfect::{Imperfect, Knots};
use super::program::{EvalFault, Program, SwitchKind};
use high_gain::HighGainScratch;

/// Caller-owned scratch space and discrete state for evaluating a program.
/// Made once per run by [`Program::workspace`]; evaluation never allocates.
#[derive(Debug, Clone)]
pub struct Workspace {
    /// Computer time of the evaluation (the executor sets it; only the
    /// imperfect machine's noise depends on it).
    pub t: f64,
    /// Signal values of the last evaluation.
    pub sig: Vec<f64>,
    /// Modes of the switches.
    pub modes: Vec<SwitchMode>,
    /// Guards of the switches after the last evaluation.
    pub guards: Vec<f64>,
    /// The sliding comparator's Filippov weight of `hi`, if one slides.
    pub alpha: f64,
    /// Derivative of the sliding comparator's sum on each side (`hi`, `lo`).
    pub sdot: (f64, f64),
    /// The fault of the last evaluation, if any.
    pub fault: Option<EvalFault>,
    /// Per slot, whether a realistic machine's limit acted in the last
    /// evaluation: the output would have passed the reference and was
    /// clamped, or (an integrator) its input drove it on past the reference
    /// it holds. An amplifier sitting exactly on the reference is not
    /// limited. Always `false` on a machine that does not saturate. During
    /// a comparator's slide, the flags of the last side evaluated.
    pub clipped: Vec<bool>,
    sig2: Vec<f64>,
    dx2: Vec<f64>,
    xp: Vec<f64>,
    fd_sig: Vec<f64>,
    fd_dx: Vec<f64>,
    hg: HighGainScratch,
    /// The imperfect machine's noise on every slot at `noise_t` (`−0` on
    /// a passive slot, see `errors::passive_noise`).
    noise: Vec<f64>,
    noise_t: f64,
    /// The control points of the noise's spline ([`Knots`]).
    knots: Knots,
}

/// What one pass of the tape reads and writes besides the states, the
/// signals and the derivatives: a workspace's other fields, borrowed apart.
struct Pass<'a> {
    t: f64,
    modes: &'a [SwitchMode],
    alpha: f64,
    noise: &'a mut [f64],
    noise_t: &'a mut f64,
    knots: &'a mut Knots,
    fault: &'a mut Option<EvalFault>,
    clipped: &'a mut [bool],
    hg: &'a mut HighGainScratch,
}

impl Workspace {
    /// The signals, and the rest for a pass that computes them in place.
    fn split(&mut self) -> (&mut [f64], Pass<'_>) {
        (
            &mut self.sig,
            Pass {
                t: self.t,
                modes: &self.modes,
                alpha: self.alpha,
                noise: &mut self.noise,
                noise_t: &mut self.noise_t,
                knots: &mut self.knots,
                fault: &mut self.fault,
                clipped: &mut self.clipped,
                hg: &mut self.hg,
            },
        )
    }

    /// The rest, for a pass into a buffer of the caller's.
    fn pass(&mut self) -> Pass<'_> {
        self.split().1
    }
}

impl Program {
    /// A fresh workspace with every switch in its kind's first mode (the
    /// executor sets the modes from the initial state).
    pub fn workspace(&self) -> Workspace {
        let n = self.names.len();
        Workspace {
            t: 0.0,
            sig: vec![0.0; n],
            modes: self
                .switches
                .iter()
                .map(|s| SwitchMode::of(&s.kind, 0))
                .collect(),
            guards: vec![0.0; self.switches.len()],
            alpha: 0.0,
            sdot: (0.0, 0.0),
            fault: None,
            clipped: vec![false; n],
            sig2: vec![0.0; n],
            dx2: vec![0.0; self.n_states()],
            xp: vec![0.0; self.n_states()],
            fd_sig: vec![0.0; n],
            fd_dx: vec![0.0; self.n_states()],
            hg: HighGainScratch::new(&self.high_gains),
            noise: errors::passive_noise(self),
            noise_t: f64::NAN,
            knots: self
                .imperfect
                .as_ref()
                .map_or_else(Knots::none, |im| im.knots()),
        }
    }

    /// Evaluate the program at state `x`: every signal into `ws.sig`, the
    /// integrators' derivatives into `dx` (zero unless `operate`), and the
    /// switches' guards into `ws.guards`. A sliding comparator contributes its
    /// Filippov convex combination of the two sides.
    ///
    /// Returns `false` (with `ws.fault` set) if a high-gain solve failed or an
    /// input left its domain; the values are then still finite.
    ///
    /// # Panics
    /// If `ws` is not this program's workspace (its buffers too short).
    #[inline]
    pub fn eval(&self, x: &[f64], operate: bool, ws: &mut Workspace, dx: &mut [f64]) -> bool {
        self.eval_with(x, operate, ws, dx, true)
    }

    /// As [`Program::eval`] but leaving `ws.guards` as they were: for the
    /// inner stages of a step, whose guards nothing reads (the executor
    /// compares guards at a step's ends and on its continuous extension).
    /// The signals and derivatives are those of [`Program::eval`], to the bit.
    #[inline]
    pub fn eval_rates(&self, x: &[f64], operate: bool, ws: &mut Workspace, dx: &mut [f64]) -> bool {
        self.eval_with(x, operate, ws, dx, false)
    }

    #[inline(always)]
    fn eval_with(
        &self,
        x: &[f64],
        operate: bool,
        ws: &mut Workspace,
        dx: &mut [f64],
        guards: bool,
    ) -> bool {
        ws.fault = None;
        // native code: all of it in one call, unless a comparator slides
        match self.tape.native.eval(self, x, operate, ws, dx, guards) {
            native::Entry::Done => {}
            native::Entry::Slides(c) => self.eval_sliding(c, x, operate, ws, dx, guards),
            native::Entry::Tape => self.eval_tape(x, operate, ws, dx, guards),
        }
        ws.fault.is_none()
    }

    /// [`Program::eval_with`] on the tape (out of line: the native
    /// entry's call stays small).
    #[inline(never)]
    fn eval_tape(
        &self,
        x: &[f64],
        operate: bool,
        ws: &mut Workspace,
        dx: &mut [f64],
        guards: bool,
    ) {
        match self.sliding(ws) {
            None => {
                // the common case: the signals computed in place
                let (sig, mut pass) = ws.split();
                self.pass_with(x, operate, &mut pass, sig, dx);
                if guards {
                    self.tape
                        .guards(self, &ws.sig, &ws.modes, ws.sdot, &mut ws.guards);
                }
            }
            Some(c) => self.eval_sliding(c, x, operate, ws, dx, guards),
        }
    }

    /// Filippov: evaluate both sides of the sliding comparator `c`, weight
    /// them so the compared sum stays still, and guard with the two sides'
    /// attraction.
    fn eval_sliding(
        &self,
        c: usize,
        x: &[f64],
        operate: bool,
        ws: &mut Workspace,
        dx: &mut [f64],
        guards: bool,
    ) {
        let mut sig = std::mem::take(&mut ws.sig);
        let mut sig2 = std::mem::take(&mut ws.sig2);
        let mut dx2 = std::mem::take(&mut ws.dx2);
        ws.modes[c] = SwitchMode::Hi;
        self.pass(x, true, ws, &mut sig, dx);
        let sp = self.sum_rate(c, x, &sig, dx, ws);
        ws.modes[c] = SwitchMode::Lo;
        self.pass(x, true, ws, &mut sig2, &mut dx2);
        let sm = self.sum_rate(c, x, &sig2, &dx2, ws);
        ws.modes[c] = SwitchMode::Sliding;
        // α weights the `hi` side: α·ṡ₊ + (1−α)·ṡ₋ = 0.
        let denom = sm - sp;
        let alpha = if denom > 0.0 {
            (sm / denom).clamp(0.0, 1.0)
        } else {
            0.5
        };
        for (a, b) in sig.iter_mut().zip(&sig2) {
            *a = alpha * *a + (1.0 - alpha) * b;
        }
        for (a, b) in dx.iter_mut().zip(&dx2) {
            *a = if operate {
                alpha * *a + (1.0 - alpha) * b
            } else {
                0.0
            };
        }
        ws.alpha = alpha;
        ws.sdot = (sp, sm);
        if guards {
            self.tape
                .guards(self, &sig, &ws.modes, ws.sdot, &mut ws.guards);
        }
        ws.sig = sig;
        ws.sig2 = sig2;
        ws.dx2 = dx2;
    }

    /// The time derivative of comparator `c`'s sum, given the signals and
    /// derivatives of one side.
    pub(super) fn sum_rate(
        &self,
        c: usize,
        x: &[f64],
        sig: &[f64],
        dx: &[f64],
        ws: &mut Workspace,
    ) -> f64 {
        let SwitchKind::Comparator { terms, dterms, .. } = &self.switches[c].kind else {
            return 0.0;
        };
        // the noise moves the sum too: its rate belongs to the sum's, or a
        // crossing the noise makes would be settled against the flow and
        // the relay would switch back and forth at one instant
        let noise = self.imperfect.as_ref().filter(|im| im.noise > 0.0);
        if let Some(d) = dterms {
            let r: f64 = self
                .dterms(*d)
                .iter()
                .map(|&(s, g)| g * dx[s as usize])
                .sum();
            return match noise {
                Some(im) => {
                    r + self
                        .terms(*terms)
                        .iter()
                        .map(|t| t.gain * im.noise_rate(t.slot, ws.t))
                        .sum::<f64>()
                }
                None => r,
            };
        }
        // Directional difference along the flow: s(x + δ·f) − s(x), over δ
        // (on a noisy machine at t + δ: the noise's own rate with it).
        let s0 = self.sum(*terms, sig);
        let norm = dx.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if norm == 0.0 && noise.is_none() {
            return 0.0;
        }
        let scale = x.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        let delta = match noise {
            // a small fraction of the noise's correlation time
            Some(im) => (1e-7 * scale / norm).min(1e-6 * im.noise_interval),
            None => 1e-7 * scale / norm,
        };
        let mut xp = std::mem::take(&mut ws.xp);
        for ((p, a), d) in xp.iter_mut().zip(x).zip(dx) {
            *p = a + delta * d;
        }
        let mut fd_sig = std::mem::take(&mut ws.fd_sig);
        let mut fd_dx = std::mem::take(&mut ws.fd_dx);
        let t = ws.t;
        if noise.is_some() {
            ws.t = t + delta;
        }
        self.pass(&xp, true, ws, &mut fd_sig, &mut fd_dx);
        ws.t = t;
        let s1 = self.sum(*terms, &fd_sig);
        ws.xp = xp;
        ws.fd_sig = fd_sig;
        ws.fd_dx = fd_dx;
        (s1 - s0) / delta
    }

    /// One pass into `sig` and `dx` with the workspace's modes and noise.
    fn pass(&self, x: &[f64], operate: bool, ws: &mut Workspace, sig: &mut [f64], dx: &mut [f64]) {
        self.pass_with(x, operate, &mut ws.pass(), sig, dx);
    }

    /// One pass: the references, the noise at the pass's time, then the
    /// tape for this kind of machine.
    #[inline(always)]
    fn pass_with(&self, x: &[f64], operate: bool, p: &mut Pass, sig: &mut [f64], dx: &mut [f64]) {
        sig[0] = self.reference;
        sig[1] = -self.reference;
        if let Some(im) = &self.imperfect {
            refresh_noise(im, p.t, p.noise, p.noise_t, p.knots);
        }
        let tape = &self.tape;
        // native code where the program has it (`native/`)
        let bufs = (p.modes, &*p.noise, &mut *p.clipped);
        if tape
            .native
            .pass(x, operate, bufs, p.alpha, p.fault, sig, dx)
        {
            return;
        }
        match (self.imperfect.is_some(), self.realistic) {
            (false, false) => tape.pass::<false, false>(self, x, operate, p, sig, dx),
            (true, false) => tape.pass::<true, false>(self, x, operate, p, sig, dx),
            (false, true) => tape.pass::<false, true>(self, x, operate, p, sig, dx),
            (true, true) => tape.pass::<true, true>(self, x, operate, p, sig, dx),
        }
    }
}

/// The noise at `t` into `noise`, unless it already holds it (`noise_t`):
/// the noise is a function of time alone, computed once per time for every
/// amplifier (the passes of a slide or of a high-gain solve share it),
/// from the control points in the ring `knots` (computed there when a
/// pass reaches a new cell).
#[inline]
fn refresh_noise(im: &Imperfect, t: f64, noise: &mut [f64], noise_t: &mut f64, knots: &mut Knots) {
    if noise_t.to_bits() != t.to_bits() {
        im.fill_noise(t, knots, noise);
        *noise_t = t;
    }
}
