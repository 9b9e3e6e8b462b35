//! What the scaler did, as typed data: per element the rule applied and its
//! numbers, the coefficients and how each is set (pot × gain, inverter),
//! the elements it added, the traces and run settings it changed, and the
//! loop-gain check. [`super::explain()`] renders it; tests read it.

use crate::patch::{Element, FixedFunction, Patch};
use std::path::PathBuf;

/// The whole report of one scaling.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// Title of the scaled patch.
    pub title: String,
    /// The sheet file, if the sheet came from one.
    pub sheet_file: Option<PathBuf>,
    /// The unscaled patch file, if known.
    pub patch_file: Option<PathBuf>,
    /// Machine unit of the unscaled patch (`R_u`).
    pub unscaled_reference: f64,
    /// Machine unit of the scaled patch (`R_s`).
    pub reference: f64,
    /// `βt`, computer seconds per problem second added by this scaling.
    pub time_scale: f64,
    /// The unscaled patch's own time scale (usually 1).
    pub unscaled_time_scale: f64,
    /// One entry per unscaled element, in file order.
    pub elements: Vec<ElementReport>,
    /// Elements the scaler added (inverters, pots, amplifiers).
    pub added: Vec<Added>,
    /// The recorded traces, relabelled.
    pub traces: Vec<TraceReport>,
    /// How the run settings changed.
    pub run: RunReport,
    /// Integrators of the reference alone (time bases) and what they feed.
    pub time_bases: Vec<TimeBase>,
    /// Amplitude rule 3, loop by loop.
    pub loops: LoopTable,
    /// Things worth a look: derived scales far from the sheet's maximum.
    pub remarks: Vec<String>,
}

/// How one unscaled element was scaled.
#[derive(Debug, Clone, PartialEq)]
pub struct ElementReport {
    /// The unscaled element's id.
    pub id: String,
    /// Its kind (`Integrator`, `Gain`, ...).
    pub kind: &'static str,
    /// The kind of the element that stands for it on the scaled patch, or
    /// `None` when it was folded into its source (a pure coefficient).
    pub scaled_kind: Option<&'static str>,
    /// The scaled signal whose voltage carries this variable.
    pub signal: String,
    /// Units per volt: problem value = `w · V(signal)` (signed).
    pub w: f64,
    /// Why `w` is what it is.
    pub rule: ScaleRule,
    /// The problem variable (from the sheet, or built from the inputs).
    pub variable: String,
    /// Its unit.
    pub unit: String,
    /// The sheet's maximum, if it gives one.
    pub sheet_max: Option<f64>,
    /// The problem value at one machine unit: `|w| · R_s`.
    pub full_scale: f64,
    /// The relabelled variable on the scaled patch (rule 4), e.g. `10·x/1`.
    pub relabel: Option<String>,
    /// The weighted inputs, each with its scaled coefficient.
    pub inputs: Vec<Coefficient>,
    /// Signals made to a scale: IC, relay contacts, prescaled inputs.
    pub signals: Vec<HelperSignal>,
    /// Scaled parameters: breakpoints, limits, an inverted operand.
    pub details: Vec<Detail>,
}

