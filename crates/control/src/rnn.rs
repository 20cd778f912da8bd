//! The diagonal recurrent neural network of one joint (the paper's eqs. (30)–(32)) and its
//! learning rule: dynamic backpropagation on `E = ½·ε²` (eqs. (33)–(36)) with the learning
//! rates of Theorem 1 and eqs. (44)–(45), corrected (`docs/control.md`).
//!
//! Fixed capacity ([`MAX_HIDDEN`] units): `forward` and `learn` never allocate. The per-unit
//! arithmetic runs [`LANES`] units at a time on the widest [`Kernel`] the CPU has; every kernel
//! gives the same bits, so results do not depend on the machine (`docs/performance.md`).

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

pub use flexhil_core::task::MAX_HIDDEN;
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

/// The bounds the learning keeps the weights within (`docs/control.md`, "Keeping the learning
/// bounded"), in the network's own units (its inputs as scaled, its output in N·m): after
/// each step the weights are scaled back onto them. [`Robustness::OFF`] is the paper's rule.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Robustness {
    /// Bound on the network's incremental gain from each input,
    /// `Σ_j |w³_j|·|w¹_mj|/(4 − |w²_j|)` (output per unit of input): `w¹`'s row `m` is
    /// scaled back onto it.
    pub max_gain: [f64; INPUTS],
    /// Bound on `Σ_j |w³_j|`, hence on `|O|`, N·m: `w³` is scaled back onto it.
    pub max_output_n_m: f64,
}

impl Robustness {
    /// The paper's rule: no bounds.
    pub const OFF: Robustness = Robustness {
        max_gain: [f64::INFINITY; INPUTS],
        max_output_n_m: f64::INFINITY,
    };
}

impl Default for Robustness {
    fn default() -> Self {
        Robustness::OFF
    }
}

/// Which instructions run the networks' per-unit arithmetic. Every kernel does the same IEEE
/// operations on every unit in the same order (no fused multiply-add, no reassociation), so
/// they give the same bits: the choice is speed only, and results do not depend on the machine.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kernel {
    /// The target's baseline instructions (SSE2 on x86-64).
    Portable,
    /// 256-bit AVX2 lanes (x86-64 with AVX2, detected at run time).
    Avx2,
}

impl Kernel {
    /// The fastest kernel this CPU runs.
    pub fn detect() -> Kernel {
        if Kernel::Avx2.available() {
            Kernel::Avx2
        } else {
            Kernel::Portable
        }
    }

    /// Whether this CPU can run the kernel.
    pub fn available(self) -> bool {
        match self {
            Kernel::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => std::arch::is_x86_feature_detected!("avx2"),
            #[cfg(not(target_arch = "x86_64"))]
            Kernel::Avx2 => false,
        }
    }
}

/// Units are processed in groups of this many (one AVX2 register of `f64`); the arrays are
/// padded to a whole group with silent units (all weights zero, kept zero).
pub const LANES: usize = 4;

/// A diagonal RNN: `h` sigmoid hidden units, each with one self-feedback weight.
///
/// Stored unit-major per quantity (`w1[m][j]`, not `w1[j][m]`) so that one instruction
/// updates [`LANES`] units at once.
#[derive(Debug, Clone)]
pub struct DiagonalRnn {
    h: usize,
    kernel: Kernel,
    /// `w¹_mj`: input `m` to hidden unit `j`.
    w1: [[f64; MAX_HIDDEN]; INPUTS],
    /// `w²_j`: self-feedback of hidden unit `j`.
    w2: [f64; MAX_HIDDEN],
    /// `w³_j`: hidden unit `j` to the output.
    w3: [f64; MAX_HIDDEN],
    /// `H_j(k)` (after `forward`), `H_j(k−1)` before it.
    hidden: [f64; MAX_HIDDEN],
    /// `δ_j(k) = ∂H_j(k)/∂w²_j`.
    delta: [f64; MAX_HIDDEN],
    /// `β_mj(k) = ∂H_j(k)/∂w¹_mj`.
    beta: [[f64; MAX_HIDDEN]; INPUTS],
    /// `w³_j·H_j(k)`, summed in unit order into `O(k)`.
    terms: [f64; MAX_HIDDEN],
    /// Inputs of the last `forward`.
    x: [f64; INPUTS],
    out: f64,
    /// `[1/(h+3), 1/h, 2/h]`, the constant factors of [`Self::rate_bounds`].
    bound_constants: [f64; 3],
    /// The bounds of the weights.
    robust: Robustness,
    /// `|w³_j|/(4 − |w²_j|)` after the last update: each unit's share of [`Self::input_gains`]
    /// per unit of `|w¹_mj|`, computed in the update's lanes.
    gain_weight: [f64; MAX_HIDDEN],
    /// Per lane, the sums of [`Self::input_gains`] and `Σ|w³|` after the last update.
    gain_sums: [[f64; LANES]; INPUTS + 1],
}

