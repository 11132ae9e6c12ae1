//! The affine-invariant ensemble sampler (Goodman & Weare 2010; the emcee scheme of Foreman-Mackey et
//! al. 2013): walkers split into two halves, each half updated in parallel against the other.
//!
//! Determinism: every walker owns its random stream, seeded from `(seed, walker)` by SplitMix64, and only
//! that walker's update draws from it, so a run is bit-identical on any number of rayon threads.
//! The sampler works in the constrained parameter space (see [`crate::params`]): proposals outside
//! the support get `ln p = −∞` and are rejected.
//!
//! Stopping: every `tau_check_interval` steps, once the chain is at least `tau_multiple` times the last
//! τ estimate long and has grown by `tau_check_growth` since the last check (so that checks stay rare
//! and cheap), τ is re-estimated for every parameter; the run
//! stops when `n_steps ≥ tau_multiple · max τ` and every τ changed by less than `tau_rel_tol` since the
//! previous check (emcee's recipe), or at `max_steps`. Burn-in `⌈2 max τ⌉` (at most half the chain) and
//! thinning `max(1, ⌊min τ / 2⌋)` are then recorded in the [`Chain`].

use rand::RngExt;
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::diagnostics::integrated_time_of;
use crate::forward::ForwardError;
use crate::params::ParameterSpace;
use crate::posterior::LogDensity;
use crate::sampler::moves::{MoveConfig, propose};

/// Sampler settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SamplerConfig {
    /// Number of walkers: even and at least `max(2·dim, 4)`.
    pub n_walkers: usize,
    /// Hard limit on the number of steps.
    pub max_steps: usize,
    /// Never stop before this many steps.
    pub min_steps: usize,
    /// Seed of all randomness.
    pub seed: u64,
    /// Proposal moves.
    pub moves: MoveConfig,
    /// Check τ every this many steps (subject to the chain being long enough, see the module docs).
    pub tau_check_interval: usize,
    /// Required chain length in units of τ (50 as emcee).
    pub tau_multiple: f64,
    /// Required relative stability of τ between checks.
    pub tau_rel_tol: f64,
    /// A check also waits until the chain has grown by this fraction since the previous check, so
    /// the (O(n log n)) τ estimates cost a bounded multiple of the final one.
    pub tau_check_growth: f64,
    /// Sokal window constant c (5).
    pub sokal_c: f64,
    /// Whether to stop once converged (otherwise run `max_steps`).
    pub stop_when_converged: bool,
    /// Attempts per walker to find a finite initial log posterior.
    pub max_init_tries: usize,
}

impl Default for SamplerConfig {
    fn default() -> Self {
        SamplerConfig {
            n_walkers: 32,
            max_steps: 10_000,
            min_steps: 0,
            seed: 0,
            moves: MoveConfig::default(),
            tau_check_interval: 100,
            tau_multiple: 50.0,
            tau_rel_tol: 0.1,
            tau_check_growth: 0.1,
            sokal_c: 5.0,
            stop_when_converged: true,
            max_init_tries: 1000,
        }
    }
}

/// How to place the walkers initially.
#[derive(Debug, Clone, PartialEq)]
pub enum Init {
    /// Independent draws from the prior.
    Prior(ParameterSpace),
    /// `center + scale ⊙ N(0, I)`, redrawn until the log posterior is finite.
    Ball {
        /// Centre of the ball.
        center: Vec<f64>,
        /// Per-coordinate standard deviation.
        scale: Vec<f64>,
    },
    /// Explicit positions, one per walker (must all have a finite log posterior and should not be
    /// confined to a lower-dimensional subspace, which the moves cannot leave).
    Walkers(Vec<Vec<f64>>),
}

/// Progress report passed to the callback after every step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Progress {
    /// Steps completed.
    pub step: usize,
    /// The step limit.
    pub max_steps: usize,
    /// Mean acceptance fraction so far.
    pub acceptance: f64,
    /// Largest τ at the last check, if any.
    pub tau_max: Option<f64>,
}

