//! The code generator: one Cranelift function for an evaluation (see the
//! module documentation of `native`).

use super::helpers;
use crate::compile::eval::errors::Errors;
use crate::compile::eval::switch::SwitchMode;
use crate::compile::eval::tape::{Deriv, FTerm, Guard, Ins, Tape};
use crate::compile::program::{Domain, EvalFault, Program, Slot};
use crate::patch::FixedFunction;
use cranelift_codegen::ir::condcodes::{FloatCC, IntCC};
use cranelift_codegen::ir::{types, AbiParam, Block, FuncRef, InstBuilder, MemFlags, Signature};
use cranelift_codegen::ir::{GlobalValue, Type, Value};
use cranelift_codegen::settings::{self, Configurable};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::{JITBuilder, JITModule};
use cranelift_module::{default_libcall_names, DataDescription, Linkage, Module};
use std::collections::HashMap;

/// The evaluation: `(x, sig, dx, modes, guards, frame, alpha)`, returning 0 when it has evaluated, or `1 + c` (nothing done)
/// when it was asked to look for a slide (`SLIDES`) and comparator `c`
/// slides. `guards` null: no guards.
pub(super) type EvalFn = unsafe extern "C" fn(
    *const f64,
    *mut f64,
    *mut f64,
    *const SwitchMode,
    *mut f64,
    *const Frame,
    f64,
) -> u32;

/// What an evaluation reads besides its buffers and the weight: the flags,
/// and what the out-of-line paths need (the fault record, the program for
/// `Program::guard`, a slide's rates): read
/// where needed, never held in a register through the evaluation.
#[repr(C)]
pub(super) struct Frame {
    pub(super) fault: *mut Option<EvalFault>,
    pub(super) prog: *const Program,
    /// `Workspace::sdot`.
    pub(super) sdot: [f64; 2],
    /// The noise (`Workspace::noise`, `n_slots` long on either machine,
    /// filled for the evaluation's time): read by the imperfect machine's
    /// code only.
    pub(super) noise: *const f64,
    /// The limits' flags (`Workspace::clipped`, `n_slots` long on every
    /// machine): written by a realistic machine's code only.
    pub(super) clipped: *mut bool,
    /// `OPERATE` and `SLIDES`.
    pub(super) flags: u32,
}

/// `Frame::flags`: the integrators integrate (their inputs into `dx`, not 0).
pub(super) const OPERATE: u32 = 1;
/// `Frame::flags`: return `1 + c` before anything else if comparator `c`
/// slides (the first of `Tape::comparators` that does, as `Tape::sliding`).
pub(super) const SLIDES: u32 = 2;

const FRAME_FAULT: i32 = std::mem::offset_of!(Frame, fault) as i32;
const FRAME_PROG: i32 = std::mem::offset_of!(Frame, prog) as i32;
const FRAME_FLAGS: i32 = std::mem::offset_of!(Frame, flags) as i32;
const FRAME_SDOT: i32 = std::mem::offset_of!(Frame, sdot) as i32;
const FRAME_NOISE: i32 = std::mem::offset_of!(Frame, noise) as i32;
const FRAME_CLIPPED: i32 = std::mem::offset_of!(Frame, clipped) as i32;

/// A tape's native code and the JIT memory it lives in.
pub(in crate::compile::eval) struct Jit {
    /// `Some` until dropped: the memory of `eval`.
    module: Option<JITModule>,
    pub(super) eval: EvalFn,
    pub(super) n_slots: usize,
    pub(super) n_switches: usize,
    pub(super) n_states: usize,
    /// The machine the pass is `Tape::pass::<IMP, SAT>` of: `IMP`, the
    /// imperfect machine's (reading the noise), and `SAT`, a realistic
    /// one's (writing the limits' flags).
    pub(super) machine: (bool, bool),
}

// SAFETY: after `finalize_definitions` the module's memory is only executed
// (never written) and the functions keep no state of their own: they read
// and write only what their arguments point to, so any number of threads
// may call them at once. The module itself (its symbol tables, not `Sync`)
// is touched again only by `Drop`, which has the one reference.
unsafe impl Send for Jit {}
// SAFETY: as for `Send`.
unsafe impl Sync for Jit {}

impl Drop for Jit {
    fn drop(&mut self) {
        if let Some(m) = self.module.take() {
            // SAFETY: `eval` is called only through `&self`,
            // and no reference to `self` outlives this drop: nothing can
            // call into the memory freed here, or be running in it.
            unsafe { m.free_memory() };
        }
    }
}

/// The byte of `m`'s discriminant (`SwitchMode` is `repr(u8)`: a tag byte,
/// then a segment's number).
pub(super) const fn tag(m: SwitchMode) -> u8 {
    // SAFETY: a `repr(u8)` enum starts with its `u8` discriminant (the
    // primitive representation of an enum with fields, RFC 2195).
    unsafe { *(&m as *const SwitchMode).cast::<u8>() }
}

const _: () = assert!(std::mem::size_of::<SwitchMode>() == 2);

/// Compile `tape` (of a realistic machine if `sat`: its amplifiers
/// saturate), or why Cranelift cannot (no back end for this host).
pub(super) fn compile(tape: &Tape, sat: bool) -> Result<Jit, String> {
    let mut flags = settings::builder();
    let set = |f: &mut settings::Builder, k: &str, v: &str| {
        f.set(k, v).map_err(|e| format!("cranelift flag {k}: {e}"))
    };
    set(&mut flags, "opt_level", "speed")?;
    set(&mut flags, "is_pic", "false")?;
    set(&mut flags, "use_colocated_libcalls", "false")?;
    // the helpers the code calls never unwind (a panic in an `extern "C"`
    // function aborts)
    set(&mut flags, "unwind_info", "false")?;
    let verify = if cfg!(debug_assertions) {
        "true"
    } else {
        "false"
    };
    set(&mut flags, "enable_verifier", verify)?;
    let isa = cranelift_native::builder()
        .map_err(|e| format!("no native back end: {e}"))?
        .finish(settings::Flags::new(flags))
        .map_err(|e| format!("cranelift: {e}"))?;
    let mut jb = JITBuilder::with_isa(isa, default_libcall_names());
    for (name, f) in helpers::symbols() {
        jb.symbol(name, f);
    }
    let mut module = JITModule::new(jb);
    let ptr = module.target_config().pointer_type();
    let cc = module.isa().default_call_conv();
    let err = |e: cranelift_module::ModuleError| format!("cranelift: {e:?}");
    // the constants both functions read: gains, values, the sign bit, the
    // breakpoints (read-only data of the module's own)
    let data = module
        .declare_data("constants", Linkage::Local, false, false)
        .map_err(err)?;
    let mut table = Table::new(tape);

    let mut ctx = module.make_context();
    let mut fbc = FunctionBuilderContext::new();
    let dump = std::env::var_os("ANACOMP_JIT_DUMP").is_some();

    // the evaluation: one function
    let mut s = Signature::new(cc);
    for t in [ptr, ptr, ptr, ptr, ptr, ptr, types::F64] {
        s.params.push(AbiParam::new(t));
    }
    s.returns.push(AbiParam::new(types::I32));
    ctx.func.signature = s.clone();
    let eval_id = module
        .declare_function("eval", Linkage::Local, &s)
        .map_err(err)?;
    {
        let refs = Helpers::declare(&mut module, &mut ctx.func, cc, ptr)?;
        let gv = module.declare_data_in_func(data, &mut ctx.func);
        let b = FunctionBuilder::new(&mut ctx.func, &mut fbc);
        PassGen::new(b, tape, sat, refs, ptr, gv, &mut table).emit();
    }
    if dump {
        ctx.set_disasm(true);
    }
    module.define_function(eval_id, &mut ctx).map_err(err)?;
    if dump {
        eprintln!(
            "{}",
            ctx.compiled_code()
                .and_then(|c| c.vcode.clone())
                .unwrap_or_default()
        );
    }
    module.clear_context(&mut ctx);

    let mut desc = DataDescription::new();
    desc.set_align(16);
    desc.define(table.bytes().into_boxed_slice());
    module.define_data(data, &desc).map_err(err)?;
    module.finalize_definitions().map_err(err)?;
    let eval = module.get_finalized_function(eval_id);
    Ok(Jit {
        module: Some(module),
        // SAFETY: `eval` was defined with `EvalFn`'s signature in the host's
        // default calling convention, which is `extern "C"`.
        eval: unsafe { std::mem::transmute::<*const u8, EvalFn>(eval) },
        n_slots: tape.n_slots,
        n_switches: tape.n_switches,
        n_states: tape.states.len(),
        machine: (tape.errors.is_some(), sat),
    })
}

