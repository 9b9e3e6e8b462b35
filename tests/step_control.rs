//! The adaptive methods' step control (`src/exec/stepper/adaptive.rs`):
//! the `beta` of a PI controller (Hairer's DOPRI5 stabilisation, Hairer &
//! Wanner, *Solving ODEs II*, §IV.2), off by default, on the copying run
//! whose step the stylus's mode holds at its stability limit; read,
//! checked and edited as a field of the method.

mod common;
use anacomp::patch::Method;
use common::*;

/// The scaled copying patch as the peers' row runs it: 5(4) at `rtol`,
/// `atol` (V), steps up to 22 ms, the sine generator exact, the
/// controller's `beta`, and the sine's output recorded.
fn peers_run(rtol: f64, atol: f64, beta: f64) -> anacomp::patch::Patch {
    let mut p = with_method(
        load("copying_scaled.ron"),
        Method::DormandPrince {
            rtol,
            atol,
            max_step: Some(0.022),
            beta,
        },
    );
    p.run.exact_linear = true;
    with_sin(p)
}

/// At rtol 1e-2 and atol 1e-4 V the I controller (`beta` 0) rejects one
/// attempt in eight (451 of 3 421): the error estimate of the stylus's
/// velocity `THD`, the largest term at 971 of 980 rejections at atol
/// 1e-5, jumps tenfold between neighbouring step sizes near its stability
/// limit, so the controller grows, is rejected, shrinks, grows again.
/// With Hairer's `beta` 0.04 it rejects 267: fewer than 0.7 of them, in
/// fewer evaluations (25 325 against 26 053), with the same switches and
/// `z` within the peers' 2·10⁻⁵ in of the bundled run (measured 9.0·10⁻⁶
/// in against the direct model, 1.29·10⁻⁵ without; the bundled run is
/// 8.2·10⁻⁷ in from it), the sine exact to 3e-8 V (as
/// `tests/exact_linear.rs` bounds it).
#[test]
fn a_pi_controller_rejects_fewer_steps_on_the_peers_run() {
    let bundled = run(&load("copying_scaled.ron"));
    let i = run(&peers_run(1e-2, 1e-4, 0.0));
    let pi = run(&peers_run(1e-2, 1e-4, 0.04));
    assert!(
        (pi.stats.rejected as f64) < 0.7 * i.stats.rejected as f64,
        "PI {:?}, I {:?}",
        pi.stats,
        i.stats
    );
    assert!(pi.stats.rhs_evals < i.stats.rhs_evals, "{:?}", pi.stats);
    for r in [&i, &pi] {
        let dz = max_diff(&values(r, "z"), &values(&bundled, "z"));
        assert!(dz < 2e-5, "z off by {dz:e} in: {:?}", r.stats);
        assert_eq!(r.stats.events, bundled.stats.events, "{:?}", r.stats);
        let err = sin_error(r);
        assert!(err < 3e-8, "SIN off by {err:e} V");
    }
}

/// The peers' fastest row (docs/speed.md, "Tenth round"): atol 1e-3 V
/// with `beta` 0.04, its steps mostly at `max_step` (2 424 steps, 87
/// rejected, 20 565 evaluations), keeps `z` within the peers' 2·10⁻⁵ in
/// of the bundled run (measured 1.28·10⁻⁵ in against the direct model;
/// the bundled run is 8.2·10⁻⁷ in from it), the 20 switches and the sine
/// exact. Without the PI control the same tolerances miss (2.31·10⁻⁵ in
/// from the bundled run): the test fails with `beta` 0.
#[test]
fn the_peers_fastest_row_keeps_z_and_the_sine() {
    let bundled = run(&load("copying_scaled.ron"));
    let fast = run(&peers_run(1e-2, 1e-3, 0.04));
    let dz = max_diff(&values(&fast, "z"), &values(&bundled, "z"));
    assert!(dz < 2e-5, "z off by {dz:e} in: {:?}", fast.stats);
    assert_eq!(fast.stats.events, bundled.stats.events, "{:?}", fast.stats);
    let err = sin_error(&fast);
    assert!(err < 3e-8, "SIN off by {err:e} V");
    assert!(fast.stats.rhs_evals < 22_000, "{:?}", fast.stats);
}