/// Why a run failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SamplerError {
    /// Too few or an odd number of walkers.
    #[error("n_walkers = {n_walkers} must be even and >= max(2 * dim, 4) = {min} (dim = {dim})")]
    Walkers {
        /// Walkers requested.
        n_walkers: usize,
        /// Dimension.
        dim: usize,
        /// Minimum.
        min: usize,
    },
    /// A configuration value out of range.
    #[error("sampler setting {field} = {value} is invalid: {why}")]
    Config {
        /// Setting.
        field: &'static str,
        /// Value.
        value: f64,
        /// Requirement.
        why: &'static str,
    },
    /// The initial positions have the wrong shape.
    #[error("initial state: {what} has length {got}, expected {expected}")]
    InitShape {
        /// Which input.
        what: &'static str,
        /// Its length.
        got: usize,
        /// Expected length.
        expected: usize,
    },
    /// No finite log posterior found for a walker.
    #[error(
        "walker {walker}: no finite log posterior after {tries} initialisation attempts \
         (check priors, observations and the initial ball)"
    )]
    Initialisation {
        /// Walker index.
        walker: usize,
        /// Attempts made.
        tries: usize,
    },
    /// The target (forward model) failed.
    #[error("step {step}, walker {walker}: {source}")]
    Forward {
        /// Step (0 for the initialisation).
        step: usize,
        /// Walker.
        walker: usize,
        /// The model's error.
        source: ForwardError,
    },
}

/// A recorded run. Arrays are flat and step-major: `positions[(step · n_walkers + walker) · dim + k]`,
/// `ln_posterior[step · n_walkers + walker]`, `blobs[(step · n_walkers + walker) · n_blobs + b]`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Chain {
    /// Number of walkers.
    pub n_walkers: usize,
    /// Parameter dimension.
    pub dim: usize,
    /// Steps recorded.
    pub n_steps: usize,
    /// Names of the per-sample blobs (forward-model quantities for a `LogPosterior`).
    pub blob_names: Vec<String>,
    /// Walker positions.
    pub positions: Vec<f64>,
    /// ln posterior of each stored position.
    pub ln_posterior: Vec<f64>,
    /// ln likelihood of each stored position.
    pub ln_likelihood: Vec<f64>,
    /// Blobs of each stored position.
    pub blobs: Vec<f64>,
    /// Accepted proposals per walker.
    pub accepted: Vec<u64>,
    /// τ per parameter on the full chain at the end of the run (steps).
    pub tau: Vec<f64>,
    /// Whether the stopping rule was met (with `stop_when_converged = false`: whether the final chain
    /// is at least `tau_multiple · max τ` long).
    pub converged: bool,
    /// Steps discarded as burn-in by [`Chain::flat`] and the per-walker accessors.
    pub burn_in: usize,
    /// Thinning stride used by [`Chain::flat`] and the per-walker accessors.
    pub thin: usize,
    /// The seed of the run.
    pub seed: u64,
}

/// Post-burn-in, thinned samples, column-major: `params[k][i]` is parameter k of sample i.
/// Samples are ordered step-major (all walkers of a step, then the next step).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlatSamples {
    /// One column per parameter.
    pub params: Vec<Vec<f64>>,
    /// One column per blob.
    pub blobs: Vec<Vec<f64>>,
    /// ln likelihood per sample.
    pub ln_likelihood: Vec<f64>,
    /// ln posterior per sample.
    pub ln_posterior: Vec<f64>,
    /// Step index of each sample.
    pub step: Vec<usize>,
    /// Walker index of each sample.
    pub walker: Vec<usize>,
}

impl FlatSamples {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.ln_posterior.len()
    }

    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.ln_posterior.is_empty()
    }
}

impl Chain {
    fn n_blobs(&self) -> usize {
        self.blob_names.len()
    }

