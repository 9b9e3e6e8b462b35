//! The native code against the tape it was compiled from: the same
//! signals, derivatives, faults and guards to the bit, at random states,
//! modes (a comparator's slide among them), weights and attractions.

use crate::compile::compile;
use crate::compile::eval::switch::SwitchMode;
use crate::compile::eval::tests::{
    bits, imperfect_machine, plain_machine, program_on, Lcg, ELEMENTS, HIGH_GAIN,
};
use crate::compile::program::{Program, SwitchKind};
use crate::patch::io::load;

/// Any mode of switch `kind`, right or wrong for the state; a comparator
/// may slide; one in ten a mode of any kind (another kind's is read as
/// the kind's own, see `SwitchMode`), which the code reads out of line.
fn random_mode(kind: &SwitchKind, rng: &mut Lcg) -> SwitchMode {
    if rng.next() > 1.6 {
        let any = [
            SwitchMode::Lo,
            SwitchMode::Hi,
            SwitchMode::Sliding,
            SwitchMode::Segment(0),
            SwitchMode::Segment(1),
            SwitchMode::Segment(2),
            SwitchMode::Below,
            SwitchMode::Between,
            SwitchMode::Above,
            SwitchMode::Negative,
            SwitchMode::NonNegative,
        ];
        return any[((rng.next() + 2.0) / 4.0 * any.len() as f64) as usize % any.len()];
    }
    let count = match kind {
        SwitchKind::Comparator { .. } => 3.0,
        SwitchKind::Abs { .. } | SwitchKind::SignedRoot { .. } => 2.0,
        SwitchKind::Dfg { points, .. } => f64::from(points.end - points.start - 1),
        SwitchKind::Limiter { .. } | SwitchKind::DeadZone { .. } => 3.0,
    };
    SwitchMode::of(kind, ((rng.next() + 2.0) / 4.0 * count) as u8)
}

/// The native pass and guards against the tape's at `states` random
/// states; returns how many passes faulted (so a caller can see the fault
/// path taken).
fn native_is_the_tape(prog: &Program, states: usize) -> usize {
    assert!(prog.runs_native(), "the plain machine runs native code");
    let tape = &prog.tape;
    let n = prog.n_states();
    let slots = prog.names.len();
    let mut ws = prog.workspace();
    let mut rng = Lcg(11);
    let mut faults = 0;
    for k in 0..states {
        let x: Vec<f64> = (0..n)
            .map(|_| match rng.next() {
                v if v < -1.6 => 0.0,
                v if v < -1.2 => -0.0,
                v => v * 3.0,
            })
            .collect();
        let modes: Vec<SwitchMode> = prog
            .switches
            .iter()
            .map(|s| random_mode(&s.kind, &mut rng))
            .collect();
        let alpha = (rng.next() + 2.0) / 4.0;
        let sdot = (rng.next(), rng.next());
        let operate = k % 3 != 2;
        // both buffers start from the same leftovers: every slot the pass
        // does not write must stay as it was, in both
        let stale: Vec<f64> = (0..slots).map(|_| rng.next()).collect();
        let (mut sig_t, mut sig_n) = (stale.clone(), stale);
        for s in [&mut sig_t, &mut sig_n] {
            s[0] = prog.reference;
            s[1] = -prog.reference;
        }
        let (mut dx_t, mut dx_n) = (vec![f64::NAN; n], vec![f64::NAN; n]);
        ws.modes.clone_from(&modes);
        ws.alpha = alpha;
        ws.fault = None;
        tape.pass::<false, false>(prog, &x, operate, &mut ws.pass(), &mut sig_t, &mut dx_t);
        let fault_t = ws.fault.take();
        // the pass alone (each side of a slide)
        let (mut sig_p, mut dx_p) = (sig_n.clone(), dx_n.clone());
        let mut fault_p = None;
        assert!(tape.native.pass(
            &x,
            operate,
            &modes,
            alpha,
            &mut fault_p,
            &mut sig_p,
            &mut dx_p
        ));
        assert_eq!(fault_p, fault_t, "state {k}: faults of the pass");
        assert_eq!(bits(&sig_p), bits(&sig_t), "state {k}: signals of the pass");
        assert_eq!(
            bits(&dx_p),
            bits(&dx_t),
            "state {k}: derivatives of the pass"
        );
        // the whole evaluation: the pass and the guards in one call
        let m = prog.switches.len();
        let (mut g_t, mut g_n) = (vec![f64::NAN; m], vec![f64::NAN; m]);
        tape.guards(prog, &sig_t, &modes, sdot, &mut g_t);
        let mut fault_n = None;
        let jit = tape.native.jit.as_ref().expect("native");
        let done = jit.run(
            Some(prog),
            &x,
            u32::from(operate),
            &modes,
            (alpha, sdot),
            &mut fault_n,
            &mut sig_n,
            &mut dx_n,
            Some(&mut g_n),
        );
        assert_eq!(done, Some(0), "state {k}: evaluated");
        assert_eq!(fault_n, fault_t, "state {k}: faults");
        assert_eq!(bits(&sig_n), bits(&sig_t), "state {k}: signals");
        assert_eq!(bits(&dx_n), bits(&dx_t), "state {k}: derivatives");
        assert_eq!(bits(&g_n), bits(&g_t), "state {k}: guards");
        faults += usize::from(fault_t.is_some());
    }
    faults
}

