//! Tests of the evaluator against a reference: the element laws written
//! out plainly, one `Op` at a time from the program's own tables, with the
//! imperfect machine's errors and a realistic machine's limits added where
//! the machine has them. The tape must compute the same signals,
//! derivatives, limit flags and faults to the bit, on every machine.

use super::switch::SwitchMode;
use super::tape::Ins;
use super::Workspace;
use crate::compile::program::{Domain, EvalFault, Op, Program, SwitchKind};
use crate::compile::{compile, compile_unchecked};
use crate::patch::io::{load, parse};

/// Every element kind but the high-gain amplifier, constants included;
/// states `A`, `B`, `C`.
pub(super) const ELEMENTS: &str = r#"
    "A": Integrator(inputs: [(from: "S2")]),
    "B": Integrator(inputs: [(from: "S1"), (from: "M", gain: 0.5)]),
    "C": Integrator(inputs: [(from: "Q"), (from: "SIN"), (from: "K2", gain: 2)]),
    "P": Pot(input: "+REF", setting: 0.25),
    "K1": Summer(inputs: [(from: "P"), (from: "-REF", gain: 0.5)]),
    "K2": Multiplier(x: "K1", y: "P"),
    "S1": Summer(inputs: [(from: "A")]),
    "S2": Summer(inputs: [(from: "A"), (from: "B", gain: -3)]),
    "S3": Summer(inputs: [(from: "A"), (from: "B"), (from: "C", gain: 0.1)]),
    "S4": Summer(inputs: [(from: "A"), (from: "B"), (from: "C"), (from: "S3", gain: 4)]),
    "N": Inverter(input: "S4"),
    "G": Gain(input: "N", gain: -2.5),
    "M": Multiplier(x: "A", y: "G"),
    "D": Summer(inputs: [(from: "B"), (from: "-REF", gain: 0.5)]),
    "Q": Divider(num: "A", den: "D"),
    "R": Root(input: "S1"),
    "SQ": Function(function: Square, input: "C"),
    "SIN": Function(function: Sin, input: "C"),
    "COS": Function(function: Cos, input: "A"),
    "LOG": Function(function: Log, input: "D"),
    "ABS": Function(function: Abs, input: "S2"),
    "SR": Function(function: Sqrt, input: "S3"),
    "CMP": Comparator(inputs: [(from: "A")], hi: "S1", lo: "G"),
    "CMP2": Comparator(inputs: [(from: "A"), (from: "B", gain: 0.3)], hi: "+REF", lo: "-REF"),
    "F": Dfg(input: "B", points: [(-10, -5), (0, 0), (5, 10)]),
    "L": Limiter(input: "C", lo: -0.5, hi: 0.75),
    "DZ": DeadZone(input: "S2", lo: -0.25, hi: 0.5),
"#;

/// A high-gain amplifier: solved by Newton's method over the tape.
pub(super) const HIGH_GAIN: &str = r#"
    "X": Integrator(inputs: [(from: "N")]),
    "P": Pot(input: "+REF", setting: 0.5),
    "HG": HighGain(inputs: [(from: "X"), (from: "M")]),
    "M": Multiplier(x: "HG", y: "P"),
    "N": Inverter(input: "HG"),
"#;

/// A pot read by a high-gain junction and an integrator, by no
/// instruction: it must stay an instruction, computed before the junction.
const JUNCTION_POT: &str = r#"
    "X": Integrator(inputs: [(from: "N"), (from: "Q")]),
    "Q": Pot(input: "X", setting: 0.5),
    "P": Pot(input: "+REF", setting: 0.5),
    "HG": HighGain(inputs: [(from: "Q"), (from: "M")]),
    "M": Multiplier(x: "HG", y: "P"),
    "N": Inverter(input: "HG"),
"#;

/// An inverter an integrator reads first, one a summer reads first.
const AMPLIFIER_CHAIN: &str = r#"
    "X": Integrator(inputs: [(from: "N")]),
    "Y": Integrator(inputs: [(from: "S", gain: 0.5)]),
    "N": Inverter(input: "Y"),
    "G": Inverter(input: "X"),
    "S": Summer(inputs: [(from: "G"), (from: "X")]),
"#;

pub(super) fn program_on(elements: &str, machine: &str) -> Program {
    let text = format!(
        "(machine: {machine}, elements: {{ {elements} }}, record: [], \
         run: (method: Rk4(step: 0.01), duration: 0.1, record_interval: 0.1))"
    );
    compile_unchecked(&parse(&text, None).expect("parses")).expect("compiles")
}

