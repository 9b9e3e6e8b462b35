//! The thesis's Figure 22: the non-dimensional equations of §5.2 as an
//! unscaled analog patch.
//!
//! The figure itself is lost (only its caption survives); this builder
//! wires the corrected equations of `docs/copying-model.md` §4 — (5.2),
//! (5.6)–(5.9), (5.11)–(5.13) — the way the EAI-680 programmer would:
//!
//! - integrators for `z*'`, `z*`, `θ'`, `θ`, `P1*`, `P2*` (amplifiers
//!   invert: every sign is in the inputs' notes);
//! - the template input `x*(τ)` from a variable DFG driven by a time base
//!   (an integrator of the reference: its ramp is `τ`), its breakpoints
//!   TEMPCON's `(ω̂ t_i, x_i/u)`;
//! - `sgn(z*')` from a comparator between `±REF`: dry friction, which
//!   sticks as the comparator's sliding mode (Filippov);
//! - the flow direction from two comparators on `y* − z* = a*θ`, relay
//!   contacts selecting each edge's radicand, and the signed roots of
//!   (5.8)–(5.9) from `Function(Sqrt)`;
//! - the divisions by `2ω*/α ± u*ω* z*/β` of (5.11)–(5.12) by dividers
//!   (the multiplier in its divide configuration: on the machine a
//!   high-gain amplifier with the multiplier in its feedback);
//! - `ε sin ωf* τ` from a sine generator, two integrators in a loop;
//! - products by quarter-square multipliers;
//! - only when `ε0 > 0`: the supply pulsation (6.5) `1 + ε0 sin ωf0* τ`
//!   (`P* = P/Ps`, so the mean supply is 1) from a second sine generator,
//!   into the radicands of the edges open to the supply, (5.8) and (5.9),
//!   and into the flow force of (5.13);
//! - only when `Ct > 0`: the turbulent leakage (§6.6)
//!   `φt·sgn(P1* − P2*)·√|P1* − P2*|` from one `Function(Sqrt)` (the signed
//!   root) of `P1* − P2*`, into (5.11)–(5.12) beside the laminar `φ`.
//!
//! Without pulsation and turbulent leakage (the defaults) the patch is
//! the one without those elements, byte for byte.
//!
//! The reference is 1 (an unscaled patch: signals are the problem's
//! non-dimensional variables). The patch runs in `τ = ω̂ t`, so
//! `machine.time_scale = ω̂` and the record's problem time is seconds; the
//! traces `x`, `z`, `e` are in inches (`x = u·x*`, ...).

use super::params::{ParamError, Params};
use super::template::{thesis_input, StylusInput, TemplateError};
use crate::patch::{
    Element, Elements, FixedFunction, Input, Machine, MachineModel, Method, Patch, PatchKind,
    RunSettings, Trace, MINUS_REF, PLUS_REF,
};

/// The reference length `u` of the bundled patch (in): see [`DEFAULT_OMEGA_HAT`].
pub const DEFAULT_U: f64 = 0.1;

/// The reference frequency `ω̂` of the bundled patch (rad/s).
///
/// The thesis gives neither `u` nor `ω̂`, but its Appendix III scales the
/// patch with maxima `Z* = 10`, `Ż* = 10²`, `Z̈* = 5·10³`, `θ = 1`,
/// `θ̇ = 10`, `θ̈ = 10²`, `P* = 1`, `Ṗ* = 10³`, which only fit a run in
/// which `τ` is of the order of seconds. With `ω̂ = 1 rad/s` (`τ = t`: the
/// DFG's breakpoints are TEMPCON's printed times, as on the machine) and
/// `u = 0.1 in` (the largest `z`, 0.51 in, is `z* = 5.1`: half of
/// `Z* = 10`, the 1-2-5 value with room) every variable of the run stays
/// within those maxima except `θ''`, which peaks near 1.5·10² for a few
/// milliseconds after the slide breaks away at the start (`docs/copying.md`
/// lists every peak). `ω̂ = ωn` (then `ω* = 1`) and `u = 0.01 in` is the
/// other natural choice; the tests run both and find the same physical run.
pub const DEFAULT_OMEGA_HAT: f64 = 1.0;

