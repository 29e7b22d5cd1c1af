//! The estimators by name: one list for the command line, the configuration files and the
//! studies.

use crate::{
    BatchEstimator, BiasModel, EpochSource, KalmanBatch, Linearisation, MaximumLikelihood,
    PriorSigmas, Solution, Step, UnscentedBatch, UnscentedForm, UnscentedOptions,
};

/// An estimation method.
#[derive(Debug, Clone, PartialEq)]
pub enum Method {
    /// The paper's linear Kalman filter on the first-order model, linearised as given.
    Kalman(Linearisation),
    /// The unscented Kalman filter on the exact model.
    Ukf,
    /// The square-root unscented Kalman filter on the exact model.
    Srukf,
    /// Batch maximum likelihood on the exact model.
    Ml,
    /// Batch maximum a posteriori estimation on the exact model (maximum likelihood with the
    /// prior): the default.
    Map,
}

impl Default for Method {
    /// MAP: consistent and at the Cramér–Rao bound on the paper's scenarios, and defined for any
    /// model (the prior bounds what the data cannot determine).
    fn default() -> Self {
        Method::Map
    }
}

impl Method {
    /// Every method's name, as written in files.
    pub const NAMES: [&'static str; 5] = ["kalman", "ukf", "srukf", "ml", "map"];

    /// The method called `name`; `linearisation` applies to `"kalman"` only (default
    /// [`Linearisation::Fused`]). The error says what is allowed.
    pub fn parse(name: &str, linearisation: Option<Linearisation>) -> Result<Self, String> {
        let method = match name {
            "kalman" => {
                return Ok(Method::Kalman(
                    linearisation.unwrap_or(Linearisation::Fused),
                ));
            }
            "ukf" => Method::Ukf,
            "srukf" => Method::Srukf,
            "ml" => Method::Ml,
            "map" => Method::Map,
            other => {
                let names: Vec<String> = Self::NAMES.iter().map(|n| format!("\"{n}\"")).collect();
                return Err(format!(
                    "unknown estimator `{other}`: use one of {}",
                    names.join(", ")
                ));
            }
        };
        match linearisation {
            Some(_) => Err(format!(
                "linearisation applies to estimator = \"kalman\" only, not to \"{name}\" (it uses the exact model)"
            )),
            None => Ok(method),
        }
    }

    /// Its name.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Kalman(_) => "kalman",
            Method::Ukf => "ukf",
            Method::Srukf => "srukf",
            Method::Ml => "ml",
            Method::Map => "map",
        }
    }

    /// The linearisation, for the Kalman filter.
    pub fn linearisation(&self) -> Option<&Linearisation> {
        match self {
            Method::Kalman(l) => Some(l),
            _ => None,
        }
    }

    /// The batch estimator of `model` with this method, the prior `prior`, for data of `radars`
    /// radars.
    pub fn batch(&self, model: &BiasModel, prior: &PriorSigmas, radars: usize) -> AnyBatch {
        match self {
            Method::Kalman(l) => AnyBatch::Kalman(KalmanBatch {
                model: model.clone(),
                prior: *prior,
                linearisation: l.clone(),
                radars,
            }),
            Method::Ukf | Method::Srukf => AnyBatch::Unscented(UnscentedBatch {
                model: model.clone(),
                prior: *prior,
                options: UnscentedOptions {
                    form: if *self == Method::Ukf {
                        UnscentedForm::Ukf
                    } else {
                        UnscentedForm::SquareRoot
                    },
                    ..UnscentedOptions::default()
                },
                radars,
            }),
            Method::Ml => AnyBatch::Ml(MaximumLikelihood::ml(model, radars)),
            Method::Map => AnyBatch::Ml(MaximumLikelihood::map(model, prior, radars)),
        }
    }
}

/// Any of the batch estimators.
#[derive(Debug, Clone, PartialEq)]
pub enum AnyBatch {
    /// The Kalman filter, one or two passes.
    Kalman(KalmanBatch),
    /// An unscented filter, one pass.
    Unscented(UnscentedBatch),
    /// Maximum likelihood or MAP.
    Ml(MaximumLikelihood),
}

impl AnyBatch {
    /// The passes over the data it makes, if known in advance.
    pub fn passes(&self) -> Option<usize> {
        match self {
            AnyBatch::Kalman(k) => Some(k.passes()),
            AnyBatch::Unscented(_) => Some(1),
            AnyBatch::Ml(_) => None,
        }
    }
}

impl BatchEstimator for AnyBatch {
    fn estimate<S: EpochSource>(
        &self,
        source: &mut S,
        observer: &mut dyn FnMut(&Step<'_>),
    ) -> Result<Solution, S::Error> {
        match self {
            AnyBatch::Kalman(k) => k.estimate(source, observer),
            AnyBatch::Unscented(u) => u.estimate(source, observer),
            AnyBatch::Ml(m) => m.estimate(source, observer),
        }
    }
}