#[test]
fn the_native_code_computes_every_element_as_the_tape() {
    let prog = program_on(ELEMENTS, &plain_machine("Ideal"));
    // the divider's, the root's and the logarithm's domains are left in
    // some of these states: the fault path is compared too
    let faults = native_is_the_tape(&prog, 2000);
    assert!(faults > 100, "{faults} faulted passes");
}

#[test]
fn the_native_code_computes_every_bundled_patch_as_the_tape() {
    let mut native = 0;
    for entry in std::fs::read_dir("patches").expect("patches/") {
        let path = entry.expect("entry").path();
        let (patch, _) = load(&path).expect("bundled patch loads");
        let prog = compile(&patch).expect("bundled patch compiles");
        if prog.runs_native() {
            native_is_the_tape(&prog, 200);
            native += 1;
        } else {
            // only a machine the tape alone serves keeps it
            assert!(
                prog.imperfect.is_some() || prog.realistic || !prog.high_gains.is_empty(),
                "{}",
                path.display()
            );
        }
    }
    assert!(native >= 15, "{native} patches run native code");
}

/// The bits of every value but a NaN's, which stand for any NaN: IEEE
/// 754 leaves a NaN result's sign and payload open, and x86-64 returns the
/// first operand's NaN of two, an order each compiler's register
/// allocation picks (`NaN + −NaN` is `NaN` in one and `−NaN` in the other).
fn nan_bits(v: &[f64]) -> Vec<Option<u64>> {
    v.iter()
        .map(|x| (!x.is_nan()).then(|| x.to_bits()))
        .collect()
}

#[test]
fn signed_zeros_and_nans_take_the_tapes_path() {
    // a root, a signed root and a function generator fed exact zeros of
    // both signs, infinities and a NaN
    let prog = program_on(ELEMENTS, &plain_machine("Ideal"));
    let tape = &prog.tape;
    let mut ws = prog.workspace();
    let specials = [
        0.0,
        -0.0,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
        1e-310,
    ];
    for &a in &specials {
        for &b in &specials {
            for &c in &specials {
                let x = [a, b, c];
                let mut sig_t = vec![0.0; prog.names.len()];
                sig_t[0] = prog.reference;
                sig_t[1] = -prog.reference;
                let mut sig_n = sig_t.clone();
                let (mut dx_t, mut dx_n) = ([0.0; 3], [0.0; 3]);
                ws.fault = None;
                tape.pass::<false, false>(&prog, &x, true, &mut ws.pass(), &mut sig_t, &mut dx_t);
                let mut fault = None;
                assert!(tape
                    .native
                    .pass(&x, true, &ws.modes, 0.5, &mut fault, &mut sig_n, &mut dx_n));
                assert_eq!(nan_bits(&sig_n), nan_bits(&sig_t), "{x:?}");
                assert_eq!(nan_bits(&dx_n), nan_bits(&dx_t), "{x:?}");
                assert_eq!(format!("{fault:?}"), format!("{:?}", ws.fault), "{x:?}");
            }
        }
    }
}

