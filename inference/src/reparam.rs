//! Sampling coordinates: log-uniform parameters are sampled in ln x.
//!
//! The affine-invariant moves work best when the target is close to an affine image of a Gaussian. A
//! parameter with a log-uniform prior over decades (e.g. a cohesion of 0.1–500 Pa) piles its
//! posterior up near the lower bound in x, which the stretch move explores slowly; in z = ln x the
//! same prior is flat. [`LogCoordinates`] wraps any [`LogDensity`] so that the sampler moves in z:
//!
//! ln p_z(z) = ln p_x(x(z)) + Σ_{log k} z_k  (the Jacobian |dx/dz| = Π x_k = exp Σ z_k).
//!
//! After the run, [`LogCoordinates::into_physical`] maps the chain back to x and removes the Jacobian
//! from the stored ln prior and ln posterior, so summaries, plots and files see the physical
//! parameters and densities. τ, burn-in and thinning are measured in the sampling coordinates.

use rand::SeedableRng;
use rand::rngs::StdRng;

use crate::forward::ForwardError;
use crate::params::{ParameterSpace, Prior};
use crate::posterior::{Evaluation, LogDensity};
use crate::sampler::ensemble::{Chain, SamplerError};

/// Parameter vectors up to this size are transformed on the stack.
const STACK_DIM: usize = 32;

/// A [`LogDensity`] over sampling coordinates: ln x for log-uniform parameters, x otherwise.
#[derive(Debug, Clone)]
pub struct LogCoordinates<'a, D> {
    inner: &'a D,
    log: Vec<bool>,
}

impl<'a, D: LogDensity> LogCoordinates<'a, D> {
    /// Wraps `inner`, whose parameters have the priors of `space`; log-uniform ones are sampled in ln x.
    pub fn new(inner: &'a D, space: &ParameterSpace) -> Self {
        let log = space
            .parameters()
            .iter()
            .map(|p| matches!(p.prior, Prior::LogUniform { .. }))
            .collect();
        LogCoordinates { inner, log }
    }

    /// Which parameters are sampled in ln x.
    pub fn log_flags(&self) -> &[bool] {
        &self.log
    }

    /// Physical parameters → sampling coordinates.
    pub fn to_sampling(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(&self.log)
            .map(|(&v, &l)| if l { v.ln() } else { v })
            .collect()
    }

    /// Sampling coordinates → physical parameters (into `x`).
    pub fn to_physical(&self, z: &[f64], x: &mut [f64]) {
        for ((o, &v), &l) in x.iter_mut().zip(z).zip(&self.log) {
            *o = if l { v.exp() } else { v };
        }
    }

    fn jacobian(&self, z: &[f64]) -> f64 {
        z.iter()
            .zip(&self.log)
            .filter(|(_, l)| **l)
            .map(|(v, _)| v)
            .sum()
    }

    /// `n` walkers drawn from the prior, in sampling coordinates, each redrawn (up to `max_tries`
    /// times) until its log density is finite. Deterministic for a seed.
    pub fn walkers_from_prior(
        &self,
        space: &ParameterSpace,
        n: usize,
        seed: u64,
        max_tries: usize,
    ) -> Result<Vec<Vec<f64>>, SamplerError> {
        let mut rng = StdRng::seed_from_u64(seed ^ 0x5DEE_CE66_D1CE_4E5B);
        let mut x = vec![0.0; space.dim()];
        let mut blobs = vec![0.0; self.inner.blob_names().len()];
        let mut walkers = Vec::with_capacity(n);
        for walker in 0..n {
            let mut found = None;
            for _ in 0..max_tries.max(1) {
                space.sample_into(&mut rng, &mut x);
                let z = self.to_sampling(&x);
                let e = self
                    .evaluate(&z, &mut blobs)
                    .map_err(|source| SamplerError::Forward {
                        step: 0,
                        walker,
                        source,
                    })?;
                if e.ln_posterior.is_finite() {
                    found = Some(z);
                    break;
                }
            }
            walkers.push(found.ok_or(SamplerError::Initialisation {
                walker,
                tries: max_tries,
            })?);
        }
        Ok(walkers)
    }

    /// Maps a chain sampled in these coordinates back to physical parameters and densities.
    pub fn into_physical(&self, chain: &mut Chain) {
        let d = chain.dim;
        let mut x = vec![0.0; d];
        for (i, z) in chain.positions.chunks_exact_mut(d).enumerate() {
            let jac = self.jacobian(z);
            self.to_physical(z, &mut x);
            z.copy_from_slice(&x);
            chain.ln_posterior[i] -= jac;
        }
    }
}

