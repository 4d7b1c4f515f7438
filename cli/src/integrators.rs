//! The integrator registry: the one list of the library's time-stepping schemes that a scenario
//! can name. Everything else (validation, dispatch, the advisor's table) is built from it.

use motes::{
    BackwardEuler, ForwardEuler, Heun, ImplicitMidpoint, Integrator, Midpoint, Rk4, Scalar, SymplecticEuler,
    VelocityVerlet,
};

/// Something done with one integrator, called once per scheme by [`each`].
pub trait Visit<S: Scalar, const D: usize> {
    /// Called with the scheme `I` in the run's scalar and `W`, the same scheme in `f64` (for the
    /// exact stability limit, computed on the `f64` system).
    fn visit<I: Integrator<S, D> + Default, W: Integrator<f64, D> + Default>(&mut self);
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
        fn visit<I: Integrator<f64, 1> + Default, W: Integrator<f64, 1> + Default>(&mut self) {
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

/// Runs `task` with the scheme called `name`; `None` when no scheme has that name.
pub fn with<S: Scalar, const D: usize, T: Task<S, D>>(name: &str, task: T) -> Option<T::Output> {
    struct Pick<'a, T: Task<S, D>, S: Scalar, const D: usize> {
        name: &'a str,
        task: Option<T>,
        output: Option<T::Output>,
        _scalar: core::marker::PhantomData<S>,
    }
    impl<T: Task<S, D>, S: Scalar, const D: usize> Visit<S, D> for Pick<'_, T, S, D> {
        fn visit<I: Integrator<S, D> + Default, W: Integrator<f64, D> + Default>(&mut self) {
            if I::NAME == self.name
                && let Some(task) = self.task.take()
            {
                self.output = Some(task.run::<I, W>(I::default()));
            }
        }
    }
    let mut pick = Pick { name, task: Some(task), output: None, _scalar: core::marker::PhantomData };
    each(&mut pick);
    pick.output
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
        assert_eq!(with::<f32, 2, _>("rk4", Name), Some("rk4"));
        assert_eq!(with::<f32, 2, _>("implicit-midpoint", Name), Some("implicit-midpoint"));
        assert_eq!(with::<f32, 2, _>("leapfrog", Name), None);
    }
}