#[test]
fn other_machines_and_high_gain_amplifiers_keep_the_tape() {
    assert!(program_on(ELEMENTS, &plain_machine("Ideal")).runs_native());
    for machine in [
        plain_machine("Realistic"),
        imperfect_machine(0.0, "Ideal"),
        imperfect_machine(1e-3, "Realistic"),
    ] {
        let prog = program_on(ELEMENTS, &machine);
        assert!(!prog.runs_native(), "{machine}");
    }
    assert!(!program_on(HIGH_GAIN, &plain_machine("Ideal")).runs_native());
}

#[test]
fn clones_share_the_code_and_the_last_frees_it() {
    let prog = program_on(ELEMENTS, &plain_machine("Ideal"));
    let jit = prog.tape.native.jit.as_ref().expect("native");
    let weak = std::sync::Arc::downgrade(jit);
    let copy = prog.clone();
    assert!(std::sync::Arc::ptr_eq(
        jit,
        copy.tape.native.jit.as_ref().expect("shared")
    ));
    drop(prog);
    // the clone still runs on it
    let mut ws = copy.workspace();
    let mut dx = vec![0.0; copy.n_states()];
    assert!(copy.eval(&[-0.1, 0.2, 0.3], true, &mut ws, &mut dx));
    assert!(weak.upgrade().is_some());
    drop(copy);
    assert!(
        weak.upgrade().is_none(),
        "the code is dropped with its last program"
    );
}

#[test]
fn a_program_is_still_send_and_sync() {
    fn both<T: Send + Sync>() {}
    both::<Program>();
}

#[test]
fn a_buffer_shorter_than_the_tapes_is_left_to_the_tape() {
    let prog = program_on(ELEMENTS, &plain_machine("Ideal"));
    let mut sig = vec![0.0; prog.names.len()];
    let mut dx = vec![0.0; 2];
    let modes = prog.workspace().modes;
    let mut fault = None;
    // three states, two derivatives: the tape's `zip` semantics, not the code's
    assert!(!prog.tape.native.pass(
        &[0.1, 0.2, 0.3],
        true,
        &modes,
        0.0,
        &mut fault,
        &mut sig,
        &mut dx
    ));
    assert!(!prog.tape.native.pass(
        &[0.1, 0.2],
        true,
        &modes,
        0.0,
        &mut fault,
        &mut sig,
        &mut [0.0; 3]
    ));
    assert!(prog.tape.native.pass(
        &[0.1, 0.2, 0.3],
        true,
        &modes,
        0.0,
        &mut fault,
        &mut sig,
        &mut [0.0; 3]
    ));
    // guards one short of the switches
    let mut ws = prog.workspace();
    ws.guards.pop();
    let mut dx = [0.0; 3];
    let entry = prog
        .tape
        .native
        .eval(&prog, &[0.1, 0.2, 0.3], true, &mut ws, &mut dx, true);
    assert_eq!(entry, super::Entry::Tape);
    // without guards their length does not matter
    let entry = prog
        .tape
        .native
        .eval(&prog, &[0.1, 0.2, 0.3], true, &mut ws, &mut dx, false);
    assert_eq!(entry, super::Entry::Done);
}

/// `prog` on the tape alone (its native code dropped).
fn on_the_tape(prog: &Program) -> Program {
    let mut t = prog.clone();
    t.tape.native = super::Code::default();
    assert!(!t.runs_native());
    t
}

