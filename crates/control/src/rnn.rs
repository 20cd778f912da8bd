//! The diagonal recurrent neural network of one joint (the paper's eqs. (30)–(32)) and its
//! learning rule: dynamic backpropagation on `E = ½·ε²` (eqs. (33)–(36)) with the learning
//! rates of Theorem 1 and eqs. (44)–(45), corrected (`docs/control.md`).
//!
//! Fixed capacity ([`MAX_HIDDEN`] units): `forward` and `learn` never allocate.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Most hidden units a network may have.
pub const MAX_HIDDEN: usize = 32;
/// Inputs: position, velocity, acceleration of the joint.
pub const INPUTS: usize = 3;

/// The weights of a network, for saving and restoring (not used on the real-time path).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Weights {
    /// `w¹_mj`: input `m` to hidden unit `j`, one row of 3 per unit.
    pub w1: Vec<[f64; INPUTS]>,
    /// `w²_j`: self-feedback of hidden unit `j`.
    pub w2: Vec<f64>,
    /// `w³_j`: hidden unit `j` to the output.
    pub w3: Vec<f64>,
}

/// Why weights could not be loaded.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WeightsError {
    /// The saved network has another number of hidden units.
    #[error("saved weights have {got} hidden units, the network has {want}")]
    Size {
        /// Units in the file.
        got: usize,
        /// Units configured.
        want: usize,
    },
    /// A weight is NaN or infinite.
    #[error("saved weights contain a non-finite value")]
    NonFinite,
    /// A weight is beyond [`MAX_ABS_WEIGHT`]: the network diverged (or learned from a faulty
    /// sensor); such weights are neither saved nor loaded.
    #[error(
        "a weight is {value:e}, beyond the bound of ±{MAX_ABS_WEIGHT:e}: the network diverged"
    )]
    OutOfBound {
        /// The offending weight.
        value: f64,
    },
}

/// The largest magnitude of any saved or loaded weight. The paper's networks settle at weights
/// of order 1–100 (output weights in N·m); beyond 1e6 a network has diverged.
pub const MAX_ABS_WEIGHT: f64 = 1.0e6;

impl Weights {
    /// Finite and within [`MAX_ABS_WEIGHT`].
    pub fn check(&self) -> Result<(), WeightsError> {
        for &x in self.w1.iter().flatten().chain(&self.w2).chain(&self.w3) {
            if !x.is_finite() {
                return Err(WeightsError::NonFinite);
            }
            if x.abs() > MAX_ABS_WEIGHT {
                return Err(WeightsError::OutOfBound { value: x });
            }
        }
        Ok(())
    }
}

/// Learning-rate settings of Theorem 1 and eqs. (44)–(45).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LearningRates {
    /// Fraction of each bound actually used, in (0, 1).
    pub fraction: f64,
    /// Cap on `α1`, `α2` (their bounds are infinite while the output weights are zero).
    pub cap: f64,
    /// No learning at all.
    pub frozen: bool,
}

/// A diagonal RNN: `h` sigmoid hidden units, each with one self-feedback weight.
#[derive(Debug, Clone)]
pub struct DiagonalRnn {
    h: usize,
    w1: [[f64; INPUTS]; MAX_HIDDEN],
    w2: [f64; MAX_HIDDEN],
    w3: [f64; MAX_HIDDEN],
    /// `H_j(k)` (after `forward`), `H_j(k−1)` before it.
    hidden: [f64; MAX_HIDDEN],
    /// `δ_j(k) = ∂H_j(k)/∂w²_j`.
    delta: [f64; MAX_HIDDEN],
    /// `β_mj(k) = ∂H_j(k)/∂w¹_mj`.
    beta: [[f64; INPUTS]; MAX_HIDDEN],
    /// Inputs of the last `forward`.
    x: [f64; INPUTS],
    out: f64,
    /// `[1/(h+3), 1/h, 2/h]`, the constant factors of [`Self::rate_bounds`].
    bound_constants: [f64; 3],
}

fn sigmoid(v: f64) -> f64 {
    1.0 / (1.0 + (-v).exp())
}