/// The patch's relative tolerance, under Dormand–Prince 8(5,3) (the
/// patch's method since the third speed round, `docs/speed.md`: at these
/// tolerances it takes 7× fewer steps than Dormand–Prince 5(4) for the same
/// accuracy). Measured under 5(4) against the direct model
/// (`tests/copying.rs`), the largest difference in `z` over the run fell in
/// proportion to `rtol`: 1e-8 in at `rtol = 1e-6`, 9e-11 in at 1e-8,
/// 8e-13 in at 1e-10; 1e-8 keeps the patch four orders of magnitude inside
/// the 10⁻⁶ in the tests require.
pub const PATCH_RTOL: f64 = 1e-8;

/// The patch's absolute tolerance, in the non-dimensional units of the
/// states. The smallest state that matters is `θ` (at most 2·10⁻³), so
/// `1e-11` keeps its error relative (`rtol·θ ≥ atol` down to `θ = 10⁻³`).
pub const PATCH_ATOL: f64 = 1e-11;

/// Interval between recorded samples, problem seconds (1 ms: the printed
/// breakpoints fall on samples, so the kinks of `e(t)` are sampled).
pub const RECORD_INTERVAL: f64 = 1e-3;

/// Largest `h·ω` of a sine generator (an undamped pair at `±i ωf*`):
/// Dormand–Prince's stability function satisfies
/// `|R(iy)| ≤ 1` only for `y ≤ 0.9972`, and beyond it amplifies the
/// generator by `|R(iy)|` a step (0.02 % at `y = 1.16`, 3.2 % at `y = 2`)
/// while the error estimate passes: at `rtol ≥ 1e-3` the steps reach that
/// far and the run goes wrong (`analysis::steps`). The patch's `max_step`
/// is `SINE_STEP / ωf*`, or `SINE_STEP / max(ωf*, ωf0*)` with a supply
/// pulsation's generator beside it (or the record interval, if shorter);
/// at its own `rtol` the steps are far shorter, so the limit only
/// matters to a user who loosens the tolerance. The bound is 5(4)'s; the
/// patch now runs Dormand–Prince 8(5,3), whose bound on the imaginary axis
/// is not measured here, so 0.9 is kept (the 8(5,3) run at the patch's
/// tolerances takes about 1.5× the steps this limit allows, `docs/speed.md`).
pub const SINE_STEP: f64 = 0.9;

/// Why a patch could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BuildError {
    /// The parameters are unusable.
    #[error("{0}")]
    Params(#[from] ParamError),
    /// The template input could not be made.
    #[error("{0}")]
    Template(#[from] TemplateError),
    /// `u` or `ω̂` is not a positive number.
    #[error(
        "the reference length u = {u} in and frequency ω̂ = {omega_hat} rad/s must be positive"
    )]
    References {
        /// The reference length.
        u: f64,
        /// The reference frequency.
        omega_hat: f64,
    },
}

/// The unscaled patch of Figure 22 for parameters `p`, reference length `u`
/// (in) and reference frequency `ω̂` (rad/s), with the thesis's input
/// ([`thesis_input`] at `p.v`, `p.gamma_deg`).
///
/// # Errors
/// [`BuildError`]: unusable parameters, `u` or `ω̂` not positive, or a
/// template the stylus cannot follow at this `γ`.
pub fn unscaled_patch(p: &Params, u: f64, omega_hat: f64) -> Result<Patch, BuildError> {
    let input = thesis_input(p.v, p.gamma_deg)?;
    unscaled_patch_with_input(p, &input, u, omega_hat)
}

/// A patch's element list under construction.
struct Builder(Vec<(String, Element)>);

fn inp(from: &str, gain: f64, note: &str) -> Input {
    Input {
        from: from.to_string(),
        gain,
        note: Some(note.to_string()),
    }
}

fn note(s: &str) -> Option<String> {
    Some(s.to_string())
}

impl Builder {
    fn add(&mut self, id: &str, e: Element) {
        self.0.push((id.to_string(), e));
    }
}

