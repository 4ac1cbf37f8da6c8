//! The chain of one grid point, whichever its scheme: the paper's static runs
//! ([`Experiment`], methods paper and traditional) or one continuous table sequence
//! ([`SequenceExperiment`], methods kalman and traditional on the dwell averages). The engine
//! schedules a [`Chain`] per grid point, the store turns a [`UnitOutcome`] into rows.

use crate::model::experiment::{Experiment, PassOutcome, RunError, UnitNoise};
use crate::model::polyfit::Fits;
use crate::model::sequence_experiment::{SequenceExperiment, SequencePass};
use crate::model::spec::ExperimentSpec;

/// The experiment of one grid point.
#[derive(Debug, Clone)]
pub enum Chain {
    /// Separate static runs, one per orientation (the paper's scheme).
    Static(Box<Experiment>),
    /// One continuous table sequence per pass.
    Sequence(Box<SequenceExperiment>),
}

/// Every pass of one finished unit.
#[derive(Debug, Clone, PartialEq)]
pub enum UnitOutcome {
    /// Of a static chain.
    Static(Vec<PassOutcome>),
    /// Of a table sequence.
    Sequence(Vec<SequencePass>),
}

impl UnitOutcome {
    /// The number of passes.
    pub fn passes(&self) -> usize {
        match self {
            Self::Static(p) => p.len(),
            Self::Sequence(p) => p.len(),
        }
    }
}

impl Chain {
    /// The chain of `spec`'s scheme.
    pub fn new(spec: &ExperimentSpec) -> Result<Self, RunError> {
        Self::with_fits(spec, &mut Fits::default())
    }

    /// [`Self::new`], a static chain's polynomial fits taken from `fits` (shared by the grid
    /// points of one timing).
    pub fn with_fits(spec: &ExperimentSpec, fits: &mut Fits) -> Result<Self, RunError> {
        Ok(match spec.sequence {
            None => Self::Static(Box::new(Experiment::with_fits(spec, fits)?)),
            Some(_) => Self::Sequence(Box::new(SequenceExperiment::new(spec)?)),
        })
    }

    /// Feedback passes of a unit.
    pub fn passes(&self) -> u32 {
        match self {
            Self::Static(e) => e.passes(),
            Self::Sequence(s) => s.passes(),
        }
    }

    /// Runs of one pass: the orientations, or the one sequence.
    pub fn runs_per_pass(&self) -> usize {
        match self {
            Self::Static(e) => e.orientation_count(),
            Self::Sequence(_) => 1,
        }
    }

    /// IMU steps of one run.
    pub fn steps_per_run(&self) -> usize {
        match self {
            Self::Static(e) => e.steps_per_run(),
            Self::Sequence(s) => s.steps_per_run(),
        }
    }

    /// Every pass of one unit, sequentially (what `verify` and the tests use; the engine
    /// schedules the static chain's runs in parallel, with the same results).
    pub fn run_unit(&self, noise: &UnitNoise) -> Result<UnitOutcome, RunError> {
        Ok(match self {
            Self::Static(e) => UnitOutcome::Static(e.run_unit(noise)?),
            Self::Sequence(s) => UnitOutcome::Sequence(s.run_unit(noise)?),
        })
    }

    /// The static chain, if this is one.
    pub fn as_static(&self) -> Option<&Experiment> {
        match self {
            Self::Static(e) => Some(e),
            Self::Sequence(_) => None,
        }
    }
}
