//! The evaluation tape: the program's instructions laid out for the loop,
//! built once when the program is made.
//!
//! [`Program`]'s instruction list is the readable form (an `Op` per
//! element, summers' terms behind a range into a shared table, switched
//! elements behind a second table). The tape is the same computation laid
//! out for speed:
//!
//! - one dense 32-byte instruction per element, with every shape inline: a
//!   summer of one or two terms carries its slots and gains, a switched
//!   element its law and its switch's index;
//! - elements whose inputs are all constant (pots on `±REF` and what
//!   follows from them alone) are evaluated once, when the tape is built,
//!   by the tape's own code, and only stored on each pass (never an
//!   amplifier of a machine that adds errors to it or limits it);
//! - every slot, switch and table index is checked against the sizes once,
//!   here, and the buffers' lengths once per pass, so the reads and writes
//!   inside need no bounds checks;
//! - the integrators' inputs and the switches' guards get the same
//!   treatment.
//!
//! Every value is computed in the program's order, a sum of terms left to
//! right from `−0.0` (as `Iterator::sum` does).

use super::errors::Errors;
use super::switch::SwitchMode;
use crate::compile::program::{Op, Product, Program, Quotient, Slot, SwitchKind, Term};
use crate::patch::FixedFunction;

/// One element of the tape (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Ins {
    /// `out = k·input`.
    Scale { out: Slot, input: Slot, k: f64 },
    /// A summer of one term: `out = −(ga·a)`.
    Sum1 { out: Slot, a: Slot, ga: f64 },
    /// A summer of two terms: `out = −(ga·a + gb·b)`.
    Sum2 {
        out: Slot,
        a: Slot,
        b: Slot,
        ga: f64,
        gb: f64,
    },
    /// A summer of `terms[start..end]`.
    SumN { out: Slot, start: u32, end: u32 },
    /// A summer of one term that computes the pot feeding it.
    SumF1 { out: Slot, t: FTerm },
    /// A summer of the two terms `fterms[start]`, `fterms[start + 1]`.
    SumF2 { out: Slot, start: u32 },
    /// A summer of `fterms[start..end]`, computing the pots fused into it.
    SumF { out: Slot, start: u32, end: u32 },
    /// A multiplier.
    Mul { out: Slot, law: Product },
    /// A divider.
    Div { out: Slot, law: Quotient },
    /// `out = −√(r·in)`.
    Root { out: Slot, input: Slot, r: f64 },
    /// `out = r·f(in/r)`.
    Func {
        out: Slot,
        input: Slot,
        f: FixedFunction,
        r: f64,
    },
    /// A comparator's relay contact: `hi`, `lo`, or both weighted by the
    /// slide.
    Relay {
        out: Slot,
        hi: Slot,
        lo: Slot,
        switch: u32,
    },
    /// `sgn(in)·√(r·|in|)`, the sign frozen in the switch's mode.
    SignedRoot {
        out: Slot,
        input: Slot,
        switch: u32,
        r: f64,
    },
    /// `|in|`, the sign frozen in the switch's mode.
    Abs { out: Slot, input: Slot, switch: u32 },
    /// A diode function generator: segment `mode` of `points[start..end]`
    /// (at least two breakpoints).
    Dfg {
        out: Slot,
        input: Slot,
        switch: u32,
        start: u32,
        end: u32,
    },
    /// A limiter (`lo`, `in` or `hi` by the switch's mode) or, `dead`, a
    /// dead zone (`in − lo`, 0 or `in − hi`).
    Band {
        out: Slot,
        input: Slot,
        switch: u32,
        lo: f64,
        hi: f64,
        dead: bool,
    },
}

/// A term of a summing junction that may also compute the pot feeding
/// it: `p = k·sig[src]`, stored into `pot`, and `g·p` added. A plain term
/// `g·sig[src]` is `k = 1`, `pot = src` (`1·x` is `x` to the bit, stored
/// back unchanged), so a junction adds both kinds without a branch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct FTerm {
    pub(super) src: Slot,
    pub(super) pot: Slot,
    pub(super) k: f64,
    pub(super) g: f64,
}

impl FTerm {
    /// The plain term `t`.
    pub(super) fn plain(t: Term) -> FTerm {
        FTerm {
            src: t.slot,
            pot: t.slot,
            k: 1.0,
            g: t.gain,
        }
    }
}