#[inline(always)]
fn sigmoid(v: f64) -> f64 {
    1.0 / (1.0 + exp(-v))
}

/// `eˣ` within 1 ulp, branch-free so that a loop of it vectorises: fdlibm's `e_exp.c`
/// (Cody–Waite reduction `x = k·ln2 + r`, `|r| ≤ ln2/2`, and its degree-5 rational
/// approximation), with `k` rounded by the 1.5·2⁵² shift and `2ᵏ` built from its bits.
/// `x` is clamped to ±708 (`e⁷⁰⁸` is finite, `e⁻⁷⁰⁸` normal): a sigmoid is 0 or 1 to double
/// precision far inside that. NaN stays NaN.
///
/// ```
/// use flexhil_control::rnn::exp;
///
/// for x in [-30.0, -1.0, 0.0, 1e-3, 0.5, 1.0, 20.0] {
///     let (ours, std) = (exp(x), f64::exp(x));
///     assert!((ours - std).abs() <= f64::EPSILON * std, "e^{x}: {ours} vs {std}");
/// }
/// assert_eq!(exp(0.0), 1.0);
/// assert!(exp(1e6).is_finite() && exp(f64::NAN).is_nan());
/// ```
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    // fdlibm's constants, by their bits: ln 2 split so that k·LN2_HI is exact
    const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76);
    const INV_LN2: f64 = std::f64::consts::LOG2_E;
    const P1: f64 = f64::from_bits(0x3fc5_5555_5555_553e);
    const P2: f64 = f64::from_bits(0xbf66_c16c_16be_bd93);
    const P3: f64 = f64::from_bits(0x3f11_566a_af25_de2c);
    const P4: f64 = f64::from_bits(0xbebb_bd41_c5d2_6bf1);
    const P5: f64 = f64::from_bits(0x3e66_3769_72be_a4d0);
    // adding 1.5·2⁵² leaves the integer nearest to its addend in the low bits
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    let x = x.clamp(-708.0, 708.0);
    let shifted = x * INV_LN2 + SHIFT;
    let k = shifted - SHIFT;
    let k_bits = shifted.to_bits().wrapping_sub(SHIFT.to_bits());
    let hi = x - k * LN2_HI;
    let lo = k * LN2_LO;
    let r = hi - lo;
    let rr = r * r;
    let c = r - rr * (P1 + rr * (P2 + rr * (P3 + rr * (P4 + rr * P5))));
    let y = 1.0 - ((lo - (r * c) / (2.0 - c)) - hi);
    // 2ᵏ, k in [−1022, 1022]: the biased exponent k + 1023 is in [1, 2045]
    y * f64::from_bits(k_bits.wrapping_add(1023) << 52)
}

