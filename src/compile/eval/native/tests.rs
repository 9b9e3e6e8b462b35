//! The native code against the tape it was compiled from: the same
//! signals, derivatives, faults and guards to the bit, at random states,
//! modes (a comparator's slide among them), weights and attractions, on
//! the plain machine and on the imperfect one (its noise at random times,
//! several seeds).

use crate::compile::compile;
use crate::compile::eval::switch::SwitchMode;
use crate::compile::eval::tests::{
    bits, imperfect_machine, plain_machine, program_on, Lcg, ELEMENTS, HIGH_GAIN,
};
use crate::compile::program::{Program, SwitchKind};
use crate::patch::io::load;
use crate::patch::{Imperfections, PatchKind};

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

/// One pass of `prog`'s native code, as the evaluator calls it for its
/// machine (the imperfect one's with the workspace's noise, a realistic
/// one's with its limits' flags): whether it ran.
#[allow(clippy::too_many_arguments)]
fn native_pass(
    prog: &Program,
    noise: &[f64],
    clipped: &mut [bool],
    x: &[f64],
    operate: bool,
    modes: &[SwitchMode],
    alpha: f64,
    fault: &mut Option<crate::compile::program::EvalFault>,
    sig: &mut [f64],
    dx: &mut [f64],
) -> bool {
    prog.tape
        .native
        .pass(x, operate, (modes, noise, clipped), alpha, fault, sig, dx)
}

/// The tape's pass for `prog`'s machine, into `sig` and `dx` (the limits'
/// flags into `ws.clipped`).
fn tape_pass(
    prog: &Program,
    x: &[f64],
    operate: bool,
    ws: &mut crate::compile::eval::Workspace,
    sig: &mut [f64],
    dx: &mut [f64],
) {
    let (tape, p) = (&prog.tape, &mut ws.pass());
    match (prog.imperfect.is_some(), prog.realistic) {
        (false, false) => tape.pass::<false, false>(prog, x, operate, p, sig, dx),
        (true, false) => tape.pass::<true, false>(prog, x, operate, p, sig, dx),
        (false, true) => tape.pass::<false, true>(prog, x, operate, p, sig, dx),
        (true, true) => tape.pass::<true, true>(prog, x, operate, p, sig, dx),
    }
}

/// The native pass and guards against the tape's at `states` random
/// states (on the imperfect machine, each at a random time, its noise
/// filled as the evaluator fills it; on a realistic one, the limits'
/// flags too); returns how many passes faulted (so a caller can see the
/// fault path taken).
fn native_is_the_tape(prog: &Program, states: usize) -> usize {
    assert!(prog.runs_native(), "the machine runs native code");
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
        // and the flags: a flag the pass does not write stays as it was
        let stale_c: Vec<bool> = (0..slots).map(|_| rng.next() > 0.0).collect();
        ws.clipped.clone_from(&stale_c);
        let (mut clipped_p, mut clipped_n) = (stale_c.clone(), stale_c);
        ws.modes.clone_from(&modes);
        ws.alpha = alpha;
        ws.fault = None;
        if let Some(im) = &prog.imperfect {
            // a time of a long run, its noise on every amplifier (the
            // noise of a passive slot stays −0: `errors::passive_noise`)
            ws.t = (rng.next() + 2.0) * 25.0;
            im.fill_noise(ws.t, &mut ws.knots, &mut ws.noise);
        }
        tape_pass(prog, &x, operate, &mut ws, &mut sig_t, &mut dx_t);
        let fault_t = ws.fault.take();
        // the pass alone (each side of a slide)
        let (mut sig_p, mut dx_p) = (sig_n.clone(), dx_n.clone());
        let mut fault_p = None;
        assert!(native_pass(
            prog,
            &ws.noise,
            &mut clipped_p,
            &x,
            operate,
            &modes,
            alpha,
            &mut fault_p,
            &mut sig_p,
            &mut dx_p
        ));
        assert_eq!(fault_p, fault_t, "state {k}: faults of the pass");
        assert_eq!(
            clipped_p, ws.clipped,
            "state {k}: limits' flags of the pass"
        );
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
            (&modes, &ws.noise, &mut clipped_n),
            (alpha, sdot),
            &mut fault_n,
            &mut sig_n,
            &mut dx_n,
            Some(&mut g_n),
        );
        assert_eq!(done, Some(0), "state {k}: evaluated");
        assert_eq!(fault_n, fault_t, "state {k}: faults");
        assert_eq!(clipped_n, ws.clipped, "state {k}: limits' flags");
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