#[test]
fn an_evaluation_is_the_tapes_through_the_one_native_call() {
    // `Program::eval` and `eval_rates` (the native entry, a slide's two
    // passes among them) against the same program on the tape: every
    // signal, derivative, guard, weight and fault to the bit
    for patch in [ELEMENTS, "patches/copying_unscaled.ron"] {
        let prog = if patch == ELEMENTS {
            program_on(ELEMENTS, &plain_machine("Ideal"))
        } else {
            let (p, _) = load(std::path::Path::new(patch)).expect("bundled patch loads");
            compile(&p).expect("bundled patch compiles")
        };
        assert!(prog.runs_native());
        assert!(!prog.tape.comparators.is_empty(), "{patch}: a comparator");
        let tape = on_the_tape(&prog);
        let (mut wn, mut wt) = (prog.workspace(), tape.workspace());
        let n = prog.n_states();
        let mut rng = Lcg(5);
        let mut slides = 0;
        for k in 0..1500 {
            let x: Vec<f64> = (0..n).map(|_| rng.next() * 2.0).collect();
            let modes: Vec<SwitchMode> = prog
                .switches
                .iter()
                .map(|s| random_mode(&s.kind, &mut rng))
                .collect();
            slides += usize::from(prog.tape.sliding(&modes).is_some());
            let sdot = (rng.next(), rng.next());
            let operate = k % 4 != 3;
            let stale: Vec<f64> = (0..prog.switches.len()).map(|_| rng.next()).collect();
            for w in [&mut wn, &mut wt] {
                w.modes.clone_from(&modes);
                w.sdot = sdot;
                w.guards.clone_from(&stale);
            }
            let (mut dn, mut dt) = (vec![f64::NAN; n], vec![f64::NAN; n]);
            let (okn, okt) = if k % 2 == 0 {
                (
                    prog.eval(&x, operate, &mut wn, &mut dn),
                    tape.eval(&x, operate, &mut wt, &mut dt),
                )
            } else {
                (
                    prog.eval_rates(&x, operate, &mut wn, &mut dn),
                    tape.eval_rates(&x, operate, &mut wt, &mut dt),
                )
            };
            assert_eq!(okn, okt, "{patch} {k}: success");
            assert_eq!(wn.fault, wt.fault, "{patch} {k}: faults");
            assert_eq!(nan_bits(&wn.sig), nan_bits(&wt.sig), "{patch} {k}: signals");
            assert_eq!(nan_bits(&dn), nan_bits(&dt), "{patch} {k}: derivatives");
            assert_eq!(
                nan_bits(&wn.guards),
                nan_bits(&wt.guards),
                "{patch} {k}: guards"
            );
            if k % 2 == 1 {
                assert_eq!(bits(&wn.guards), bits(&stale), "{patch} {k}: rates alone");
            }
            assert_eq!(
                wn.alpha.to_bits(),
                wt.alpha.to_bits(),
                "{patch} {k}: weight"
            );
            assert_eq!(
                wn.sdot.0.to_bits(),
                wt.sdot.0.to_bits(),
                "{patch} {k}: sdot"
            );
            assert_eq!(
                wn.sdot.1.to_bits(),
                wt.sdot.1.to_bits(),
                "{patch} {k}: sdot"
            );
        }
        assert!(slides > 100, "{patch}: {slides} sliding evaluations");
    }
}

#[test]
fn a_sliding_comparator_is_named_and_nothing_is_done() {
    let prog = program_on(ELEMENTS, &plain_machine("Ideal"));
    let mut ws = prog.workspace();
    let n = prog.n_states();
    let x = vec![0.25; n];
    let comparators = prog.tape.comparators.clone();
    assert!(!comparators.is_empty());
    let mut dx = vec![f64::NAN; n];
    assert_eq!(
        prog.tape
            .native
            .eval(&prog, &x, true, &mut ws, &mut dx, true),
        super::Entry::Done
    );
    assert!(dx.iter().all(|d| !d.is_nan()), "derivatives written");
    // the last comparator slides, then the first too: the first of the
    // tape's comparators that slides is named, as `Tape::sliding` names it
    for (sliding, named) in [
        (
            vec![*comparators.last().expect("one")],
            *comparators.last().expect("one"),
        ),
        (comparators.clone(), comparators[0]),
    ] {
        let mut ws = prog.workspace();
        for &c in &sliding {
            ws.modes[c as usize] = SwitchMode::Sliding;
        }
        ws.sig.fill(7.0);
        ws.guards.fill(7.0);
        let mut dx = vec![7.0; n];
        assert_eq!(
            prog.tape
                .native
                .eval(&prog, &x, true, &mut ws, &mut dx, true),
            super::Entry::Slides(named as usize)
        );
        assert_eq!(prog.sliding(&ws), Some(named as usize));
        let untouched = |v: &[f64]| v.iter().all(|&s| s == 7.0);
        assert!(untouched(&ws.sig) && untouched(&ws.guards) && untouched(&dx));
    }
}