/// The module's read-only constants: the tape's breakpoints first (at
/// the tape's indices), then every other number the code reads, once each.
struct Table {
    vals: Vec<f64>,
    index: HashMap<u64, usize>,
}

impl Table {
    fn new(tape: &Tape) -> Table {
        let vals: Vec<f64> = tape.points.iter().flat_map(|&(x, y)| [x, y]).collect();
        Table {
            vals,
            index: HashMap::new(),
        }
    }

    /// The byte offset of `v` in the table.
    fn offset(&mut self, v: f64) -> i32 {
        let n = self.vals.len();
        let i = *self.index.entry(v.to_bits()).or_insert(n);
        if i == n {
            self.vals.push(v);
        }
        i32::try_from(i * 8).expect("constants fit 2 GiB")
    }

    fn bytes(&self) -> Vec<u8> {
        self.vals.iter().flat_map(|v| v.to_ne_bytes()).collect()
    }
}

/// The bits of `−0.0`: `x ^ SIGN` is `−x`, to the bit (NaN too).
const SIGN: f64 = -0.0;

/// The flags of a read of the constants.
fn konst() -> MemFlags {
    MemFlags::trusted().with_readonly()
}

/// The Rust functions the code calls, declared in one function.
struct Helpers {
    fault: FuncRef,
    sin: FuncRef,
    cos: FuncRef,
    log: FuncRef,
    log_quiet: FuncRef,
    min: FuncRef,
    dfg_guard: FuncRef,
    other_guard: FuncRef,
}

impl Helpers {
    fn declare(
        module: &mut JITModule,
        func: &mut cranelift_codegen::ir::Function,
        cc: cranelift_codegen::isa::CallConv,
        ptr: Type,
    ) -> Result<Helpers, String> {
        let f64_ = types::F64;
        let mut one = |name: &str, params: &[Type], ret: Option<Type>| {
            let mut s = Signature::new(cc);
            s.params.extend(params.iter().map(|&t| AbiParam::new(t)));
            s.returns.extend(ret.map(AbiParam::new));
            let id = module
                .declare_function(name, Linkage::Import, &s)
                .map_err(|e| e.to_string())?;
            Ok::<FuncRef, String>(module.declare_func_in_func(id, func))
        };
        let func_sig = [f64_, types::I32, f64_, ptr];
        Ok(Helpers {
            fault: one(helpers::FAULT, &[ptr, types::I32, f64_, types::I32], None)?,
            sin: one(helpers::SIN, &func_sig, Some(f64_))?,
            cos: one(helpers::COS, &func_sig, Some(f64_))?,
            log: one(helpers::LOG, &func_sig, Some(f64_))?,
            log_quiet: one(helpers::LOG_QUIET, &[f64_, f64_], Some(f64_))?,
            min: one(helpers::MIN, &[f64_, f64_], Some(f64_))?,
            dfg_guard: one(
                helpers::DFG_GUARD,
                &[ptr, ptr, types::I32, f64_],
                Some(f64_),
            )?,
            other_guard: one(
                helpers::OTHER_GUARD,
                &[ptr, types::I32, ptr, ptr, ptr, f64_, f64_, f64_],
                Some(f64_),
            )?,
        })
    }
}

/// A slot's byte offset in the signal buffer.
fn off(s: Slot) -> i32 {
    // below `n_slots` (checked by `Tape::new`), a buffer the process holds
    i32::try_from(s as usize * 8).expect("a slot's offset fits 2 GiB")
}

/// Switch `i`'s mode's tag byte's offset.
fn mode_off(i: u32) -> i32 {
    i32::try_from(i as usize * std::mem::size_of::<SwitchMode>()).expect("switches fit 2 GiB")
}

/// The memory flags of every access to the caller's buffers: aligned, in
/// bounds (asserted per pass), never trapping.
fn mem() -> MemFlags {
    MemFlags::trusted()
}

/// The tags the code compares modes with.
struct Tags {
    hi: i64,
    below: i64,
    above: i64,
    non_negative: i64,
}

impl Tags {
    fn new() -> Tags {
        let t = |m| i64::from(tag(m));
        Tags {
            hi: t(SwitchMode::Hi),
            below: t(SwitchMode::Below),
            above: t(SwitchMode::Above),
            non_negative: t(SwitchMode::NonNegative),
        }
    }
}

const _: () = assert!(tag(SwitchMode::Lo) == 0 && tag(SwitchMode::Hi) == 1);

/// Switch `i`'s mode's tag, as an `i32`.
fn load_tag(b: &mut FunctionBuilder, modes: Value, i: u32) -> Value {
    b.ins().uload8(types::I32, mem(), modes, mode_off(i))
}

/// The modes a switch's kind has, whose `SwitchMode::raw` the code reads
/// in line (any other, out of line).
#[derive(Clone, Copy)]
enum Kind {
    /// A function generator's `Segment(k)`: `k`.
    Segments,
    /// A limiter's or dead zone's `Below`, `Between`, `Above`: 0, 1, 2.
    Bands,
}

