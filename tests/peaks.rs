//! Amplifier peaks are read on the continuous trajectory, not only where the
//! run has points: a crest between two long steps is found, to the bit the
//! integration allows, against analytic solutions.

mod common;
use common::*;
use std::f64::consts::PI;

#[test]
fn the_crest_of_a_damped_sine_between_two_long_steps_is_its_analytic_peak() {
    // the peak of e^{−at} sin t is its first crest, at tan t = 1/a
    let a: f64 = 0.1;
    let t_star = (1.0 / a).atan();
    let peak = (-a * t_star).exp() * t_star.sin();
    let r = run(&damped_sine(
        a,
        "Dop853(rtol: 1e-12, atol: 1e-14)",
        5.0,
        20.0,
    ));
    // the steps are long (0.18 s measured), so their ends miss a crest by
    // up to 1 − cos(h/2) ≈ 1e-3 of it, and no sample is near it
    assert!(r.largest_step > 0.1, "{}", r.largest_step);
    for id in ["X", "NX"] {
        let p = r.peak(id).unwrap();
        // DOP853 at rtol 1e-12 solves x to ~1e-12 and the crest is located
        // on its order-7 extension to 1e-9 of its height (CREST_TOL), so
        // 1e-8 relative is loose; a step's end is up to 1e-3 off
        assert!(
            (p.peak - peak).abs() < 1e-8 * peak,
            "{id}: peak {} against {peak} (off {:e})",
            p.peak,
            (p.peak - peak) / peak
        );
        // a value error of 1e-9 leaves the time within ~5e-5 s of the crest
        assert!(
            (p.peak_time - t_star).abs() < 1e-3,
            "{id} at {}",
            p.peak_time
        );
    }
}

#[test]
fn every_crest_of_a_steady_sine_is_read_and_the_peak_is_its_amplitude() {
    // sin t, crests of |sin| at π/2 + kπ, all of height 1; 5(4) as well,
    // whose extension is of order 4 (at rtol 1e-12 the steps are shorter)
    for method in [
        "Dop853(rtol: 1e-12, atol: 1e-14)",
        "DormandPrince(rtol: 1e-12, atol: 1e-14)",
    ] {
        let r = run(&damped_sine(0.0, method, 4.0, 40.0));
        let p = r.peak("X").unwrap();
        assert!(
            (p.peak - 1.0).abs() < 1e-8,
            "{method}: peak {} (off {:e}), {:?}",
            p.peak,
            p.peak - 1.0,
            r.stats
        );
        let k = ((p.peak_time - PI / 2.0) / PI).round();
        assert!(
            (p.peak_time - (PI / 2.0 + k * PI)).abs() < 1e-3,
            "{method}: the peak at {} is not on a crest",
            p.peak_time
        );
    }
}

#[test]
fn a_crest_between_steps_lights_the_overload_lamp_of_a_scaled_patch() {
    // a scaled patch (reference 1 V) whose sine peaks at 1.02 V: a lamp
    // only a crest can light when the steps' ends stay below the reference
    let src = r#"(
    title: "crest overload",
    machine: (reference: 1.0, kind: Scaled),
    elements: {
        "C": Integrator(inputs: [(from: "NS")], ic: "+REF"),
        "S": Integrator(inputs: [(from: "C")]),
        "NS": Inverter(input: "S"),
        "P": Pot(input: "S", setting: 0.102),
        "BIG": Summer(inputs: [(from: "P", gain: 10.0)]),
    },
    record: [(label: "big", signal: "BIG")],
    run: (method: Dop853(rtol: 1e-12, atol: 1e-14), duration: 3.0, record_interval: 3.0),
)"#;
    let p = anacomp::patch::io::parse(src, None).unwrap_or_else(|e| panic!("{e}"));
    let r = run(&p);
    let peak = r.peak("BIG").unwrap();
    assert!((peak.peak - 1.02).abs() < 1e-8, "{}", peak.peak);
    let o = r.overload("BIG").expect("BIG overloaded");
    // 1.02 sin t > 1 from asin(1/1.02) = 1.3724 s; the first point read
    // above the reference is inside that stretch (before π/2 + its width)
    let on = (1.0f64 / 1.02).asin();
    assert!(
        o.first_time >= on && o.first_time < PI - on,
        "{}",
        o.first_time
    );
}

#[test]
fn a_crest_just_before_an_event_inside_its_step_is_found() {
    // sin t and a comparator on S − 0.99, switching where sin t = 0.99
    // (t = 1.4293) and again past the crest (t = 1.7123): the crest lies
    // between two events, in a step cut by the second, and the step after
    // the first has no parabola yet
    let src = r#"(
    title: "crest between events",
    machine: (reference: 1.0, kind: Unscaled),
    elements: {
        "C": Integrator(inputs: [(from: "NS")], ic: "+REF"),
        "S": Integrator(inputs: [(from: "C")]),
        "NS": Inverter(input: "S"),
        "P": Pot(input: "-REF", setting: 0.99),
        "ZC": Comparator(inputs: [(from: "S"), (from: "P")], hi: "+REF", lo: "-REF"),
    },
    record: [(label: "s", signal: "S")],
    run: (method: Dop853(rtol: 1e-12, atol: 1e-14), duration: 3.0, record_interval: 3.0),
)"#;
    let r = run(&anacomp::patch::io::parse(src, None).unwrap_or_else(|e| panic!("{e}")));
    let t = switch_times(&r, "ZC");
    assert_eq!(t.len(), 2, "{t:?}");
    assert!((t[0] - 0.99f64.asin()).abs() < 1e-9 && (t[1] - (PI - 0.99f64.asin())).abs() < 1e-9);
    let p = r.peak("S").unwrap();
    assert!(
        (p.peak - 1.0).abs() < 1e-8,
        "{} (off {:e})",
        p.peak,
        p.peak - 1.0
    );
    assert!((p.peak_time - PI / 2.0).abs() < 1e-3, "{}", p.peak_time);
}
