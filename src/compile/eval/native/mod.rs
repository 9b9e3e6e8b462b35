//! Native code for the tape of every machine (the `native` feature, on by
//! default): the tape compiled by Cranelift, once per program, into one
//! machine-code function that does exactly what `Program::eval` does on
//! the tape when no comparator slides, in one call: the sliding check,
//! the references and states into their slots, every instruction
//! (`Tape::pass::<IMP, SAT>` of the program's machine; on the imperfect
//! machine the noise filled for the evaluation's time first), the
//! integrators' inputs and (for `eval`, not `eval_rates`) the guards
//! (`Tape::guards`). Its buffers'
//! lengths are asserted once, before the call. A slide is found by the
//! code and handed back (nothing done): the two sides are two calls of
//! the same function without the check and the guards ([`Code::pass`]),
//! weighted in Rust.
//!
//! Bit for bit the tape's: every value is the same operation on the same
//! operands in the same order (sums left to right, no fused multiply-add:
//! Cranelift fuses nothing it is not asked to); the smooth functions, the
//! guards' `f64::min` and the function generators' and multi-term
//! comparators' guards call the very Rust functions the tape calls. What
//! the code adds is what an interpreter cannot: no dispatch, each gain a
//! constant in the instruction, each signal kept in a register from the
//! instruction that computes it to those that read it (still stored into
//! its slot: everything reads the signals after a pass).
//!
//! Which programs: those without high-gain amplifiers, on every machine,
//! every instruction included.
//! On the imperfect machine the code adds the errors the tape adds, in its
//! order: each amplifier's output `v + o + n` (a function generator's
//! `v·g + o + n`, a multiplier's square law first), an integrator's output
//! `x + (o + n)` and its input `drift − gain·acc`, each error a constant of
//! the code but the noise, read from the workspace's buffer, which the
//! entry fills for the evaluation's time before the call (in Rust, as for
//! the tape: the fill is not generated). On a realistic machine it limits
//! each amplifier's output and holds an integrator at the reference as the
//! tape does, writing the same flags into `Workspace::clipped`. Programs
//! with high-gain amplifiers, and every program when Cranelift has no back
//! end for the host or the feature is off, run on the tape: it stays the
//! reference and the fallback, whole programs at a time.
//!
//! `ANACOMP_NATIVE=off` in the environment keeps every program made
//! meanwhile on the tape; `ANACOMP_JIT_DUMP=1` prints each program's
//! machine code as Cranelift emits it (a developer's aid).
//!
//! Ownership: the code lives in its own JIT memory behind an `Arc`, shared
//! by a program's clones and freed when the last drops.

#[cfg(feature = "native")]
mod gen;
#[cfg(feature = "native")]
mod helpers;
#[cfg(all(test, feature = "native"))]
mod tests;

use super::switch::SwitchMode;
use super::tape::Tape;
use super::Workspace;
use crate::compile::program::{EvalFault, Program};

/// A tape's native code, if it has one.
#[derive(Clone, Default)]
pub(in crate::compile) struct Code {
    #[cfg(feature = "native")]
    jit: Option<std::sync::Arc<gen::Jit>>,
}

impl std::fmt::Debug for Code {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.is_native() { "native" } else { "tape" })
    }
}

/// The code is a function of the tape's other fields: two tapes equal in
/// those are equal.
impl PartialEq for Code {
    fn eq(&self, _: &Code) -> bool {
        true
    }
}

impl Code {
    /// The native code of `tape` (`prog`'s), if it has no high-gain
    /// amplifier and the host has a back end.
    pub(in crate::compile::eval) fn new(tape: &Tape, prog: &Program) -> Code {
        if !prog.high_gains.is_empty() || !wanted() {
            return Code::default();
        }
        #[cfg(feature = "native")]
        {
            Code {
                jit: gen::compile(tape, prog.realistic)
                    .ok()
                    .map(std::sync::Arc::new),
            }
        }
        #[cfg(not(feature = "native"))]
        {
            let _ = tape;
            Code::default()
        }
    }

    /// Whether the program runs native code.
    pub(in crate::compile::eval) fn is_native(&self) -> bool {
        #[cfg(feature = "native")]
        {
            self.jit.is_some()
        }
        #[cfg(not(feature = "native"))]
        {
            false
        }
    }

    /// One evaluation, the whole of what `Program::eval` does when no
    /// comparator slides, in one call: (on the imperfect machine the noise
    /// at `ws.t` into `ws.noise`, unless it holds it, in Rust) the
    /// references and the states into `ws.sig`, every instruction, the
    /// integrators' inputs into `dx`, and (if `guards`) every switch's guard
    /// into `ws.guards`, each as the tape computes it
    /// (`Tape::pass::<IMP, SAT>` of the program's machine, `Tape::guards`).
    /// `ws.fault` records a domain fault, as the tape's (the caller clears
    /// it); on a realistic machine `ws.clipped` the limits' flags, as the
    /// tape's (a flag no limit writes stays as it was).
    ///
    /// [`Entry::Slides`] (nothing done) if a comparator slides: the caller
    /// weighs the two sides ([`Code::pass`] for each). [`Entry::Tape`]
    /// (nothing done) if there is no native code or a buffer is shorter
    /// than the tape's: the caller runs the tape.
    #[inline]
    pub(in crate::compile::eval) fn eval(
        &self,
        prog: &Program,
        x: &[f64],
        operate: bool,
        ws: &mut Workspace,
        dx: &mut [f64],
        guards: bool,
    ) -> Entry {
        #[cfg(feature = "native")]
        if let Some(j) = &self.jit {
            if j.machine.0 && ws.noise_t.to_bits() != ws.t.to_bits() {
                fill_noise(prog, ws);
            }
            let out = guards.then_some(ws.guards.as_mut_slice());
            let flags = gen::SLIDES | u32::from(operate);
            let (sdot, alpha) = (ws.sdot, ws.alpha);
            return match j.run(
                Some(prog),
                x,
                flags,
                (&ws.modes, &ws.noise, &mut ws.clipped),
                (alpha, sdot),
                &mut ws.fault,
                &mut ws.sig,
                dx,
                out,
            ) {
                Some(0) => Entry::Done,
                Some(c) => Entry::Slides(c as usize - 1),
                None => Entry::Tape,
            };
        }
        let _ = (prog, x, operate, ws, dx, guards);
        Entry::Tape
    }