/// A sine generator `sin wτ` (two integrators in a loop), elements
/// `S`, `NS`, `SIN`, `CS`, `NCS` with `suffix` appended; `SIN…` is its
/// output. `w` is the frequency in `τ` and `sym` its symbol for the notes.
/// `NS`, `SIN` and `NCS` are inverters here (no-ops on the unscaled
/// machine); they are the amplifiers the scaled loop needs: at ωf*/βt =
/// 200 rad/s of computer time an integrator's output is at most 10/200 of
/// its input, so the loop's amplitude must be restored by amplifiers (gain
/// ≤ 10 each), at least three of them (`docs/copying.md`, the scaled patch).
fn sine_generator(b: &mut Builder, suffix: &str, w: f64, sym: &str) {
    let id = |name: &str| format!("{name}{suffix}");
    b.add(
        &id("S"),
        Element::Integrator {
            inputs: vec![Input {
                from: id("NCS"),
                gain: w,
                note: Some(format!("S{suffix}' = {sym}·cos {sym}τ (from −cos)")),
            }],
            ic: None,
            note: Some(format!("sin {sym}τ")),
        },
    );
    b.add(
        &id("NS"),
        Element::Inverter {
            input: id("S"),
            note: Some(format!(
                "−sin {sym}τ (a rescaling stage of the scaled sine loop)"
            )),
        },
    );
    b.add(
        &id("SIN"),
        Element::Inverter {
            input: id("NS"),
            note: Some(format!(
                "sin {sym}τ, the generator's output (a rescaling stage)"
            )),
        },
    );
    b.add(
        &id("CS"),
        Element::Integrator {
            inputs: vec![Input {
                from: id("SIN"),
                gain: w,
                note: Some(format!("C{suffix}' = −{sym}·sin {sym}τ")),
            }],
            ic: Some(MINUS_REF.into()),
            note: Some(format!("cos {sym}τ; IC −(−1) = 1")),
        },
    );
    b.add(
        &id("NCS"),
        Element::Inverter {
            input: id("CS"),
            note: Some(format!(
                "−cos {sym}τ (a rescaling stage of the scaled sine loop)"
            )),
        },
    );
}