/// The rule that gave an element its scale `w` (units per volt).
#[derive(Debug, Clone, PartialEq)]
pub enum ScaleRule {
    /// Amplitude rule 1: the sheet's maximum, `w = max / R_s`.
    Maximum {
        /// The maximum.
        max: f64,
    },
    /// A pure coefficient folded into its source: `w = factor · w_source`.
    Folded {
        /// The unscaled source.
        source: String,
        /// The pot setting or gain.
        factor: f64,
        /// The source's scale.
        w_source: f64,
    },
    /// An inverter kept at its input's scale: `w = w_source`.
    Inverter {
        /// The unscaled source.
        source: String,
    },
    /// Multiplier: `w = w_x · w_y · R_s / R_u` (the machine's `/R_s`
    /// compensated).
    Product {
        /// Scale of `x`.
        w_x: f64,
        /// Scale of `y`.
        w_y: f64,
    },
    /// Divider: `w = R_u · w_num / (R_s · |w_den|)`.
    Quotient {
        /// Scale of the numerator.
        w_num: f64,
        /// Scale of the denominator.
        w_den: f64,
    },
    /// Square root configuration: `w = √(R_u · |w_in| / R_s)`.
    Root {
        /// Scale of the radicand.
        w_in: f64,
    },
    /// Square function: `w = w_in² · R_s / R_u`.
    Square {
        /// Scale of the input.
        w_in: f64,
    },
    /// Signed root: `w = sgn(w_in) · √(R_u · |w_in| / R_s)`.
    SignedRoot {
        /// Scale of the input.
        w_in: f64,
    },
    /// Absolute value: `w = |w_in|`.
    Abs {
        /// Scale of the input.
        w_in: f64,
    },
    /// Sin, cos, log: the input is prescaled by `k = R_s · w_in / R_u` so
    /// that the machine's `f(in/R_s)` sees the problem's argument; `w = R_u / R_s`.
    Prescaled {
        /// Which function.
        function: FixedFunction,
        /// Scale of the input.
        w_in: f64,
        /// The prescaling factor.
        k: f64,
    },
    /// Limiter or dead zone: `w = w_in`, limits divided by `w_in`.
    Limits {
        /// Scale of the input.
        w_in: f64,
    },
    /// A relay contact without a sheet maximum: the scale of its larger
    /// contact, `hi` or `lo`.
    Contact {
        /// Scale of `hi`.
        w_hi: f64,
        /// Scale of `lo`.
        w_lo: f64,
    },
}

/// One weighted input and its scaled coefficient (amplitude rule 2, time
/// rule 2): `c' = c · w_from / w_to / β`.
#[derive(Debug, Clone, PartialEq)]
pub struct Coefficient {
    /// The field of the unscaled element (`inputs[1]`).
    pub field: String,
    /// Index into the unscaled element's `inputs`.
    pub index: usize,
    /// The unscaled source.
    pub from: String,
    /// The unscaled coefficient (input gain, or `−g` for a free gain made
    /// into an amplifier).
    pub c: f64,
    /// Scale of the source.
    pub w_from: f64,
    /// Scale of the destination; for a comparator or high-gain junction,
    /// the normaliser (the largest `|c · w_from|` of the junction).
    pub w_to: f64,
    /// `βt` for an integrator input, else 1.
    pub beta: f64,
    /// Whether `w_to` is a junction's normaliser rather than a scale.
    pub normalised: bool,
    /// How it is set on the machine.
    pub realised: Realisation,
}

/// How a scaled coefficient (or a signal `k · V(source)`) is set on the
/// machine: an inverter if negative, a pot, an input gain of 1 or 10, and
/// for factors above 1 outside a summing junction, an amplifier.
#[derive(Debug, Clone, PartialEq)]
pub struct Realisation {
    /// The scaled signal it starts from.
    pub source: String,
    /// The inverter used for a negative factor.
    pub inverter: Option<String>,
    /// The pot, if the factor is not 1 or 10.
    pub pot: Option<PotSetting>,
    /// The input gain (1 or 10; 1 for a signal made without an amplifier).
    pub gain: f64,
    /// The amplifier added to make a factor above 1 outside a junction.
    pub amplifier: Option<String>,
    /// The signal the consumer reads.
    pub signal: String,
    /// The exact factor wanted.
    pub exact: f64,
    /// The factor set (after pot rounding), signed.
    pub value: f64,
    /// The term vanished (zero coefficient or an identically zero source).
    pub dropped: bool,
}

impl Realisation {
    /// `src` itself for the factor `exact` (set so far: `value`), before an
    /// inverter, pot, gain or amplifier is chosen.
    pub fn from_source(src: &str, exact: f64, value: f64) -> Realisation {
        Realisation {
            source: src.to_string(),
            inverter: None,
            pot: None,
            gain: 1.0,
            amplifier: None,
            signal: src.to_string(),
            exact,
            value,
            dropped: false,
        }
    }