/// `SwitchMode::raw` of switch `i`'s mode, as an `i32`: in line for a mode
/// of its `kind`, out of line for any other (a mode of another kind's).
fn load_raw(b: &mut FunctionBuilder, modes: Value, i: u32, kind: Kind) -> Value {
    let tag = load_tag(b, modes, i);
    let k = b.ins().uload8(types::I32, mem(), modes, mode_off(i) + 1);
    let (ok, raw) = match kind {
        Kind::Segments => {
            let seg = i64::from(self::tag(SwitchMode::Segment(0)));
            (b.ins().icmp_imm(IntCC::Equal, tag, seg), k)
        }
        Kind::Bands => {
            // the three tags are consecutive (asserted below), `raw` their
            // distance from `Below`'s
            let below = i64::from(self::tag(SwitchMode::Below));
            let r = b.ins().iadd_imm(tag, -below);
            (b.ins().icmp_imm(IntCC::UnsignedLessThanOrEqual, r, 2), r)
        }
    };
    let cold = b.create_block();
    let join = b.create_block();
    b.append_block_param(join, types::I32);
    b.ins().brif(ok, join, &[raw.into()], cold, &[]);
    b.switch_to_block(cold);
    b.set_cold_block(cold);
    let raw = raw_of(b, tag, k);
    b.ins().jump(join, &[raw.into()]);
    b.switch_to_block(join);
    b.block_params(join)[0]
}

const _: () = assert!(
    tag(SwitchMode::Between) == tag(SwitchMode::Below) + 1
        && tag(SwitchMode::Above) == tag(SwitchMode::Below) + 2
        && SwitchMode::Below.raw() == 0
        && SwitchMode::Between.raw() == 1
        && SwitchMode::Above.raw() == 2
);

/// `SwitchMode::raw` of any mode, from its tag and its segment's byte.
fn raw_of(b: &mut FunctionBuilder, tag: Value, k: Value) -> Value {
    let mut raw = b.ins().iconst(types::I32, 0);
    for (m, r) in [
        (SwitchMode::Hi, 1),
        (SwitchMode::Sliding, 2),
        (SwitchMode::Between, 1),
        (SwitchMode::Above, 2),
        (SwitchMode::NonNegative, 1),
    ] {
        let is = b.ins().icmp_imm(IntCC::Equal, tag, i64::from(self::tag(m)));
        let r = b.ins().iconst(types::I32, r);
        raw = b.ins().select(is, r, raw);
    }
    let is_segment = b.ins().icmp_imm(
        IntCC::Equal,
        tag,
        i64::from(self::tag(SwitchMode::Segment(0))),
    );
    b.ins().select(is_segment, k, raw)
}

/// `a.min(b)` as the host's `f64::min`: the smaller where they are
/// ordered and differ; equal (`±0`) or unordered, the helper decides, out
/// of line.
fn min_exact(b: &mut FunctionBuilder, h: &Helpers, x: Value, y: Value) -> Value {
    let lt = b.ins().fcmp(FloatCC::LessThan, x, y);
    let gt = b.ins().fcmp(FloatCC::GreaterThan, x, y);
    let fast = b.ins().select(lt, x, y);
    let ordered = b.ins().bor(lt, gt);
    let cold = b.create_block();
    let join: Block = b.create_block();
    b.append_block_param(join, types::F64);
    b.ins().brif(ordered, join, &[fast.into()], cold, &[]);
    b.switch_to_block(cold);
    b.set_cold_block(cold);
    b.seal_block(cold);
    let call = b.ins().call(h.min, &[x, y]);
    let m = b.inst_results(call)[0];
    b.ins().jump(join, &[m.into()]);
    b.switch_to_block(join);
    b.seal_block(join);
    b.block_params(join)[0]
}

/// How many instructions a signal is kept in a register after it is
/// computed or read; after that it is read again from its slot (it is
/// there: every signal is stored). A longer life makes more values live at
/// once than x86-64's 16 registers hold, and the spills cost more than
/// the reads (measured: callgrind on the unscaled copying patch).
const WINDOW: u32 = 3;

/// A domain check of the pass: `sig[input] cc 0` faults element `out`.
#[derive(Clone, Copy)]
struct Check {
    input: Slot,
    out: Slot,
    cc: FloatCC,
    domain: Domain,
}

/// Whether every domain check can wait for the end of the instructions:
/// its input is written by no instruction at or after the check's, so the
/// slot holds the checked value then (the program is well ordered, as
/// every compiled one is). Otherwise each is made where the tape makes it.
fn checks_can_wait(tape: &Tape) -> bool {
    let mut last: Vec<Option<usize>> = vec![None; tape.n_slots];
    let mut write = |s: Slot, i: usize| last[s as usize] = Some(i);
    for (i, ins) in tape.ins.iter().enumerate() {
        for s in ins_writes(tape, ins) {
            write(s, i);
        }
    }
    let n = tape.ins.len();
    let plain = |t: &FTerm| t.k == 1.0 && t.pot == t.src;
    for d in &tape.derivs {
        let ts: Vec<FTerm> = match *d {
            Deriv::One(t) => vec![t],
            Deriv::Two(a, b) => vec![a, b],
            Deriv::Many { start, end } => tape.deriv_terms[start as usize..end as usize].to_vec(),
        };
        ts.iter()
            .filter(|t| !plain(t))
            .for_each(|t| write(t.pot, n));
    }
    if let Some(ones) = &tape.deriv_ones {
        ones.pots
            .iter()
            .filter(|t| !plain(t))
            .for_each(|t| write(t.pot, n));
    }
    tape.ins
        .iter()
        .enumerate()
        .all(|(i, ins)| check_of(ins).is_none_or(|c| last[c.input as usize].is_none_or(|j| j < i)))
}

/// The slots `ins` writes: its output and its fused pots.
fn ins_writes(tape: &Tape, ins: &Ins) -> Vec<Slot> {
    let fused: &[FTerm] = match *ins {
        Ins::SumF1 { ref t, .. } => std::slice::from_ref(t),
        Ins::SumF2 { start, .. } => &tape.fterms[start as usize..start as usize + 2],
        Ins::SumF { start, end, .. } => &tape.fterms[start as usize..end as usize],
        _ => &[],
    };
    // a plain term stores nothing (see `PassGen::fused`)
    let mut w: Vec<Slot> = fused
        .iter()
        .filter(|t| !(t.k == 1.0 && t.pot == t.src))
        .map(|t| t.pot)
        .collect();
    w.push(out_of(ins));
    w
}

fn out_of(ins: &Ins) -> Slot {
    match *ins {
        Ins::Scale { out, .. }
        | Ins::Sum1 { out, .. }
        | Ins::Sum2 { out, .. }
        | Ins::SumN { out, .. }
        | Ins::SumF1 { out, .. }
        | Ins::SumF2 { out, .. }
        | Ins::SumF { out, .. }
        | Ins::Mul { out, .. }
        | Ins::Div { out, .. }
        | Ins::Root { out, .. }
        | Ins::Func { out, .. }
        | Ins::Relay { out, .. }
        | Ins::SignedRoot { out, .. }
        | Ins::Abs { out, .. }
        | Ins::Dfg { out, .. }
        | Ins::Band { out, .. } => out,
    }
}