/// `beta` 0 is the controller as it was: the bundled copying patch with
/// `beta: 0.0` written out gives its record to the bit, and DOP853 takes
/// `beta` too (a different run, as a different controller gives).
#[test]
fn beta_zero_is_the_default_to_the_bit() {
    let bundled = load("copying_scaled.ron");
    let Method::Dop853 {
        rtol,
        atol,
        max_step,
        beta,
    } = bundled.run.method
    else {
        panic!("the bundled copying patch runs DOP853");
    };
    assert_eq!(beta, 0.0);
    let at = |beta: f64| {
        with_method(
            bundled.clone(),
            Method::Dop853 {
                rtol,
                atol,
                max_step,
                beta,
            },
        )
    };
    let r = run(&bundled);
    assert_eq!(run(&at(0.0)), r);
    let pi = run(&at(0.04));
    assert_ne!(pi.stats, r.stats);
    let dz = max_diff(&values(&pi, "z"), &values(&r, "z"));
    // both at rtol 1e-8: within a few 1e-8 in of each other
    assert!(dz < 1e-7, "{dz:e}");
}

/// In a patch file: read where given, left out when 0; out of 0..=0.2 (or
/// on `Rk4`, which has no step control) an error at its place.
#[test]
fn beta_parses_and_a_bad_value_is_located() {
    let bundled = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/patches/sine_generator.ron"
    ))
    .expect("read");
    let set = |m: &str| {
        bundled.replace(
            "run: (method: Rk4(step: 0.01),",
            &format!("run: (method: {m},"),
        )
    };
    let p = anacomp::patch::io::parse(
        &set("DormandPrince(rtol: 1e-3, atol: 1e-6, beta: 0.04)"),
        None,
    )
    .expect("parses");
    assert!(matches!(p.run.method, Method::DormandPrince { beta, .. } if beta == 0.04));
    let p =
        anacomp::patch::io::parse(&set("Dop853(rtol: 1e-3, atol: 1e-6)"), None).expect("parses");
    assert!(matches!(p.run.method, Method::Dop853 { beta, .. } if beta == 0.0));
    // a field Rk4 has not: refused where it stands (line 40, its column)
    let e = anacomp::patch::io::parse(&set("Rk4(step: 0.01, beta: 0.04)"), None)
        .expect_err("Rk4 has no beta")
        .to_string();
    assert!(e.starts_with("40:35:") && e.contains("beta"), "{e}");
    // out of range: the check names the field and the range
    let d = tmp_patch(&set("DormandPrince(rtol: 1e-3, atol: 1e-6, beta: 0.5)"));
    let o = anacomp(&["check", d.1.to_str().unwrap()]);
    let (out, err) = text(&o);
    assert_eq!(o.status.code(), Some(2), "{out}{err}");
    let all = format!("{out}{err}");
    assert!(
        all.contains(":40:63:") && all.contains("run.method.beta") && all.contains("0 to 0.2"),
        "{all}"
    );
}

/// A patch file in a fresh directory (kept alive by the first element).
fn tmp_patch(text: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let d = tempfile::tempdir().expect("temp dir");
    let p = d.path().join("p.ron");
    std::fs::write(&p, text).expect("write");
    (d, p)
}

/// `anacomp set` writes `run.method.beta` and refuses a value out of range
/// without touching the file.
#[test]
fn set_edits_beta() {
    let original = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/patches/copying_scaled.ron"
    ))
    .expect("read");
    let (_d, p) = tmp_patch(&original);
    let ps = p.to_str().unwrap();
    let o = anacomp(&["set", ps, "run.method.beta=0.04"]);
    assert_eq!(o.status.code(), Some(0), "{:?}", text(&o));
    let edited = std::fs::read_to_string(&p).unwrap();
    let want = original.replacen(
        "max_step: 0.0045,\n",
        "max_step: 0.0045,\n            beta: 0.04,\n",
        1,
    );
    assert_ne!(want, original);
    assert_eq!(edited, want);
    let p2 = anacomp::patch::io::parse(&edited, None).expect("parses");
    assert!(matches!(p2.run.method, Method::Dop853 { beta, .. } if beta == 0.04));
    let o = anacomp(&["set", ps, "run.method.beta=0.3"]);
    let (out, e) = text(&o);
    assert_ne!(o.status.code(), Some(0), "{out}{e}");
    assert!(format!("{out}{e}").contains("0 to 0.2"), "{out}{e}");
    assert_eq!(
        std::fs::read_to_string(&p).unwrap(),
        want,
        "a refused edit writes nothing"
    );
}
