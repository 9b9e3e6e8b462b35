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
/// may slide.
fn random_mode(kind: &SwitchKind, rng: &mut Lcg) -> SwitchMode {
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
    let code = &prog.tape.native;
    let (n, c) = (noise, clipped);
    match (prog.imperfect.is_some(), prog.realistic) {
        (false, false) => code.pass(x, operate, modes, alpha, fault, sig, dx),
        (true, false) => {
            code.pass_on::<true, false>(x, operate, modes, alpha, n, c, fault, sig, dx)
        }
        (false, true) => {
            code.pass_on::<false, true>(x, operate, modes, alpha, n, c, fault, sig, dx)
        }
        (true, true) => code.pass_on::<true, true>(x, operate, modes, alpha, n, c, fault, sig, dx),
    }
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
        let mut clipped: Vec<bool> = (0..slots).map(|_| rng.next() > 0.0).collect();
        ws.clipped.clone_from(&clipped);
        ws.modes.clone_from(&modes);
        ws.alpha = alpha;
        ws.fault = None;
        if let Some(im) = &prog.imperfect {
            // a time of a long run, its noise on every amplifier (the
            // noise of a passive slot stays −0: `errors::passive_noise`)
            ws.t = (rng.next() + 2.0) * 25.0;
            im.fill_noise(ws.t, &mut ws.noise);
        }
        tape_pass(prog, &x, operate, &mut ws, &mut sig_t, &mut dx_t);
        let fault_t = ws.fault.take();
        let mut fault_n = None;
        assert!(native_pass(
            prog,
            &ws.noise,
            &mut clipped,
            &x,
            operate,
            &modes,
            alpha,
            &mut fault_n,
            &mut sig_n,
            &mut dx_n
        ));
        assert_eq!(fault_n, fault_t, "state {k}: faults");
        assert_eq!(clipped, ws.clipped, "state {k}: limits' flags");
        assert_eq!(bits(&sig_n), bits(&sig_t), "state {k}: signals");
        assert_eq!(bits(&dx_n), bits(&dx_t), "state {k}: derivatives");
        faults += usize::from(fault_t.is_some());
        let m = prog.switches.len();
        let (mut g_t, mut g_n) = (vec![f64::NAN; m], vec![f64::NAN; m]);
        tape.guards(prog, &sig_t, &modes, sdot, &mut g_t);
        assert!(tape.native.guards(prog, &sig_n, &modes, sdot, &mut g_n));
        assert_eq!(bits(&g_n), bits(&g_t), "state {k}: guards");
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
            im.fill_noise(1.25, &mut ws.noise);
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
        im.fill_noise(t, &mut ws.noise);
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
fn each_machines_code_runs_as_its_own_only() {
    // a plain machine's code takes no noise nor flags, and an imperfect or
    // realistic machine's never runs without them
    let x = [0.1, 0.2, 0.3];
    for machine in machines() {
        let prog = program_on(ELEMENTS, &machine);
        let mut ws = prog.workspace();
        let (mut sig, mut dx) = (vec![0.0; prog.names.len()], [0.0; 3]);
        let (noise, modes, mut fault) = (ws.noise.clone(), ws.modes.clone(), None);
        let c = &mut ws.clipped;
        let code = &prog.tape.native;
        let ran = [
            code.pass(&x, true, &modes, 0.0, &mut fault, &mut sig, &mut dx),
            code.pass_on::<true, false>(
                &x, true, &modes, 0.0, &noise, c, &mut fault, &mut sig, &mut dx,
            ),
            code.pass_on::<false, true>(
                &x, true, &modes, 0.0, &noise, c, &mut fault, &mut sig, &mut dx,
            ),
            code.pass_on::<true, true>(
                &x, true, &modes, 0.0, &noise, c, &mut fault, &mut sig, &mut dx,
            ),
        ];
        let own = 2 * usize::from(prog.imperfect.is_some()) + usize::from(prog.realistic);
        let own = [0, 2, 1, 3][own];
        for (k, r) in ran.iter().enumerate() {
            assert_eq!(*r, k == own, "{machine}: pass {k}");
        }
    }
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
}

#[test]
fn a_noise_or_flags_buffer_shorter_than_the_tapes_is_left_to_the_tape() {
    let prog = imperfect_on(5, 0.0, "Realistic");
    let n = prog.names.len();
    let mut sig = vec![0.0; n];
    let ws = prog.workspace();
    let mut fault = None;
    let x = [0.1, 0.2, 0.3];
    let mut pass = |noise: &[f64], clipped: &mut [bool], sig: &mut [f64]| {
        prog.tape.native.pass_on::<true, true>(
            &x,
            true,
            &ws.modes,
            0.0,
            noise,
            clipped,
            &mut fault,
            sig,
            &mut [0.0; 3],
        )
    };
    assert!(!pass(&ws.noise[..n - 1], &mut vec![false; n], &mut sig));
    assert!(!pass(&ws.noise, &mut vec![false; n - 1], &mut sig));
    assert!(pass(&ws.noise, &mut vec![false; n], &mut sig));
}