/// The named machine with loud errors (every error visible in the
/// signals' bits), `hysteresis` volts on its relays, of `model`.
pub(super) fn imperfect_machine(hysteresis: f64, model: &str) -> String {
    format!(
        "(kind: Scaled, reference: 1.0, model: {model}, imperfections: Eai680(seed: 5, \
         noise: 1e-2, offset: 1e-2, drift: 1e-2, capacitor_tolerance: 1e-2, \
         multiplier_error: 1e-2, multiplier_nonlinearity: 1e-2, function_error: 1e-2, \
         noise_interval: 0.05, hysteresis: {hysteresis:?}))"
    )
}

/// The ideal machine or a saturating one, reference 1 (so the states
/// below, up to ±2, drive amplifiers past it).
pub(super) fn plain_machine(model: &str) -> String {
    format!("(kind: Scaled, reference: 1.0, model: {model})")
}

/// A small deterministic generator of values in [−2, 2).
pub(super) struct Lcg(pub(super) u64);
impl Lcg {
    pub(super) fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0
    }
}

pub(super) fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// What the reference computes for one pass.
struct Reference {
    sig: Vec<f64>,
    dx: Vec<f64>,
    clipped: Vec<bool>,
    fault: Option<EvalFault>,
}

/// One pass written out plainly: the states (with an integrator's offset
/// and noise, limited on a realistic machine), every instruction's law in
/// its frozen mode, each amplifier's errors and limit, the derivatives
/// (drift and capacitor error, an integrator at the reference held).
fn reference(prog: &Program, x: &[f64], operate: bool, modes: &[SwitchMode], t: f64) -> Reference {
    let n = prog.names.len();
    let r = prog.reference;
    let mut noise = super::errors::passive_noise(prog);
    if let Some(im) = &prog.imperfect {
        im.fill_noise(t, &mut im.knots(), &mut noise);
    }
    let limit = |v: f64, slot: usize, clipped: &mut Vec<bool>| {
        if prog.realistic && prog.saturates[slot] {
            clipped[slot] = v.abs() > r;
            v.clamp(-r, r)
        } else {
            v
        }
    };
    let mut sig = vec![0.0; n];
    let mut clipped = vec![false; n];
    let mut fault = None;
    sig[0] = r;
    sig[1] = -r;
    for (i, integ) in prog.integrators.iter().enumerate() {
        let o = integ.out as usize;
        let mut v = x[i];
        if let Some(im) = &prog.imperfect {
            v += im.offset[o] + noise[o];
        }
        sig[o] = limit(v, o, &mut clipped);
    }
    for op in &prog.ops {
        let o = op.out() as usize;
        let mut domain = |value: f64, domain: Domain| {
            fault.get_or_insert(EvalFault::Domain {
                slot: o as u32,
                value,
                domain,
            });
        };
        let v = match *op {
            Op::Sum { terms, .. } => -prog.sum(terms, &sig),
            Op::Scale { input, k, .. } => k * sig[input as usize],
            Op::Mul { law, .. } => law.k * sig[law.x as usize] * sig[law.y as usize] + law.bias,
            Op::Div { law, .. } => {
                let d = sig[law.den as usize];
                if d <= 0.0 {
                    domain(d, Domain::Denominator);
                }
                let d = if d > 0.0 { d } else { f64::EPSILON * r };
                law.k * sig[law.num as usize] / d
            }
            Op::Root { input, r, .. } => {
                let v = sig[input as usize];
                if v < 0.0 {
                    domain(v, Domain::Root);
                }
                -(r * v.max(0.0)).sqrt()
            }
            // the smooth functions' laws are the evaluator's own (checked
            // against their values in tests/elements.rs)
            Op::Func { input, f, r, .. } => {
                let mut fault = None;
                let v = super::run::function(f, r, o as u32, sig[input as usize], &mut fault);
                if let Some(EvalFault::Domain { value, .. }) = fault {
                    domain(value, Domain::Log);
                }
                v
            }
            Op::Switched { switch, .. } => {
                let m = modes[switch as usize];
                match &prog.switches[switch as usize].kind {
                    SwitchKind::Comparator { hi, lo, .. } => match m {
                        SwitchMode::Hi => sig[*hi as usize],
                        _ => sig[*lo as usize],
                    },
                    SwitchKind::Dfg { input, points } => {
                        let p = &prog.points[points.range()];
                        let k = (m.raw() as usize).min(p.len() - 2);
                        let ((x0, y0), (x1, y1)) = (p[k], p[k + 1]);
                        y0 + (sig[*input as usize] - x0) * (y1 - y0) / (x1 - x0)
                    }
                    SwitchKind::Limiter { input, lo, hi } => match m {
                        SwitchMode::Below => *lo,
                        SwitchMode::Above => *hi,
                        _ => sig[*input as usize],
                    },
                    SwitchKind::DeadZone { input, lo, hi } => match m {
                        SwitchMode::Below => sig[*input as usize] - lo,
                        SwitchMode::Above => sig[*input as usize] - hi,
                        _ => 0.0,
                    },
                    SwitchKind::Abs { input } => match m {
                        SwitchMode::NonNegative => sig[*input as usize],
                        _ => -sig[*input as usize],
                    },
                    SwitchKind::SignedRoot { input, r } => {
                        let v = sig[*input as usize];
                        match m {
                            SwitchMode::NonNegative => (r * v.max(0.0)).sqrt(),
                            _ => -(r * (-v).max(0.0)).sqrt(),
                        }
                    }
                }
            }
        };
        // an imperfect amplifier adds its errors, offset and noise
        let v = match &prog.imperfect {
            Some(im) if prog.saturates[o] => {
                let v = match *op {
                    Op::Mul { law, .. } => {
                        let (x, y) = (sig[law.x as usize], sig[law.y as usize]);
                        v + im.curve[o] * (x * x + y * y) / r
                    }
                    _ => v * im.scale[o],
                };
                v + im.offset[o] + noise[o]
            }
            _ => v,
        };
        sig[o] = limit(v, o, &mut clipped);
    }
    let mut dx = vec![0.0; prog.n_states()];
    for (i, integ) in prog.integrators.iter().enumerate() {
        let mut d = match (operate, &prog.imperfect) {
            (false, _) => 0.0,
            (true, Some(im)) => im.drift[i] - im.gain[i] * prog.sum(integ.terms, &sig),
            (true, None) => 0.0 - prog.sum(integ.terms, &sig),
        };
        if prog.realistic && ((x[i] >= r && d > 0.0) || (x[i] <= -r && d < 0.0)) {
            d = 0.0;
            clipped[integ.out as usize] = true;
        }
        dx[i] = d;
    }
    Reference {
        sig,
        dx,
        clipped,
        fault,
    }
}

