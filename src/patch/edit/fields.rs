//! What each field holds: the fields of every element kind and of the
//! `machine` and `run` settings, their types, and the check and
//! normalisation of a new value.

use super::*;

/// What a field holds, to check and normalise a new value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Ty {
    Signal,
    Text,
    Number,
    Inputs,
    Input,
    Points,
    Point,
    Function,
    /// A unit variant, one of the names listed.
    Choice(&'static str),
    /// An integration method `Rk4(step: ..)`, `DormandPrince(rtol: .., atol: ..)`,
    /// `Dop853(rtol: .., atol: ..)`.
    Method,
    /// A settings struct `(field: value, ..)` (`repetitive`).
    Section,
    /// The imperfect machine: a named one (`Eai680`, `Eai680(seed: 3, ..)`)
    /// or its fields (`(seed: 7, ..)`).
    Machine,
}

impl Ty {
    pub(super) fn describe(self) -> &'static str {
        match self {
            Ty::Signal => "a signal id (a string)",
            Ty::Text => "a string",
            Ty::Number => "a number",
            Ty::Inputs => "a list of inputs `[(from: \"X\", gain: 1.0), ..]`",
            Ty::Input => "an input `(from: \"X\", gain: 1.0)`",
            Ty::Points => "a list of breakpoints `[(x, y), ..]`",
            Ty::Point => "a breakpoint `(x, y)`",
            Ty::Function => "a fixed function (Square, Sqrt, Sin, Cos, Log, Abs)",
            Ty::Choice(names) => names,
            Ty::Method => {
                "a method `Rk4(step: ..)`, `DormandPrince(rtol: .., atol: ..)` or `Dop853(rtol: .., atol: ..)`"
            }
            Ty::Section => "a settings struct `(field: value, ..)`",
            Ty::Machine => {
                "a machine: `Eai680`, `Eai680(seed: 3, ..)` or its fields `(seed: 7, ..)` (or None)"
            }
        }
    }
}

pub(super) type Fields = &'static [(&'static str, Ty, bool)];

/// The fields of each element kind: name, type, optional.
pub(super) fn fields(kind: &str) -> Option<Fields> {
    use Ty::*;
    const NOTE: (&str, Ty, bool) = ("note", Text, true);
    Some(match kind {
        "Integrator" => &[("inputs", Inputs, false), ("ic", Signal, true), NOTE],
        "Summer" => &[("inputs", Inputs, false), NOTE],
        "Inverter" | "Root" => &[("input", Signal, false), NOTE],
        "Pot" => &[("input", Signal, false), ("setting", Number, false), NOTE],
        "Gain" => &[("input", Signal, false), ("gain", Number, false), NOTE],
        "Multiplier" => &[("x", Signal, false), ("y", Signal, false), NOTE],
        "Divider" => &[("num", Signal, false), ("den", Signal, false), NOTE],
        "Comparator" => &[
            ("inputs", Inputs, false),
            ("hi", Signal, false),
            ("lo", Signal, false),
            NOTE,
        ],
        "Dfg" => &[("input", Signal, false), ("points", Points, false), NOTE],
        "Function" => &[
            ("function", Function, false),
            ("input", Signal, false),
            NOTE,
        ],
        "Limiter" | "DeadZone" => &[
            ("input", Signal, false),
            ("lo", Number, false),
            ("hi", Number, false),
            NOTE,
        ],
        "HighGain" => &[("inputs", Inputs, false), ("guess", Number, true), NOTE],
        _ => return None,
    })
}

pub(super) const INPUT_FIELDS: Fields = &[
    ("from", Ty::Signal, false),
    ("gain", Ty::Number, true),
    ("note", Ty::Text, true),
];

pub(super) const KINDS: &str =
    "Integrator, Summer, Inverter, Pot, Gain, Multiplier, Divider, Root, \
                     Comparator, Dfg, Function, Limiter, DeadZone, HighGain";

pub(super) fn names(f: Fields) -> String {
    f.iter().map(|(n, _, _)| *n).collect::<Vec<_>>().join(", ")
}