/// The every-element patch on the imperfect machine of `seed` (loud
/// errors, `hysteresis` volts on the relays) of `model`.
fn imperfect_on(seed: u64, hysteresis: f64, model: &str) -> Program {
    let machine = imperfect_machine(hysteresis, model).replace("seed: 5", &format!("seed: {seed}"));
    assert!(machine.contains(&format!("seed: {seed},")), "{machine}");
    program_on(ELEMENTS, &machine)
}

#[test]
fn the_native_code_computes_every_element_as_the_tape_on_the_imperfect_machine() {
    for (seed, hysteresis) in [(5, 0.0), (0, 0.01), (17, 0.05), (123_456, 0.0)] {
        let prog = imperfect_on(seed, hysteresis, "Ideal");
        let faults = native_is_the_tape(&prog, 1000);
        assert!(faults > 50, "seed {seed}: {faults} faulted passes");
    }
}

#[test]
fn the_native_code_computes_every_element_as_the_tape_on_realistic_machines() {
    // reference 1 and states up to ±6: amplifiers limited, integrators
    // held at the reference in both directions, and neither
    let mut progs = vec![program_on(ELEMENTS, &plain_machine("Realistic"))];
    progs.extend([(5, 0.0), (9, 0.02)].map(|(s, h)| imperfect_on(s, h, "Realistic")));
    for prog in &progs {
        assert!(prog.realistic);
        let faults = native_is_the_tape(prog, 1000);
        assert!(faults > 50, "{faults} faulted passes");
        // the limits act, and not everywhere
        let mut ws = prog.workspace();
        let mut dx = vec![0.0; prog.n_states()];
        let (mut limited, mut held) = (0, 0);
        let mut rng = Lcg(3);
        let states: Vec<usize> = prog.integrators.iter().map(|g| g.out as usize).collect();
        for _ in 0..200 {
            let x: Vec<f64> = (0..prog.n_states()).map(|_| rng.next() * 1.5).collect();
            ws.t = rng.next() + 2.0;
            prog.eval(&x, true, &mut ws, &mut dx);
            let at_ref = |i: usize| x[i].abs() >= prog.reference;
            held += (0..x.len())
                .filter(|&i| at_ref(i) && dx[i] == 0.0 && ws.clipped[states[i]])
                .count();
            limited += ws.clipped.iter().filter(|&&c| c).count();
        }
        let all = 200 * prog.names.len();
        assert!(
            held > 20 && limited > 200 && limited < all,
            "{held} held, {limited} limited"
        );
    }
}

#[test]
fn the_imperfect_machines_errors_reach_the_native_signals() {
    // not a test of the tape against itself: the native signals of the
    // imperfect machine differ from the plain machine's wherever it has an
    // error, and equal them where it has none
    let plain = program_on(ELEMENTS, &plain_machine("Ideal"));
    let imp = imperfect_on(5, 0.0, "Ideal");
    let run = |prog: &Program| {
        let mut ws = prog.workspace();
        if let Some(im) = &prog.imperfect {
            im.fill_noise(1.25, &mut ws.knots, &mut ws.noise);
        }
        let (mut sig, mut dx) = (vec![0.0; prog.names.len()], vec![0.0; prog.n_states()]);
        sig[0] = prog.reference;
        sig[1] = -prog.reference;
        let mut fault = None;
        let x = [0.3, -0.2, 0.1];
        let modes = ws.modes.clone();
        let c = &mut ws.clipped;
        assert!(native_pass(
            prog, &ws.noise, c, &x, true, &modes, 0.5, &mut fault, &mut sig, &mut dx
        ));
        (sig, dx)
    };
    let ((sig_p, dx_p), (sig_i, dx_i)) = (run(&plain), run(&imp));
    assert_eq!(plain.names, imp.names);
    for (k, name) in plain.names.iter().enumerate() {
        if imp.saturates[k] {
            assert_ne!(sig_p[k], sig_i[k], "{name}: an amplifier's errors");
        }
    }
    // every integrator drifts and has a capacitor error
    for (a, b) in dx_p.iter().zip(&dx_i) {
        assert_ne!(a, b);
    }
}