    /// `|value − exact|`.
    pub fn abs_error(&self) -> f64 {
        (self.value - self.exact).abs()
    }
    /// `|value − exact| / |exact|` (0 for an exact zero).
    pub fn rel_error(&self) -> f64 {
        if self.exact == 0.0 {
            0.0
        } else {
            self.abs_error() / self.exact.abs()
        }
    }
    /// `value / exact`, the factor the rounding applied (1 for zero).
    pub fn ratio(&self) -> f64 {
        if self.exact == 0.0 {
            1.0
        } else {
            self.value / self.exact
        }
    }
}

/// A pot's exact and rounded setting.
#[derive(Debug, Clone, PartialEq)]
pub struct PotSetting {
    /// The pot's id on the scaled patch.
    pub id: String,
    /// The setting wanted.
    pub exact: f64,
    /// The setting, rounded to 4 decimals as on the machine.
    pub setting: f64,
}

/// What a helper signal is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Purpose {
    /// An integrator's initial condition.
    Ic,
    /// A relay's `hi` contact.
    Hi,
    /// A relay's `lo` contact.
    Lo,
    /// The prescaled input of a function generator.
    Input,
}

impl Purpose {
    /// The field of the element it feeds.
    pub fn field(self) -> &'static str {
        match self {
            Purpose::Ic => "ic",
            Purpose::Hi => "hi",
            Purpose::Lo => "lo",
            Purpose::Input => "input",
        }
    }
}

/// A signal made equal to `k · V(source)`, `k = w_from / w_to`.
#[derive(Debug, Clone, PartialEq)]
pub struct HelperSignal {
    /// What it feeds.
    pub purpose: Purpose,
    /// The unscaled source.
    pub from: String,
    /// Scale of the source.
    pub w_from: f64,
    /// The scale wanted (for a prescaled input, `R_u / R_s`).
    pub w_to: f64,
    /// How it is made.
    pub realised: Realisation,
}

/// A scaled parameter of an element.
#[derive(Debug, Clone, PartialEq)]
pub enum Detail {
    /// Breakpoints of a function generator, both axes scaled.
    Breakpoints {
        /// `(in, out)` in problem units.
        unscaled: Vec<(f64, f64)>,
        /// `(in, out)` in volts, point by point as `unscaled` (the patch
        /// lists them in reverse when the input's scale is negative).
        scaled: Vec<(f64, f64)>,
        /// Whether the input's scale is negative, so that the order of the
        /// breakpoints is reversed on the machine.
        reversed: bool,
    },
    /// Limits of a limiter or dead zone.
    Limits {
        /// `(lo, hi)` in problem units.
        unscaled: (f64, f64),
        /// `(lo, hi)` in volts (swapped when the input's scale is negative).
        scaled: (f64, f64),
    },
    /// An operand inverted to keep a denominator or radicand positive.
    Inverted {
        /// The field (`den`, `input`).
        field: String,
        /// The inverter used.
        inverter: String,
    },
    /// A high-gain amplifier's starting guess, in volts.
    Guess {
        /// Unscaled guess.
        unscaled: f64,
        /// Scaled guess.
        scaled: f64,
    },
}

/// An element the scaler added.
#[derive(Debug, Clone, PartialEq)]
pub struct Added {
    /// Its id.
    pub id: String,
    /// Its kind.
    pub kind: &'static str,
    /// Why it is there.
    pub why: String,
}

/// One trace, relabelled to read problem units from the scaled signal.
#[derive(Debug, Clone, PartialEq)]
pub struct TraceReport {
    /// The trace label.
    pub label: String,
    /// The unscaled signal.
    pub signal: String,
    /// The scaled signal.
    pub scaled_signal: String,
    /// Old and new factor (new = old · w).
    pub factor: (f64, f64),
}