    /// Position of `walker` after `step`.
    pub fn position(&self, step: usize, walker: usize) -> &[f64] {
        let o = (step * self.n_walkers + walker) * self.dim;
        &self.positions[o..o + self.dim]
    }

    /// Acceptance fraction per walker.
    pub fn acceptance_fractions(&self) -> Vec<f64> {
        self.accepted
            .iter()
            .map(|&a| a as f64 / self.n_steps.max(1) as f64)
            .collect()
    }

    /// Mean acceptance fraction over walkers.
    pub fn mean_acceptance(&self) -> f64 {
        let f = self.acceptance_fractions();
        f.iter().sum::<f64>() / f.len().max(1) as f64
    }

    fn kept_steps(&self) -> impl Iterator<Item = usize> + '_ {
        (self.burn_in.min(self.n_steps)..self.n_steps).step_by(self.thin.max(1))
    }

    fn series(&self, steps: &[usize], get: impl Fn(usize, usize) -> f64) -> Vec<Vec<f64>> {
        (0..self.n_walkers)
            .map(|w| steps.iter().map(|&s| get(s, w)).collect())
            .collect()
    }

    /// Parameter `k` per walker over **all** steps (for τ and trace plots).
    pub fn param_series_full(&self, k: usize) -> Vec<Vec<f64>> {
        let steps: Vec<usize> = (0..self.n_steps).collect();
        self.series(&steps, |s, w| {
            self.positions[(s * self.n_walkers + w) * self.dim + k]
        })
    }

    /// Parameter `k` per walker after burn-in and thinning (for R̂ / ESS / summaries).
    pub fn param_chains(&self, k: usize) -> Vec<Vec<f64>> {
        let steps: Vec<usize> = self.kept_steps().collect();
        self.series(&steps, |s, w| {
            self.positions[(s * self.n_walkers + w) * self.dim + k]
        })
    }

    /// Blob `b` per walker after burn-in and thinning.
    pub fn blob_chains(&self, b: usize) -> Vec<Vec<f64>> {
        let nb = self.n_blobs();
        let steps: Vec<usize> = self.kept_steps().collect();
        self.series(&steps, |s, w| self.blobs[(s * self.n_walkers + w) * nb + b])
    }

    /// All post-burn-in, thinned samples.
    pub fn flat(&self) -> FlatSamples {
        let nb = self.n_blobs();
        let mut out = FlatSamples {
            params: vec![Vec::new(); self.dim],
            blobs: vec![Vec::new(); nb],
            ln_likelihood: Vec::new(),
            ln_posterior: Vec::new(),
            step: Vec::new(),
            walker: Vec::new(),
        };
        for s in self.kept_steps() {
            for w in 0..self.n_walkers {
                let i = s * self.n_walkers + w;
                for (k, col) in out.params.iter_mut().enumerate() {
                    col.push(self.positions[i * self.dim + k]);
                }
                for (b, col) in out.blobs.iter_mut().enumerate() {
                    col.push(self.blobs[i * nb + b]);
                }
                out.ln_likelihood.push(self.ln_likelihood[i]);
                out.ln_posterior.push(self.ln_posterior[i]);
                out.step.push(s);
                out.walker.push(w);
            }
        }
        out
    }
}

/// One walker's state plus its scratch buffers, so the hot loop does not allocate.
struct Walker {
    x: Vec<f64>,
    blobs: Vec<f64>,
    lnp: f64,
    lnl: f64,
    accepted: u64,
    rng: StdRng,
    proposal: Vec<f64>,
    proposal_blobs: Vec<f64>,
    error: Option<ForwardError>,
}

/// SplitMix64 finaliser (Steele, Lea & Flood 2014): decorrelates seeds built from small integers.
fn splitmix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Seed of stream `stream` (0 = moves, 1 = initialisation) of walker `walker`.
fn walker_seed(seed: u64, walker: usize, stream: u64) -> u64 {
    splitmix(splitmix(splitmix(seed) ^ walker as u64) ^ stream)
}