/// Every integrator's one input term, for a loop without the dispatch on
/// [`Deriv`]: `pots`, the pots fused into those terms, computed first
/// (`sig[pot] = k·sig[src]`, as [`FTerm`] does), then `terms`, plain terms
/// `g·sig[slot]` (a fused one reads its pot's slot: the same value).
#[derive(Debug, Clone, PartialEq)]
pub(super) struct Ones {
    pub(super) pots: Vec<FTerm>,
    pub(super) terms: Vec<Term>,
}

/// An integrator's input: `d = 0 − Σ terms`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Deriv {
    /// One term.
    One(FTerm),
    /// Two terms.
    Two(FTerm, FTerm),
    /// `terms[start..end]` of the tape's derivative terms.
    Many { start: u32, end: u32 },
}

/// A switch's guard.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Guard {
    /// A comparator of one term: `±(g·a)` by its side.
    Comparator1 { a: Slot, g: f64 },
    /// `|in|` or the signed root: `±in` by its side.
    Sign { input: Slot },
    /// A function generator: how far its input is inside its segment of
    /// `points[start..end]`.
    Dfg { input: Slot, start: u32, end: u32 },
    /// A limiter or dead zone: how far its input is inside its region.
    Band { input: Slot, lo: f64, hi: f64 },
    /// Any other: [`Program::guard`].
    Other,
}

/// The tape (see the module documentation).
#[derive(Debug, Clone, Default, PartialEq)]
pub(in crate::compile) struct Tape {
    /// Every slot the tape names is below this; the signal buffer of a
    /// pass must be at least this long.
    pub(super) n_slots: usize,
    /// The number of switches: the modes and guards must be this long,
    /// and every switch the tape names is below it.
    pub(super) n_switches: usize,
    /// The machine unit (a divider's stand-in denominator, the limit).
    pub(super) reference: f64,
    /// The integrators' output slots, in state order.
    pub(super) states: Vec<Slot>,
    /// The constant elements' slots and values, stored before the rest.
    pub(super) consts: Vec<(Slot, f64)>,
    pub(super) ins: Vec<Ins>,
    pub(super) terms: Vec<Term>,
    pub(super) points: Vec<(f64, f64)>,
    /// The fused summers' terms.
    pub(super) fterms: Vec<FTerm>,
    pub(super) derivs: Vec<Deriv>,
    /// When every integrator has one input (the common case), those
    /// inputs, for a loop without the dispatch on `Deriv`.
    pub(super) deriv_ones: Option<Ones>,
    pub(super) deriv_terms: Vec<FTerm>,
    pub(super) guards: Vec<Guard>,
    /// The comparators' switch indices (those that can slide).
    pub(super) comparators: Vec<u32>,
    /// Per slot: an amplifier's output (gets the imperfect machine's
    /// errors, saturates on a realistic one).
    pub(super) amp: Vec<bool>,
    /// The imperfect machine's errors; `None` on the ideal machine.
    pub(super) errors: Option<Errors>,
    /// The relays' hysteresis, volts (0 on the ideal machine).
    pub(super) hysteresis: f64,
    /// The pass and guards as native code, if the program has it
    /// (`native`: no high-gain amplifier).
    pub(super) native: super::native::Code,
}

/// The slots an instruction reads and the one it writes, or why it names a
/// table entry or switch the program does not have.
fn slots(prog: &Program, op: &Op) -> Result<(Vec<Slot>, Slot), String> {
    Ok(match *op {
        Op::Sum { out, terms } => (
            terms_of(prog, terms.start, terms.end)?
                .iter()
                .map(|t| t.slot)
                .collect(),
            out,
        ),
        Op::Scale { out, input, .. }
        | Op::Root { out, input, .. }
        | Op::Func { out, input, .. } => (vec![input], out),
        Op::Mul { out, law } => (vec![law.x, law.y], out),
        Op::Div { out, law } => (vec![law.num, law.den], out),
        Op::Switched { out, switch } => match &switch_of(prog, switch)?.kind {
            SwitchKind::Comparator { hi, lo, .. } => (vec![*hi, *lo], out),
            SwitchKind::Dfg { input, .. }
            | SwitchKind::Limiter { input, .. }
            | SwitchKind::DeadZone { input, .. }
            | SwitchKind::Abs { input }
            | SwitchKind::SignedRoot { input, .. } => (vec![*input], out),
        },
    })
}

fn terms_of(prog: &Program, start: u32, end: u32) -> Result<&[Term], String> {
    prog.terms
        .get(start as usize..end as usize)
        .ok_or_else(|| format!("terms {start}..{end} of {}", prog.terms.len()))
}