/// The run settings before and after time scaling (time rule 1).
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// Duration, computer seconds: before, after.
    pub duration: (f64, f64),
    /// Record interval: before, after.
    pub record_interval: (f64, f64),
    /// RK4 step, or Dormand–Prince max step (if set): before, after.
    pub step: Option<(f64, f64)>,
    /// Dormand–Prince absolute tolerance: before, after.
    pub atol: Option<(f64, f64)>,
    /// Number of scheduled mode changes (times multiplied by `βt`).
    pub schedule: usize,
    /// Repetitive period: before, after.
    pub period: Option<(f64, f64)>,
}

/// A time base: an integrator of the reference alone.
#[derive(Debug, Clone, PartialEq)]
pub struct TimeBase {
    /// The integrator.
    pub id: String,
    /// Elements fed by it.
    pub feeds: Vec<String>,
}

/// The loop-gain check of amplitude rule 3 and time rule 2.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopTable {
    /// The elementary cycles of the unscaled signal graph.
    pub loops: Vec<LoopReport>,
    /// Whether enumeration stopped at the cap (more loops exist).
    pub capped: bool,
    /// The cap on the number of loops (and work) of the enumeration.
    pub cap: usize,
}

/// One elementary loop.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopReport {
    /// The unscaled elements around the loop, in signal-flow order.
    pub elements: Vec<String>,
    /// Integrators in the loop.
    pub integrators: usize,
    /// The check.
    pub check: LoopCheck,
}

/// The outcome of one loop's check.
#[derive(Debug, Clone, PartialEq)]
pub enum LoopCheck {
    /// A linear loop: products of gains, unscaled and read off the scaled
    /// patch, and `scaled = unscaled / βt^integrators` checked.
    Linear {
        /// Product around the loop in the unscaled patch.
        unscaled: f64,
        /// Product around the loop on the scaled patch (pots, gains, signs).
        scaled: f64,
        /// `unscaled / βt^integrators`.
        expected: f64,
        /// `|scaled − expected| / |expected|`.
        rel_diff: f64,
        /// What the pot rounding on the loop allows.
        bound: f64,
        /// `rel_diff ≤ bound`.
        ok: bool,
    },
    /// The loop's gain is zero in the unscaled patch.
    Zero,
    /// Through nonlinear or implicit elements: listed, not checked.
    Nonlinear {
        /// The elements that make it nonlinear.
        through: Vec<String>,
    },
}

impl Report {
    /// The unscaled patch that the scaled machine really solves: every
    /// coefficient multiplied by what pot rounding did to it. Running it and
    /// the scaled patch must agree to the solver's tolerance; comparing it
    /// with the original shows the cost of the rounding.
    pub fn realised_problem(&self, unscaled: &Patch) -> Patch {
        let mut p = unscaled.clone();
        let mut extra: Vec<(String, Element)> = Vec::new();
        let mut taken: std::collections::HashSet<String> =
            p.elements.iter().map(|(k, _)| k.to_string()).collect();
        for er in &self.elements {
            let Some(el) = p.elements.get_mut(&er.id) else {
                continue;
            };
            for c in &er.inputs {
                let r = c.realised.ratio();
                match el {
                    Element::Integrator { inputs, .. }
                    | Element::Summer { inputs, .. }
                    | Element::Comparator { inputs, .. }
                    | Element::HighGain { inputs, .. } => {
                        if let Some(inp) = inputs.get_mut(c.index) {
                            inp.gain *= r;
                        }
                    }
                    Element::Gain { gain, .. } => *gain *= r,
                    Element::Pot { setting, .. } => *setting *= r,
                    Element::Inverter { input, note } => {
                        *el = Element::Gain {
                            input: input.clone(),
                            gain: -r,
                            note: note.clone(),
                        };
                    }
                    _ => {}
                }
            }
            for h in &er.signals {
                let r = h.realised.ratio();
                if r == 1.0 {
                    continue;
                }
                let mut id = format!("{}~{}", er.id, h.purpose.field());
                while taken.contains(&id) {
                    id.push('~');
                }
                taken.insert(id.clone());
                extra.push((
                    id.clone(),
                    Element::Gain {
                        input: h.from.clone(),
                        gain: r,
                        note: Some("pot rounding of the scaled patch".to_string()),
                    },
                ));
                match (&mut *el, h.purpose) {
                    (Element::Integrator { ic, .. }, Purpose::Ic) => *ic = Some(id),
                    (Element::Comparator { hi, .. }, Purpose::Hi) => *hi = id,
                    (Element::Comparator { lo, .. }, Purpose::Lo) => *lo = id,
                    (Element::Function { input, .. }, Purpose::Input) => *input = id,
                    _ => {}
                }
            }
        }
        p.elements.0.extend(extra);
        p
    }

