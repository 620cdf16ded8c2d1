//! Temporal smoothing of the per-frame measures: the seed's weighted moving average (§3.2), a One
//! Euro filter (Casiez, Roussel, Vogel, CHI 2012; `docs/faces.md` §4), or none.

use std::f64::consts::PI;

use super::features::{Features, FEATURE_COUNT};

/// The longest moving-average window accepted.
pub const MAX_WINDOW: usize = 64;

/// Which smoothing to apply, and its parameters.
/// # Example
/// ```
/// use yanimoji::mapper::OneEuroParams;
/// let seed_default = yanimoji::Smoothing::Average { weights: vec![1.0, 1.0, 1.0] };
/// let one_euro = yanimoji::Smoothing::OneEuro(OneEuroParams::default());
/// assert_ne!(seed_default, one_euro);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub enum Smoothing {
    /// No smoothing (single frames, or when the caller smooths).
    None,
    /// Seed §3.2 eq. 2: `smooth(x_i) = Σ_j p_j x_{i−j}`, `Σ p = 1`. `weights[0]` is the newest
    /// frame's; they are normalised to sum to 1.
    Average {
        /// Non-negative weights, newest first.
        weights: Vec<f32>,
    },
    /// One Euro filter on every measure.
    OneEuro(OneEuroParams),
}

impl Smoothing {
    /// The moving average over `window` frames with equal weights.
    #[must_use]
    pub fn uniform(window: usize) -> Self {
        Self::Average { weights: vec![1.0; window] }
    }
}

/// One Euro parameters (`docs/faces.md` §4). Speeds are in measure units per second; the measures are
/// ratios of order 0.1–1, so `beta` is in Hz per (ratio per second).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OneEuroParams {
    /// Cutoff frequency at rest, Hz: lower removes more jitter.
    pub min_cutoff_hz: f64,
    /// How fast the cutoff rises with speed: higher lags less.
    pub beta: f64,
    /// Cutoff of the speed estimate, Hz (1 Hz in the paper).
    pub d_cutoff_hz: f64,
}

impl Default for OneEuroParams {
    fn default() -> Self {
        Self { min_cutoff_hz: 1.0, beta: 5.0, d_cutoff_hz: 1.0 }
    }
}

/// Why a smoothing configuration is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SmoothingError {
    /// The window is empty or longer than [`MAX_WINDOW`].
    #[error("moving-average window of {0} frames (expected 1 to {MAX_WINDOW})")]
    Window(usize),
    /// A weight is negative or not finite, or they sum to 0.
    #[error("moving-average weights must be finite, non-negative and not all zero: {0:?}")]
    Weights(Vec<f32>),
    /// A One Euro parameter is not positive and finite (beta may be 0).
    #[error("One Euro parameters must be finite, cutoffs > 0 and beta ≥ 0: {0:?}")]
    OneEuro(OneEuroParams),
}

/// The weighted moving average of eq. 2 over whole [`Features`], in a ring allocated once.
#[derive(Clone, Debug)]
pub struct MovingAverage {
    weights: Vec<f32>,
    ring: Vec<Features>,
    newest: usize,
    filled: usize,
}

impl MovingAverage {
    /// Checks and normalises the weights (`weights[0]` for the newest frame).
    ///
    /// # Errors
    /// An empty or too long window, or weights that are negative, non-finite or all zero.
    pub fn new(weights: &[f32]) -> Result<Self, SmoothingError> {
        if weights.is_empty() || weights.len() > MAX_WINDOW {
            return Err(SmoothingError::Window(weights.len()));
        }
        let sum: f32 = weights.iter().sum();
        if weights.iter().any(|w| !w.is_finite() || *w < 0.0) || sum <= 0.0 || !sum.is_finite() {
            return Err(SmoothingError::Weights(weights.to_vec()));
        }
        Ok(Self {
            weights: weights.iter().map(|w| w / sum).collect(),
            ring: vec![Features::ZERO; weights.len()],
            newest: 0,
            filled: 0,
        })
    }

    /// The normalised weights, newest first; they sum to 1 (§3.2).
    #[must_use]
    pub fn weights(&self) -> &[f32] {
        &self.weights
    }

    /// Pushes `x` and returns the weighted average of the window. Until the window has filled, the
    /// weights of the frames seen so far are renormalised to sum to 1.
    ///
    /// Eq. 2 literally sums `x_{i−1} … x_{i−m}`, i.e. it would lag one frame behind; we read it as
    /// the m newest frames including the current one (a constant stays fixed either way).
    pub fn push(&mut self, x: &Features) -> Features {
        let m = self.ring.len();
        self.newest = (self.newest + 1) % m;
        self.ring[self.newest] = *x;
        self.filled = (self.filled + 1).min(m);
        let mut out = Features::ZERO;
        let mut total = 0.0;
        for age in 0..self.filled {
            let w = self.weights[age];
            let sample = &self.ring[(self.newest + m - age) % m];
            for (o, s) in out.0.iter_mut().zip(sample.0) {
                *o += w * s;
            }
            total += w;
        }
        if total > 0.0 && total != 1.0 {
            for o in &mut out.0 {
                *o /= total;
            }
        } else if total == 0.0 {
            // Only zero weights for the frames seen so far (e.g. [0, 1] at the first frame).
            out = *x;
        }
        out
    }

    /// Forgets the history.
    pub fn reset(&mut self) {
        self.filled = 0;
    }
}

/// A One Euro filter for one scalar signal (`docs/faces.md` §4).
#[derive(Clone, Copy, Debug)]
pub struct OneEuro {
    params: OneEuroParams,
    previous: Option<(f64, f64, f64)>,
}

