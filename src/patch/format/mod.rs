//! The patch file format: plain serde types, read and written as RON.
//!
//! A patch is what a programmer wires on the patch panel: named elements whose
//! inputs name other elements' outputs. Ids are for people; the compiler turns
//! them into dense indices (see [`crate::compile`]). Every element, field, sign
//! and factor is documented in `docs/patch-format.md`.

use serde::de::{MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;

mod imperfections;
pub use imperfections::*;

/// The always-available positive reference signal.
pub const PLUS_REF: &str = "+REF";
/// The always-available negative reference signal.
pub const MINUS_REF: &str = "-REF";

/// A whole patch: machine settings, elements, recorder and run settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Patch {
    /// A title shown in reports and plots.
    #[serde(default)]
    pub title: String,
    /// Free text: what the patch computes, where its equations come from.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub notes: String,
    /// The machine the patch is written for.
    pub machine: Machine,
    /// The computing elements, keyed by id, in the order of the file.
    pub elements: Elements,
    /// Strip-chart traces recorded during a run.
    #[serde(default)]
    pub record: Vec<Trace>,
    /// X–Y plots, each a pair of trace labels.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub xy: Vec<XyPlot>,
    /// How the patch is run.
    pub run: RunSettings,
}

/// Machine settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Machine {
    /// The machine unit: the value of `+REF` (10 V on the EAI-680).
    #[serde(default = "default_reference")]
    pub reference: f64,
    /// Scaled (volts, pots in [0, 1], gains 1 or 10, limits apply) or unscaled
    /// (problem variables, any coefficients, no limits).
    pub kind: PatchKind,
    /// Ideal amplifiers compute on past the reference; realistic ones saturate.
    #[serde(default)]
    pub model: MachineModel,
    /// Computer seconds per problem second (`βt` of a time-scaled patch).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub time_scale: f64,
    /// The imperfect machine (scaled patches): pot resolution, amplifier
    /// offset, noise and drift, multiplier error, comparator hysteresis.
    /// None: a perfect machine.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imperfections: Option<Imperfections>,
}

fn default_reference() -> f64 {
    10.0
}
fn one() -> f64 {
    1.0
}
fn is_one(v: &f64) -> bool {
    *v == 1.0
}

/// Scaled or unscaled patch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PatchKind {
    /// Signals are volts; the machine's limits apply.
    Scaled,
    /// Signals are problem variables; no machine limits.
    Unscaled,
}

/// How faithfully the amplifiers are modelled.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum MachineModel {
    /// Amplifiers compute on beyond the reference (overloads are still recorded).
    #[default]
    Ideal,
    /// Amplifier outputs saturate at ±reference.
    Realistic,
}

/// One weighted input of a summing element: `gain · from`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Input {
    /// The id of the element whose output feeds this input (or `+REF`/`-REF`).
    pub from: String,
    /// The input's gain: 1 or 10 on a scaled patch, any real on an unscaled one.
    #[serde(default = "one")]
    pub gain: f64,
    /// Which term of which equation this input is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// A fixed diode function generator's function, `out = ref · f(in / ref)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum FixedFunction {
    /// `f(u) = u²`.
    Square,
    /// `f(u) = sgn(u)·√|u|` (the signed root).
    Sqrt,
    /// `f(u) = sin(π u)`: ±reference is ±180°.
    Sin,
    /// `f(u) = cos(π u)`.
    Cos,
    /// `f(u) = log10(u)`, for `u > 0`.
    Log,
    /// `f(u) = |u|`.
    Abs,
}

