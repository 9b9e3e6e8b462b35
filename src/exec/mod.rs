//! The executor: steppers, events, modes, overloads and the recorder.

pub mod csv;
pub mod record;

pub use record::*;
pub mod pacer;
pub mod root;
pub mod run;
pub mod tableau;

pub use run::{
    run, static_check, Control, Executor, Resume, RunError, RunPlan, Sample, StaticValue, TraceSpec,
};