/// The domain check of `ins`, if it has one.
fn check_of(ins: &Ins) -> Option<Check> {
    match *ins {
        Ins::Div { out, law } => Some(Check {
            input: law.den,
            out,
            cc: FloatCC::LessThanOrEqual,
            domain: Domain::Denominator,
        }),
        Ins::Root { out, input, .. } => Some(Check {
            input,
            out,
            cc: FloatCC::LessThan,
            domain: Domain::Root,
        }),
        Ins::Func {
            out,
            input,
            f: FixedFunction::Log,
            ..
        } => Some(Check {
            input,
            out,
            cc: FloatCC::LessThanOrEqual,
            domain: Domain::Log,
        }),
        _ => None,
    }
}

/// A signal held in a register: its value and the instruction it was
/// computed or read at.
#[derive(Clone, Copy)]
struct Held {
    v: Value,
    at: u32,
}

/// The pass's generator: each signal kept in a register for the next few
/// instructions (`WINDOW`), every one stored into its slot (the caller
/// reads them all after the pass).
struct PassGen<'a, 'b, 't> {
    b: FunctionBuilder<'b>,
    tape: &'a Tape,
    h: Helpers,
    tags: Tags,
    ptr: Type,
    table: &'t mut Table,
    /// The constants' address.
    k: Value,
    /// Per slot, its value in a register, if it is still held.
    vals: Vec<Option<Held>>,
    /// The instruction being generated.
    now: u32,
    /// The domain checks left for the end of the instructions, in order.
    checks: Option<Vec<Check>>,
    x: Value,
    sig: Value,
    dx: Value,
    modes: Value,
    /// Where the guards go; null for none.
    guards: Value,
    frame: Value,
    alpha: Value,
    /// `Frame::flags`.
    flags: Value,
    /// Nonzero when operating.
    operate: Value,
    /// The imperfect machine's errors (the tape's), and its noise buffer
    /// (`n_slots` long): `None` on the plain machine.
    imp: Option<(&'a Errors, Value)>,
    /// A realistic machine's flags of the limits (`n_slots` long): `None`
    /// on a machine that does not saturate.
    clipped: Option<Value>,
}

impl<'a, 'b, 't> PassGen<'a, 'b, 't> {
    fn new(
        mut b: FunctionBuilder<'b>,
        tape: &'a Tape,
        sat: bool,
        h: Helpers,
        ptr: Type,
        gv: GlobalValue,
        table: &'t mut Table,
    ) -> Self {
        let entry = b.create_block();
        b.append_block_params_for_function_params(entry);
        b.switch_to_block(entry);
        b.seal_block(entry);
        let p = b.block_params(entry).to_vec();
        let k = b.ins().symbol_value(ptr, gv);
        let flags = b.ins().load(types::I32, mem(), p[5], FRAME_FLAGS);
        let operate = b.ins().band_imm(flags, i64::from(OPERATE));
        // the imperfect machine's noise buffer, once
        let imp = tape.errors.as_ref().map(|e| {
            let noise = b.ins().load(ptr, mem(), p[5], FRAME_NOISE);
            (e, noise)
        });
        // a realistic machine's flags, once
        let clipped = sat.then(|| b.ins().load(ptr, mem(), p[5], FRAME_CLIPPED));
        PassGen {
            b,
            tape,
            h,
            tags: Tags::new(),
            ptr,
            table,
            k,
            vals: vec![None; tape.n_slots],
            now: 0,
            checks: checks_can_wait(tape).then(Vec::new),
            x: p[0],
            sig: p[1],
            dx: p[2],
            modes: p[3],
            guards: p[4],
            frame: p[5],
            alpha: p[6],
            flags,
            operate,
            imp,
            clipped,
        }
    }

    /// The constant `v`: `0` made in a register, any other read from the
    /// table (an operand of the instruction that uses it).
    fn f(&mut self, v: f64) -> Value {
        if v.to_bits() == 0 {
            return self.b.ins().f64const(0.0);
        }
        let o = self.table.offset(v);
        self.b.ins().load(types::F64, konst(), self.k, o)
    }

    /// Slot `s`'s value: held, or read from the slot.
    fn get(&mut self, s: Slot) -> Value {
        if let Some(h) = self.vals[s as usize] {
            if self.now - h.at <= WINDOW {
                return h.v;
            }
        }
        let v = self.b.ins().load(types::F64, mem(), self.sig, off(s));
        self.vals[s as usize] = Some(Held { v, at: self.now });
        v
    }

    fn set(&mut self, s: Slot, v: Value) {
        self.b.ins().store(mem(), v, self.sig, off(s));
        self.vals[s as usize] = Some(Held { v, at: self.now });
    }

    /// Nothing held survives a call (every float register is the callee's
    /// to clobber): read again after it.
    fn forget(&mut self) {
        self.vals.fill(None);
    }

    /// `a·b` (`b` itself for `a = 1`: `1·b` is `b` to the bit, for every
    /// `b` but a signalling NaN, which no arithmetic makes)
    fn mul(&mut self, a: f64, b: Value) -> Value {
        if a == 1.0 {
            return b;
        }
        let a = self.f(a);
        self.b.ins().fmul(a, b)
    }

    /// `−v`, to the bit: the sign flipped.
    fn neg(&mut self, v: Value) -> Value {
        let m = self.f(SIGN);
        self.b.ins().bxor(v, m)
    }

    /// A junction's term's signal: a fused pot's `k·x`, stored into its
    /// slot (a plain term, `k = 1` and `pot = src`, stores nothing: `1·x`
    /// is `x` and its slot holds it already).
    fn fused(&mut self, t: FTerm) -> Value {
        let x = self.get(t.src);
        if t.k == 1.0 && t.pot == t.src {
            return x;
        }
        let p = self.mul(t.k, x);
        self.set(t.pot, p);
        p
    }

    /// `Σ g·fused(t)` left to right (a sum from `−0.0`: the first term is
    /// the sum of one).
    fn sum_fused(&mut self, ts: &[FTerm]) -> Value {
        let mut acc = None;
        for &t in ts {
            let p = self.fused(t);
            let v = self.mul(t.g, p);
            acc = Some(match acc {
                None => v,
                Some(a) => self.b.ins().fadd(a, v),
            });
        }
        acc.unwrap_or_else(|| self.f(-0.0))
    }

    /// Check `c` on value `v`: left for the end of the instructions, or
    /// (if checks cannot wait) made here.
    fn check(&mut self, c: Check, v: Value) {
        if let Some(checks) = &mut self.checks {
            checks.push(c);
            return;
        }
        self.check_now(c, v);
    }

