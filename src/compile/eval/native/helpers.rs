//! The Rust functions the native code calls: the tape's own fixed
//! functions, guards and fault record, behind `extern "C"` wrappers, so
//! their results are the tape's to the bit.

use crate::compile::eval::run::function;
use crate::compile::eval::switch::{dfg_edges, SwitchMode};
use crate::compile::program::{Domain, EvalFault, Program};
use crate::patch::FixedFunction;

pub(super) const FAULT: &str = "anacomp_native_fault";
pub(super) const SIN: &str = "anacomp_native_sin";
pub(super) const COS: &str = "anacomp_native_cos";
pub(super) const LOG: &str = "anacomp_native_log";
pub(super) const LOG_QUIET: &str = "anacomp_native_log_quiet";
pub(super) const MIN: &str = "anacomp_native_min";
pub(super) const DFG_GUARD: &str = "anacomp_native_dfg_guard";
pub(super) const OTHER_GUARD: &str = "anacomp_native_other_guard";

/// Every helper's symbol and address, for the JIT's symbol table.
pub(super) fn symbols() -> [(&'static str, *const u8); 8] {
    type Func = extern "C" fn(f64, u32, f64, *mut Option<EvalFault>) -> f64;
    [
        (
            FAULT,
            fault as extern "C" fn(*mut Option<EvalFault>, u32, f64, u32) as *const u8,
        ),
        (SIN, sin as Func as *const u8),
        (COS, cos as Func as *const u8),
        (LOG, log as Func as *const u8),
        (
            LOG_QUIET,
            log_quiet as extern "C" fn(f64, f64) -> f64 as *const u8,
        ),
        (MIN, min as extern "C" fn(f64, f64) -> f64 as *const u8),
        (
            DFG_GUARD,
            dfg_guard as extern "C" fn(*const (f64, f64), usize, u32, f64) -> f64 as *const u8,
        ),
        (
            OTHER_GUARD,
            other_guard
                as extern "C" fn(
                    *const Program,
                    u32,
                    *const f64,
                    usize,
                    *const SwitchMode,
                    f64,
                    f64,
                    f64,
                ) -> f64 as *const u8,
        ),
    ]
}

/// The number the code passes for `d`.
pub(super) fn domain_code(d: Domain) -> u32 {
    match d {
        Domain::Denominator => 0,
        Domain::Root => 1,
        Domain::Log => 2,
    }
}

/// The first domain fault of a pass, as the tape records it.
extern "C" fn fault(f: *mut Option<EvalFault>, slot: u32, value: f64, domain: u32) {
    let domain = match domain {
        0 => Domain::Denominator,
        1 => Domain::Root,
        _ => Domain::Log,
    };
    // SAFETY: `f` is the pass's `fault` argument, a `&mut` the caller
    // holds for the whole pass and lends to nothing else meanwhile.
    let f = unsafe { &mut *f };
    f.get_or_insert(EvalFault::Domain {
        slot,
        value,
        domain,
    });
}

/// `r·f(v/r)` by the tape's own function.
fn call(f: FixedFunction, r: f64, out: u32, v: f64, fault: *mut Option<EvalFault>) -> f64 {
    // SAFETY: as in `fault`.
    function(f, r, out, v, unsafe { &mut *fault })
}

extern "C" fn sin(r: f64, out: u32, v: f64, fault: *mut Option<EvalFault>) -> f64 {
    call(FixedFunction::Sin, r, out, v, fault)
}

extern "C" fn cos(r: f64, out: u32, v: f64, fault: *mut Option<EvalFault>) -> f64 {
    call(FixedFunction::Cos, r, out, v, fault)
}

extern "C" fn log(r: f64, out: u32, v: f64, fault: *mut Option<EvalFault>) -> f64 {
    call(FixedFunction::Log, r, out, v, fault)
}

/// The logarithm's value alone: its domain is checked by the code, at
/// the end of the pass's instructions, in the tape's order of faults.
extern "C" fn log_quiet(r: f64, v: f64) -> f64 {
    function(FixedFunction::Log, r, 0, v, &mut None)
}

/// `f64::min`, whose result at `±0` and NaN is the host's own.
extern "C" fn min(a: f64, b: f64) -> f64 {
    a.min(b)
}

/// A function generator's guard, as `Tape::guards` computes it.
extern "C" fn dfg_guard(p: *const (f64, f64), n: usize, raw: u32, v: f64) -> f64 {
    // SAFETY: `p..p + n` is the generator's breakpoints in the code's own
    // copy of the tape's table (the module's constants), alive while the
    // code runs.
    let p = unsafe { std::slice::from_raw_parts(p, n) };
    let (lower, upper) = dfg_edges(p, raw as usize, v);
    lower.min(upper)
}

/// Any other switch's guard: [`Program::guard`].
#[allow(clippy::too_many_arguments)]
extern "C" fn other_guard(
    prog: *const Program,
    i: u32,
    sig: *const f64,
    n: usize,
    modes: *const SwitchMode,
    s0: f64,
    s1: f64,
    hyst: f64,
) -> f64 {
    // SAFETY: the code passes the program it was compiled for, its signal
    // buffer (at least `n`, the tape's slots, long) and its modes (at
    // least `n_switches`, asserted with the signals' length; `i` is below
    // it).
    let (prog, sig, m) = unsafe {
        (
            &*prog,
            std::slice::from_raw_parts(sig, n),
            *modes.add(i as usize),
        )
    };
    prog.guard(i as usize, sig, m, (s0, s1), hyst)
}