/// A computing element. Amplifiers invert (EAI convention); the sign of each
/// element is given with its variant and in `docs/patch-format.md`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Element {
    /// `out = −ic − ∫ Σ gain·in dt`; at reset (IC mode) `out = −ic`.
    Integrator {
        /// Weighted inputs.
        inputs: Vec<Input>,
        /// The id of the signal on the IC input (none: IC is 0).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        ic: Option<String>,
        /// Free text.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        note: Option<String>,
    },
    /// `out = −Σ gain·in`.
    Summer {
        /// Weighted inputs.
        inputs: Vec<Input>,
        /// Free text.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        note: Option<String>,
    },
    /// `out = −in`.
    Inverter {
        /// The input signal's id.
        input: String,
        /// Free text.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        note: Option<String>,
    },
    /// Coefficient potentiometer: `out = setting · in`.
    Pot {
        /// The input signal's id.
        input: String,
        /// In [0, 1] with 4 decimals on a scaled patch.
        setting: f64,
        /// Free text.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        note: Option<String>,
    },
    /// Free gain (unscaled patches only): `out = gain · in`.
    Gain {
        /// The input signal's id.
        input: String,
        /// Any real number.
        gain: f64,
        /// Free text.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        note: Option<String>,
    },
    /// Quarter-square multiplier: `out = −x·y / ref`.
    Multiplier {
        /// First factor.
        x: String,
        /// Second factor.
        y: String,
        /// Free text.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        note: Option<String>,
    },
    /// Multiplier in the divide configuration: `out = −ref · num / den`, `den > 0`.
    Divider {
        /// Numerator.
        num: String,
        /// Denominator (must stay positive).
        den: String,
        /// Free text.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        note: Option<String>,
    },
    /// Multiplier in the square-root configuration: `out = −√(ref · in)`, `in ≥ 0`.
    Root {
        /// The radicand.
        input: String,
        /// Free text.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        note: Option<String>,
    },
    /// Comparator with relay: `out = hi` while `Σ gain·in > 0`, else `lo`.
    /// `sgn(s)` is a comparator with `hi: "+REF"`, `lo: "-REF"`.
    Comparator {
        /// Weighted inputs whose sum is compared with zero.
        inputs: Vec<Input>,
        /// The signal passed while the sum is positive.
        hi: String,
        /// The signal passed while the sum is negative.
        lo: String,
        /// Free text.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        note: Option<String>,
    },
    /// Variable diode function generator: piecewise linear through `points`
    /// (`(in, out)`, strictly increasing `in`), extended beyond the ends by the
    /// end segments. At most 10 segments on a scaled patch.
    Dfg {
        /// The input signal's id.
        input: String,
        /// Breakpoints `(in, out)`.
        points: Vec<(f64, f64)>,
        /// Free text.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        note: Option<String>,
    },
    /// Fixed function generator: `out = ref · f(in / ref)`.
    Function {
        /// Which function.
        function: FixedFunction,
        /// The input signal's id.
        input: String,
        /// Free text.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        note: Option<String>,
    },
    /// Limiter: `out = clamp(in, lo, hi)`.
    Limiter {
        /// The input signal's id.
        input: String,
        /// Lower limit.
        lo: f64,
        /// Upper limit.
        hi: f64,
        /// Free text.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        note: Option<String>,
    },
    /// Dead zone: `out = in − hi` above `hi`, `in − lo` below `lo`, else 0.
    DeadZone {
        /// The input signal's id.
        input: String,
        /// Lower edge.
        lo: f64,
        /// Upper edge.
        hi: f64,
        /// Free text.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        note: Option<String>,
    },
    /// High-gain (open) amplifier: `out` is whatever makes `Σ gain·in = 0`.
    HighGain {
        /// Weighted inputs of the summing junction; some depend on `out`.
        inputs: Vec<Input>,
        /// Starting guess for the first solve.
        #[serde(default, skip_serializing_if = "is_zero")]
        guess: f64,
        /// Free text.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        note: Option<String>,
    },
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Element {
    /// The variant's name as written in a patch file.
    pub fn kind_name(&self) -> &'static str {
        match self {
            Element::Integrator { .. } => "Integrator",
            Element::Summer { .. } => "Summer",
            Element::Inverter { .. } => "Inverter",
            Element::Pot { .. } => "Pot",
            Element::Gain { .. } => "Gain",
            Element::Multiplier { .. } => "Multiplier",
            Element::Divider { .. } => "Divider",
            Element::Root { .. } => "Root",
            Element::Comparator { .. } => "Comparator",
            Element::Dfg { .. } => "Dfg",
            Element::Function { .. } => "Function",
            Element::Limiter { .. } => "Limiter",
            Element::DeadZone { .. } => "DeadZone",
            Element::HighGain { .. } => "HighGain",
        }
    }

    /// Whether the element is an amplifier, whose output can overload.
    /// Pots and relay contacts are passive.
    pub fn is_amplifier(&self) -> bool {
        !matches!(
            self,
            Element::Pot { .. } | Element::Gain { .. } | Element::Comparator { .. }
        )
    }

    /// Every signal this element reads, with the field it is read in
    /// (`inputs[2]`, `ic`, `x`, ...).
    pub fn sources(&self) -> Vec<(String, &str)> {
        let mut out = Vec::new();
        fn weighted<'a>(out: &mut Vec<(String, &'a str)>, name: &str, inputs: &'a [Input]) {
            for (i, inp) in inputs.iter().enumerate() {
                out.push((format!("{name}[{i}]"), inp.from.as_str()));
            }
        }
        match self {
            Element::Integrator { inputs, ic, .. } => {
                weighted(&mut out, "inputs", inputs);
                if let Some(ic) = ic {
                    out.push(("ic".to_string(), ic.as_str()));
                }
            }
            Element::Summer { inputs, .. } | Element::HighGain { inputs, .. } => {
                weighted(&mut out, "inputs", inputs)
            }
            Element::Comparator { inputs, hi, lo, .. } => {
                weighted(&mut out, "inputs", inputs);
                out.push(("hi".to_string(), hi.as_str()));
                out.push(("lo".to_string(), lo.as_str()));
            }
            Element::Inverter { input, .. }
            | Element::Pot { input, .. }
            | Element::Gain { input, .. }
            | Element::Root { input, .. }
            | Element::Dfg { input, .. }
            | Element::Function { input, .. }
            | Element::Limiter { input, .. }
            | Element::DeadZone { input, .. } => out.push(("input".to_string(), input.as_str())),
            Element::Multiplier { x, y, .. } => {
                out.push(("x".to_string(), x.as_str()));
                out.push(("y".to_string(), y.as_str()));
            }
            Element::Divider { num, den, .. } => {
                out.push(("num".to_string(), num.as_str()));
                out.push(("den".to_string(), den.as_str()));
            }
        }
        out
    }

    /// The sources the element's output depends on *algebraically*, within
    /// one evaluation of the program: these are the edges that order the
    /// program and that make an algebraic loop when they close a cycle.
    /// Integrators (whose output is a state), high-gain amplifiers (whose
    /// output is solved for), the IC input and a comparator's compared sum
    /// (which acts only through the relay's switching, an event) are not
    /// ordering edges.
    pub fn ordering_sources(&self) -> Vec<(String, &str)> {
        match self {
            Element::Integrator { .. } | Element::HighGain { .. } => Vec::new(),
            Element::Comparator { hi, lo, .. } => vec![
                ("hi".to_string(), hi.as_str()),
                ("lo".to_string(), lo.as_str()),
            ],
            _ => self.sources(),
        }
    }

    /// The free-text note, if any.
    pub fn note(&self) -> Option<&str> {
        match self {
            Element::Integrator { note, .. }
            | Element::Summer { note, .. }
            | Element::Inverter { note, .. }
            | Element::Pot { note, .. }
            | Element::Gain { note, .. }
            | Element::Multiplier { note, .. }
            | Element::Divider { note, .. }
            | Element::Root { note, .. }
            | Element::Comparator { note, .. }
            | Element::Dfg { note, .. }
            | Element::Function { note, .. }
            | Element::Limiter { note, .. }
            | Element::DeadZone { note, .. }
            | Element::HighGain { note, .. } => note.as_deref(),
        }
    }
}