/// As [`unscaled_patch`], with any stylus input (its breakpoints become
/// the DFG's; more than 11 breakpoints make a patch that validates
/// unscaled but would need more than one DFG when scaled).
///
/// # Errors
/// As [`unscaled_patch`], or an unusable input ([`StylusInput::validate`]).
pub fn unscaled_patch_with_input(
    p: &Params,
    input: &StylusInput,
    u: f64,
    omega_hat: f64,
) -> Result<Patch, BuildError> {
    p.validate()?;
    if !(u > 0.0 && u.is_finite() && omega_hat > 0.0 && omega_hat.is_finite()) {
        return Err(BuildError::References { u, omega_hat });
    }
    input.validate()?;
    // references and groups, §4
    let us = p.u_star();
    let ws = p.omega_star(omega_hat);
    let as_ = p.a_star(u);
    let bs = p.b_star(u);
    let al = p.alpha(u);
    let beta = p.beta();
    let pes = p.pe_star();
    let phi = p.phi(u);
    let wfs = p.omega_f_star(omega_hat);
    let pulsation = p.eps0 > 0.0;
    let wf0s = p.omega_f0_star(omega_hat);
    let phi_t = p.phi_t(u);
    // (5.2) solved for z*'': every term over α ω*²
    let cz = 1.0 / (al * ws * ws);
    // (5.13) solved for θ'': every term over K
    let kk = p.big_k(u, omega_hat);
    let g_km = p.mu_km(u) * us * bs / as_;
    // the stiffness of θ in (5.13) besides the contact's b*·(μkm u* b*/a*),
    // which enters through the contact deflection x* − x0* (`DEL`)
    let k_rest = (p.mu_s(u) * us * as_ + p.k(u) * us * as_ * (1.0 - pes)) / kk;
    // the constant terms of (5.13), zero when a*λk = b*λkm (§5.2)
    let c0 = (bs * p.lambda_km() - as_ * p.lambda_k()) / as_;
    let p0 = 0.5 * (1.0 + pes);

    let mut b = Builder(Vec::new());
    // --- time base and template input (Appendix III, time-scaling rule 4)
    b.add(
        "T",
        Element::Integrator {
            inputs: vec![inp(MINUS_REF, 1.0, "time base: T' = 1, T = τ = ω̂ t")],
            ic: None,
            note: note("τ"),
        },
    );
    b.add(
        "X",
        Element::Dfg {
            input: "T".into(),
            points: input
                .t
                .iter()
                .zip(&input.x)
                .map(|(t, x)| (omega_hat * t, x / u))
                .collect(),
            note: note("x*(τ): TEMPCON's breakpoints (ω̂ t_i, x_i/u)"),
        },
    );
    // --- the cutting-force fluctuation sin ωf*τ (2.9), (5.2)
    sine_generator(&mut b, "", wfs, "ωf*");
    // --- the supply pulsation sin ωf0*τ (6.5): a second generator, wired
    // as the first
    if pulsation {
        sine_generator(&mut b, "0", wf0s, "ωf0*");
    }
    // --- the copying slide (5.2)
    b.add(
        "SGN",
        Element::Comparator {
            inputs: vec![inp("ZD", 1.0, "z*'")],
            hi: MINUS_REF.into(),
            lo: PLUS_REF.into(),
            note: note("−sgn(z*'): dry friction; slides (sticks) while |net force| < σ/u*"),
        },
    );
    b.add(
        "ZDS",
        Element::Multiplier {
            x: "ZD".into(),
            y: "SIN".into(),
            note: note("−z*'·sin ωf*τ"),
        },
    );
    b.add(
        "NZDD",
        Element::Summer {
            inputs: vec![
                inp("DP", cz / us, "(5.2): (P1* − P2*)/u*, over αω*²"),
                inp(
                    PLUS_REF,
                    cz * (p.lambda_k() + p.sigma_c()) / us,
                    "(5.2): λk/u* + σc/u*, over αω*²",
                ),
                inp(
                    "SIN",
                    cz * p.sigma_c() * p.eps / us,
                    "(5.2): (σc/u*)·ε sin ωf*τ, over αω*²",
                ),
                inp(
                    "ZD",
                    -cz * (p.nu_c(u) + p.nu(u)) * ws,
                    "(5.2): −νc ω* z*' − ν ω* z*', over αω*²",
                ),
                inp(
                    "ZDS",
                    cz * p.nu_c(u) * ws * p.eps,
                    "(5.2): −νc ω* z*'·ε sin ωf*τ, over αω*²",
                ),
                inp(
                    "TH",
                    cz * p.mu_s(u) * as_,
                    "(5.2): −μs(z* − y*) = μs a*θ, over αω*²",
                ),
                inp(
                    "SGN",
                    cz * p.sigma() / us,
                    "(5.2): −(σ/u*) sgn(z*') (from −sgn), over αω*²",
                ),
            ],
            note: note("−z*''"),
        },
    );
    b.add(
        "ZD",
        Element::Integrator {
            inputs: vec![inp("NZDD", 1.0, "z*'' (from −z*'')")],
            ic: None,
            note: note("z*'"),
        },
    );
    b.add(
        "Z",
        Element::Integrator {
            inputs: vec![inp("ZD", -1.0, "z*'")],
            ic: None,
            note: note("z*"),
        },
    );
    // --- the stylus and valve (5.13), with (5.6)–(5.7)
    b.add(
        "DP",
        Element::Summer {
            inputs: vec![inp("P1", -1.0, "−P1*"), inp("P2", 1.0, "P2*")],
            note: note("P1* − P2*"),
        },
    );
    b.add(
        "THDP",
        Element::Multiplier {
            x: "NTH".into(),
            y: "DP".into(),
            note: note("θ·(P1* − P2*) (from −θ)"),
        },
    );
    // Rescaling stages (inverters and a summer; the inverters are no-ops on
    // the unscaled machine). The stylus's contact mode is stiff
    // (√(Km b²/Im) = 894 rad/s), so (5.13) sums terms each far beyond the
    // range of θ'' that nearly cancel; the patch forms the contact
    // deflection x* − x0* first (`NE`, `DEL`), from copies of θ (`NTH`,
    // `TH2`) that the scaled patch amplifies (each stage a gain of at most
    // 10), and takes θ' from `NTHD` (`docs/copying.md`, the scaled patch).
    b.add(
        "NTH",
        Element::Inverter {
            input: "TH".into(),
            note: note("−θ (a rescaling stage)"),
        },
    );
    b.add(
        "TH2",
        Element::Inverter {
            input: "NTH".into(),
            note: note("θ (a rescaling stage)"),
        },
    );
    b.add(
        "NTHD",
        Element::Inverter {
            input: "THD".into(),
            note: note("−θ' (a rescaling stage)"),
        },
    );
    b.add(
        "NE",
        Element::Inverter {
            input: "E".into(),
            note: note("−e* = −(x* − z*) (a rescaling stage)"),
        },
    );
    b.add(
        "DEL",
        Element::Summer {
            inputs: vec![inp("NE", 1.0, "x* − z* (from −e*)"), inp("TH2", bs, "−b*θ")],
            note: note("x* − x0* = x* − z* − b*θ (5.6): the contact deflection"),
        },
    );
    b.add(
        "ZDDC",
        Element::Inverter {
            input: "NZDD".into(),
            note: note("z*'' (a rescaling stage, for the spool-mass term's pot)"),
        },
    );
    let mut th_inputs = vec![
        inp(
            "DEL",
            g_km / kk,
            "(5.13): (μkm u* b*/a*)·(x* − x0*), over K",
        ),
        inp(
            "NTH",
            k_rest,
            "(5.13): −[μs u* a* + k u* a* (1 − Pe*)]·θ (from −θ), over K",
        ),
        inp(
            "NTHD",
            (p.k1(u, omega_hat) + p.cs_star() * ws) / kk,
            "(5.13): −K1 θ' (and −Cs* ω* θ' if Cs ≠ 0) (from −θ'), over K",
        ),
        inp(
            "THDP",
            p.k(u) * us * as_ / kk,
            "(5.13): +k u* a* θ (P1* − P2*), over K",
        ),
        inp(
            "ZDDC",
            -p.alpha_s(u) * ws * ws * us / kk,
            "(5.13): −αs ω*² u* z*'', over K",
        ),
    ];
    if pulsation {
        b.add(
            "THS0",
            Element::Multiplier {
                x: "NTH".into(),
                y: "SIN0".into(),
                note: note("θ·sin ωf0*τ (from −θ)"),
            },
        );
        th_inputs.push(inp(
            "THS0",
            -p.k(u) * us * as_ * p.eps0 / kk,
            "(5.13): −k u* a* θ·ε0 sin ωf0*τ (the pulsating supply in the flow force), over K",
        ));
    }
    if c0 != 0.0 {
        th_inputs.push(inp(
            PLUS_REF,
            c0 / kk,
            "(5.13): (b*λkm − a*λk)/a*, over K (zero when a*λk = b*λkm)",
        ));
    }
    b.add(
        "NTHDD",
        Element::Summer {
            inputs: th_inputs,
            note: note("−θ''"),
        },
    );
    b.add(
        "THD",
        Element::Integrator {
            inputs: vec![inp("NTHDD", 1.0, "θ'' (from −θ'')")],
            ic: None,
            note: note("θ'"),
        },
    );
    b.add(
        "TH",
        Element::Integrator {
            inputs: vec![inp("NTHD", 1.0, "θ' (from −θ')")],
            ic: None,
            note: note("θ"),
        },
    );
    b.add(
        "EV",
        Element::Gain {
            input: "TH2".into(),
            gain: as_,
            note: note("y* − z* = a*θ (5.7)"),
        },
    );
    // --- valve flows (5.8)–(5.9): relays select each edge's radicand
    // the supply over Ps, 1 (+ ε0 sin ωf0*τ with a pulsation, (6.5))
    let supply = |p_in: &str, minus: &str, rest: &str| {
        let mut v = vec![inp(MINUS_REF, 1.0, "1"), inp(p_in, 1.0, minus)];
        if pulsation {
            v.push(inp("SIN0", -p.eps0, "ε0 sin ωf0*τ (6.5)"));
        }
        let what = if pulsation {
            format!("1 + ε0 sin ωf0*τ − {rest}")
        } else {
            format!("1 − {rest}")
        };
        (v, what)
    };
    let (ra1, ra1_what) = supply("P1", "−P1*", "P1*");
    b.add(
        "RA1",
        Element::Summer {
            inputs: ra1,
            note: Some(format!("{ra1_what} (5.8), y* ≥ z*")),
        },
    );
    b.add(
        "RB1",
        Element::Summer {
            inputs: vec![inp(PLUS_REF, pes, "−Pe*"), inp("P1", -1.0, "P1*")],
            note: note("P1* − Pe* (5.9), y* < z*"),
        },
    );
    b.add(
        "RA2",
        Element::Summer {
            inputs: vec![inp(PLUS_REF, pes, "−Pe*"), inp("P2", -1.0, "P2*")],
            note: note("P2* − Pe* (5.8), y* ≥ z*"),
        },
    );
    let (rb2, rb2_what) = supply("P2", "−P2*", "P2*");
    b.add(
        "RB2",
        Element::Summer {
            inputs: rb2,
            note: Some(format!("{rb2_what} (5.9), y* < z*")),
        },
    );
    b.add(
        "SEL1",
        Element::Comparator {
            inputs: vec![inp("TH2", as_, "y* − z* = a*θ")],
            hi: "RA1".into(),
            lo: "RB1".into(),
            note: note("edge 1's radicand by the flow direction"),
        },
    );
    b.add(
        "SEL2",
        Element::Comparator {
            inputs: vec![inp("TH2", as_, "y* − z* = a*θ")],
            hi: "RA2".into(),
            lo: "RB2".into(),
            note: note("edge 2's radicand by the flow direction"),
        },
    );
    b.add(
        "SQ1",
        Element::Function {
            function: FixedFunction::Sqrt,
            input: "SEL1".into(),
            note: note("signed √ of edge 1's radicand"),
        },
    );
    b.add(
        "SQ2",
        Element::Function {
            function: FixedFunction::Sqrt,
            input: "SEL2".into(),
            note: note("signed √ of edge 2's radicand"),
        },
    );
    b.add(
        "NQ1",
        Element::Multiplier {
            x: "EV".into(),
            y: "SQ1".into(),
            note: note("−Q1* = −(y* − z*)·√(…) (5.8)–(5.9)"),
        },
    );
    b.add(
        "NQ2",
        Element::Multiplier {
            x: "EV".into(),
            y: "SQ2".into(),
            note: note("−Q2* = −(y* − z*)·√(…) (5.8)–(5.9)"),
        },
    );
    // --- continuity (5.11)–(5.12)
    if phi_t > 0.0 {
        b.add(
            "SQL",
            Element::Function {
                function: FixedFunction::Sqrt,
                input: "DP".into(),
                note: note("sgn(P1* − P2*)·√|P1* − P2*|: the turbulent leakage's root (§6.6)"),
            },
        );
    }
    let cont = |q: &str| {
        let mut v = vec![
            inp(q, 1.0, "Q* (from −Q*)"),
            inp("ZD", us * ws, "−u* ω* z*'"),
            inp("P1", phi, "−φ P1*"),
            inp("P2", -phi, "+φ P2*"),
        ];
        if phi_t > 0.0 {
            v.push(inp(
                "SQL",
                phi_t,
                "−φt·sgn(P1* − P2*)·√|P1* − P2*| (turbulent leakage, §6.6)",
            ));
        }
        v
    };
    b.add(
        "N1",
        Element::Summer {
            inputs: cont("NQ1"),
            note: note("Q1* − u*ω* z*' − φ(P1* − P2*) (5.11)"),
        },
    );
    b.add(
        "D1",
        Element::Summer {
            inputs: vec![
                inp(MINUS_REF, 2.0 * ws / al, "2ω*/α"),
                inp("Z", -us * ws / beta, "+u* ω* z*/β"),
            ],
            note: note("2ω*/α + u* ω* z*/β (5.11)"),
        },
    );
    b.add(
        "NP1D",
        Element::Divider {
            num: "N1".into(),
            den: "D1".into(),
            note: note("−P1*' (5.11)"),
        },
    );
    // `PD1`, `PD2`: rescaling stages between the dividers and the
    // integrators (Appendix III's Ṗ* = 10³ beside P* = 1 at βt = 10 asks
    // for an integrator gain of 100: 10 here, 10 at the integrator)
    b.add(
        "PD1",
        Element::Inverter {
            input: "NP1D".into(),
            note: note("P1*' (a rescaling stage)"),
        },
    );
    b.add(
        "P1",
        Element::Integrator {
            inputs: vec![inp("PD1", -1.0, "P1*'")],
            ic: Some("PIC".into()),
            note: note("P1*; IC (1 + Pe*)/2"),
        },
    );
    b.add(
        "N2",
        Element::Summer {
            inputs: cont("NQ2"),
            note: note("Q2* − u*ω* z*' − φ(P1* − P2*) (5.12)"),
        },
    );
    b.add(
        "D2",
        Element::Summer {
            inputs: vec![
                inp(MINUS_REF, 2.0 * ws / al, "2ω*/α"),
                inp("Z", us * ws / beta, "−u* ω* z*/β"),
            ],
            note: note("2ω*/α − u* ω* z*/β (5.12)"),
        },
    );
    b.add(
        "NP2D",
        Element::Divider {
            num: "N2".into(),
            den: "D2".into(),
            note: note("P2*' = −(Q2* − …)/(2ω*/α − …) (5.12)"),
        },
    );
    b.add(
        "PD2",
        Element::Inverter {
            input: "NP2D".into(),
            note: note("−P2*' (a rescaling stage)"),
        },
    );
    b.add(
        "P2",
        Element::Integrator {
            inputs: vec![inp("PD2", 1.0, "P2*' (from −P2*')")],
            ic: Some("PIC".into()),
            note: note("P2*; IC (1 + Pe*)/2"),
        },
    );
    b.add(
        "PIC",
        Element::Gain {
            input: MINUS_REF.into(),
            gain: p0,
            note: note("−(1 + Pe*)/2: the chambers' initial pressure (Ps + Pe)/2, over Ps"),
        },
    );
    // --- the error, for the recorder
    b.add(
        "E",
        Element::Summer {
            inputs: vec![inp("X", -1.0, "x*"), inp("Z", 1.0, "−z*")],
            note: note("e* = x* − z*"),
        },
    );

    let trace = |label: &str, signal: &str, unit: &str, factor: f64| Trace {
        label: label.into(),
        signal: signal.into(),
        unit: unit.into(),
        factor,
    };
    let end = input.duration();
    // the faster generator sets the step limit (see SINE_STEP)
    let w_max = if pulsation { wfs.max(wf0s) } else { wfs };
    let mut extra = String::new();
    if pulsation {
        extra += &format!(
            " Supply pulsation (6.5): ε0 = {}, ωf0 = {} rad/s (generator S0 CS0, into RA1, RB2 \
             and the flow force through THS0).",
            p.eps0, p.omega_f0
        );
    }
    if phi_t > 0.0 {
        extra += &format!(
            " Turbulent leakage (§6.6): Ct = {} in⁴/(s·lb^½), φt = {phi_t} (SQL into N1, N2).",
            p.Ct
        );
    }
    Ok(Patch {
        title: "Hydraulic copying system, unscaled (thesis Figure 22)".into(),
        notes: format!(
            "The non-dimensional model of §5.2 as corrected in docs/copying-model.md §4: \
             (5.2), (5.6)–(5.9), (5.11)–(5.13), Appendix V parameters. Reference length \
             u = {u} in, reference frequency ω̂ = {omega_hat} rad/s (τ = ω̂ t; time_scale = ω̂, \
             so problem time is seconds). ωn = {wn} rad/s, u* = {us}, ω* = {ws}. Traces x, z, e \
             in inches (x = u·x*), ż in in/s (u ω̂ z*'), P1, P2 in psi (Ps·P*). \
             An input's note names the term of the equation it realises; summers and \
             integrators output minus their input sum, and each element's note says what it \
             outputs. Generated by anacomp::copying::unscaled::unscaled_patch; regenerate, do not edit.{extra}",
            wn = p.omega_n(),
        ),
        machine: Machine {
            reference: 1.0,
            kind: PatchKind::Unscaled,
            model: MachineModel::Ideal,
            time_scale: omega_hat,
            imperfections: None,
        },
        elements: Elements(b.0),
        record: vec![
            trace("x", "X", "in", u),
            trace("z", "Z", "in", u),
            trace("e", "E", "in", u),
            trace("zdot", "ZD", "in/s", u * omega_hat),
            trace("theta", "TH", "rad", 1.0),
            trace("P1", "P1", "psi", p.Ps),
            trace("P2", "P2", "psi", p.Ps),
        ],
        xy: Vec::new(),
        run: RunSettings {
            method: Method::Dop853 {
                rtol: PATCH_RTOL,
                atol: PATCH_ATOL,
                max_step: (w_max > 0.0 && SINE_STEP / w_max < omega_hat * RECORD_INTERVAL)
                    .then(|| SINE_STEP / w_max),
                beta: 0.0,
            },
            duration: omega_hat * end,
            record_interval: omega_hat * RECORD_INTERVAL,
            schedule: Vec::new(),
            repetitive: None,
            max_steps: None,
            exact_linear: false,
        },
    })
}