/// The fields of `machine.imperfections`, from the one list
/// [`IMPERFECTION_FIELDS`]: the flag a choice, the others numbers, every
/// one optional (left out, it takes the EAI-680's value).
pub(super) const IMPERFECTIONS: [(&str, Ty, bool); IMPERFECTION_FIELDS.len()] = {
    let mut out = [("", Ty::Number, true); IMPERFECTION_FIELDS.len()];
    let mut i = 0;
    while i < out.len() {
        let (name, kind) = IMPERFECTION_FIELDS[i];
        let ty = match kind {
            ImperfectionField::Flag => Ty::Choice("true, false"),
            _ => Ty::Number,
        };
        out[i] = (name, ty, true);
        i += 1;
    }
    out
};

/// The fields of the patch's `machine` and `run` settings that `set` edits
/// (`machine.time_scale`, `run.duration`, `run.method.step`, ...), and of
/// their parts; `run.schedule` is edited in the file.
pub(super) fn settings(section: &str) -> Option<Fields> {
    use Ty::*;
    Some(match section {
        "machine" => &[
            ("reference", Number, false),
            ("kind", Choice("Scaled, Unscaled"), false),
            ("model", Choice("Ideal, Realistic"), true),
            ("time_scale", Number, true),
            ("imperfections", Machine, true),
        ],
        "run" => &[
            ("method", Method, false),
            ("duration", Number, false),
            ("record_interval", Number, false),
            ("max_steps", Number, true),
            ("repetitive", Section, true),
            ("exact_linear", Choice("true, false"), true),
        ],
        "imperfections" => &IMPERFECTIONS,
        "method" => &[
            ("step", Number, false),
            ("rtol", Number, false),
            ("atol", Number, false),
            ("max_step", Number, true),
            ("beta", Number, true),
        ],
        "repetitive" => &[("period", Number, false), ("count", Number, false)],
        _ => return None,
    })
}

/// The type of the value at `segs` inside the `machine` or `run` settings,
/// and whether the field may be left out.
pub(super) fn settings_target(section: &str, segs: &[Segment]) -> Result<(Ty, bool), String> {
    let lookup = |part: &str, name: &str| {
        let fs = settings(part).unwrap_or(&[]);
        fs.iter()
            .find(|(n, _, _)| *n == name)
            .map(|&(_, t, o)| (t, o))
            .ok_or_else(|| {
                format!(
                    "`{section}` has no field `{name}` here (the fields of `{part}`: {})",
                    names(fs)
                )
            })
    };
    match segs {
        [Segment::Field(f)] => lookup(section, f),
        [Segment::Field(f), Segment::Field(g)] if settings(f).is_some() => {
            lookup(section, f)?;
            lookup(f, g)
        }
        _ => Err(format!(
            "`set` edits one field of `{section}` or of its parts (its fields: {})",
            names(settings(section).unwrap_or(&[]))
        )),
    }
}

/// The type of the value at `segs` inside an element of `kind`, and whether
/// the field may be left out.
pub(super) fn target(kind: &str, segs: &[Segment]) -> Result<(Ty, bool), String> {
    let fs = fields(kind).ok_or_else(|| format!("unknown element kind `{kind}`"))?;
    let lookup = |fs: Fields, name: &str, what: &str| {
        fs.iter()
            .find(|(n, _, _)| *n == name)
            .map(|&(_, t, o)| (t, o))
            .ok_or_else(|| format!("{what} has no field `{name}` (its fields: {})", names(fs)))
    };
    match segs {
        [Segment::Field(f)] => lookup(fs, f, kind),
        [Segment::Field(f), Segment::Index(_), rest @ ..] => {
            let (t, _) = lookup(fs, f, kind)?;
            match (t, rest) {
                (Ty::Inputs, []) => Ok((Ty::Input, false)),
                (Ty::Inputs, [Segment::Field(g)]) => lookup(INPUT_FIELDS, g, "an input"),
                (Ty::Points, []) => Ok((Ty::Point, false)),
                (Ty::Points, [Segment::Index(j)]) if *j < 2 => Ok((Ty::Number, false)),
                _ => Err(format!("`{kind}` has no such field")),
            }
        }
        [Segment::Field(f), ..] => {
            lookup(fs, f, kind)?;
            Err(format!("`{f}` of a {kind} has no parts"))
        }
        _ => Err("a field path starts with a field name".to_string()),
    }
}