    /// The largest relative pot-rounding error of any coefficient or signal.
    pub fn worst_rounding(&self) -> f64 {
        self.elements
            .iter()
            .flat_map(|e| {
                e.inputs
                    .iter()
                    .map(|c| &c.realised)
                    .chain(e.signals.iter().map(|h| &h.realised))
            })
            .map(Realisation::rel_error)
            .fold(0.0, f64::max)
    }

    /// One line for a command to print: elements before and after, what
    /// was added, the worst pot rounding and the loops checked.
    pub fn summary(&self) -> String {
        let on_machine = self
            .elements
            .iter()
            .filter(|e| e.scaled_kind.is_some())
            .count();
        let folded = self.elements.len() - on_machine;
        let pots = self
            .elements
            .iter()
            .flat_map(|e| {
                e.inputs
                    .iter()
                    .map(|c| &c.realised)
                    .chain(e.signals.iter().map(|h| &h.realised))
            })
            .filter(|r| r.pot.is_some())
            .count();
        let inverters = self.added.iter().filter(|a| a.kind == "Inverter").count();
        let amplifiers = self.added.len() - inverters;
        let linear = self
            .loops
            .loops
            .iter()
            .filter(|l| matches!(l.check, LoopCheck::Linear { .. }))
            .count();
        format!(
            "{} elements ({folded} folded) → {on_machine} kept, {pots} pots, {inverters} inverters and {amplifiers} amplifiers added; R {} → {}, βt {}; {}; {linear} of {} loops checked{}",
            self.elements.len(),
            num(self.unscaled_reference),
            num(self.reference),
            num(self.time_scale),
            match self.worst_rounding() {
                e if e <= 1e-12 => "pots exact".to_string(),
                e => format!("worst pot rounding {e:.1e}"),
            },
            self.loops.loops.len(),
            if self.loops.capped { " (enumeration capped)" } else { "" }
        )
    }

    /// Whether every linear loop passed its check.
    pub fn loops_ok(&self) -> bool {
        self.loops
            .loops
            .iter()
            .all(|l| !matches!(l.check, LoopCheck::Linear { ok: false, .. }))
    }
}

/// A number in at most 6 significant digits, without trailing zeros:
/// `0.04`, `1.962`, `5000`, `1.5e-7`.
pub fn num(v: f64) -> String {
    if v == 0.0 {
        return "0".to_string();
    }
    if !v.is_finite() {
        return format!("{v}");
    }
    let e = v.abs().log10().floor() as i32;
    if (-4..7).contains(&e) {
        let decimals = (5 - e).max(0) as usize;
        let s = format!("{v:.decimals$}");
        let s = if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        };
        if s == "-0" {
            "0".to_string()
        } else {
            s
        }
    } else {
        let s = format!("{v:.5e}");
        match s.split_once('e') {
            Some((m, x)) => {
                let m = if m.contains('.') {
                    m.trim_end_matches('0').trim_end_matches('.')
                } else {
                    m
                };
                format!("{m}e{x}")
            }
            None => s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::num;

    #[test]
    fn numbers_read_well() {
        assert_eq!(num(0.04), "0.04");
        assert_eq!(num(1.9620000000000002), "1.962");
        assert_eq!(num(5000.0), "5000");
        assert_eq!(num(-0.25), "-0.25");
        assert_eq!(num(1.5e-7), "1.5e-7");
        assert_eq!(num(2.5e9), "2.5e9");
        assert_eq!(num(0.41666666), "0.416667");
        assert_eq!(num(0.0), "0");
    }
}
