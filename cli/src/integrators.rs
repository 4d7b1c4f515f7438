//! The integrator registry: the one list of the library's time-stepping schemes that a scenario
//! can name. Everything else (validation, dispatch, the advisor's table) is built from it.

use motes::{
    BackwardEuler, ForwardEuler, Heun, ImplicitMidpoint, Integrator, Midpoint, Rk4, Scalar, SolverSettings,
    SymplecticEuler, VelocityVerlet,
};

use crate::build::config;
use crate::scenario::{ScenarioError, SolverSpec};

/// A scheme as a scenario configures it: the implicit ones take `[solver]`, the explicit ones
/// have nothing to set.
pub trait Configure<S: Scalar> {
    /// Applies `spec` to the scheme.
    ///
    /// # Errors
    ///
    /// A tolerance the scalar cannot hold (it would round to zero or overflow).
    fn configure(&mut self, spec: &SolverSpec) -> Result<(), ScenarioError> {
        let _ = spec;
        Ok(())
    }
}

impl<S: Scalar> Configure<S> for ForwardEuler {}
impl<S: Scalar> Configure<S> for SymplecticEuler {}
impl<S: Scalar> Configure<S> for VelocityVerlet {}
impl<S: Scalar> Configure<S> for Midpoint {}
impl<S: Scalar> Configure<S> for Heun {}
impl<S: Scalar> Configure<S> for Rk4 {}
impl<S: Scalar> Configure<S> for BackwardEuler<S> {
    fn configure(&mut self, spec: &SolverSpec) -> Result<(), ScenarioError> {
        settings(&mut self.settings, spec)
    }
}
impl<S: Scalar> Configure<S> for ImplicitMidpoint<S> {
    fn configure(&mut self, spec: &SolverSpec) -> Result<(), ScenarioError> {
        settings(&mut self.settings, spec)
    }
}

/// `spec`'s fields over the library's defaults in `settings`.
fn settings<S: Scalar>(settings: &mut SolverSettings<S>, spec: &SolverSpec) -> Result<(), ScenarioError> {
    let scalar = |x: f64, field: &str| match S::from_f64(x) {
        Some(v) if v > S::ZERO || x == 0.0 => Ok(v),
        _ => Err(config(
            field,
            format!("{x} is below {}'s resolution ({:e}): it would round to zero", S::NAME, S::EPSILON.to_f64()),
        )),
    };
    if let Some(t) = spec.tolerance {
        settings.tolerance = scalar(t, "solver.tolerance")?;
    }
    if let Some(t) = spec.stall_tolerance {
        settings.stall_tolerance = scalar(t, "solver.stall_tolerance")?;
    }
    if let Some(t) = spec.cg_tolerance {
        settings.cg_tolerance = scalar(t, "solver.cg_tolerance")?;
    }
    if let Some(n) = spec.newton_iterations {
        settings.newton_iterations = n;
    }
    if let Some(n) = spec.cg_iterations {
        settings.cg_iterations = n;
    }
    Ok(())
}

/// Something done with one integrator, called once per scheme by [`each`].
pub trait Visit<S: Scalar, const D: usize> {
    /// Called with the scheme `I` in the run's scalar and `W`, the same scheme in `f64` (for the
    /// exact stability limit, computed on the `f64` system).
    fn visit<I: Integrator<S, D> + Default + Configure<S>, W: Integrator<f64, D> + Default>(&mut self);
}

/// Calls `visitor` with every scheme, in the order the advisor lists them: the explicit ones,
/// then the implicit ones.
pub fn each<S: Scalar, const D: usize, V: Visit<S, D>>(visitor: &mut V) {
    visitor.visit::<ForwardEuler, ForwardEuler>();
    visitor.visit::<SymplecticEuler, SymplecticEuler>();
    visitor.visit::<VelocityVerlet, VelocityVerlet>();
    visitor.visit::<Midpoint, Midpoint>();
    visitor.visit::<Heun, Heun>();
    visitor.visit::<Rk4, Rk4>();
    visitor.visit::<BackwardEuler<S>, BackwardEuler<f64>>();
    visitor.visit::<ImplicitMidpoint<S>, ImplicitMidpoint<f64>>();
}