/// A RON string literal for `s` (escaped the way ron escapes).
pub(super) fn ron_string(s: &str) -> String {
    format!("\"{}\"", s.escape_debug())
}

/// A RON number for `v` (`10.0`, `0.4`, `1e-7`, `inf`, `NaN`).
pub(super) fn ron_number(v: f64) -> String {
    format!("{v:?}")
}

/// Check that `value` is one RON value of type `ty`, quoting bare text for
/// text fields.
pub(super) fn normalise(value: &str, ty: Ty, optional: bool) -> Result<String, String> {
    let v = value.trim();
    let textual = matches!(ty, Ty::Signal | Ty::Text);
    let quoted = v.starts_with('"') || v.starts_with("r\"") || v.starts_with("r#");
    let some = v
        .strip_prefix("Some")
        .is_some_and(|r| r.trim_start().starts_with('('));
    let v = if textual && !quoted && !(optional && (v == "None" || some)) {
        ron_string(v)
    } else {
        v.to_string()
    };
    let map = SourceMap::new(&v);
    if let Some(e) = map.errors().first() {
        return Err(format!(
            "`{value}` is not a RON value: {} (at column {})",
            e.message, e.pos.col
        ));
    }
    let root = map
        .root()
        .ok_or_else(|| format!("`{value}` is not a value"))?;
    let is_num = |v: &Value| matches!(v.kind, ValueKind::Number(_));
    let ok = match (&root.kind, ty) {
        (ValueKind::Number(_), Ty::Number) => true,
        (ValueKind::Str(_), Ty::Signal | Ty::Text) => true,
        (ValueKind::Ident(n), Ty::Signal | Ty::Text) => optional && n == "None",
        (
            ValueKind::Tuple {
                name: Some(n),
                body,
            },
            Ty::Signal | Ty::Text,
        ) => {
            optional
                && n == "Some"
                && body.items.len() == 1
                && body
                    .items
                    .first()
                    .is_some_and(|i| matches!(i.value.kind, ValueKind::Str(_)))
        }
        (ValueKind::List(_), Ty::Inputs | Ty::Points) => true,
        (ValueKind::Struct { .. }, Ty::Input) => true,
        (ValueKind::Tuple { name: None, body }, Ty::Point) => {
            body.items.len() == 2 && body.items.iter().all(|i| is_num(&i.value))
        }
        (ValueKind::Ident(_), Ty::Function) => true,
        (ValueKind::Ident(n), Ty::Choice(names)) => {
            names.split(", ").any(|c| c == n) || (optional && n == "None")
        }
        (ValueKind::Struct { name: Some(n), .. }, Ty::Method) => {
            n == "Rk4" || n == "DormandPrince" || n == "Dop853"
        }
        (ValueKind::Struct { name: None, .. }, Ty::Section) => true,
        (ValueKind::Ident(n), Ty::Section) => optional && n == "None",
        (ValueKind::Struct { name: None, .. }, Ty::Machine) => true,
        (ValueKind::Ident(n), Ty::Machine) => {
            MACHINE_NAMES.contains(&n.as_str()) || (optional && n == "None")
        }
        (ValueKind::Struct { name: Some(n), .. }, Ty::Machine) => {
            MACHINE_NAMES.contains(&n.as_str())
        }
        (
            ValueKind::Tuple {
                name: Some(n),
                body,
            },
            Ty::Machine,
        ) => body.items.is_empty() && MACHINE_NAMES.contains(&n.as_str()),
        _ => false,
    };
    if ok {
        Ok(v)
    } else {
        Err(format!("takes {}, not `{value}`", ty.describe()))
    }
}