/// The evaluator and the reference agree to the bit on signals,
/// derivatives, limit flags and faults, at random states and times, with
/// the switches in their natural modes and in random ones, in OP and IC;
/// and the guards are each switch's [`Program::guard`].
fn agree(prog: &Program, states: usize) {
    let mut ws: Workspace = prog.workspace();
    let n = prog.n_states();
    let mut dx = vec![0.0; n];
    let mut rng = Lcg(7);
    let hyst = prog.imperfect.as_ref().map_or(0.0, |im| im.hysteresis);
    for k in 0..states {
        let t = (rng.next() + 2.0) * 10.0;
        ws.t = t;
        // exact zeros of both signs too: `0.0 − x` and `−x` differ there
        let x: Vec<f64> = (0..n)
            .map(|_| match rng.next() {
                v if v < -1.5 => 0.0,
                v if v < -1.0 => -0.0,
                v => v,
            })
            .collect();
        ws.modes = prog.workspace().modes;
        prog.eval(&x, false, &mut ws, &mut dx);
        for i in 0..prog.switches.len() {
            ws.modes[i] = prog.natural_mode(i, &ws.sig, ws.modes[i]);
        }
        if k % 4 == 2 {
            // any mode, right or wrong for the state (never a slide)
            for (i, sw) in prog.switches.iter().enumerate() {
                let count = match sw.kind {
                    SwitchKind::Comparator { .. }
                    | SwitchKind::Abs { .. }
                    | SwitchKind::SignedRoot { .. } => 2.0,
                    SwitchKind::Dfg { points, .. } => f64::from(points.end - points.start - 1),
                    SwitchKind::Limiter { .. } | SwitchKind::DeadZone { .. } => 3.0,
                };
                let raw = ((rng.next() + 2.0) / 4.0 * count) as u8;
                ws.modes[i] = SwitchMode::of(&sw.kind, raw);
            }
        }
        let operate = k % 5 != 4;
        let want = reference(prog, &x, operate, &ws.modes, t);
        let before = ws.guards.clone();
        let ok = if k % 2 == 1 {
            prog.eval_rates(&x, operate, &mut ws, &mut dx)
        } else {
            prog.eval(&x, operate, &mut ws, &mut dx)
        };
        assert_eq!(ok, want.fault.is_none(), "state {k}: verdict");
        assert_eq!(ws.fault, want.fault, "state {k}: faults");
        assert_eq!(bits(&ws.sig), bits(&want.sig), "state {k}: signals");
        assert_eq!(bits(&dx), bits(&want.dx), "state {k}: derivatives");
        assert_eq!(ws.clipped, want.clipped, "state {k}: limits");
        let guards: Vec<f64> = if k % 2 == 1 {
            // `eval_rates` leaves the guards as they were
            before
        } else {
            (0..prog.switches.len())
                .map(|i| prog.guard(i, &want.sig, ws.modes[i], ws.sdot, hyst))
                .collect()
        };
        assert_eq!(bits(&ws.guards), bits(&guards), "state {k}: guards");
    }
}