    /// `v cc 0`: record the domain fault of `c.out` (the first of a pass
    /// stays), out of line.
    fn check_now(&mut self, c: Check, v: Value) {
        let zero = self.b.ins().f64const(0.0);
        let bad = self.b.ins().fcmp(c.cc, v, zero);
        let cold = self.b.create_block();
        let cont = self.b.create_block();
        self.b.ins().brif(bad, cold, &[], cont, &[]);
        self.b.switch_to_block(cold);
        self.b.set_cold_block(cold);
        self.b.seal_block(cold);
        let slot = self.b.ins().iconst(types::I32, i64::from(c.out));
        let d = self
            .b
            .ins()
            .iconst(types::I32, i64::from(helpers::domain_code(c.domain)));
        let fault = self.fault();
        self.b.ins().call(self.h.fault, &[fault, slot, v, d]);
        self.b.ins().jump(cont, &[]);
        self.b.switch_to_block(cont);
        self.b.seal_block(cont);
        self.forget();
    }

    /// `v.max(0.0)`: `v` if above zero, else `+0.0` (a NaN, `−0.0` too),
    /// as `f64::max` against a constant zero compiles on x86-64 (`maxsd v,
    /// 0`) and AArch64 (`fmaxnm`); the tests hold it to the tape at `±0`.
    fn max0(&mut self, v: Value) -> Value {
        let zero = self.b.ins().f64const(0.0);
        let pos = self.b.ins().fcmp(FloatCC::GreaterThan, v, zero);
        self.b.ins().select(pos, v, zero)
    }

    /// Whether `tag` is `Lo`'s or `Hi`'s (0 or 1, asserted below).
    fn lo_or_hi(&mut self, tag: Value) -> Value {
        self.b
            .ins()
            .icmp_imm(IntCC::UnsignedLessThanOrEqual, tag, 1)
    }

    /// `hi` if `tag` is the high side, `lo` if the low one, and for any
    /// other mode `cold`'s value, computed in a cold block out of line; the
    /// builder continues in the join block. A caller whose `cold` reads
    /// slots must `forget` after it (what the cold block held does not
    /// dominate the join).
    fn hi_lo_else(
        &mut self,
        tag: Value,
        hi: Value,
        lo: Value,
        cold: impl FnOnce(&mut Self) -> Value,
    ) -> Value {
        let is_hi = self.is(tag, self.tags.hi);
        let side = self.b.ins().select(is_hi, hi, lo);
        let either = self.lo_or_hi(tag);
        let cold_block = self.b.create_block();
        let join = self.b.create_block();
        self.b.append_block_param(join, types::F64);
        self.b
            .ins()
            .brif(either, join, &[side.into()], cold_block, &[]);
        self.b.switch_to_block(cold_block);
        self.b.set_cold_block(cold_block);
        let v = cold(self);
        self.b.ins().jump(join, &[v.into()]);
        self.b.switch_to_block(join);
        self.b.block_params(join)[0]
    }

    /// Whether `tag` is `t`.
    fn is(&mut self, tag: Value, t: i64) -> Value {
        self.b.ins().icmp_imm(IntCC::Equal, tag, t)
    }

    /// The fault record's address, read from the frame (for a call).
    fn fault(&mut self) -> Value {
        self.b.ins().load(self.ptr, mem(), self.frame, FRAME_FAULT)
    }

    /// A call of a fixed function's helper: `r·f(v/r)`.
    fn call_function(&mut self, f: FuncRef, r: f64, out: Slot, v: Value) -> Value {
        let r = self.f(r);
        let out = self.b.ins().iconst(types::I32, i64::from(out));
        let fault = self.fault();
        let call = self.b.ins().call(f, &[r, out, v, fault]);
        let y = self.b.inst_results(call)[0];
        self.forget();
        y
    }

    fn emit(mut self) {
        let tape = self.tape;
        self.slides();
        // the references, then the states into their slots
        let r = self.f(tape.reference);
        self.set(0, r);
        let r = self.f(-tape.reference);
        self.set(1, r);
        for (i, &slot) in tape.states.iter().enumerate() {
            let o = i32::try_from(i * 8).expect("states fit 2 GiB");
            let v = self.b.ins().load(types::F64, mem(), self.x, o);
            // an integrator's output on the imperfect machine: its state,
            // offset and noise, `x + (o + n)`
            let v = match self.imp {
                Some((e, noise)) => {
                    let k = self.f(e.offset[slot as usize]);
                    let n = self.b.ins().load(types::F64, mem(), noise, off(slot));
                    let kn = self.b.ins().fadd(k, n);
                    self.b.ins().fadd(v, kn)
                }
                None => v,
            };
            let v = self.limit(slot, v);
            self.set(slot, v);
        }
        for &(slot, v) in &tape.consts {
            let v = self.f(v);
            self.set(slot, v);
        }
        for ins in &tape.ins {
            self.now += 1;
            self.ins(ins);
        }
        // the domain checks left to here, in the tape's order
        if let Some(checks) = self.checks.take() {
            for c in checks {
                let v = self.b.ins().load(types::F64, mem(), self.sig, off(c.input));
                self.check_now(c, v);
            }
        }
        self.now += 1;
        let tail = self.b.create_block();
        self.derivs(tail);
        self.b.switch_to_block(tail);
        // the two paths of the inputs meet here: nothing either computed
        // is held (read again)
        self.forget();
        if !tape.guards.is_empty() {
            let guards = self.b.create_block();
            let done = self.b.create_block();
            self.b.ins().brif(self.guards, guards, &[], done, &[]);
            self.b.switch_to_block(guards);
            self.all_guards();
            self.b.ins().jump(done, &[]);
            self.b.switch_to_block(done);
        }
        let zero = self.b.ins().iconst(types::I32, 0);
        self.b.ins().return_(&[zero]);
        self.b.seal_all_blocks();
        self.b.finalize();
    }

    /// With `SLIDES`: `1 + c` returned, nothing done, if comparator `c`
    /// slides (the first in `Tape::comparators` that does).
    fn slides(&mut self) {
        let tape = self.tape;
        if tape.comparators.is_empty() {
            return;
        }
        let look = self.b.create_block();
        let body = self.b.create_block();
        let asked = self.b.ins().band_imm(self.flags, i64::from(SLIDES));
        self.b.ins().brif(asked, look, &[], body, &[]);
        self.b.switch_to_block(look);
        let sliding = i64::from(tag(SwitchMode::Sliding));
        for &c in &tape.comparators {
            let t = load_tag(&mut self.b, self.modes, c);
            let is = self.is(t, sliding);
            let found = self.b.create_block();
            let next = self.b.create_block();
            self.b.ins().brif(is, found, &[], next, &[]);
            self.b.switch_to_block(found);
            self.b.set_cold_block(found);
            let r = self.b.ins().iconst(types::I32, i64::from(c) + 1);
            self.b.ins().return_(&[r]);
            self.b.switch_to_block(next);
        }
        self.b.ins().jump(body, &[]);
        self.b.switch_to_block(body);
    }