/// The ensemble sampler.
#[derive(Debug, Clone, PartialEq)]
pub struct EnsembleSampler {
    config: SamplerConfig,
}

impl EnsembleSampler {
    /// A sampler with the given settings (validated when run).
    pub fn new(config: SamplerConfig) -> Self {
        EnsembleSampler { config }
    }

    /// The settings.
    pub fn config(&self) -> &SamplerConfig {
        &self.config
    }

    fn validate(&self, dim: usize) -> Result<(), SamplerError> {
        let c = &self.config;
        let min = (2 * dim).max(4);
        if c.n_walkers < min || !c.n_walkers.is_multiple_of(2) {
            return Err(SamplerError::Walkers {
                n_walkers: c.n_walkers,
                dim,
                min,
            });
        }
        let checks: [(&'static str, f64, bool, &'static str); 5] = [
            (
                "moves.stretch_a",
                c.moves.stretch_a,
                c.moves.stretch_a > 1.0,
                "must be > 1",
            ),
            (
                "moves.de_probability",
                c.moves.de_probability,
                (0.0..=1.0).contains(&c.moves.de_probability),
                "must be in [0, 1]",
            ),
            (
                "tau_check_interval",
                c.tau_check_interval as f64,
                c.tau_check_interval > 0,
                "must be > 0",
            ),
            (
                "tau_multiple",
                c.tau_multiple,
                c.tau_multiple > 0.0,
                "must be > 0",
            ),
            (
                "max_steps",
                c.max_steps as f64,
                c.max_steps > 0,
                "must be > 0",
            ),
        ];
        for (field, value, ok, why) in checks {
            if !ok {
                return Err(SamplerError::Config { field, value, why });
            }
        }
        Ok(())
    }

    /// Initial walkers with finite log posterior, evaluated in parallel with per-walker streams.
    fn initialise<D: LogDensity>(
        &self,
        target: &D,
        init: &Init,
    ) -> Result<Vec<Walker>, SamplerError> {
        let c = &self.config;
        let dim = target.dim();
        let nb = target.blob_names().len();
        match init {
            Init::Prior(space) if space.dim() != dim => {
                return Err(SamplerError::InitShape {
                    what: "prior space",
                    got: space.dim(),
                    expected: dim,
                });
            }
            Init::Ball { center, scale } if center.len() != dim || scale.len() != dim => {
                return Err(SamplerError::InitShape {
                    what: "ball center/scale",
                    got: center.len().min(scale.len()),
                    expected: dim,
                });
            }
            Init::Walkers(w) if w.len() != c.n_walkers => {
                return Err(SamplerError::InitShape {
                    what: "walker list",
                    got: w.len(),
                    expected: c.n_walkers,
                });
            }
            Init::Walkers(w) => {
                if let Some(bad) = w.iter().find(|p| p.len() != dim) {
                    return Err(SamplerError::InitShape {
                        what: "walker position",
                        got: bad.len(),
                        expected: dim,
                    });
                }
            }
            _ => {}
        }
        let results: Vec<Result<Walker, SamplerError>> = (0..c.n_walkers)
            .into_par_iter()
            .map(|w| {
                let mut init_rng = StdRng::seed_from_u64(walker_seed(c.seed, w, 1));
                let mut x = vec![0.0; dim];
                let mut blobs = vec![f64::NAN; nb];
                let tries = if matches!(init, Init::Walkers(_)) {
                    1
                } else {
                    c.max_init_tries.max(1)
                };
                for _ in 0..tries {
                    match init {
                        Init::Prior(space) => space.sample_into(&mut init_rng, &mut x),
                        Init::Ball { center, scale } => {
                            for k in 0..dim {
                                let e: f64 = StandardNormal.sample(&mut init_rng);
                                x[k] = center[k] + scale[k] * e;
                            }
                        }
                        Init::Walkers(ws) => x.copy_from_slice(&ws[w]),
                    }
                    let e = target.evaluate(&x, &mut blobs).map_err(|source| {
                        SamplerError::Forward {
                            step: 0,
                            walker: w,
                            source,
                        }
                    })?;
                    if e.ln_posterior.is_finite() {
                        return Ok(Walker {
                            proposal: vec![0.0; dim],
                            proposal_blobs: vec![0.0; nb],
                            x,
                            blobs,
                            lnp: e.ln_posterior,
                            lnl: e.ln_likelihood,
                            accepted: 0,
                            rng: StdRng::seed_from_u64(walker_seed(c.seed, w, 0)),
                            error: None,
                        });
                    }
                }
                Err(SamplerError::Initialisation { walker: w, tries })
            })
            .collect();
        results.into_iter().collect()
    }