/// A scheme's name and whether the stability advisor bounds its `dt` (explicit schemes).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Entry {
    /// The name scenario files use (`Scheme::NAME`).
    pub name: &'static str,
    /// `false` for the A-stable implicit schemes, which have no `dt` limit.
    pub bounded: bool,
}

/// Every scheme, in [`each`]'s order.
pub fn all() -> Vec<Entry> {
    struct Names(Vec<Entry>);
    impl Visit<f64, 1> for Names {
        fn visit<I: Integrator<f64, 1> + Default + Configure<f64>, W: Integrator<f64, 1> + Default>(&mut self) {
            self.0.push(Entry { name: I::NAME, bounded: !I::UNCONDITIONALLY_STABLE });
        }
    }
    let mut names = Names(Vec::new());
    each(&mut names);
    names.0
}

/// The registry's entry called `name`.
pub fn find(name: &str) -> Option<Entry> {
    all().into_iter().find(|e| e.name == name)
}

/// Something run with the integrator a scenario names.
pub trait Task<S: Scalar, const D: usize> {
    /// What the task gives.
    type Output;
    /// Runs with `integrator`.
    fn run<I: Integrator<S, D>, W: Integrator<f64, D> + Default>(self, integrator: I) -> Self::Output;
}

/// Runs `task` with the scheme called `name`, configured by `solver`; `Ok(None)` when no
/// scheme has that name.
///
/// # Errors
///
/// A `[solver]` value the scalar cannot hold.
pub fn with<S: Scalar, const D: usize, T: Task<S, D>>(
    name: &str,
    solver: &SolverSpec,
    task: T,
) -> Result<Option<T::Output>, ScenarioError> {
    struct Pick<'a, T: Task<S, D>, S: Scalar, const D: usize> {
        name: &'a str,
        solver: &'a SolverSpec,
        task: Option<T>,
        output: Option<Result<T::Output, ScenarioError>>,
        _scalar: core::marker::PhantomData<S>,
    }
    impl<T: Task<S, D>, S: Scalar, const D: usize> Visit<S, D> for Pick<'_, T, S, D> {
        fn visit<I: Integrator<S, D> + Default + Configure<S>, W: Integrator<f64, D> + Default>(&mut self) {
            if I::NAME == self.name
                && let Some(task) = self.task.take()
            {
                let mut integrator = I::default();
                self.output = Some(integrator.configure(self.solver).map(|()| task.run::<I, W>(integrator)));
            }
        }
    }
    let mut pick = Pick { name, solver, task: Some(task), output: None, _scalar: core::marker::PhantomData };
    each(&mut pick);
    pick.output.transpose()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_the_library_schemes_and_unique() {
        let names: Vec<&str> = all().iter().map(|e| e.name).collect();
        assert_eq!(
            names,
            [
                "forward-euler",
                "symplectic-euler",
                "velocity-verlet",
                "midpoint",
                "heun",
                "rk4",
                "backward-euler",
                "implicit-midpoint"
            ]
        );
        let bounded: Vec<bool> = all().iter().map(|e| e.bounded).collect();
        assert_eq!(bounded, [true, true, true, true, true, true, false, false]);
    }

    #[test]
    fn with_runs_the_named_scheme_once() {
        struct Name;
        impl Task<f32, 2> for Name {
            type Output = &'static str;
            fn run<I: Integrator<f32, 2>, W: Integrator<f64, 2> + Default>(self, _: I) -> &'static str {
                I::NAME
            }
        }
        let solver = SolverSpec::default();
        assert_eq!(with::<f32, 2, _>("rk4", &solver, Name).unwrap(), Some("rk4"));
        assert_eq!(with::<f32, 2, _>("implicit-midpoint", &solver, Name).unwrap(), Some("implicit-midpoint"));
        assert_eq!(with::<f32, 2, _>("leapfrog", &solver, Name).unwrap(), None);
    }
}