#[test]
fn the_tape_computes_every_element_as_written() {
    let prog = program_on(ELEMENTS, &plain_machine("Ideal"));
    // the pot on +REF and what follows from it alone are constants
    assert_eq!(prog.tape.consts.len(), 3);
    agree(&prog, 600);
}

#[test]
fn the_tape_computes_the_imperfect_machine_as_written() {
    for h in [0.0, 1e-3] {
        let prog = program_on(ELEMENTS, &imperfect_machine(h, "Ideal"));
        let e = prog.tape.errors.as_ref().expect("errors");
        // every kind of error is there to be seen
        assert!(e.curve.iter().any(|&c| c != 0.0) && e.post.iter().any(|&(g, _)| g != 1.0));
        assert!(e.drift.iter().all(|&d| d != 0.0) && e.gain.iter().all(|&g| g != 1.0));
        assert!(prog
            .imperfect
            .as_ref()
            .is_some_and(|im| !im.noisy.is_empty()));
        // no amplifier is constant: its noise moves it
        assert_eq!(prog.tape.consts.len(), 1, "the pot alone");
        agree(&prog, 600);
    }
}

#[test]
fn the_tape_computes_the_saturating_machine_as_written() {
    for machine in [
        plain_machine("Realistic"),
        imperfect_machine(0.0, "Realistic"),
    ] {
        let prog = program_on(ELEMENTS, &machine);
        assert!(prog.realistic);
        // no amplifier is constant: its limit flag is set each pass
        assert_eq!(prog.tape.consts.len(), 1, "the pot alone");
        agree(&prog, 600);
    }
    // the limits act in these states: the test can see them
    let prog = program_on(ELEMENTS, &plain_machine("Realistic"));
    let mut ws = prog.workspace();
    let mut dx = vec![0.0; prog.n_states()];
    prog.eval(&[2.0, -2.0, 1.5], true, &mut ws, &mut dx);
    assert!(ws.clipped.iter().filter(|&&c| c).count() >= 3);
}

#[test]
fn the_tape_computes_every_bundled_patch_as_written_on_every_machine() {
    let mut seen = 0;
    for entry in std::fs::read_dir("patches").expect("patches/") {
        let path = entry.expect("entry").path();
        let (mut patch, _) = load(&path).expect("bundled patch loads");
        agree(&compile(&patch).expect("bundled patch compiles"), 50);
        if patch.machine.kind == crate::patch::PatchKind::Scaled {
            patch.machine.imperfections = Some(crate::patch::Imperfections::eai680(11));
            agree(&compile(&patch).expect("compiles on the EAI-680"), 50);
            patch.machine.model = crate::patch::MachineModel::Realistic;
            agree(&compile(&patch).expect("compiles saturating"), 50);
        }
        seen += 1;
    }
    assert!(seen >= 20, "{seen} patches");
}

#[test]
fn the_high_gain_amplifier_is_solved_on_every_machine() {
    // reference 1: P = 0.5, M = −HG·P, and HG balances its junction
    // X + M = 0, so HG = 2x; N = −HG, so dX/dt = HG
    for machine in [
        plain_machine("Ideal"),
        imperfect_machine(0.0, "Ideal"),
        plain_machine("Realistic"),
    ] {
        let prog = program_on(HIGH_GAIN, &machine);
        let g = &prog.high_gains[0];
        let mut ws = prog.workspace();
        let mut dx = vec![0.0; 1];
        for x in [0.1, -0.3, 0.45] {
            assert!(
                prog.eval(&[x], true, &mut ws, &mut dx),
                "{machine}: converges"
            );
            // the junction is at zero (Newton's own test, 1e-13 · ref)
            assert!(prog.sum(g.terms, &ws.sig).abs() <= 1e-13, "{machine}");
            if prog.imperfect.is_none() {
                let hg = ws.sig[g.out as usize];
                assert!((hg - 2.0 * x).abs() <= 1e-12, "{machine}: {hg} for {x}");
                assert_eq!(dx[0], hg, "dX/dt = −N = HG");
            }
        }
        // past the reference, a saturating machine limits the solution
        // (HG = 1.5 would balance the junction; the amplifier gives 1)
        if prog.realistic {
            assert!(prog.eval(&[0.75], true, &mut ws, &mut dx));
            assert_eq!(ws.sig[g.out as usize], 1.0);
            assert!(ws.clipped[g.out as usize]);
        }
    }
}