impl<D: LogDensity> LogDensity for LogCoordinates<'_, D> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    fn blob_names(&self) -> Vec<String> {
        self.inner.blob_names()
    }

    fn evaluate(&self, z: &[f64], blobs: &mut [f64]) -> Result<Evaluation, ForwardError> {
        let mut stack = [0.0; STACK_DIM];
        let mut heap = Vec::new();
        let x: &mut [f64] = if z.len() <= STACK_DIM {
            &mut stack[..z.len()]
        } else {
            heap.resize(z.len(), 0.0);
            &mut heap
        };
        self.to_physical(z, x);
        let e = self.inner.evaluate(x, blobs)?;
        if !e.ln_posterior.is_finite() {
            return Ok(e);
        }
        let jac = self.jacobian(z);
        Ok(Evaluation {
            ln_prior: e.ln_prior + jac,
            ln_likelihood: e.ln_likelihood,
            ln_posterior: e.ln_posterior + jac,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::forward::{ForwardModel, Predicted};
    use crate::likelihood::{Likelihood, Observation};
    use crate::params::Parameter;
    use crate::posterior::LogPosterior;
    use crate::sampler::ensemble::{EnsembleSampler, Init, SamplerConfig};

    struct Identity;
    impl ForwardModel for Identity {
        fn quantity_names(&self) -> Vec<String> {
            vec!["a".into(), "b".into()]
        }
        fn predict(&self, p: &[f64], out: &mut [Predicted]) -> Result<(), ForwardError> {
            out[0] = Predicted {
                mean: p[0],
                variance: 0.0,
            };
            out[1] = Predicted {
                mean: p[1],
                variance: 0.0,
            };
            Ok(())
        }
    }

    fn space() -> ParameterSpace {
        ParameterSpace::new(vec![
            Parameter::new("c", Prior::log_uniform(0.1, 500.0).unwrap()).unwrap(),
            Parameter::new("f", Prior::uniform(0.0, 1.0).unwrap()).unwrap(),
        ])
        .unwrap()
    }

    /// A weak constraint on `f` only, so the marginal of `c` is its log-uniform prior, known exactly.
    fn posterior() -> LogPosterior<Identity> {
        let obs = vec![Observation {
            name: "f".into(),
            quantity_index: 1,
            likelihood: Likelihood::Gaussian {
                value: 0.5,
                sigma: 0.2,
            },
            model_sigma: 0.0,
        }];
        LogPosterior::new(space(), obs, Identity).unwrap()
    }

    #[test]
    fn round_trip_and_density_bookkeeping() {
        let post = posterior();
        let lc = LogCoordinates::new(&post, &space());
        assert_eq!(lc.log_flags(), &[true, false]);
        let x = [3.0, 0.4];
        let z = lc.to_sampling(&x);
        let mut back = [0.0; 2];
        lc.to_physical(&z, &mut back);
        assert!((back[0] - 3.0).abs() < 1e-12 && back[1] == 0.4);
        let mut blobs = [0.0; 2];
        let ez = lc.evaluate(&z, &mut blobs).unwrap();
        let ex = post.evaluate(&x, &mut blobs).unwrap();
        assert!((ez.ln_posterior - ex.ln_posterior - 3f64.ln()).abs() < 1e-12);
        assert_eq!(ez.ln_likelihood, ex.ln_likelihood);
    }

    #[test]
    fn samples_a_log_uniform_marginal_and_maps_back() {
        let post = posterior();
        let sp = space();
        let lc = LogCoordinates::new(&post, &sp);
        let walkers = lc.walkers_from_prior(&sp, 16, 7, 100).unwrap();
        let sampler = EnsembleSampler::new(SamplerConfig {
            n_walkers: 16,
            max_steps: 3000,
            seed: 7,
            stop_when_converged: false,
            ..SamplerConfig::default()
        });
        let mut chain = sampler.run(&lc, &Init::Walkers(walkers), None).unwrap();
        lc.into_physical(&mut chain);
        let flat = chain.flat();
        let c = &flat.params[0];
        assert!(c.iter().all(|&v| (0.1..=500.0).contains(&v)));
        // Under the log-uniform prior, P(c < 1) = ln(1/0.1) / ln(500/0.1) = 0.2703.
        let below = c.iter().filter(|&&v| v < 1.0).count() as f64 / c.len() as f64;
        assert!((below - 0.2703).abs() < 0.04, "P(c < 1) = {below}");
        // Stored densities are those of the physical parameters.
        let mut blobs = [0.0; 2];
        for i in (0..flat.len()).step_by(997) {
            let x = [flat.params[0][i], flat.params[1][i]];
            let e = post.evaluate(&x, &mut blobs).unwrap();
            assert!((e.ln_posterior - flat.ln_posterior[i]).abs() < 1e-9);
        }
    }
}
