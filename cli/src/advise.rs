//! The stability advisor's table: the largest stable `dt` of every explicit scheme for a
//! scenario, exact for small systems and the library's conservative bound for large ones.

use motes::{Integrator, Scalar, StabilityBounds};

use crate::build::{self, InScalar, config};
use crate::integrators::{self, Visit};
use crate::scenario::{Scenario, ScenarioError};

/// Systems with at most this many unknowns (position and velocity components of the free
/// particles) get the exact limit ([`motes::DynSystem::stable_dt_exact`], a dense eigenvalue
/// problem of this side per bisection point: 2.6 s for the six schemes at this size on the
/// host); larger ones the advisor's conservative bound.
pub const EXACT_UNKNOWNS: usize = 120;

/// How [`advise`] computed its limits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Advice {
    /// The exact limit of the linearised system (its f64 build), from the step matrix.
    Exact,
    /// The bound from the forces (conservative), in the scenario's own scalar (on its f64
    /// build when a fixed-point scalar cannot hold the stiffness sums): the system has more
    /// than [`EXACT_UNKNOWNS`] unknowns.
    Bound {
        /// The system's unknowns.
        unknowns: usize,
    },
}

/// The advised limits, `(integrator name, largest stable dt)`, and how they were computed.
pub type Limits = (Vec<(&'static str, f64)>, Advice);

/// The largest stable dt for the scenario, one per explicit scheme of the
/// [registry](crate::integrators).
///
/// # Errors
///
/// A [`ScenarioError`] when the system cannot be built, or overflow while bounding (fixed
/// point).
pub fn advise(scenario: &Scenario) -> Result<Limits, ScenarioError> {
    struct Advise;
    impl InScalar for Advise {
        type Output = Result<Limits, ScenarioError>;
        fn run<S: Scalar, const D: usize>(self, scenario: &Scenario) -> Self::Output {
            let (sys, _) = build::build::<S, D>(scenario)?;
            let unknowns = 2 * D * (0..sys.len()).filter(|&i| !sys.is_pinned(i)).count();
            let failed = |e: motes::StepError| config("scenario", e.to_string());
            let mut table = Table::<D> { wide: None, bounds: None, limits: Vec::new(), error: None };
            if unknowns <= EXACT_UNKNOWNS {
                table.wide = Some(build::build::<f64, D>(scenario)?.0);
            } else {
                // A fixed-point system whose stiffness sums leave the format (a stiff Q16.16
                // membrane) is bounded on its f64 build: the same physics, and the bound is a
                // property of it, not of the scalar's arithmetic.
                let bounds = match sys.stability_bounds() {
                    Err(motes::StepError::Overflow { .. }) if S::IS_FIXED => {
                        build::build::<f64, D>(scenario)?.0.stability_bounds().map_err(failed)?
                    }
                    other => other.map_err(failed)?,
                };
                table.bounds = Some(bounds);
            }
            integrators::each::<S, D, _>(&mut table);
            if let Some(e) = table.error {
                return Err(failed(e));
            }
            let how = if unknowns <= EXACT_UNKNOWNS { Advice::Exact } else { Advice::Bound { unknowns } };
            Ok((table.limits, how))
        }
    }
    build::in_scalar(scenario, scenario.scalar, Advise)
}

/// Collects the limit of each bounded scheme.
struct Table<const D: usize> {
    wide: Option<DynSystem64<D>>,
    bounds: Option<StabilityBounds>,
    limits: Vec<(&'static str, f64)>,
    error: Option<motes::StepError>,
}

type DynSystem64<const D: usize> = motes::DynSystem<f64, build::Forces<f64, D>, D>;

impl<S: Scalar, const D: usize> Visit<S, D> for Table<D> {
    fn visit<I: Integrator<S, D> + Default, W: Integrator<f64, D> + Default>(&mut self) {
        if I::UNCONDITIONALLY_STABLE || self.error.is_some() {
            return;
        }
        let limit = match (&self.wide, &self.bounds) {
            (Some(wide), _) => wide.stable_dt_exact::<W>(),
            (None, Some(b)) => Ok(b.stable_dt::<I>()),
            (None, None) => return,
        };
        match limit {
            Ok(l) => self.limits.push((I::NAME, l)),
            Err(e) => self.error = Some(e),
        }
    }
}
