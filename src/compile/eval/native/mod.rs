//! Native code for the tape of the plain and the imperfect machine (the
//! `native` feature, on by default): the tape's pass and guards compiled
//! by Cranelift, once per program, into two machine-code functions that do
//! exactly what `Tape::pass::<false, false>` (or `::<true, false>`) and
//! `Tape::guards` do.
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
//! evaluator fills for the pass's time before the call (as for the tape:
//! the fill is not generated). On a realistic machine it limits each
//! amplifier's output and holds an integrator at the reference as the tape
//! does, writing the same flags. Programs with high-gain amplifiers, and
//! every program when Cranelift has no back end for the host or the
//! feature is off, run on the tape: it stays the reference and the
//! fallback, whole programs at a time.
//!
//! `ANACOMP_NATIVE=off` in the environment keeps every program made
//! meanwhile on the tape; `ANACOMP_JIT_DUMP=1` prints each pass's machine
//! code as Cranelift emits it (a developer's aid).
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

    /// One pass of the plain machine (`Tape::pass::<false, false>`), or
    /// `false` (nothing done) if there is no native code or a buffer is
    /// shorter than the tape's: the caller runs the tape.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub(in crate::compile::eval) fn pass(
        &self,
        x: &[f64],
        operate: bool,
        modes: &[SwitchMode],
        alpha: f64,
        fault: &mut Option<EvalFault>,
        sig: &mut [f64],
        dx: &mut [f64],
    ) -> bool {
        #[cfg(feature = "native")]
        if let Some(j) = &self.jit {
            if j.machine != (false, false)
                || x.len() < j.n_states
                || dx.len() < j.n_states
                || sig.len() < j.n_slots
                || modes.len() < j.n_switches
            {
                return false;
            }
            // SAFETY: the code reads `x[..n_states]`, `modes[..n_switches]`,
            // its own constants and `sig[..n_slots]`, writes `sig[..n_slots]` and
            // `dx[..n_states]` (every index the tape names checked below
            // those sizes by `Tape::new`), and `fault` through the fault
            // helper; the lengths are checked just above, and the borrows
            // are exclusive where written.
            unsafe {
                (j.pass)(
                    x.as_ptr(),
                    sig.as_mut_ptr(),
                    dx.as_mut_ptr(),
                    modes.as_ptr(),
                    alpha,
                    fault,
                    u32::from(operate),
                    std::ptr::null(),
                    std::ptr::null_mut(),
                )
            };
            return true;
        }
        let _ = (x, operate, modes, alpha, fault, sig, dx);
        false
    }

    /// One pass of the machine `(IMP, SAT)` (`Tape::pass::<IMP, SAT>`)
    /// with the noise `noise` (the workspace's, filled for the pass's
    /// time; read with `IMP`) and the limits' flags `clipped` (written with
    /// `SAT`), or `false` (nothing done) if the code is another machine's
    /// or as for [`Code::pass`].
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub(in crate::compile::eval) fn pass_on<const IMP: bool, const SAT: bool>(
        &self,
        x: &[f64],
        operate: bool,
        modes: &[SwitchMode],
        alpha: f64,
        noise: &[f64],
        clipped: &mut [bool],
        fault: &mut Option<EvalFault>,
        sig: &mut [f64],
        dx: &mut [f64],
    ) -> bool {
        #[cfg(feature = "native")]
        if let Some(j) = &self.jit {
            if j.machine != (IMP, SAT)
                || x.len() < j.n_states
                || dx.len() < j.n_states
                || sig.len() < j.n_slots
                || (IMP && noise.len() < j.n_slots)
                || (SAT && clipped.len() < j.n_slots)
                || modes.len() < j.n_switches
            {
                return false;
            }
            // SAFETY: as in `pass`, and the code reads `noise[..n_slots]`
            // with `IMP` and writes `clipped[..n_slots]` with `SAT`
            // (checked just above; the code of a machine without them
            // touches neither).
            unsafe {
                (j.pass)(
                    x.as_ptr(),
                    sig.as_mut_ptr(),
                    dx.as_mut_ptr(),
                    modes.as_ptr(),
                    alpha,
                    fault,
                    u32::from(operate),
                    noise.as_ptr(),
                    clipped.as_mut_ptr(),
                )
            };
            return true;
        }
        let _ = (x, operate, modes, alpha, noise, clipped, fault, sig, dx);
        false
    }

    /// Every switch's guard (`Tape::guards`), or `false` (nothing done) as
    /// for [`Code::pass`].
    #[inline]
    pub(in crate::compile::eval) fn guards(
        &self,
        prog: &Program,
        sig: &[f64],
        modes: &[SwitchMode],
        sdot: (f64, f64),
        guards: &mut [f64],
    ) -> bool {
        #[cfg(feature = "native")]
        if let Some(j) = &self.jit {
            if sig.len() < j.n_slots || modes.len() < j.n_switches || guards.len() < j.n_switches {
                return false;
            }
            // SAFETY: as in `pass`: the code reads `sig[..n_slots]`,
            // `modes[..n_switches]` and its own constants, writes
            // `guards[..n_switches]`, and hands `prog` (the program this
            // code is `prog.tape`'s) to `Program::guard` with `sig` whole.
            unsafe {
                (j.guards)(
                    prog,
                    sig.as_ptr(),
                    sig.len(),
                    modes.as_ptr(),
                    sdot.0,
                    sdot.1,
                    guards.as_mut_ptr(),
                )
            };
            return true;
        }
        let _ = (prog, sig, modes, sdot, guards);
        false
    }
}

/// Whether native code is wanted: unless the environment says
/// `ANACOMP_NATIVE=off` (the tape alone, to compare or to rule the JIT
/// out), read when a program is made, never while it runs.
fn wanted() -> bool {
    std::env::var_os("ANACOMP_NATIVE").is_none_or(|v| v != "off")
}

impl Program {
    /// Whether this program's evaluations run native code (the plain
    /// machine without high-gain amplifiers, built with the `native`
    /// feature on a host Cranelift compiles for) rather than the tape's
    /// interpreter. Either computes the same values to the bit.
    pub fn runs_native(&self) -> bool {
        self.tape.native.is_native()
    }
}