    fn ins(&mut self, ins: &Ins) {
        let tape = self.tape;
        let (out, v) = match *ins {
            Ins::Scale { out, input, k } => {
                let x = self.get(input);
                (out, self.mul(k, x))
            }
            Ins::Sum1 { out, a, ga } => {
                let a = self.get(a);
                let v = self.mul(ga, a);
                (out, self.neg(v))
            }
            Ins::Sum2 { out, a, b, ga, gb } => {
                let (a, b) = (self.get(a), self.get(b));
                let a = self.mul(ga, a);
                let b = self.mul(gb, b);
                let v = self.b.ins().fadd(a, b);
                (out, self.neg(v))
            }
            Ins::SumN { out, start, end } => {
                let ts: Vec<FTerm> = tape.terms[start as usize..end as usize]
                    .iter()
                    .map(|&t| FTerm::plain(t))
                    .collect();
                let v = self.sum_fused(&ts);
                (out, self.neg(v))
            }
            Ins::SumF1 { out, t } => {
                let v = self.sum_fused(&[t]);
                (out, self.neg(v))
            }
            Ins::SumF2 { out, start } => {
                let s = start as usize;
                let v = self.sum_fused(&tape.fterms[s..s + 2]);
                (out, self.neg(v))
            }
            Ins::SumF { out, start, end } => {
                let v = self.sum_fused(&tape.fterms[start as usize..end as usize]);
                (out, self.neg(v))
            }
            Ins::Mul { out, law } => {
                let (x, y) = (self.get(law.x), self.get(law.y));
                let kx = self.mul(law.k, x);
                let v = self.b.ins().fmul(kx, y);
                let bias = self.f(law.bias);
                (out, self.b.ins().fadd(v, bias))
            }
            Ins::Div { out, law } => {
                let d = self.get(law.den);
                self.check(check_of(ins).expect("a divider's"), d);
                let d = self.get(law.den);
                let zero = self.b.ins().f64const(0.0);
                let pos = self.b.ins().fcmp(FloatCC::GreaterThan, d, zero);
                let stand_in = self.f(f64::EPSILON * tape.reference);
                let d = self.b.ins().select(pos, d, stand_in);
                let num = self.get(law.num);
                let n = self.mul(law.k, num);
                (out, self.b.ins().fdiv(n, d))
            }
            Ins::Root { out, input, r } => {
                let v = self.get(input);
                self.check(check_of(ins).expect("a root's"), v);
                let v = self.get(input);
                let m = self.max0(v);
                let rv = self.mul(r, m);
                let s = self.b.ins().sqrt(rv);
                (out, self.neg(s))
            }
            Ins::Func { out, input, f, r } => {
                let v = self.get(input);
                let y = match f {
                    FixedFunction::Square => {
                        let vv = self.b.ins().fmul(v, v);
                        let r = self.f(r);
                        self.b.ins().fdiv(vv, r)
                    }
                    FixedFunction::Sin => self.call_function(self.h.sin, r, out, v),
                    FixedFunction::Cos => self.call_function(self.h.cos, r, out, v),
                    // the check at the end records the fault, or the
                    // function does here
                    FixedFunction::Log if self.checks.is_some() => {
                        self.checks
                            .as_mut()
                            .expect("waiting")
                            .push(check_of(ins).expect("a logarithm's"));
                        let r = self.f(r);
                        let call = self.b.ins().call(self.h.log_quiet, &[r, v]);
                        let y = self.b.inst_results(call)[0];
                        self.forget();
                        y
                    }
                    FixedFunction::Log => self.call_function(self.h.log, r, out, v),
                    FixedFunction::Sqrt | FixedFunction::Abs => v,
                };
                (out, y)
            }
            Ins::Relay {
                out,
                hi,
                lo,
                switch,
            } => {
                let tag = load_tag(&mut self.b, self.modes, switch);
                let (h, l) = (self.get(hi), self.get(lo));
                // any other mode: the weighted sides, out of line
                let v = self.hi_lo_else(tag, h, l, |s| {
                    let ah = s.b.ins().fmul(s.alpha, h);
                    let one = s.f(1.0);
                    let beta = s.b.ins().fsub(one, s.alpha);
                    let bl = s.b.ins().fmul(beta, l);
                    s.b.ins().fadd(ah, bl)
                });
                (out, v)
            }
            Ins::SignedRoot {
                out,
                input,
                switch,
                r,
            } => {
                let tag = load_tag(&mut self.b, self.modes, switch);
                let v = self.get(input);
                let m = self.max0(v);
                let rv = self.mul(r, m);
                let pos = self.b.ins().sqrt(rv);
                let nv = self.neg(v);
                let m = self.max0(nv);
                let rv = self.mul(r, m);
                let s = self.b.ins().sqrt(rv);
                let neg = self.neg(s);
                let nn = self.is(tag, self.tags.non_negative);
                (out, self.b.ins().select(nn, pos, neg))
            }
            Ins::Abs { out, input, switch } => {
                let tag = load_tag(&mut self.b, self.modes, switch);
                let v = self.get(input);
                let nv = self.neg(v);
                let nn = self.is(tag, self.tags.non_negative);
                (out, self.b.ins().select(nn, v, nv))
            }
            Ins::Dfg {
                out,
                input,
                switch,
                start,
                end,
            } => {
                // segment min(raw, len − 2) of points[start..end], the
                // table's first entries
                let raw = load_raw(&mut self.b, self.modes, switch, Kind::Segments);
                let last = self.b.ins().iconst(types::I32, i64::from(end - start - 2));
                let k = self.b.ins().umin(raw, last);
                let k = self.b.ins().uextend(self.ptr, k);
                let k = self.b.ins().imul_imm(k, 16);
                let base = self.b.ins().iadd(self.k, k);
                let o = i32::try_from(start as usize * 16).expect("points fit 2 GiB");
                let x0 = self.b.ins().load(types::F64, konst(), base, o);
                let y0 = self.b.ins().load(types::F64, konst(), base, o + 8);
                let x1 = self.b.ins().load(types::F64, konst(), base, o + 16);
                let y1 = self.b.ins().load(types::F64, konst(), base, o + 24);
                let v = self.get(input);
                let dv = self.b.ins().fsub(v, x0);
                let dy = self.b.ins().fsub(y1, y0);
                let dx = self.b.ins().fsub(x1, x0);
                let m = self.b.ins().fmul(dv, dy);
                let q = self.b.ins().fdiv(m, dx);
                (out, self.b.ins().fadd(y0, q))
            }
            Ins::Band {
                out,
                input,
                switch,
                lo,
                hi,
                dead,
            } => {
                let tag = load_tag(&mut self.b, self.modes, switch);
                let v = self.get(input);
                let (lo, hi) = (self.f(lo), self.f(hi));
                let (below, above, between) = if dead {
                    let zero = self.b.ins().f64const(0.0);
                    (self.b.ins().fsub(v, lo), self.b.ins().fsub(v, hi), zero)
                } else {
                    (lo, hi, v)
                };
                let is_above = self.is(tag, self.tags.above);
                let y = self.b.ins().select(is_above, above, between);
                let is_below = self.is(tag, self.tags.below);
                (out, self.b.ins().select(is_below, below, y))
            }
        };
        let v = self.finish(ins, out, v);
        self.set(out, v);
    }

