//! A run at a loose tolerance spends no evaluations locating what its own
//! accuracy cannot tell apart: the overload tracking's crests are looked
//! for only where they could top an amplifier's peak by more than the
//! larger of 1e-7 and the run's `rtol` of the reference
//! (`exec/overload.rs`, `SKIP_TOL`), and the peaks stay within that of the
//! truth.

mod common;
use common::*;

/// `X = e^{g t} sin t` V on a 1 V machine (`common::damped_sine` with
/// `a = −g`) under `method`, one sample at each end: a sine growing by
/// `e^{gπ}` from one crest of `|X|` to the next.
fn growing_sine(g: f64, method: &str, duration: f64) -> anacomp::patch::Patch {
    damped_sine(-g, method, duration, duration)
}

/// The largest `|e^{g t} sin t|` over `[0, d]`: at the last crest
/// `tan t = −1/g` (mod π) before `d`, or at `d` itself.
fn true_peak(g: f64, d: f64) -> f64 {
    let crest0 = std::f64::consts::FRAC_PI_2 - g.atan(); // tan t = −1/g, first
    let k = ((d - crest0) / std::f64::consts::PI).floor();
    let last = crest0 + k * std::f64::consts::PI;
    let at = |t: f64| ((g * t).exp() * t.sin()).abs();
    at(last).max(at(d))
}

#[test]
fn a_loose_run_does_not_locate_crests_finer_than_its_tolerance() {
    // each crest tops the one before by g·π ≈ 3e-4 of the reference: more
    // than 1e-7 (so at rtol 1e-8 every crest is located) and less than
    // rtol 1e-3 (so at rtol 1e-3 none need be, beyond what the parabola
    // through the steps' ends cannot vouch for)
    let (g, d) = (1e-4, 200.0);
    let want = true_peak(g, d);
    let loose = run(&growing_sine(g, "DormandPrince(rtol: 1e-3, atol: 1e-6)", d));
    let s = loose.stats;
    // 6 evaluations a step (FSAL), 3 to start (the starting step's trial
    // and the start again) and the first point: what is left is probes
    let probes = s.rhs_evals - 6 * (s.steps + s.rejected) - 4;
    let crests = (d / std::f64::consts::PI) as u64; // of |X|: 63
                                                    // measured (210 steps): 175 probes with the rule; 407 without it (the
                                                    // skip at 1e-7 of the reference and every crest located to 1e-9 of
                                                    // its height, 6.5 probes a crest), 400 with the skip alone
    assert!(
        probes < 3 * crests,
        "{probes} probes for {crests} crests, {s:?}"
    );
    // and the peak is the truth to the trajectory's accuracy: 2.0e-3 low
    // (measured), the run's own error in the sine's amplitude after 32
    // periods at rtol 1e-3 (its ~0.95 s steps damp a sine a little); the
    // same to 6 digits without the rule, whose 232 more probes buy nothing
    let p = loose.peak("X").unwrap().peak;
    assert!(
        (p - want).abs() < 3e-3,
        "peak {p} against {want} (off {:e})",
        p - want
    );
}

#[test]
fn a_tight_run_still_locates_every_crest_that_tops_its_peak() {
    // the same sine at rtol 1e-8: its crests top the peak by far more than
    // 1e-7 of the reference, so each is located, and the peak is the
    // truth to the trajectory's accuracy
    let (g, d) = (1e-4, 200.0);
    let want = true_peak(g, d);
    let tight = run(&growing_sine(
        g,
        "DormandPrince(rtol: 1e-8, atol: 1e-10)",
        d,
    ));
    let p = tight.peak("X").unwrap().peak;
    assert!(
        (p - want).abs() < 1e-6,
        "peak {p} against {want} (off {:e})",
        p - want
    );
}