fn switch_of(prog: &Program, i: u32) -> Result<&crate::compile::program::Switch, String> {
    prog.switches
        .get(i as usize)
        .ok_or_else(|| format!("switch {i} of {}", prog.switches.len()))
}

/// Whether every slot has at most one writer, written before it is read,
/// and no instruction writes a reference: then an instruction may be
/// evaluated anywhere between its inputs' writers and its first reader.
fn well_ordered(slots: &[(Vec<Slot>, Slot)], n: usize) -> bool {
    let mut writer: Vec<Option<usize>> = vec![None; n];
    for (i, (_, out)) in slots.iter().enumerate() {
        let w = &mut writer[*out as usize];
        if w.is_some() || *out < 2 {
            return false;
        }
        *w = Some(i);
    }
    slots.iter().enumerate().all(|(i, (reads, _))| {
        reads
            .iter()
            .all(|&s| writer[s as usize].is_none_or(|j| j < i))
    })
}

impl Tape {
    /// The tape of `prog`, or why the program's tables are inconsistent (a
    /// slot, switch or table entry out of range: the compiler's fault).
    pub(in crate::compile) fn new(prog: &Program) -> Result<Tape, String> {
        let errors = match &prog.imperfect {
            Some(im) => Some(Errors::new(prog, im)?),
            None => None,
        };
        let n_slots = prog.names.len();
        let n_switches = prog.switches.len();
        if n_slots < 2 || prog.saturates.len() != n_slots {
            return Err(format!(
                "{n_slots} slots, {} saturation flags",
                prog.saturates.len()
            ));
        }
        let ok = |s: Slot| {
            if (s as usize) < n_slots {
                Ok(())
            } else {
                Err(format!("slot {s} of {n_slots}"))
            }
        };
        let ops = &prog.ops;
        let slots: Vec<(Vec<Slot>, Slot)> = ops
            .iter()
            .map(|op| slots(prog, op))
            .collect::<Result<_, _>>()?;
        for (reads, out) in &slots {
            ok(*out)?;
            reads.iter().try_for_each(|&s| ok(s))?;
        }
        // the tape finishes every output but a function generator's as
        // `v + o + n` (`Errors`): none other may have a gain error
        if let Some(e) = &errors {
            for op in ops {
                let function = match *op {
                    Op::Func { .. } => true,
                    Op::Switched { switch, .. } => matches!(
                        switch_of(prog, switch)?.kind,
                        SwitchKind::Dfg { .. }
                            | SwitchKind::Abs { .. }
                            | SwitchKind::SignedRoot { .. }
                    ),
                    _ => false,
                };
                let out = op.out();
                if !function && !e.unit_gain(out) {
                    return Err(format!(
                        "a gain error on slot {out}, not a function generator's"
                    ));
                }
                // and every multiplier's output gets its errors
                if matches!(op, Op::Mul { .. }) && !prog.saturates[out as usize] {
                    return Err(format!("the multiplier on slot {out} is not an amplifier"));
                }
            }
        }
        for sw in &prog.switches {
            ok(sw.out)?;
            match &sw.kind {
                SwitchKind::Comparator {
                    terms,
                    hi,
                    lo,
                    dterms,
                } => {
                    ok(*hi)?;
                    ok(*lo)?;
                    for t in terms_of(prog, terms.start, terms.end)? {
                        ok(t.slot)?;
                    }
                    if let Some(d) = dterms {
                        let d = prog
                            .dterms
                            .get(d.range())
                            .ok_or_else(|| format!("derivative terms {}..{}", d.start, d.end))?;
                        let n = prog.integrators.len();
                        if let Some(&(s, _)) = d.iter().find(|(s, _)| *s as usize >= n) {
                            return Err(format!("state {s} of {n}"));
                        }
                    }
                }
                SwitchKind::Dfg { input, points } => {
                    ok(*input)?;
                    match prog.points.get(points.range()) {
                        Some(p) if p.len() >= 2 => {}
                        _ => return Err(format!("breakpoints {}..{}", points.start, points.end)),
                    }
                }
                SwitchKind::Limiter { input, .. }
                | SwitchKind::DeadZone { input, .. }
                | SwitchKind::Abs { input }
                | SwitchKind::SignedRoot { input, .. } => ok(*input)?,
            }
        }
        for g in &prog.high_gains {
            ok(g.out)?;
            for t in terms_of(prog, g.terms.start, g.terms.end)? {
                ok(t.slot)?;
            }
        }
        let mut tape = Tape {
            n_slots,
            n_switches,
            reference: prog.reference,
            states: prog.integrators.iter().map(|g| g.out).collect(),
            consts: Vec::new(),
            ins: Vec::with_capacity(ops.len()),
            terms: Vec::new(),
            points: Vec::new(),
            fterms: Vec::new(),
            derivs: Vec::with_capacity(prog.integrators.len()),
            deriv_ones: None,
            deriv_terms: Vec::new(),
            guards: Vec::with_capacity(n_switches),
            comparators: Vec::new(),
            amp: prog.saturates.clone(),
            hysteresis: prog.imperfect.as_ref().map_or(0.0, |im| im.hysteresis),
            errors,
            native: Default::default(),
        };
        for op in ops {
            let ins = tape.instruction(prog, op);
            tape.ins.push(ins);
        }
        // an amplifier is never constant on a machine that adds errors to
        // it or limits it
        let plain = prog.imperfect.is_none() && !prog.realistic;
        let fixed = |out: Slot| plain || !prog.saturates[out as usize];
        let ordered = well_ordered(&slots, n_slots);
        let slots = tape.fold_constants(slots, ordered, fixed);
        let mut inputs = Vec::with_capacity(prog.integrators.len());
        for g in &prog.integrators {
            ok(g.out)?;
            let t = terms_of(prog, g.terms.start, g.terms.end)?;
            t.iter().try_for_each(|t| ok(t.slot))?;
            inputs.push(t.iter().map(|&t| FTerm::plain(t)).collect());
        }
        // a pot is computed by the first junction that reads it, and so is
        // an inverter or gain on the plain machine (elsewhere an amplifier's
        // output gets errors or a limit of its own)
        let fusable = |out: Slot| plain || !prog.saturates[out as usize];
        let inputs = if ordered {
            let junctions: Vec<Slot> = prog
                .high_gains
                .iter()
                .flat_map(|g| prog.terms[g.terms.range()].iter().map(|t| t.slot))
                .collect();
            tape.fuse_scales(&slots, inputs, &junctions, fusable)
        } else {
            inputs
        };
        for t in inputs {
            let d = match *t.as_slice() {
                [a] => Deriv::One(a),
                [a, b] => Deriv::Two(a, b),
                _ => {
                    let start = tape.deriv_terms.len() as u32;
                    tape.deriv_terms.extend_from_slice(&t);
                    Deriv::Many {
                        start,
                        end: tape.deriv_terms.len() as u32,
                    }
                }
            };
            tape.derivs.push(d);
        }
        let ones: Option<Vec<FTerm>> = tape
            .derivs
            .iter()
            .map(|d| match *d {
                Deriv::One(t) => Some(t),
                _ => None,
            })
            .collect();
        tape.deriv_ones = ones.map(|t| Ones {
            pots: t.iter().filter(|t| t.pot != t.src).copied().collect(),
            terms: t
                .iter()
                .map(|t| Term {
                    slot: t.pot,
                    gain: t.g,
                })
                .collect(),
        });
        for (i, sw) in prog.switches.iter().enumerate() {
            tape.guards.push(match &sw.kind {
                SwitchKind::Comparator { terms, .. } => {
                    tape.comparators.push(i as u32);
                    match terms_of(prog, terms.start, terms.end)? {
                        [t] => Guard::Comparator1 {
                            a: t.slot,
                            g: t.gain,
                        },
                        _ => Guard::Other,
                    }
                }
                SwitchKind::Abs { input } | SwitchKind::SignedRoot { input, .. } => {
                    Guard::Sign { input: *input }
                }
                SwitchKind::Dfg { input, points } => {
                    let start = tape.points.len() as u32;
                    tape.points.extend_from_slice(&prog.points[points.range()]);
                    Guard::Dfg {
                        input: *input,
                        start,
                        end: tape.points.len() as u32,
                    }
                }
                SwitchKind::Limiter { input, lo, hi } | SwitchKind::DeadZone { input, lo, hi } => {
                    Guard::Band {
                        input: *input,
                        lo: *lo,
                        hi: *hi,
                    }
                }
            });
        }
        tape.native = super::native::Code::new(&tape, prog);
        Ok(tape)
    }