impl DiagonalRnn {
    /// A network of `h` units (1 to [`MAX_HIDDEN`], clamped) with `w¹` uniform in
    /// `±init_scale`, `w²` uniform in `±0.5` (so `|w²| < 1`, Theorem 1's condition) and
    /// `w³ = 0`: the network starts silent and the law starts as its PD part.
    pub fn new(h: usize, seed: u64, init_scale: f64) -> Self {
        let h = h.clamp(1, MAX_HIDDEN);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut n = DiagonalRnn {
            h,
            w1: [[0.0; INPUTS]; MAX_HIDDEN],
            w2: [0.0; MAX_HIDDEN],
            w3: [0.0; MAX_HIDDEN],
            hidden: [0.0; MAX_HIDDEN],
            delta: [0.0; MAX_HIDDEN],
            beta: [[0.0; INPUTS]; MAX_HIDDEN],
            x: [0.0; INPUTS],
            out: 0.0,
            bound_constants: {
                let h = h as f64;
                [1.0 / (h + 3.0), 1.0 / h, 2.0 / h]
            },
        };
        for j in 0..h {
            for m in 0..INPUTS {
                n.w1[j][m] = rng.gen_range(-init_scale..=init_scale);
            }
            n.w2[j] = rng.gen_range(-0.5..=0.5);
        }
        n.reset_state();
        n
    }

    /// Hidden units.
    pub fn hidden_units(&self) -> usize {
        self.h
    }

    /// Forget the recurrent state and the sensitivities (weights are kept): `H(−1) = σ(0)`,
    /// `δ = β = 0`.
    pub fn reset_state(&mut self) {
        self.hidden = [0.0; MAX_HIDDEN];
        for j in 0..self.h {
            self.hidden[j] = 0.5;
        }
        self.delta = [0.0; MAX_HIDDEN];
        self.beta = [[0.0; INPUTS]; MAX_HIDDEN];
        self.x = [0.0; INPUTS];
        self.out = 0.0;
    }

    /// One step of eqs. (30)–(32) and of the sensitivity recursions: returns `O(k)`.
    #[inline]
    pub fn forward(&mut self, x: [f64; INPUTS]) -> f64 {
        let mut out = 0.0;
        for j in 0..self.h {
            let h_prev = self.hidden[j];
            let w2 = self.w2[j];
            // eq. (31)
            let mut net = w2 * h_prev;
            for m in 0..INPUTS {
                net += self.w1[j][m] * x[m];
            }
            let hj = sigmoid(net);
            let dsig = hj * (1.0 - hj);
            // dynamic backpropagation: exact for fixed weights
            self.delta[j] = dsig * (h_prev + w2 * self.delta[j]);
            for m in 0..INPUTS {
                self.beta[j][m] = dsig * (x[m] + w2 * self.beta[j][m]);
            }
            self.hidden[j] = hj;
            out += self.w3[j] * hj; // eq. (32)
        }
        self.x = x;
        self.out = out;
        out
    }

    /// `O(k)` of the last `forward`.
    pub fn output(&self) -> f64 {
        self.out
    }

    /// `∂O(k)/∂w³_j = H_j(k)` (eq. (43)).
    pub fn grad_w3(&self, j: usize) -> f64 {
        self.hidden[j]
    }

    /// `∂O(k)/∂w²_j = w³_j·δ_j(k)` (eq. (34) with `w³` where the print has `w²`).
    pub fn grad_w2(&self, j: usize) -> f64 {
        self.w3[j] * self.delta[j]
    }

    /// `∂O(k)/∂w¹_mj = w³_j·β_mj(k)` (eq. (35)).
    pub fn grad_w1(&self, j: usize, m: usize) -> f64 {
        self.w3[j] * self.beta[j][m]
    }