#[test]
fn a_pot_a_junction_reads_is_computed_before_it() {
    // Q = x/2 balances M = −HG/2: HG = x; dX/dt = −(N + Q) = x − x/2
    let prog = program_on(JUNCTION_POT, &plain_machine("Ideal"));
    let mut ws = prog.workspace();
    let mut dx = vec![0.0; 1];
    for x in [0.4, -0.2] {
        assert!(prog.eval(&[x], true, &mut ws, &mut dx));
        assert!((ws.sig[prog.high_gains[0].out as usize] - x).abs() <= 1e-12);
        assert!((dx[0] - 0.5 * x).abs() <= 1e-12, "{} for {x}", dx[0]);
    }
}

#[test]
fn pots_are_computed_by_the_junctions_they_feed() {
    let (mut patch, _) = load(std::path::Path::new("patches/copying_scaled.ron")).expect("loads");
    for imperfect in [false, true] {
        if imperfect {
            patch.machine.imperfections = Some(crate::patch::Imperfections::eai680(0));
        }
        let prog = compile(&patch).expect("compiles");
        let passive = |out: u32| !prog.saturates[out as usize];
        let pots = prog
            .ops
            .iter()
            .filter(|op| matches!(op, Op::Scale { out, .. } if passive(*out)))
            .count();
        let left = prog
            .tape
            .ins
            .iter()
            .filter(|i| matches!(i, Ins::Scale { out, .. } if passive(*out)))
            .count();
        // every pot not on a reference feeds a summer or an integrator
        // first: none is left on its own
        assert_eq!(pots, 36);
        assert_eq!(left, 0, "imperfect: {imperfect}");
        // and every pot's slot still holds its value after a pass
        agree(&prog, 100);
    }
}

#[test]
fn inverters_are_computed_by_their_readers_on_the_plain_machine_alone() {
    for (machine, fused) in [
        (plain_machine("Ideal"), true),
        (plain_machine("Realistic"), false),
        (imperfect_machine(0.0, "Ideal"), false),
    ] {
        let prog = program_on(AMPLIFIER_CHAIN, &machine);
        let scales = |ins: &[Ins]| {
            ins.iter()
                .filter(|i| matches!(i, Ins::Scale { .. }))
                .count()
        };
        // on the plain machine one inverter moves into the integrator's
        // input and the other into the summer; elsewhere each output gets
        // its own errors or limit, so both stay instructions
        assert_eq!(
            scales(&prog.tape.ins),
            if fused { 0 } else { 2 },
            "{machine}"
        );
        let pots = prog.tape.deriv_ones.as_ref().map(|o| o.pots.len());
        assert_eq!(pots, Some(usize::from(fused)), "{machine}");
        // and both outputs still hold their values after a pass
        agree(&prog, 200);
    }
}

#[test]
fn a_gain_error_off_a_function_generator_or_a_passive_multiplier_is_refused() {
    // the tape finishes every other output without its gain (`v + o + n`):
    // a gain error anywhere else would be dropped, so the tape refuses it
    let mut prog = program_on(ELEMENTS, &imperfect_machine(0.0, "Ideal"));
    assert!(super::tape::Tape::new(&prog).is_ok());
    let s1 = prog.names.iter().position(|n| n == "S1").expect("S1");
    prog.imperfect.as_mut().expect("imperfect").scale[s1] = 1.5;
    let e = super::tape::Tape::new(&prog).expect_err("refused");
    assert!(e.contains(&format!("slot {s1}")), "{e}");
    // and a multiplier's errors are added without asking whether its
    // output is an amplifier's: a passive one is refused
    prog.imperfect.as_mut().expect("imperfect").scale[s1] = 1.0;
    let m = prog.names.iter().position(|n| n == "M").expect("M");
    prog.saturates[m] = false;
    let e = super::tape::Tape::new(&prog).expect_err("refused");
    assert!(e.contains(&format!("multiplier on slot {m}")), "{e}");
}