    /// `op`'s instruction (its indices already checked).
    fn instruction(&mut self, prog: &Program, op: &Op) -> Ins {
        match *op {
            Op::Scale { out, input, k } => Ins::Scale { out, input, k },
            Op::Sum { out, terms } => match prog.terms[terms.range()] {
                [a] => Ins::Sum1 {
                    out,
                    a: a.slot,
                    ga: a.gain,
                },
                [a, b] => Ins::Sum2 {
                    out,
                    a: a.slot,
                    b: b.slot,
                    ga: a.gain,
                    gb: b.gain,
                },
                ref t => {
                    let start = self.terms.len() as u32;
                    self.terms.extend_from_slice(t);
                    Ins::SumN {
                        out,
                        start,
                        end: self.terms.len() as u32,
                    }
                }
            },
            Op::Mul { out, law } => Ins::Mul { out, law },
            Op::Div { out, law } => Ins::Div { out, law },
            Op::Root { out, input, r } => Ins::Root { out, input, r },
            Op::Func { out, input, f, r } => Ins::Func { out, input, f, r },
            Op::Switched { out, switch } => match prog.switches[switch as usize].kind {
                SwitchKind::Comparator { hi, lo, .. } => Ins::Relay {
                    out,
                    hi,
                    lo,
                    switch,
                },
                SwitchKind::SignedRoot { input, r } => Ins::SignedRoot {
                    out,
                    input,
                    switch,
                    r,
                },
                SwitchKind::Abs { input } => Ins::Abs { out, input, switch },
                SwitchKind::Dfg { input, points } => {
                    let start = self.points.len() as u32;
                    self.points.extend_from_slice(&prog.points[points.range()]);
                    Ins::Dfg {
                        out,
                        input,
                        switch,
                        start,
                        end: self.points.len() as u32,
                    }
                }
                SwitchKind::Limiter { input, lo, hi } | SwitchKind::DeadZone { input, lo, hi } => {
                    Ins::Band {
                        out,
                        input,
                        switch,
                        lo,
                        hi,
                        dead: matches!(
                            prog.switches[switch as usize].kind,
                            SwitchKind::DeadZone { .. }
                        ),
                    }
                }
            },
        }
    }