    /// One pass (`Tape::pass::<IMP, SAT>` of the program's machine: with
    /// the imperfect machine's `noise`, filled for the pass's time, and a
    /// realistic machine's flags `clipped`; both the workspace's on every
    /// machine, `n_slots` long) with the modes as they are (a sliding
    /// comparator's relays weighted by `alpha`), or `false` (nothing done)
    /// if there is no native code or a buffer is shorter than the tape's:
    /// the caller runs the tape.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub(in crate::compile::eval) fn pass(
        &self,
        x: &[f64],
        operate: bool,
        (modes, noise, clipped): (&[SwitchMode], &[f64], &mut [bool]),
        alpha: f64,
        fault: &mut Option<EvalFault>,
        sig: &mut [f64],
        dx: &mut [f64],
    ) -> bool {
        #[cfg(feature = "native")]
        if let Some(j) = &self.jit {
            let flags = u32::from(operate);
            let r = j.run(
                None,
                x,
                flags,
                (modes, noise, clipped),
                (alpha, (0.0, 0.0)),
                fault,
                sig,
                dx,
                None,
            );
            return r.is_some();
        }
        let _ = (x, operate, modes, noise, clipped, alpha, fault, sig, dx);
        false
    }
}

/// The imperfect machine's noise at `ws.t` into `ws.noise` (out of line:
/// the plain machine's entry stays small).
#[cfg(feature = "native")]
#[inline(never)]
fn fill_noise(prog: &Program, ws: &mut Workspace) {
    if let Some(im) = &prog.imperfect {
        super::refresh_noise(im, ws.t, &mut ws.noise, &mut ws.noise_t, &mut ws.knots);
    }
}

/// What [`Code::eval`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(in crate::compile::eval) enum Entry {
    /// The evaluation, all of it.
    Done,
    /// Nothing: this comparator slides.
    Slides(usize),
    /// Nothing: the tape's to do.
    Tape,
}

#[cfg(feature = "native")]
impl gen::Jit {
    /// The code on these buffers, or `None` (nothing done) if one is
    /// shorter than the tape's; `Some` of the code's answer (0, or `1 + c`
    /// for a sliding comparator `c` when `flags` has `SLIDES`). `prog` is
    /// needed, and must be the program whose tape this code is, when
    /// `guards` is given.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(super) fn run(
        &self,
        prog: Option<&Program>,
        x: &[f64],
        flags: u32,
        (modes, noise, clipped): (&[SwitchMode], &[f64], &mut [bool]),
        (alpha, sdot): (f64, (f64, f64)),
        fault: &mut Option<EvalFault>,
        sig: &mut [f64],
        dx: &mut [f64],
        guards: Option<&mut [f64]>,
    ) -> Option<u32> {
        let (out, n_out) = match guards {
            Some(g) => (g.as_mut_ptr(), g.len()),
            None => (std::ptr::null_mut(), usize::MAX),
        };
        // one test for every length (each at least the tape's)
        let short = (x.len() < self.n_states)
            | (dx.len() < self.n_states)
            | (sig.len() < self.n_slots)
            | (modes.len() < self.n_switches)
            | (n_out < self.n_switches)
            | (noise.len() < self.n_slots)
            | (clipped.len() < self.n_slots);
        if short || (!out.is_null() && prog.is_none()) {
            return None;
        }
        let frame = gen::Frame {
            fault,
            prog: prog.map_or(std::ptr::null(), |p| p as *const Program),
            sdot: [sdot.0, sdot.1],
            noise: noise.as_ptr(),
            clipped: clipped.as_mut_ptr(),
            flags,
        };
        // SAFETY: the code reads `x[..n_states]`, `modes[..n_switches]`,
        // its own constants, `sig[..n_slots]` and (the imperfect machine's
        // code) `noise[..n_slots]`, writes `sig[..n_slots]`,
        // `dx[..n_states]`, (a realistic machine's code; it reads them too)
        // `clipped[..n_slots]` and (when not null) `guards[..n_switches]`
        // (every index the tape names checked below those sizes by
        // `Tape::new`), `fault` through the fault helper, and hands `prog`
        // (the program this code is `prog.tape`'s, given whenever guards
        // are) to `Program::guard` with `sig` whole; the lengths are
        // checked just above, and the borrows are exclusive where written.
        Some(unsafe {
            (self.eval)(
                x.as_ptr(),
                sig.as_mut_ptr(),
                dx.as_mut_ptr(),
                modes.as_ptr(),
                out,
                &frame,
                alpha,
            )
        })
    }
}

/// Whether native code is wanted: unless the environment says
/// `ANACOMP_NATIVE=off` (the tape alone, to compare or to rule the JIT
/// out), read when a program is made, never while it runs.
fn wanted() -> bool {
    std::env::var_os("ANACOMP_NATIVE").is_none_or(|v| v != "off")
}

impl Program {
    /// Whether this program's evaluations run native code (any machine,
    /// without high-gain amplifiers, built with the `native` feature on a
    /// host Cranelift compiles for) rather than the tape's interpreter. Either computes the same values to the bit.
    pub fn runs_native(&self) -> bool {
        self.tape.native.is_native()
    }
}