    /// Runs the sampler on `target`. `progress`, if given, is called after every step (pass `None`
    /// for a quiet run).
    pub fn run<D: LogDensity>(
        &self,
        target: &D,
        init: &Init,
        mut progress: Option<&mut dyn FnMut(&Progress)>,
    ) -> Result<Chain, SamplerError> {
        let c = &self.config;
        let dim = target.dim();
        self.validate(dim)?;
        let blob_names = target.blob_names();
        let nb = blob_names.len();
        let nw = c.n_walkers;
        let half = nw / 2;
        let mut walkers = self.initialise(target, init)?;

        // Reserve for the whole run up to a cap, so a huge max_steps does not reserve memory it may not use.
        let reserve_steps = c.max_steps.min(20_000);
        let mut chain = Chain {
            n_walkers: nw,
            dim,
            n_steps: 0,
            blob_names,
            positions: Vec::with_capacity(reserve_steps * nw * dim),
            ln_posterior: Vec::with_capacity(reserve_steps * nw),
            ln_likelihood: Vec::with_capacity(reserve_steps * nw),
            blobs: Vec::with_capacity(reserve_steps * nw * nb),
            accepted: vec![0; nw],
            tau: vec![f64::NAN; dim],
            converged: false,
            burn_in: 0,
            thin: 1,
            seed: c.seed,
        };
        let mut last_tau: Option<Vec<f64>> = None;
        let mut last_check = 0usize;
        let moves = c.moves;
        for step in 0..c.max_steps {
            for h in 0..2 {
                let (first, second) = walkers.split_at_mut(half);
                let (active, comp): (&mut [Walker], &[Walker]) = if h == 0 {
                    (first, second)
                } else {
                    (second, first)
                };
                active.par_iter_mut().for_each(|w| {
                    let ln_factor = propose(
                        &moves,
                        &w.x,
                        comp.len(),
                        |i| &comp[i].x,
                        &mut w.rng,
                        &mut w.proposal,
                    );
                    match target.evaluate(&w.proposal, &mut w.proposal_blobs) {
                        Err(e) => w.error = Some(e),
                        Ok(e) => {
                            let ln_alpha = ln_factor + e.ln_posterior - w.lnp;
                            // NaN or −∞ posteriors are rejected by these comparisons.
                            let accept = e.ln_posterior > f64::NEG_INFINITY
                                && (ln_alpha >= 0.0 || w.rng.random::<f64>().ln() < ln_alpha);
                            if accept {
                                std::mem::swap(&mut w.x, &mut w.proposal);
                                std::mem::swap(&mut w.blobs, &mut w.proposal_blobs);
                                w.lnp = e.ln_posterior;
                                w.lnl = e.ln_likelihood;
                                w.accepted += 1;
                            }
                        }
                    }
                });
                let offset = h * half;
                for (i, w) in active.iter_mut().enumerate() {
                    if let Some(source) = w.error.take() {
                        return Err(SamplerError::Forward {
                            step,
                            walker: offset + i,
                            source,
                        });
                    }
                }
            }
            for w in &walkers {
                chain.positions.extend_from_slice(&w.x);
                chain.ln_posterior.push(w.lnp);
                chain.ln_likelihood.push(w.lnl);
                chain.blobs.extend_from_slice(&w.blobs);
            }
            chain.n_steps = step + 1;
            let n = chain.n_steps;

            let long_enough = last_tau.as_ref().is_none_or(|t| {
                let tmax = t.iter().copied().fold(0.0, f64::max);
                n as f64 >= c.tau_multiple * tmax
            });
            let grown = n as f64 >= (1.0 + c.tau_check_growth) * last_check as f64;
            // Without early stopping, τ is only needed once, at the end.
            if c.stop_when_converged
                && n.is_multiple_of(c.tau_check_interval)
                && long_enough
                && grown
                && n >= c.min_steps.max(2)
            {
                last_check = n;
                let tau = self.taus(&chain);
                let tmax = tau.iter().copied().fold(f64::NAN, f64::max);
                let stable = last_tau.as_ref().is_some_and(|old| {
                    old.iter()
                        .zip(&tau)
                        .all(|(o, t)| ((t - o) / t).abs() < c.tau_rel_tol)
                });
                let converged = tau.iter().all(|t| t.is_finite())
                    && n as f64 >= c.tau_multiple * tmax
                    && stable;
                last_tau = Some(tau);
                if converged {
                    chain.converged = true;
                    self.report(&mut progress, &walkers, n, &last_tau);
                    break;
                }
            }
            self.report(&mut progress, &walkers, n, &last_tau);
        }
        for (a, w) in chain.accepted.iter_mut().zip(&walkers) {
            *a = w.accepted;
        }
        chain.tau = self.taus(&chain);
        if !c.stop_when_converged {
            chain.converged = chain.tau.iter().all(|t| t.is_finite())
                && chain.n_steps as f64
                    >= c.tau_multiple * chain.tau.iter().copied().fold(0.0, f64::max);
        }
        let finite: Vec<f64> = chain
            .tau
            .iter()
            .copied()
            .filter(|t| t.is_finite())
            .collect();
        let tmax = finite.iter().copied().fold(1.0, f64::max);
        let tmin = finite.iter().copied().fold(f64::INFINITY, f64::min);
        chain.burn_in = ((2.0 * tmax).ceil() as usize).min(chain.n_steps / 2);
        chain.thin = if tmin.is_finite() {
            ((tmin / 2.0).floor() as usize).max(1)
        } else {
            1
        };
        Ok(chain)
    }

