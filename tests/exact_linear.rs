//! `run.exact_linear`: a linear, autonomous oscillator (a sine generator)
//! integrated exactly by Dormand–Prince 5(4) instead of by its stages
//! (`exec/stepper/exact.rs`), checked against the analytic sine; and off
//! (the default), on a saturating machine and with another method, nothing
//! changes or the run says why.

mod common;
use anacomp::patch::Method;
use common::*;

/// The bundled sine generator (`y = 8 sin t` V, `−8 cos t` V) under 5(4) at
/// a loose tolerance with steps up to `max_step` (seconds, `ω = 1`), the
/// oscillator exact or not.
fn sine(exact: bool, max_step: f64) -> anacomp::patch::Patch {
    let mut p = with_method(
        load("sine_generator.ron"),
        Method::DormandPrince {
            rtol: 1e-3,
            atol: 1e-6,
            max_step: Some(max_step),
            beta: 0.0,
        },
    );
    p.run.exact_linear = exact;
    p
}

/// The largest difference of the traces from `8 sin t` and `−8 cos t`.
fn sine_error(r: &anacomp::exec::Record) -> f64 {
    let (s, c) = (values(r, "sin"), values(r, "-cos"));
    r.times
        .iter()
        .zip(s.iter().zip(&c))
        .map(|(&t, (s, c))| (s - 8.0 * t.sin()).abs().max((c + 8.0 * t.cos()).abs()))
        .fold(0.0, f64::max)
}

/// 100 periods in steps of up to 5 s (`ωh` = 5, far outside any explicit
/// method's stability on the imaginary axis): the samples are the analytic
/// sine to rounding (1e-10 V: each step's end time `t + h` rounds by half
/// an ulp, ≤ 5.7e-14 s at 628 s, which the exact solution does not see;
/// over ~130 steps ≤ 7.4e-12 s, times 8 V/s: 6e-11 V), in ~200 steps.
/// Without the setting the same run is off by volts.
#[test]
fn the_sine_generator_is_exact_at_any_step() {
    let r = run(&sine(true, 5.0));
    let err = sine_error(&r);
    assert!(err < 1e-10, "{err:e} V");
    // 126 steps of 5 s, and each zero crossing the comparator sees ends one
    assert!(r.stats.steps < 126 + 200, "{:?}", r.stats);
    let off = run(&sine(false, 5.0));
    assert!(sine_error(&off) > 0.1, "{:e} V", sine_error(&off));
}

/// The comparator on the exact sine sees every zero crossing, at `kπ` to
/// 1e-9 s (located on the exact extension), while a step is shorter than
/// half a period (1.5 s here). A step longer than that can hold two
/// crossings whose guard is of one sign at both ends: the grazing look
/// catches some, not all (at 5 s steps it misses the first two of 200), so
/// where a comparator watches the oscillator `max_step` must stay below
/// `π/ω` (`docs/executor.md`).
#[test]
fn a_comparator_on_the_exact_sine_sees_every_crossing() {
    let r = run(&sine(true, 1.5));
    assert!(sine_error(&r) < 1e-10, "{:e} V", sine_error(&r));
    let zc = switch_times(&r, "ZC");
    // kπ for k = 1..=200, the last at the run's end (its duration is 200π)
    assert_eq!(zc.len(), 200, "{zc:?}");
    for (k, t) in zc.iter().enumerate() {
        let want = (k + 1) as f64 * std::f64::consts::PI;
        assert!((t - want).abs() < 1e-9, "crossing {k}: {t} against {want}");
    }
    assert!(switch_times(&run(&sine(true, 5.0)), "ZC").len() < 200);
}

/// In HOLD the integrators stop, and so does the exact oscillator: held
/// from t = 1 to 2 s, the sine is `8 sin(t − 1)` after it.
#[test]
fn hold_stops_the_exact_oscillator() {
    let mut p = sine(true, 5.0);
    p.run.duration = 10.0;
    p.run.schedule = vec![
        anacomp::patch::ModeChange {
            at: 1.0,
            mode: anacomp::patch::Mode::Hold,
        },
        anacomp::patch::ModeChange {
            at: 2.0,
            mode: anacomp::patch::Mode::Op,
        },
    ];
    let r = run(&p);
    let s = values(&r, "sin");
    for (&t, s) in r.times.iter().zip(&s) {
        let running = if t <= 1.0 {
            t
        } else if t <= 2.0 {
            1.0
        } else {
            t - 1.0
        };
        assert!((s - 8.0 * running.sin()).abs() < 1e-12, "t = {t}: {s}");
    }
}