    /// Element output `v` of `ins` into slot `out` finished as
    /// `Tape::exec` finishes it (`Post`): on the imperfect machine a
    /// multiplier's square law `v + c·(x² + y²)/ref`, a function
    /// generator's gain `v·g`, then an amplifier's offset and noise,
    /// `v + o + n`. A passive slot's `(o, n)` is `(−0, −0)` (`Errors`, and
    /// the noise buffer, `errors::passive_noise`, which the noise never
    /// writes there) and `v + (−0) + (−0)` is `v`: its output is left as
    /// it is. On the plain machine, `v`.
    fn finish(&mut self, ins: &Ins, out: Slot, v: Value) -> Value {
        let Some((e, noise)) = self.imp else {
            return self.limit(out, v);
        };
        let o = out as usize;
        let v = match *ins {
            Ins::Mul { law, .. } => {
                let (x, y) = (self.get(law.x), self.get(law.y));
                let xx = self.b.ins().fmul(x, x);
                let yy = self.b.ins().fmul(y, y);
                let sq = self.b.ins().fadd(xx, yy);
                let c = self.f(e.curve[o]);
                let csq = self.b.ins().fmul(c, sq);
                let r = self.f(self.tape.reference);
                let err = self.b.ins().fdiv(csq, r);
                self.b.ins().fadd(v, err)
            }
            Ins::Func { .. } | Ins::SignedRoot { .. } | Ins::Abs { .. } | Ins::Dfg { .. } => {
                self.mul(e.post[o].0, v)
            }
            _ => v,
        };
        if !self.tape.amp[o] {
            return v;
        }
        let k = self.f(e.offset[o]);
        let n = self.b.ins().load(types::F64, mem(), noise, off(out));
        let v = self.b.ins().fadd(v, k);
        let v = self.b.ins().fadd(v, n);
        self.limit(out, v)
    }

    /// `Post::limit`: on a realistic machine an amplifier's value `v`
    /// limited to ±reference (`f64::clamp`: below the lower bound, the
    /// bound; then above the upper, the bound; a NaN as it is), its flag
    /// set to whether the limit acts (`|v| > ref`); anything else, `v`.
    fn limit(&mut self, out: Slot, v: Value) -> Value {
        let Some(clipped) = self.clipped else {
            return v;
        };
        if !self.tape.amp[out as usize] {
            return v;
        }
        let r = self.f(self.tape.reference);
        let m = self.f(-self.tape.reference);
        let a = self.b.ins().fabs(v);
        let over = self.b.ins().fcmp(FloatCC::GreaterThan, a, r);
        self.store_flag(clipped, out, over);
        let below = self.b.ins().fcmp(FloatCC::LessThan, v, m);
        let v = self.b.ins().select(below, m, v);
        let above = self.b.ins().fcmp(FloatCC::GreaterThan, v, r);
        self.b.ins().select(above, r, v)
    }

    /// `clipped[out] = flag` (a `bool`: one byte, 0 or 1, as `fcmp` and
    /// `bor` of them give).
    fn store_flag(&mut self, clipped: Value, out: Slot, flag: Value) {
        let o = i32::try_from(out as usize).expect("slots fit 2 GiB");
        self.b.ins().store(mem(), flag, clipped, o);
    }

    /// Integrator `i`'s input `v` on a realistic machine: 0 if the
    /// integrator holds the reference and `v` would drive it on (`x ≥ ref`
    /// and `v > 0`, or `x ≤ −ref` and `v < 0`, its state `x` as the pass
    /// was given it), its flag then set; anything else, `v`.
    fn hold(&mut self, i: usize, v: Value) -> Value {
        let Some(clipped) = self.clipped else {
            return v;
        };
        let o = i32::try_from(i * 8).expect("states fit 2 GiB");
        let x = self.b.ins().load(types::F64, mem(), self.x, o);
        let (r, m) = (self.f(self.tape.reference), self.f(-self.tape.reference));
        let zero = self.b.ins().f64const(0.0);
        let top = self.b.ins().fcmp(FloatCC::GreaterThanOrEqual, x, r);
        let up = self.b.ins().fcmp(FloatCC::GreaterThan, v, zero);
        let bottom = self.b.ins().fcmp(FloatCC::LessThanOrEqual, x, m);
        let down = self.b.ins().fcmp(FloatCC::LessThan, v, zero);
        let a = self.b.ins().band(top, up);
        let b = self.b.ins().band(bottom, down);
        let held = self.b.ins().bor(a, b);
        let slot = self.tape.states[i];
        let so = i32::try_from(slot as usize).expect("slots fit 2 GiB");
        let was = self.b.ins().load(types::I8, mem(), clipped, so);
        let flag = self.b.ins().bor(was, held);
        self.store_flag(clipped, slot, flag);
        self.b.ins().select(held, zero, v)
    }

    /// Integrator `i`'s input from its junction's sum `acc`, when
    /// operating: `0 − acc` (`0.0 −`, not `−`: to the bit), on the
    /// imperfect machine `drift − gain·acc` (the capacitor's error scales
    /// the input current; the drift is the amplifier's own).
    fn input(&mut self, i: usize, acc: Value) -> Value {
        match self.imp {
            Some((e, _)) => {
                let drift = self.f(e.drift[i]);
                let ga = self.mul(e.gain[i], acc);
                self.b.ins().fsub(drift, ga)
            }
            None => {
                let zero = self.b.ins().f64const(0.0);
                self.b.ins().fsub(zero, acc)
            }
        }
    }

    /// The integrators' inputs into `dx`, then on to `tail`: the tape's
    /// common case (`Ones`, when operating) or its loop over `Deriv`.
    fn derivs(&mut self, tail: Block) {
        let tape = self.tape;
        // the tape's one-term loop serves the plain machine and the
        // imperfect one, saturating or not; a realistic machine without
        // imperfections takes the general loop
        let ones = match (&tape.deriv_ones, self.imp, self.clipped) {
            (Some(_), None, Some(_)) => None,
            (ones, ..) => ones.as_ref(),
        };
        let Some(ones) = ones else {
            let operate = self.operate;
            self.deriv_loop(Some(operate));
            self.b.ins().jump(tail, &[]);
            return;
        };
        let fast = self.b.create_block();
        let slow = self.b.create_block();
        self.b.ins().brif(self.operate, fast, &[], slow, &[]);
        // each path starts from the values held here
        let held = self.vals.clone();
        self.b.switch_to_block(fast);
        for &t in &ones.pots {
            self.fused(t);
        }
        for (i, t) in ones.terms.iter().enumerate() {
            let v = self.get(t.slot);
            let gv = self.mul(t.gain, v);
            let d = self.input(i, gv);
            let d = self.hold(i, d);
            self.store_dx(i, d);
        }
        self.b.ins().jump(tail, &[]);
        self.vals = held;
        self.b.switch_to_block(slow);
        self.deriv_loop(None);
        self.b.ins().jump(tail, &[]);
    }

    fn store_dx(&mut self, i: usize, v: Value) {
        let o = i32::try_from(i * 8).expect("states fit 2 GiB");
        self.b.ins().store(mem(), v, self.dx, o);
    }

