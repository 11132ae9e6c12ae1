//! The surrogate plus the derived quantities of the observation file, as an inference forward model.

use anyhow::{Result, anyhow, bail};
use inference::{ForwardError, ForwardModel, Predicted};
use surrogates::Surrogate;

use super::derived::{MomentumBalance, bulk_density_kgm3};
use super::obsfile::ObsFile;

/// Name of the derived bulk density (kg/m³).
pub const BULK_DENSITY: &str = "bulk_density_kgm3";
/// Name of the derived target mass (kg).
pub const MASS: &str = "mass_kg";
/// Name of the derived along-track velocity change (m/s).
pub const DELTA_V: &str = "delta_v_along_track_mps";
/// Surrogate output that holds the momentum enhancement β.
pub const BETA: &str = "beta";

/// Where the bulk density comes from.
#[derive(Debug, Clone, Copy)]
enum BulkSource {
    /// A surrogate output (index into the outputs).
    Output(usize),
    /// ρg[(1 − φb)fb + (1 − φ)(1 − fb)] from parameters (indices into the parameter vector).
    Formula {
        grain_density: usize,
        porosity: usize,
        boulder_fraction: usize,
        boulder_porosity: f64,
    },
}

/// A surrogate alone as a forward model: parameters = its inputs, quantities = its outputs, each with
/// the GP's predictive variance as the emulator variance.
pub struct GpForward(pub Surrogate);

impl GpForward {
    fn fill(&self, x: &[f64], out: &mut [Predicted]) -> Result<(), ForwardError> {
        let preds = self.0.predict(x).map_err(|e| ForwardError::Failed {
            message: e.to_string(),
        })?;
        for (o, p) in out.iter_mut().zip(&preds) {
            *o = Predicted {
                mean: p.mean,
                variance: p.variance,
            };
        }
        Ok(())
    }
}

impl ForwardModel for GpForward {
    fn quantity_names(&self) -> Vec<String> {
        self.0.output_names().to_vec()
    }

    fn predict(&self, params: &[f64], out: &mut [Predicted]) -> Result<(), ForwardError> {
        if out.len() != self.0.output_names().len() {
            return Err(ForwardError::OutputLength {
                expected: self.0.output_names().len(),
                got: out.len(),
            });
        }
        self.fill(params, out)
    }
}

/// Parameters = surrogate inputs then nuisance parameters; quantities = surrogate outputs then the
/// derived quantities that the file's tables make available.
pub struct SurrogateForward {
    gp: GpForward,
    n_inputs: usize,
    n_params: usize,
    names: Vec<String>,
    bulk: Option<BulkSource>,
    volume: Option<usize>,
    momentum: Option<(MomentumBalance, usize)>,
    has_impact: bool,
}

impl SurrogateForward {
    /// Builds the forward model; `param_names` is the full parameter vector's names (surrogate inputs
    /// first, in the surrogate's order).
    pub fn new(surrogate: Surrogate, obs: &ObsFile, param_names: &[String]) -> Result<Self> {
        let n_inputs = surrogate.input_names().len();
        if param_names.len() < n_inputs || param_names[..n_inputs] != *surrogate.input_names() {
            bail!("internal: parameter vector must start with the surrogate inputs");
        }
        let param = |name: &str| param_names.iter().position(|p| p == name);
        let outputs = surrogate.output_names().to_vec();
        let mut names = outputs.clone();
        let bulk = if let Some(i) = outputs.iter().position(|o| o == BULK_DENSITY) {
            Some(BulkSource::Output(i))
        } else if let Some(bd) = &obs.bulk_density {
            let need = |n: &str| {
                param(n).ok_or_else(|| {
                    anyhow!(
                        "{}: [bulk_density] needs parameter `{n}`, which is neither a surrogate input nor a nuisance parameter",
                        obs.path.display()
                    )
                })
            };
            names.push(BULK_DENSITY.to_string());
            Some(BulkSource::Formula {
                grain_density: need(&bd.grain_density_parameter)?,
                porosity: need(&bd.porosity_parameter)?,
                boulder_fraction: need(&bd.boulder_fraction_parameter)?,
                boulder_porosity: *bd.boulder_porosity.get_ref(),
            })
        } else {
            None
        };
        let volume_name = obs
            .bulk_density
            .as_ref()
            .map_or("volume_m3", |b| b.volume_parameter.as_str());
        let volume = match (bulk, param(volume_name)) {
            (Some(_), Some(v)) => {
                names.push(MASS.to_string());
                Some(v)
            }
            _ => None,
        };
        let momentum = match (&obs.impact, outputs.iter().position(|o| o == BETA), volume) {
            (Some(imp), Some(b), Some(_)) => {
                names.push(DELTA_V.to_string());
                Some((
                    MomentumBalance {
                        spacecraft_mass_kg: *imp.spacecraft_mass_kg.get_ref(),
                        u_along_track_m_s: imp.u_along_track_m_s,
                        ejecta_geometry_k_m_s: imp.ejecta_geometry_k_m_s,
                    },
                    b,
                ))
            }
            _ => None,
        };
        Ok(SurrogateForward {
            gp: GpForward(surrogate),
            n_inputs,
            n_params: param_names.len(),
            names,
            bulk,
            volume,
            momentum,
            has_impact: obs.impact.is_some(),
        })
    }