impl OneEuro {
    /// A filter with no history.
    ///
    /// # Errors
    /// A cutoff that is not positive and finite, or a negative or non-finite beta.
    pub fn new(params: OneEuroParams) -> Result<Self, SmoothingError> {
        let ok = params.min_cutoff_hz > 0.0
            && params.d_cutoff_hz > 0.0
            && params.beta >= 0.0
            && params.min_cutoff_hz.is_finite()
            && params.d_cutoff_hz.is_finite()
            && params.beta.is_finite();
        if !ok {
            return Err(SmoothingError::OneEuro(params));
        }
        Ok(Self { params, previous: None })
    }

    /// `alpha(fc) = 1 / (1 + tau/Te)`, `tau = 1/(2π fc)`.
    fn alpha(cutoff_hz: f64, dt_s: f64) -> f64 {
        let tau = 1.0 / (2.0 * PI * cutoff_hz);
        1.0 / (1.0 + tau / dt_s)
    }

    /// Filters sample `x` taken at time `t_s` (seconds). A time that does not advance returns the
    /// previous output unchanged.
    pub fn filter(&mut self, t_s: f64, x: f64) -> f64 {
        let Some((t_prev, x_prev, dx_prev)) = self.previous else {
            self.previous = Some((t_s, x, 0.0));
            return x;
        };
        let dt = t_s - t_prev;
        if dt.is_nan() || dt <= 0.0 {
            return x_prev;
        }
        let dx = (x - x_prev) / dt;
        let edx = dx_prev + Self::alpha(self.params.d_cutoff_hz, dt) * (dx - dx_prev);
        let cutoff = self.params.min_cutoff_hz + self.params.beta * edx.abs();
        let out = x_prev + Self::alpha(cutoff, dt) * (x - x_prev);
        self.previous = Some((t_s, out, edx));
        out
    }

    /// Forgets the history.
    pub fn reset(&mut self) {
        self.previous = None;
    }
}

/// One Euro filters for every measure sharing one clock, so the per-frame terms (`1/dt`, the speed
/// filter's alpha) are computed once per frame, not once per measure: the same arithmetic as
/// [`OneEuro`] with one division per measure.
#[derive(Clone, Debug)]
pub struct OneEuroBank {
    params: OneEuroParams,
    t_prev: Option<f64>,
    x_prev: [f64; FEATURE_COUNT],
    dx_prev: [f64; FEATURE_COUNT],
}

impl OneEuroBank {
    /// A bank with no history.
    ///
    /// # Errors
    /// As [`OneEuro::new`].
    pub fn new(params: OneEuroParams) -> Result<Self, SmoothingError> {
        OneEuro::new(params)?;
        Ok(Self { params, t_prev: None, x_prev: [0.0; FEATURE_COUNT], dx_prev: [0.0; FEATURE_COUNT] })
    }

    /// Filters every measure of `features`, taken at `t_s`, in place.
    pub fn apply(&mut self, t_s: f64, features: &mut Features) {
        let Some(t_prev) = self.t_prev else {
            self.t_prev = Some(t_s);
            for (p, x) in self.x_prev.iter_mut().zip(features.0) {
                *p = f64::from(x);
            }
            self.dx_prev = [0.0; FEATURE_COUNT];
            return;
        };
        let dt = t_s - t_prev;
        if dt.is_nan() || dt <= 0.0 {
            for (x, p) in features.0.iter_mut().zip(self.x_prev) {
                *x = p as f32;
            }
            return;
        }
        self.t_prev = Some(t_s);
        let inv_dt = 1.0 / dt;
        let alpha_d = OneEuro::alpha(self.params.d_cutoff_hz, dt);
        let two_pi_dt = 2.0 * PI * dt;
        for ((x, x_prev), dx_prev) in features.0.iter_mut().zip(&mut self.x_prev).zip(&mut self.dx_prev) {
            let value = f64::from(*x);
            let dx = (value - *x_prev) * inv_dt;
            let edx = *dx_prev + alpha_d * (dx - *dx_prev);
            // alpha(fc) = 1 / (1 + tau/Te) = k / (k + 1) with k = 2π·fc·Te.
            let k = two_pi_dt * (self.params.min_cutoff_hz + self.params.beta * edx.abs());
            let out = *x_prev + k / (k + 1.0) * (value - *x_prev);
            (*x_prev, *dx_prev) = (out, edx);
            *x = out as f32;
        }
    }

    /// Forgets the history.
    pub fn reset(&mut self) {
        self.t_prev = None;
    }
}

/// The running state of a [`Smoothing`] over whole [`Features`].
#[derive(Clone, Debug)]
pub enum Smoother {
    /// Pass-through.
    None,
    /// Seed §3.2.
    Average(MovingAverage),
    /// One Euro on every measure.
    OneEuro(Box<OneEuroBank>),
}

impl Smoother {
    /// The state for `smoothing`, allocated once.
    ///
    /// # Errors
    /// See [`SmoothingError`].
    pub fn new(smoothing: &Smoothing) -> Result<Self, SmoothingError> {
        Ok(match smoothing {
            Smoothing::None => Self::None,
            Smoothing::Average { weights } => Self::Average(MovingAverage::new(weights)?),
            Smoothing::OneEuro(params) => Self::OneEuro(Box::new(OneEuroBank::new(*params)?)),
        })
    }

    /// Smooths `features` measured at `t_s` in place.
    pub fn apply(&mut self, t_s: f64, features: &mut Features) {
        match self {
            Self::None => {}
            Self::Average(average) => *features = average.push(features),
            Self::OneEuro(bank) => bank.apply(t_s, features),
        }
    }

    /// Forgets the history.
    pub fn reset(&mut self) {
        match self {
            Self::None => {}
            Self::Average(average) => average.reset(),
            Self::OneEuro(bank) => bank.reset(),
        }
    }
}