    /// Upper bounds `[α1, α2, α3]` on the learning rates at this step: Theorem 1's `2/h` for
    /// the output layer, and eqs. (44)–(45) with the output weights where the print has `w²`,
    /// `w¹` (the chain rule runs through `w³`): `(1/h)/w³max²`, `(1/(h+3))/(w³max·x_max)²`.
    /// The latter two are infinite while `w³ = 0`.
    pub fn rate_bounds(&self) -> [f64; 3] {
        let w3max = self.w3[..self.h].iter().fold(0.0f64, |a, w| a.max(w.abs()));
        let xmax = self.x.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        // `1/h / w3max²` evaluates `1/h` first: the constant is the same bits, and the step's
        // critical path keeps one division per bound instead of two (issue 10)
        let [inv_h3, inv_h, b3] = self.bound_constants;
        let b2 = inv_h / (w3max * w3max);
        let b1 = inv_h3 / (w3max * xmax).powi(2);
        [b1, b2, b3]
    }

    /// The rates actually used: the configured fraction of each bound, `α1`, `α2` capped.
    pub fn rates(&self, cfg: &LearningRates) -> [f64; 3] {
        if cfg.frozen {
            return [0.0; 3];
        }
        let [b1, b2, b3] = self.rate_bounds();
        [
            (cfg.fraction * b1).min(cfg.cap),
            (cfg.fraction * b2).min(cfg.cap),
            cfg.fraction * b3,
        ]
    }

    /// One gradient step on `E = ½·ε²` (eq. (36)): `w ← w + α·ε·∂O/∂w` (feedback-error
    /// learning: `ε` is the torque the servo loop still has to supply). Returns the rates used.
    /// A non-finite `ε` is ignored.
    #[inline]
    pub fn learn(&mut self, eps: f64, cfg: &LearningRates) -> [f64; 3] {
        let alpha = self.rates(cfg);
        if !eps.is_finite() || cfg.frozen {
            return alpha;
        }
        for j in 0..self.h {
            // all gradients at the current weights, then the update
            let g3 = self.grad_w3(j);
            let g2 = self.grad_w2(j);
            let mut g1 = [0.0; INPUTS];
            for (m, g) in g1.iter_mut().enumerate() {
                *g = self.grad_w1(j, m);
            }
            self.w3[j] += alpha[2] * eps * g3;
            // keep the recurrence contracting (Theorem 1's |w²| < 1)
            self.w2[j] = (self.w2[j] + alpha[1] * eps * g2).clamp(-0.99, 0.99);
            for m in 0..INPUTS {
                self.w1[j][m] += alpha[0] * eps * g1[m];
            }
        }
        alpha
    }

    /// A copy of the weights (allocates: not for the real-time path).
    pub fn weights(&self) -> Weights {
        Weights {
            w1: self.w1[..self.h].to_vec(),
            w2: self.w2[..self.h].to_vec(),
            w3: self.w3[..self.h].to_vec(),
        }
    }

    /// Every weight in the order of [`Weights`] (`w1` row by row, `w2`, `w3`), without
    /// allocating: for a checkpoint taken from the real-time loop.
    #[inline]
    pub fn for_each_weight(&self, mut f: impl FnMut(f64)) {
        for row in &self.w1[..self.h] {
            row.iter().for_each(|x| f(*x));
        }
        self.w2[..self.h].iter().for_each(|x| f(*x));
        self.w3[..self.h].iter().for_each(|x| f(*x));
    }

    /// Restore saved weights (the recurrent state is reset).
    pub fn set_weights(&mut self, w: &Weights) -> Result<(), WeightsError> {
        for got in [w.w1.len(), w.w2.len(), w.w3.len()] {
            if got != self.h {
                return Err(WeightsError::Size { got, want: self.h });
            }
        }
        w.check()?;
        self.w1[..self.h].copy_from_slice(&w.w1);
        self.w2[..self.h].copy_from_slice(&w.w2);
        self.w3[..self.h].copy_from_slice(&w.w3);
        self.reset_state();
        Ok(())
    }

    /// Mutable access to one weight, for finite-difference tests: `layer` 1, 2 or 3.
    pub fn weight_mut(&mut self, layer: u8, j: usize, m: usize) -> &mut f64 {
        match layer {
            1 => &mut self.w1[j][m],
            2 => &mut self.w2[j],
            _ => &mut self.w3[j],
        }
    }
}
