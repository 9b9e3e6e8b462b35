//! Dormand–Prince 8(5,3) (`method: Dop853(..)`): its steps, its dense
//! output and its events against analytic solutions, its stability
//! function against the exponential, its settings checked like the other
//! adaptive method's.

mod common;
use anacomp::patch::Method;
use common::*;
use nalgebra::Complex;
use std::f64::consts::PI;

fn dop853(rtol: f64, atol: f64) -> Method {
    Method::Dop853 {
        rtol,
        atol,
        max_step: None,
        beta: 0.0,
    }
}

/// A unit sine/cosine pair (reference 1): `S = sin t`, `C = −cos t`, and a
/// comparator on `C`, which switches at π/2 + kπ.
fn unit_sine(method: &str, interval: f64) -> anacomp::patch::Patch {
    anacomp::patch::io::parse(
        &format!(
            r#"(
    title: "unit sine",
    machine: (reference: 1.0, kind: Unscaled),
    elements: {{
        "C": Integrator(inputs: [(from: "NS")], ic: "+REF"),
        "S": Integrator(inputs: [(from: "C")]),
        "NS": Inverter(input: "S"),
        "ZC": Comparator(inputs: [(from: "C")], hi: "+REF", lo: "-REF"),
    }},
    record: [(label: "s", signal: "S"), (label: "zc", signal: "ZC")],
    run: (method: {method}, duration: 31.0, record_interval: {interval}),
)"#
        ),
        None,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_sine_is_computed_to_its_tolerance_in_far_fewer_steps_than_the_fifth_order_method() {
    // max_step is the record interval (0.5 s), so the 8th-order steps are
    // long and most samples and all ten crossings fall inside a step: the
    // values there come from the order-7 extension.
    let p = unit_sine("Dop853(rtol: 1e-12, atol: 1e-14)", 0.5);
    let r = run(&p);
    let s = values(&r, "s");
    let worst = r
        .times
        .iter()
        .zip(&s)
        .map(|(t, v)| (v - t.sin()).abs())
        .fold(0.0, f64::max);
    // rtol 1e-12 over ~5 periods: a global error of a few 1e-12 (the local
    // errors add); the extension's own error is of the same order.
    // Measured 5.8e-12 in 180 steps.
    println!("DOP853 rtol 1e-12: sin error {worst:e}, {:?}", r.stats);
    assert!(worst < 2e-11, "{worst}");
    let five = run(&with_method(p.clone(), dp(1e-12, 1e-14)));
    assert!(
        3 * r.stats.steps < five.stats.steps,
        "{:?} against DP5 {:?}",
        r.stats,
        five.stats
    );
    // the crossings, located on the extension
    let t = switch_times(&r, "ZC");
    assert_eq!(t.len(), 10, "{t:?}");
    let late = t
        .iter()
        .enumerate()
        .map(|(k, t)| (t - (PI / 2.0 + k as f64 * PI)).abs())
        .fold(0.0, f64::max);
    // the phase error (~1e-12 rad) plus the location's 1e-13·t. Measured 1.6e-12 s.
    assert!(late < 1e-10, "{late}");
    let zc = values(&r, "zc");
    assert_eq!((zc[2], zc[4], zc[10]), (-1.0, 1.0, -1.0));
}

#[test]
fn the_error_falls_as_the_eighth_power_of_the_step() {
    // a largest step far below what the tolerance allows: every step is
    // max_step (or cut by an event), and the error goes as h⁸
    let err = |h: f64| {
        let p = with_method(
            unit_sine("Rk4(step: 0.1)", 0.5),
            Method::Dop853 {
                rtol: 1e-3,
                atol: 1e-3,
                max_step: Some(h),
                beta: 0.0,
            },
        );
        let r = run(&p);
        let s = values(&r, "s");
        r.times
            .iter()
            .zip(&s)
            .map(|(t, v)| (v - t.sin()).abs())
            .fold(0.0, f64::max)
    };
    // the events cut some steps short, so one halving alone is uneven
    // (measured ratios 82 and 756); over two the order comes out at 7.96
    let (e1, e3) = (err(0.5), err(0.125));
    let order = (e1 / e3).log2() / 2.0;
    println!("DOP853 at h 0.5, 0.125: {e1:e} {e3:e}, order {order}");
    assert!(order > 7.5 && order < 8.5, "{e1} {e3}");
}

#[test]
fn its_stability_function_is_the_exponential_to_eighth_order() {
    let m = dop853(1e-6, 1e-9);
    for z in [Complex::new(-0.05, 0.0), Complex::new(0.0, 0.05)] {
        let r = anacomp::analysis::steps::amplification(&m, z);
        // |R(z) − e^z| = O(z⁹): 0.05⁹/9! ≈ 5e-18, below the rounding of 1
        assert!((r - z.exp().norm()).abs() < 1e-15, "{z}: {r}");
    }
    // and it is not the 5th-order method's: at z = −1 the two differ
    let one = Complex::new(-1.0, 0.0);
    let a = anacomp::analysis::steps::amplification(&m, one);
    let b = anacomp::analysis::steps::amplification(&dp(1e-6, 1e-9), one);
    assert!(
        (a - (-1f64).exp()).abs() < 1e-6 && (a - b).abs() > 1e-5,
        "{a} {b}"
    );
}

#[test]
fn a_non_positive_tolerance_is_refused_naming_the_field() {
    let text = std::fs::read_to_string("patches/damped_oscillator.ron").expect("patch");
    let p = with_method(
        anacomp::patch::io::parse(&text, None).expect("parses"),
        dop853(0.0, 1e-9),
    );
    // refused by validation before a step, at the field
    let e = anacomp::run_patch(&p).expect_err("refused");
    let anacomp::Error::Patch(d) = &e else {
        panic!("{e:?}")
    };
    let fields: Vec<Option<&str>> = d.0.iter().map(|p| p.field.as_deref()).collect();
    assert_eq!(fields, [Some("run.method.rtol")], "{e:?}");
}