impl DiagonalRnn {
    /// A network of `h` units (1 to [`MAX_HIDDEN`], clamped) with `w¹` uniform in
    /// `±init_scale`, `w²` uniform in `±0.5` (so `|w²| < 1`, Theorem 1's condition) and
    /// `w³ = 0`: the network starts silent and the law starts as its PD part. It runs on
    /// [`Kernel::detect`]'s kernel.
    ///
    /// A silent network learns the feedback torque `ε` it is shown (feedback-error learning,
    /// eq. (36)): after one step its output moves toward `ε`, within Theorem 1's rates
    /// without overshooting it.
    ///
    /// ```
    /// use flexhil_control::rnn::{DiagonalRnn, LearningRates};
    ///
    /// let mut net = DiagonalRnn::new(8, 42, 0.5);
    /// let x = [0.4, 0.2, -0.1]; // the joint's position, velocity, acceleration (scaled)
    /// assert_eq!(net.forward(x), 0.0, "w³ = 0: the network starts silent");
    /// let [a1, a2, a3] = net.rate_bounds();
    /// assert!(a1.is_infinite() && a2.is_infinite(), "eqs. (44)–(45) while w³ = 0");
    /// assert_eq!(a3, 2.0 / 8.0, "Theorem 1: 2/h");
    ///
    /// let rates = LearningRates { fraction: 0.5, cap: 1.0, frozen: false };
    /// let eps_n_m = 2.0;
    /// net.learn(eps_n_m, &rates);
    /// net.reset_state();
    /// let o = net.forward(x);
    /// assert!(o > 0.0 && o < eps_n_m, "toward ε, not past it: {o}");
    /// ```
    pub fn new(h: usize, seed: u64, init_scale: f64) -> Self {
        let h = h.clamp(1, MAX_HIDDEN);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut n = DiagonalRnn {
            h,
            kernel: Kernel::detect(),
            w1: [[0.0; MAX_HIDDEN]; INPUTS],
            w2: [0.0; MAX_HIDDEN],
            w3: [0.0; MAX_HIDDEN],
            hidden: [0.0; MAX_HIDDEN],
            delta: [0.0; MAX_HIDDEN],
            beta: [[0.0; MAX_HIDDEN]; INPUTS],
            terms: [0.0; MAX_HIDDEN],
            x: [0.0; INPUTS],
            out: 0.0,
            bound_constants: {
                let h = h as f64;
                [1.0 / (h + 3.0), 1.0 / h, 2.0 / h]
            },
            robust: Robustness::OFF,
            gain_weight: [0.0; MAX_HIDDEN],
            gain_sums: [[0.0; LANES]; INPUTS + 1],
        };
        // unit by unit, as the seeds have always been drawn
        for j in 0..h {
            for m in 0..INPUTS {
                n.w1[m][j] = rng.gen_range(-init_scale..=init_scale);
            }
            n.w2[j] = rng.gen_range(-0.5..=0.5);
        }
        n.reset_state();
        n
    }

    /// Keep the weights within `r` ([`Robustness::OFF`]: the paper's rule).
    pub fn set_robustness(&mut self, r: Robustness) {
        self.robust = r;
    }

    /// The bounds in use.
    pub fn robustness(&self) -> Robustness {
        self.robust
    }

    /// The network's bound on its incremental gain from each input,
    /// `Σ_j |w³_j|·|w¹_mj|/(4 − |w²_j|)`: a change `Δx_m` held for any time moves the output
    /// by at most this times `|Δx_m|` (σ' ≤ 1/4, and the recurrence amplifies by at most
    /// `1/(1 − |w²|/4)`).
    pub fn input_gains(&self) -> [f64; INPUTS] {
        let mut g = [0.0; INPUTS];
        for j in 0..self.h {
            let r = self.w3[j].abs() / (4.0 - self.w2[j].abs());
            for (m, gm) in g.iter_mut().enumerate() {
                *gm += r * self.w1[m][j].abs();
            }
        }
        g
    }

    /// Hidden units.
    pub fn hidden_units(&self) -> usize {
        self.h
    }

    /// `h` rounded up to a whole number of [`LANES`] (at most [`MAX_HIDDEN`]).
    #[inline(always)]
    fn padded(&self) -> usize {
        (self.h.div_ceil(LANES) * LANES).min(MAX_HIDDEN)
    }

    /// The kernel in use.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// Run on `kernel`; refused (`false`, nothing changed) if this CPU cannot run it.
    pub fn set_kernel(&mut self, kernel: Kernel) -> bool {
        let ok = kernel.available();
        if ok {
            self.kernel = kernel;
        }
        ok
    }

