//! The crests of an exactly integrated oscillator's amplifiers
//! (`run.exact_linear`) in closed form (`Exact::crests`): the peaks the
//! analytic sine has, without an evaluation to look for them.

mod common;
use anacomp::patch::Method;
use common::*;

/// The scaled copying patch as the peers' row runs it (5(4) rtol 1e-2,
/// atol 1e-4 V, steps up to 22 ms, `beta` 0.04, the sine exact): its sine
/// generator's five amplifiers, `S = 0.2 sin 200t`, `CS = 0.4 cos 200t`
/// and the inverters and summer after them (`NS` 2 V, `NCS` 4 V, `SIN`
/// 8 V), peak at their amplitudes to rounding (1e-12 V: the crest's value
/// from `x0` rotated exactly, the rotation's rounding over ~3 000 steps a
/// few 1e-14). Before, the overloads looked for each crest (the parabola
/// through a step's points cannot rule one out at 0.7 of a period a
/// step): 3 942 evaluations besides the steps' and the samples'; now
/// those are the events' and the grazing looks' (517 measured: under
/// 1 000).
#[test]
fn the_sine_generators_peaks_are_its_amplitudes_without_a_look() {
    let mut p = with_method(
        load("copying_scaled.ron"),
        Method::DormandPrince {
            rtol: 1e-2,
            atol: 1e-4,
            max_step: Some(0.022),
            beta: 0.04,
        },
    );
    p.run.exact_linear = true;
    let r = run(&p);
    for (id, amplitude) in [
        ("S", 0.2),
        ("CS", 0.4),
        ("NS", 2.0),
        ("NCS", 4.0),
        ("SIN", 8.0),
    ] {
        let peak = r
            .peaks
            .iter()
            .find(|k| k.element == id)
            .unwrap_or_else(|| panic!("{id} has a peak"))
            .peak;
        assert!((peak - amplitude).abs() < 1e-12, "{id}: {peak} V");
    }
    let s = r.stats;
    let samples = r.times.len() as u64;
    let extra = s.rhs_evals - 6 * (s.steps + s.rejected) - samples;
    assert!(extra < 1_000, "{extra} extra evaluations: {s:?}");
}