#[test]
fn the_native_code_computes_every_bundled_patch_as_the_tape() {
    let mut native = 0;
    let mut imperfect = 0;
    for entry in std::fs::read_dir("patches").expect("patches/") {
        let path = entry.expect("entry").path();
        let (patch, _) = load(&path).expect("bundled patch loads");
        // as bundled, then (a scaled patch) on three named machines
        let seeds: &[Option<u64>] = match patch.machine.kind {
            PatchKind::Scaled => &[None, Some(0), Some(7), Some(1_000_003)],
            _ => &[None],
        };
        for &seed in seeds {
            let mut patch = patch.clone();
            if let Some(seed) = seed {
                patch.machine.imperfections = Some(Imperfections::eai680(seed));
            }
            let prog = compile(&patch).expect("bundled patch compiles");
            if prog.runs_native() {
                native_is_the_tape(&prog, 100);
                native += 1;
                imperfect += usize::from(prog.imperfect.is_some());
            } else {
                // only high-gain amplifiers keep the tape
                assert!(
                    !prog.high_gains.is_empty(),
                    "{} (seed {seed:?})",
                    path.display()
                );
            }
        }
    }
    assert!(native >= 45, "{native} programs run native code");
    assert!(
        imperfect >= 30,
        "{imperfect} imperfect programs run native code"
    );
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
    // both signs, infinities and a NaN, on the plain machine and on the
    // imperfect one (with and without its noise)
    signed_zeros_and_nans(&program_on(ELEMENTS, &plain_machine("Ideal")), None);
    let imp = imperfect_on(3, 0.0, "Ideal");
    signed_zeros_and_nans(&imp, None);
    signed_zeros_and_nans(&imp, Some(0.75));
}

/// The specials of [`signed_zeros_and_nans_take_the_tapes_path`] on
/// `prog`, its noise filled at `t` if given.
fn signed_zeros_and_nans(prog: &Program, t: Option<f64>) {
    let mut ws = prog.workspace();
    if let (Some(im), Some(t)) = (&prog.imperfect, t) {
        im.fill_noise(t, &mut ws.knots, &mut ws.noise);
    }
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
                tape_pass(prog, &x, true, &mut ws, &mut sig_t, &mut dx_t);
                let mut fault = None;
                let modes = ws.modes.clone();
                let mut c = ws.clipped.clone();
                assert!(native_pass(
                    prog, &ws.noise, &mut c, &x, true, &modes, 0.5, &mut fault, &mut sig_n,
                    &mut dx_n
                ));
                assert_eq!(c, ws.clipped, "{x:?}");
                assert_eq!(nan_bits(&sig_n), nan_bits(&sig_t), "{x:?}");
                assert_eq!(nan_bits(&dx_n), nan_bits(&dx_t), "{x:?}");
                assert_eq!(format!("{fault:?}"), format!("{:?}", ws.fault), "{x:?}");
            }
        }
    }
}

/// The four machines of the every-element patch.
fn machines() -> [String; 4] {
    [
        plain_machine("Ideal"),
        plain_machine("Realistic"),
        imperfect_machine(0.0, "Ideal"),
        imperfect_machine(1e-3, "Realistic"),
    ]
}

#[test]
fn high_gain_amplifiers_keep_the_tape_on_every_machine() {
    for machine in machines() {
        assert!(program_on(ELEMENTS, &machine).runs_native(), "{machine}");
        assert!(!program_on(HIGH_GAIN, &machine).runs_native(), "{machine}");
    }
}