/// The elements of a patch, in file order. Written as a RON map keyed by id;
/// duplicate ids are kept (not merged) so that validation can report them.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Elements(pub Vec<(String, Element)>);

impl Elements {
    /// The element with this id (the first, if the id is duplicated).
    pub fn get(&self, id: &str) -> Option<&Element> {
        self.0.iter().find(|(k, _)| k == id).map(|(_, e)| e)
    }
    /// Mutable access to the element with this id.
    pub fn get_mut(&mut self, id: &str) -> Option<&mut Element> {
        self.0.iter_mut().find(|(k, _)| k == id).map(|(_, e)| e)
    }
    /// Iterate over `(id, element)` in file order.
    pub fn iter(&self) -> impl Iterator<Item = (&str, &Element)> {
        self.0.iter().map(|(k, e)| (k.as_str(), e))
    }
    /// Number of elements.
    pub fn len(&self) -> usize {
        self.0.len()
    }
    /// Whether there are no elements.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }
}

impl Serialize for Elements {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            m.serialize_entry(k, v)?;
        }
        m.end()
    }
}

impl<'de> Deserialize<'de> for Elements {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Elements;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a map of element id to element")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut a: A) -> Result<Elements, A::Error> {
                let mut v = Vec::new();
                while let Some((k, e)) = a.next_entry::<String, Element>()? {
                    v.push((k, e));
                }
                Ok(Elements(v))
            }
        }
        d.deserialize_map(V)
    }
}