    fn report(
        &self,
        progress: &mut Option<&mut dyn FnMut(&Progress)>,
        walkers: &[Walker],
        n: usize,
        tau: &Option<Vec<f64>>,
    ) {
        if let Some(cb) = progress.as_mut() {
            let acc =
                walkers.iter().map(|w| w.accepted).sum::<u64>() as f64 / (walkers.len() * n) as f64;
            cb(&Progress {
                step: n,
                max_steps: self.config.max_steps,
                acceptance: acc,
                tau_max: tau
                    .as_ref()
                    .map(|t| t.iter().copied().fold(f64::NAN, f64::max)),
            });
        }
    }

    /// τ per parameter over the whole recorded chain (parallel over parameters, order-preserving).
    fn taus(&self, chain: &Chain) -> Vec<f64> {
        let (n, nw, d) = (chain.n_steps, chain.n_walkers, chain.dim);
        (0..d)
            .into_par_iter()
            .map(|k| {
                // One contiguous buffer, walker-major, instead of a Vec per walker.
                let mut buf = vec![0.0; n * nw];
                for s in 0..n {
                    for w in 0..nw {
                        buf[w * n + s] = chain.positions[(s * nw + w) * d + k];
                    }
                }
                let refs: Vec<&[f64]> = buf.chunks(n.max(1)).collect();
                integrated_time_of(&refs, self.config.sokal_c)
            })
            .collect()
    }
}