#[test]
fn each_machines_code_is_its_own() {
    // the code reads the noise on an imperfect machine only and writes the
    // flags on a realistic one only: compiled for the program's machine
    for machine in machines() {
        let prog = program_on(ELEMENTS, &machine);
        let jit = prog.tape.native.jit.as_ref().expect("native");
        let own = (prog.imperfect.is_some(), prog.realistic);
        assert_eq!(jit.machine, own, "{machine}");
    }
    let kinds: Vec<_> = machines()
        .iter()
        .map(|m| {
            let p = program_on(ELEMENTS, m);
            (p.imperfect.is_some(), p.realistic)
        })
        .collect();
    assert_eq!(
        kinds,
        [(false, false), (false, true), (true, false), (true, true)]
    );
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
    let ws = prog.workspace();
    let (modes, noise, mut clipped) = (ws.modes, ws.noise, ws.clipped);
    let mut fault = None;
    let mut pass = |x: &[f64], dx: &mut [f64]| {
        let bufs = (&modes[..], &noise[..], &mut clipped[..]);
        prog.tape
            .native
            .pass(x, true, bufs, 0.0, &mut fault, &mut sig, dx)
    };
    // three states, two derivatives: the tape's `zip` semantics, not the code's
    assert!(!pass(&[0.1, 0.2, 0.3], &mut dx));
    assert!(!pass(&[0.1, 0.2], &mut [0.0; 3]));
    assert!(pass(&[0.1, 0.2, 0.3], &mut [0.0; 3]));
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
    // signal, derivative, guard, weight, fault and limit's flag to the bit
    // (the imperfect machine's noise filled by the entry at each time)
    let patches = [
        "elements",
        "imperfect",
        "realistic",
        "realistic imperfect",
        "patches/copying_unscaled.ron",
    ];
    for patch in patches {
        let prog = match patch {
            "elements" => program_on(ELEMENTS, &plain_machine("Ideal")),
            "imperfect" => imperfect_on(17, 0.05, "Ideal"),
            "realistic" => program_on(ELEMENTS, &plain_machine("Realistic")),
            "realistic imperfect" => imperfect_on(9, 0.02, "Realistic"),
            _ => {
                let (p, _) = load(std::path::Path::new(patch)).expect("bundled patch loads");
                compile(&p).expect("bundled patch compiles")
            }
        };
        assert!(prog.runs_native());
        assert!(!prog.tape.comparators.is_empty(), "{patch}: a comparator");
        let tape = on_the_tape(&prog);
        let (mut wn, mut wt) = (prog.workspace(), tape.workspace());
        let n = prog.n_states();
        let mut rng = Lcg(5);
        let (mut slides, mut limited) = (0, 0);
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
            // a new time one in three evaluations (the noise kept between)
            let t = if k % 3 == 0 {
                (rng.next() + 2.0) * 25.0
            } else {
                wn.t
            };
            for w in [&mut wn, &mut wt] {
                w.t = t;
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
            assert_eq!(bits(&wn.noise), bits(&wt.noise), "{patch} {k}: noise");
            assert_eq!(wn.clipped, wt.clipped, "{patch} {k}: limits' flags");
            limited += wn.clipped.iter().filter(|&&c| c).count();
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
        // a realistic machine's limits act on some slots, not on all
        let all = 1500 * prog.names.len();
        let want = if prog.realistic { 1500..all } else { 0..1 };
        assert!(want.contains(&limited), "{patch}: {limited} limited");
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

#[test]
fn a_noise_or_flags_buffer_shorter_than_the_tapes_is_left_to_the_tape() {
    let prog = imperfect_on(5, 0.0, "Realistic");
    let n = prog.names.len();
    let mut sig = vec![0.0; n];
    let ws = prog.workspace();
    let mut fault = None;
    let x = [0.1, 0.2, 0.3];
    let short = &ws.noise[..n - 1];
    let mut pass = |noise: &[f64], clipped: &mut [bool], sig: &mut [f64]| {
        prog.tape.native.pass(
            &x,
            true,
            (&ws.modes, noise, clipped),
            0.0,
            &mut fault,
            sig,
            &mut [0.0; 3],
        )
    };
    assert!(!pass(short, &mut vec![false; n], &mut sig));
    assert!(!pass(&ws.noise, &mut vec![false; n - 1], &mut sig));
    assert!(pass(&ws.noise, &mut vec![false; n], &mut sig));
    // the whole evaluation too (its noise held for the time: not filled)
    for short_flags in [false, true] {
        let mut ws = prog.workspace();
        ws.noise_t = ws.t;
        if short_flags {
            ws.clipped.pop();
        } else {
            ws.noise.pop();
        }
        let mut dx = [0.0; 3];
        let entry = prog
            .tape
            .native
            .eval(&prog, &x, true, &mut ws, &mut dx, true);
        assert_eq!(entry, super::Entry::Tape, "flags short: {short_flags}");
    }
}