    /// Move the constant instructions out of the loop: evaluated once, in
    /// order, by the tape's own code, and kept as `(slot, value)`. An
    /// instruction is constant if it is pure (a summer, pot or multiplier),
    /// its output is one `fixed` allows, and it reads only the references
    /// and constant outputs. Storing those first changes nothing only if
    /// the program is `ordered` ([`well_ordered`]); otherwise none is
    /// folded. Returns the slots read and written by the instructions kept.
    fn fold_constants(
        &mut self,
        slots: Vec<(Vec<Slot>, Slot)>,
        ordered: bool,
        fixed: impl Fn(Slot) -> bool,
    ) -> Vec<(Vec<Slot>, Slot)> {
        if !ordered {
            return slots;
        }
        let n = self.n_slots;
        let mut writer: Vec<Option<usize>> = vec![None; n];
        for (i, (_, out)) in slots.iter().enumerate() {
            writer[*out as usize] = Some(i);
        }
        let mut constant = vec![false; slots.len()];
        let mut scratch = vec![0.0; n];
        scratch[0] = self.reference;
        scratch[1] = -self.reference;
        let mut consts = Vec::new();
        for (i, ins) in self.ins.iter().enumerate() {
            let pure = matches!(
                ins,
                Ins::Scale { .. }
                    | Ins::Sum1 { .. }
                    | Ins::Sum2 { .. }
                    | Ins::SumN { .. }
                    | Ins::Mul { .. }
            );
            constant[i] = pure
                && fixed(slots[i].1)
                && slots[i]
                    .0
                    .iter()
                    .all(|&s| s < 2 || writer[s as usize].is_some_and(|j| constant[j]));
            if constant[i] {
                consts.push((slots[i].1, self.evaluate_alone(ins, &mut scratch)));
            }
        }
        self.consts = consts;
        let mut keep = constant.iter().map(|c| !c);
        self.ins.retain(|_| keep.next() == Some(true));
        slots
            .into_iter()
            .zip(constant)
            .filter_map(|(io, c)| (!c).then_some(io))
            .collect()
    }

    /// Whether a program of this tape's kind of machine has a sliding
    /// comparator in `modes`, and which.
    #[inline]
    pub(super) fn sliding(&self, modes: &[SwitchMode]) -> Option<usize> {
        self.comparators
            .iter()
            .find(|&&c| modes[c as usize] == SwitchMode::Sliding)
            .map(|&c| c as usize)
    }
}