/// One strip-chart trace: `factor · signal`, in `unit`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Trace {
    /// The column name in CSV and the label on the plot.
    pub label: String,
    /// The id of the recorded signal.
    pub signal: String,
    /// The problem unit of `factor · signal`.
    #[serde(default)]
    pub unit: String,
    /// Factor from the signal to problem units (e.g. `max / ref` on a scaled patch).
    #[serde(default = "one")]
    pub factor: f64,
}

/// An X–Y plot of two traces.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct XyPlot {
    /// Label of the trace on the horizontal axis.
    pub x: String,
    /// Label of the trace on the vertical axis.
    pub y: String,
}

/// The values an adaptive method's `beta` may take: Hairer's bound (his
/// DOPRI5 and DOP853 refuse a larger one).
pub const BETA_RANGE: std::ops::RangeInclusive<f64> = 0.0..=0.2;

/// The integration method (a field it does not have, such as `beta` on
/// `Rk4`, is an error, not ignored).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Method {
    /// Classical fixed-step Runge–Kutta of order 4.
    Rk4 {
        /// Step in computer seconds.
        step: f64,
    },
    /// Adaptive Dormand–Prince 5(4) with dense output.
    DormandPrince {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance (signal units).
        atol: f64,
        /// Largest step allowed (computer seconds); none: the record interval.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max_step: Option<f64>,
        /// The step control's weight of the previous step's error, 0 to
        /// 0.2 (0: the last attempt's error alone; Hairer's DOPRI5 uses
        /// 0.04): fewer rejected steps where the step is held by stability.
        #[serde(default, skip_serializing_if = "is_zero")]
        beta: f64,
    },
    /// Adaptive Dormand–Prince 8(5,3) with dense output of order 7: twelve
    /// evaluations a step, for tight tolerances in few steps.
    Dop853 {
        /// Relative tolerance.
        rtol: f64,
        /// Absolute tolerance (signal units).
        atol: f64,
        /// Largest step allowed (computer seconds); none: the record interval.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        max_step: Option<f64>,
        /// The step control's weight of the previous step's error, 0 to
        /// 0.2 (0: the last attempt's error alone; Hairer's DOPRI5 uses
        /// 0.04): fewer rejected steps where the step is held by stability.
        #[serde(default, skip_serializing_if = "is_zero")]
        beta: f64,
    },
}

/// A computer mode of the integrators.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Mode {
    /// Initial condition (reset): integrator outputs are held at −IC.
    Ic,
    /// Operate: the integrators integrate.
    Op,
    /// Hold: the integrators keep their outputs.
    Hold,
}

/// A mode change at a computer time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModeChange {
    /// Computer time of the change (seconds).
    pub at: f64,
    /// The mode from then on.
    pub mode: Mode,
}

/// Repetitive operation: OP for `period`, reset, repeat `count` times.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Repetitive {
    /// Length of one OP period (computer seconds).
    pub period: f64,
    /// Number of repetitions.
    pub count: u32,
}

/// Run settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSettings {
    /// Integration method and its step or tolerances.
    pub method: Method,
    /// Length of the run (computer seconds). Ignored in repetitive operation.
    pub duration: f64,
    /// Interval between recorded samples (computer seconds).
    pub record_interval: f64,
    /// Mode changes after the start (the run starts in OP at t = 0 from IC).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub schedule: Vec<ModeChange>,
    /// Repetitive operation, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub repetitive: Option<Repetitive>,
    /// Most steps (accepted and rejected) a run may take before it stops
    /// with an error, so that a run that crawls (a step size pinned tiny by
    /// a near-singular problem) ends instead of hanging; none:
    /// [`DEFAULT_MAX_STEPS`].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_steps: Option<u64>,
    /// Integrate each linear, autonomous oscillator of the patch (two
    /// integrators whose inputs come, through summers, inverters and pots,
    /// only from each other and the references, with complex eigenvalues:
    /// a sine generator) exactly instead of by the method's stages, so that
    /// it no longer bounds the step (`docs/executor.md`). Dormand–Prince
    /// 5(4) on the ideal machine only; off by default.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub exact_linear: bool,
}

/// The step budget of a run that sets none: 10⁸ steps, minutes of
/// computing on this machine, far beyond any bundled patch (the copying run
/// takes about 10⁵).
pub const DEFAULT_MAX_STEPS: u64 = 100_000_000;