/// Off by default: the patch as bundled and with `exact_linear: false`
/// give the same record to the bit; on a saturating machine (clipping is
/// not linear) the setting finds no oscillator and changes nothing either.
#[test]
fn off_and_on_a_saturating_machine_nothing_changes() {
    let plain = run(&sine(false, 0.5));
    let bundled = run(&load("sine_generator.ron"));
    let mut explicit = load("sine_generator.ron");
    explicit.run.exact_linear = false;
    assert_eq!(run(&explicit), bundled);
    let mut sat = sine(true, 0.5);
    sat.machine.model = anacomp::patch::MachineModel::Realistic;
    let mut sat_off = sine(false, 0.5);
    sat_off.machine.model = anacomp::patch::MachineModel::Realistic;
    let (a, b) = (run(&sat), run(&sat_off));
    assert_eq!(a.traces, b.traces);
    assert_eq!(a.stats, b.stats);
    // and the setting is what makes the difference on the ideal machine
    assert_ne!(run(&sine(true, 0.5)).traces, plain.traces);
}

/// Another method with the setting is an error that says what to do.
#[test]
fn another_method_is_refused() {
    let mut p = load("sine_generator.ron");
    p.run.exact_linear = true;
    let e = anacomp::run_patch(&p)
        .expect_err("RK4 with exact_linear")
        .to_string();
    assert!(
        e.contains("exact_linear") && e.contains("DormandPrince"),
        "{e}"
    );
}

/// The setting in a patch file: read, and a wrong value reported at its
/// place.
#[test]
fn the_setting_parses_and_a_bad_value_is_located() {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/patches/sine_generator.ron"
    ))
    .expect("read");
    let set = |v: &str| {
        text.replace(
            "run: (method: Rk4(step: 0.01),",
            &format!(
                "run: (exact_linear: {v}, method: DormandPrince(rtol: 1e-3, atol: 1e-6, max_step: Some(5.0)),"
            ),
        )
    };
    let p = anacomp::patch::io::parse(&set("true"), None).expect("parses");
    assert!(p.run.exact_linear);
    let e = anacomp::patch::io::parse(&set("yes"), None)
        .expect_err("not a bool")
        .to_string();
    // line 40 of the file, the column of the value
    assert!(e.starts_with("40:24:") && e.contains("boolean"), "{e}");
}

/// The copying patch (scaled) under 5(4) at rtol 3e-3, atol 1e-5 V and
/// steps up to 22 ms (`ωf h` = 4.4 on its cutting-force sine, which 5(4)
/// alone bends by more than its amplitude; the slide's mode keeps the step
/// below 22.5 ms): with the sine exact, the sine
/// generator's output is `8 sin 200t` V to 3e-8 V (rounding: each step's
/// end time rounds by half an ulp, ≤ 3.6e-15 s at 50 s, unseen by the
/// exact solution; over ~4 400 steps ≤ 1.6e-11 s, times ω·8 V = 1 600 V/s:
/// 2.5e-8 V), and `z` within the peers' 2·10⁻⁵ in
/// of the bundled run (DOP853 rtol 1e-8, itself 8.2·10⁻⁷ in from the
/// direct model: `docs/speed.md`, "Eighth round", measured 4.1·10⁻⁶ in).
#[test]
fn the_copying_patch_keeps_its_sine_at_long_steps() {
    let bundled = run(&load("copying_scaled.ron"));
    let mut p = with_method(
        load("copying_scaled.ron"),
        Method::DormandPrince {
            rtol: 3e-3,
            atol: 1e-5,
            max_step: Some(0.022),
            beta: 0.0,
        },
    );
    p.run.exact_linear = true;
    let r = run(&with_sin(p));
    let err = sin_error(&r);
    assert!(err < 3e-8, "SIN off by {err:e} V");
    let dz = max_diff(&values(&r, "z"), &values(&bundled, "z"));
    assert!(dz < 2e-5, "z off by {dz:e} in");
    // the same stick/slip switches (the sine no comparator's guard alone)
    assert_eq!(r.stats.events, bundled.stats.events, "{:?}", r.stats);
    assert!(r.stats.rhs_evals < 60_000, "{:?}", r.stats);
}