    /// `Tape::pass`'s loop over `Deriv`: `operate` a run-time flag, or
    /// `None` when known false (every input 0, the fused pots computed).
    fn deriv_loop(&mut self, operate: Option<Value>) {
        let tape = self.tape;
        for (i, d) in tape.derivs.iter().enumerate() {
            let acc = match *d {
                Deriv::One(t) => self.sum_fused(&[t]),
                Deriv::Two(a, b) => self.sum_fused(&[a, b]),
                Deriv::Many { start, end } => {
                    self.sum_fused(&tape.deriv_terms[start as usize..end as usize])
                }
            };
            let v = match operate {
                Some(op) => {
                    let d = self.input(i, acc);
                    let zero = self.b.ins().f64const(0.0);
                    let d = self.b.ins().select(op, d, zero);
                    self.hold(i, d)
                }
                None => self.b.ins().f64const(0.0),
            };
            self.store_dx(i, v);
        }
    }
}

impl PassGen<'_, '_, '_> {
    /// Every switch's guard into `guards`: `Tape::guards`, one switch after
    /// another.
    fn all_guards(&mut self) {
        let tape = self.tape;
        for (i, guard) in tape.guards.iter().enumerate() {
            self.now += 1;
            let sw = u32::try_from(i).expect("switches are u32");
            let v = self.guard(sw, *guard);
            let o = i32::try_from(i * 8).expect("switches fit 2 GiB");
            self.b.ins().store(mem(), v, self.guards, o);
        }
    }

    /// The slide's rates, read from the frame (out of line).
    fn sdot(&mut self) -> (Value, Value) {
        let f = self.frame;
        let s0 = self.b.ins().load(types::F64, mem(), f, FRAME_SDOT);
        let s1 = self.b.ins().load(types::F64, mem(), f, FRAME_SDOT + 8);
        (s0, s1)
    }

    /// Switch `sw`'s guard.
    fn guard(&mut self, sw: u32, guard: Guard) -> Value {
        let tape = self.tape;
        match guard {
            Guard::Comparator1 { a, g } => {
                let tag = load_tag(&mut self.b, self.modes, sw);
                let x = self.get(a);
                let g = self.f(g);
                let gx = self.b.ins().fmul(g, x);
                let hy = self.b.ins().f64const(tape.hysteresis);
                let hi = self.b.ins().fadd(gx, hy);
                let lo = self.b.ins().fsub(hy, gx);
                // any other mode: the slide's attraction, out of line
                let v = self.hi_lo_else(tag, hi, lo, |s| {
                    let (s0, s1) = s.sdot();
                    let ns0 = s.b.ins().fneg(s0);
                    let call = s.b.ins().call(s.h.min, &[ns0, s1]);
                    s.b.inst_results(call)[0]
                });
                // as this guard always did: the held values let go after it
                self.forget();
                v
            }
            Guard::Sign { input } => {
                let tag = load_tag(&mut self.b, self.modes, sw);
                let v = self.get(input);
                let nv = self.neg(v);
                let nn = self.is(tag, self.tags.non_negative);
                self.b.ins().select(nn, v, nv)
            }
            Guard::Dfg { input, start, end } => {
                // `dfg_edges` for a segment inside the table; any other
                // (a mode no segment has) by the helper, as the tape does
                let raw = load_raw(&mut self.b, self.modes, sw, Kind::Segments);
                let v = self.get(input);
                let n = end - start;
                let inside =
                    self.b
                        .ins()
                        .icmp_imm(IntCC::UnsignedLessThanOrEqual, raw, i64::from(n - 2));
                let fast = self.b.create_block();
                let cold = self.b.create_block();
                let join = self.b.create_block();
                self.b.append_block_param(join, types::F64);
                self.b.ins().brif(inside, fast, &[], cold, &[]);
                self.b.switch_to_block(cold);
                self.b.set_cold_block(cold);
                let base = self.b.ins().iadd_imm(self.k, i64::from(start) * 16);
                let len = self.b.ins().iconst(self.ptr, i64::from(n));
                let call = self.b.ins().call(self.h.dfg_guard, &[base, len, raw, v]);
                let g = self.b.inst_results(call)[0];
                self.b.ins().jump(join, &[g.into()]);
                self.b.switch_to_block(fast);
                let kk = self.b.ins().uextend(self.ptr, raw);
                let kk = self.b.ins().imul_imm(kk, 16);
                let at = self.b.ins().iadd(self.k, kk);
                let o = i32::try_from(start as usize * 16).expect("points fit 2 GiB");
                let x0 = self.b.ins().load(types::F64, konst(), at, o);
                let x1 = self.b.ins().load(types::F64, konst(), at, o + 16);
                let inf = self.f(f64::INFINITY);
                let lower = self.b.ins().fsub(v, x0);
                let has_lower = self.b.ins().icmp_imm(IntCC::NotEqual, raw, 0);
                let lower = self.b.ins().select(has_lower, lower, inf);
                let upper = self.b.ins().fsub(x1, v);
                // k + 2 < n
                let has_upper =
                    self.b
                        .ins()
                        .icmp_imm(IntCC::UnsignedLessThan, raw, i64::from(n) - 2);
                let upper = self.b.ins().select(has_upper, upper, inf);
                let m = min_exact(&mut self.b, &self.h, lower, upper);
                self.b.ins().jump(join, &[m.into()]);
                self.b.switch_to_block(join);
                self.forget();
                self.b.block_params(join)[0]
            }
            Guard::Band { input, lo, hi } => {
                let raw = load_raw(&mut self.b, self.modes, sw, Kind::Bands);
                let v = self.get(input);
                let (lo, hi) = (self.f(lo), self.f(hi));
                let below = self.b.ins().fsub(lo, v);
                let above = self.b.ins().fsub(v, hi);
                let vl = self.b.ins().fsub(v, lo);
                let hv = self.b.ins().fsub(hi, v);
                let between = min_exact(&mut self.b, &self.h, vl, hv);
                self.forget();
                let is0 = self.b.ins().icmp_imm(IntCC::Equal, raw, 0);
                let is1 = self.b.ins().icmp_imm(IntCC::Equal, raw, 1);
                let y = self.b.ins().select(is1, between, above);
                self.b.ins().select(is0, below, y)
            }
            Guard::Other => {
                let i = self.b.ins().iconst(types::I32, i64::from(sw));
                let hy = self.b.ins().f64const(tape.hysteresis);
                let prog = self.b.ins().load(self.ptr, mem(), self.frame, FRAME_PROG);
                let (s0, s1) = self.sdot();
                // the tape's slots, every one `Program::guard` reads (the
                // buffer is at least as long)
                let n_sig = self.b.ins().iconst(self.ptr, tape.n_slots as i64);
                let call = self.b.ins().call(
                    self.h.other_guard,
                    &[prog, i, self.sig, n_sig, self.modes, s0, s1, hy],
                );
                self.forget();
                self.b.inst_results(call)[0]
            }
        }
    }
}
