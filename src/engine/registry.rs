//! The registry of dynamics modes: each once, as `Variant(Type)`, tried in order by
//! `ModeStepper::new`. The serialized variant names are part of a checkpoint.

use super::integrate::Heun;
use super::params::ModelParams;
use super::quasistatic::Quasistatic;
use super::rkc::Rkc;
use super::stepper::Stepper;

macro_rules! modes {
    ($($(#[$doc:meta])* $variant:ident($ty:ty)),+ $(,)?) => {
        /// The stepper of a replica, whichever mode it runs.
        #[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
        pub enum ModeStepper {
            $($(#[$doc])* $variant($ty)),+
        }

        impl ModeStepper {
            /// The stepper the parameters choose.
            pub fn new(p: &ModelParams) -> ModeStepper {
                $(if <$ty as Stepper>::chosen(p) {
                    return ModeStepper::$variant(<$ty as Stepper>::new_for(p));
                })+
                unreachable!("every dynamics mode and integrator is registered")
            }

            pub fn get(&self) -> &dyn Stepper {
                match self {
                    $(ModeStepper::$variant(s) => s),+
                }
            }

            pub fn get_mut(&mut self) -> &mut dyn Stepper {
                match self {
                    $(ModeStepper::$variant(s) => s),+
                }
            }
        }
    };
}

modes! {
    /// Overdamped, adaptive Heun (the default integrator).
    Heun(Heun),
    /// Overdamped, the stabilised RKC2 (`integrator = "rkc"`).
    Rkc2(Rkc),
    /// The ε_K → 0 limit: volumes only, positions at force balance.
    Quasistatic(Quasistatic),
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::params::{DynamicsMode, Integrator};

    /// Every choice of mode and integrator picks exactly one stepper, the one it names.
    #[test]
    fn each_choice_picks_one_stepper() {
        for dynamics in [DynamicsMode::Overdamped, DynamicsMode::Quasistatic] {
            for integrator in [Integrator::Heun, Integrator::Rkc] {
                let p = ModelParams {
                    dynamics,
                    integrator,
                    ..ModelParams::default()
                };
                let chosen = [Heun::chosen(&p), Rkc::chosen(&p), Quasistatic::chosen(&p)];
                assert_eq!(chosen.iter().filter(|&&c| c).count(), 1, "{dynamics:?} {integrator:?}");
                let picked = match ModeStepper::new(&p) {
                    ModeStepper::Heun(_) => "heun",
                    ModeStepper::Rkc2(_) => "rkc",
                    ModeStepper::Quasistatic(_) => "quasistatic",
                };
                let expected = match (dynamics, integrator) {
                    (DynamicsMode::Quasistatic, _) => "quasistatic",
                    (DynamicsMode::Overdamped, Integrator::Heun) => "heun",
                    (DynamicsMode::Overdamped, Integrator::Rkc) => "rkc",
                };
                assert_eq!(picked, expected);
            }
        }
    }
}