    /// The wrapped surrogate.
    pub fn surrogate(&self) -> &Surrogate {
        &self.gp.0
    }

    /// Why `quantity` is unavailable, for an error message, or `None` if it is available.
    pub fn explain_missing(&self, quantity: &str) -> Option<String> {
        if self.names.iter().any(|n| n == quantity) {
            return None;
        }
        let has = |q: &str| self.names.iter().any(|n| n == q);
        let hint = match quantity {
            BULK_DENSITY => {
                " (needs a [bulk_density] table, or a surrogate output of that name)".to_string()
            }
            MASS if !has(BULK_DENSITY) => {
                " (needs the bulk density: a [bulk_density] table or a surrogate output)"
                    .to_string()
            }
            MASS => " (needs a volume parameter, e.g. [nuisance.volume_m3])".to_string(),
            DELTA_V => {
                let mut missing = Vec::new();
                if !self.has_impact {
                    missing.push("an [impact] table");
                }
                if !has(BETA) {
                    missing.push("a `beta` surrogate output");
                }
                if !has(MASS) {
                    missing.push("the target mass (bulk density and a volume parameter)");
                }
                format!(" (missing: {})", missing.join(", "))
            }
            _ => String::new(),
        };
        Some(format!(
            "unknown quantity `{quantity}`{hint}; available: {}",
            self.names.join(", ")
        ))
    }
}

impl ForwardModel for SurrogateForward {
    fn quantity_names(&self) -> Vec<String> {
        self.names.clone()
    }

    fn predict(&self, params: &[f64], out: &mut [Predicted]) -> Result<(), ForwardError> {
        if params.len() != self.n_params {
            return Err(ForwardError::InputLength {
                expected: self.n_params,
                got: params.len(),
            });
        }
        if out.len() != self.names.len() {
            return Err(ForwardError::OutputLength {
                expected: self.names.len(),
                got: out.len(),
            });
        }
        let n_out = self.gp.0.output_names().len();
        self.gp.fill(&params[..self.n_inputs], &mut out[..n_out])?;
        let mut k = n_out;
        let bulk = match self.bulk {
            Some(BulkSource::Output(i)) => Some(out[i]),
            Some(BulkSource::Formula {
                grain_density,
                porosity,
                boulder_fraction,
                boulder_porosity,
            }) => {
                let rho = bulk_density_kgm3(
                    params[grain_density],
                    boulder_porosity,
                    params[boulder_fraction],
                    params[porosity],
                );
                out[k] = Predicted {
                    mean: rho,
                    variance: 0.0,
                };
                k += 1;
                Some(out[k - 1])
            }
            None => None,
        };
        if let (Some(rho), Some(v)) = (bulk, self.volume) {
            let volume = params[v];
            let mass = Predicted {
                mean: rho.mean * volume,
                variance: rho.variance * volume * volume,
            };
            out[k] = mass;
            k += 1;
            if let Some((mb, b)) = &self.momentum {
                let beta = out[*b];
                let (dv, var) =
                    mb.delta_v_along_track(beta.mean, beta.variance, mass.mean, mass.variance);
                out[k] = Predicted {
                    mean: dv,
                    variance: var,
                };
            }
        }
        Ok(())
    }
}