    /// Forget the recurrent state and the sensitivities (weights are kept): `H(−1) = σ(0)`,
    /// `δ = β = 0`.
    pub fn reset_state(&mut self) {
        self.hidden = [0.0; MAX_HIDDEN];
        for j in 0..self.h {
            self.hidden[j] = 0.5;
        }
        self.delta = [0.0; MAX_HIDDEN];
        self.beta = [[0.0; MAX_HIDDEN]; INPUTS];
        self.x = [0.0; INPUTS];
        self.out = 0.0;
    }

    /// One step of eqs. (30)–(32) and of the sensitivity recursions: returns `O(k)`.
    #[inline]
    pub fn forward(&mut self, x: [f64; INPUTS]) -> f64 {
        match self.kernel {
            // SAFETY: `kernel` is `Avx2` only if the CPU has AVX2 (`set_kernel`, `detect`)
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => unsafe { self.forward_avx2(x) },
            _ => self.forward_units(x),
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn forward_avx2(&mut self, x: [f64; INPUTS]) -> f64 {
        self.forward_units(x)
    }

    #[inline(always)]
    fn forward_units(&mut self, x: [f64; INPUTS]) -> f64 {
        let n = self.padded();
        for j in 0..n {
            let h_prev = self.hidden[j];
            let w2 = self.w2[j];
            // eq. (31)
            let net =
                w2 * h_prev + self.w1[0][j] * x[0] + self.w1[1][j] * x[1] + self.w1[2][j] * x[2];
            let hj = sigmoid(net);
            let dsig = hj * (1.0 - hj);
            // dynamic backpropagation: exact for fixed weights
            self.delta[j] = dsig * (h_prev + w2 * self.delta[j]);
            for m in 0..INPUTS {
                self.beta[m][j] = dsig * (x[m] + w2 * self.beta[m][j]);
            }
            self.hidden[j] = hj;
            self.terms[j] = self.w3[j] * hj;
        }
        // eq. (32), summed in unit order (the same bits on every kernel)
        let mut out = 0.0;
        for t in &self.terms[..self.h.min(MAX_HIDDEN)] {
            out += t;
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
        self.w3[j] * self.beta[m][j]
    }

    /// Upper bounds `[α1, α2, α3]` on the learning rates at this step: Theorem 1's `2/h` for
    /// the output layer, and eqs. (44)–(45) with the output weights where the print has `w²`,
    /// `w¹` (the chain rule runs through `w³`): `(1/h)/w³max²`, `(1/(h+3))/(w³max·x_max)²`.
    /// The latter two are infinite while `w³ = 0`.
    pub fn rate_bounds(&self) -> [f64; 3] {
        let w3max = self.w3[..self.h].iter().fold(0.0f64, |a, w| a.max(w.abs()));
        let xmax = self.x.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        // `1/h / w3max²` evaluates `1/h` first: the constant is the same bits, and the step's
        // critical path keeps one division per bound instead of two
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
        self.learn_scaled(eps, cfg, 1.0)
    }

    /// [`Self::learn`] with every rate multiplied by `scale` (in (0, 1]: the law's dynamic
    /// normalisation, `docs/control.md`). Returns the rates used.
    #[inline]
    pub fn learn_scaled(&mut self, eps: f64, cfg: &LearningRates, scale: f64) -> [f64; 3] {
        let [a1, a2, a3] = self.rates(cfg);
        let alpha = [a1 * scale, a2 * scale, a3 * scale];
        if !eps.is_finite() || cfg.frozen {
            return alpha;
        }
        let steps = [alpha[0] * eps, alpha[1] * eps, alpha[2] * eps];
        match self.kernel {
            // SAFETY: as in `forward`
            #[cfg(target_arch = "x86_64")]
            Kernel::Avx2 => unsafe { self.learn_avx2(steps) },
            _ => self.learn_units(steps),
        }
        self.project();
        alpha
    }

    /// Scale `w¹`'s rows and `w³` back onto the bounds of [`Robustness`] (nothing changes
    /// while the weights are inside them).
    #[inline]
    fn project(&mut self) {
        let r = self.robust;
        if r == Robustness::OFF {
            return;
        }
        // Self::input_gains from the update's lanes (`gain_sums`: per input and lane, the
        // lanes added in a fixed order so that every kernel gives the same bits)
        let mut g = [0.0; INPUTS];
        for (m, gm) in g.iter_mut().enumerate() {
            let l = &self.gain_sums[m];
            *gm = ((l[0] + l[1]) + l[2]) + l[3];
        }
        for (m, &gm) in g.iter().enumerate() {
            if gm > r.max_gain[m] {
                let k = r.max_gain[m] / gm;
                for w in &mut self.w1[m][..self.h] {
                    *w *= k;
                }
            }
        }
        let l = &self.gain_sums[INPUTS];
        let s = ((l[0] + l[1]) + l[2]) + l[3];
        if s > r.max_output_n_m {
            let k = r.max_output_n_m / s;
            for w in &mut self.w3[..self.h] {
                *w *= k;
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn learn_avx2(&mut self, steps: [f64; 3]) {
        self.learn_units(steps)
    }

    /// `steps[l] = α_l·ε`.
    #[inline(always)]
    fn learn_units(&mut self, [s1, s2, s3]: [f64; 3]) {
        let n = self.padded();
        for j in 0..n {
            // all gradients at the current weights (eqs. (34), (35), (43)), then the update
            let w3 = self.w3[j];
            let g2 = w3 * self.delta[j];
            self.w3[j] = w3 + s3 * self.hidden[j];
            // keep the recurrence contracting (Theorem 1's |w²| < 1)
            let w2 = (self.w2[j] + s2 * g2).clamp(-0.99, 0.99);
            self.w2[j] = w2;
            for m in 0..INPUTS {
                self.w1[m][j] += s1 * (w3 * self.beta[m][j]);
            }
            self.gain_weight[j] = self.w3[j].abs() / (4.0 - w2.abs());
        }
        // per lane: Σ_j |w³_j|/(4 − |w²_j|)·|w¹_mj| for each input m, and Σ_j |w³_j| (the
        // padding units add zeros)
        let mut sums = [[0.0; LANES]; INPUTS + 1];
        for c in (0..n).step_by(LANES) {
            for lane in 0..LANES {
                let j = c + lane;
                for m in 0..INPUTS {
                    sums[m][lane] += self.gain_weight[j] * self.w1[m][j].abs();
                }
                sums[INPUTS][lane] += self.w3[j].abs();
            }
        }
        self.gain_sums = sums;
        // the padding units stay silent
        for j in self.h..n {
            self.w3[j] = 0.0;
            self.w2[j] = 0.0;
            for m in 0..INPUTS {
                self.w1[m][j] = 0.0;
            }
        }
    }

    /// A copy of the weights (allocates: not for the real-time path).
    pub fn weights(&self) -> Weights {
        Weights {
            w1: (0..self.h)
                .map(|j| [self.w1[0][j], self.w1[1][j], self.w1[2][j]])
                .collect(),
            w2: self.w2[..self.h].to_vec(),
            w3: self.w3[..self.h].to_vec(),
        }
    }

    /// Every weight in the order of [`Weights`] (`w1` row by row, `w2`, `w3`), without
    /// allocating: for a checkpoint taken from the real-time loop.
    #[inline]
    pub fn for_each_weight(&self, mut f: impl FnMut(f64)) {
        for j in 0..self.h {
            (0..INPUTS).for_each(|m| f(self.w1[m][j]));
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
        for (j, row) in w.w1.iter().enumerate() {
            for m in 0..INPUTS {
                self.w1[m][j] = row[m];
            }
        }
        self.w2[..self.h].copy_from_slice(&w.w2);
        self.w3[..self.h].copy_from_slice(&w.w3);
        self.reset_state();
        Ok(())
    }

    /// Mutable access to one weight, for finite-difference tests: `layer` 1, 2 or 3.
    pub fn weight_mut(&mut self, layer: u8, j: usize, m: usize) -> &mut f64 {
        match layer {
            1 => &mut self.w1[m][j],
            2 => &mut self.w2[j],
            _ => &mut self.w3[j],
        }
    }
}
