//! How the solver weighs data against its priors, and how hard it iterates.

/// How the solver weighs data against its priors.
/// # Example
/// ```
/// // Points from a detector: more of the detector profile's error modes, a lighter jaw line, and
/// // the lead-in as the reference pose.
/// let (detected, anchors) = (yanimoji::SolveSettings::detected(), yanimoji::SolveSettings::default());
/// assert!(detected.error_modes > anchors.error_modes);
/// assert!(detected.jaw_outline_weight < anchors.jaw_outline_weight);
/// assert!(detected.lead_in_faces_camera && !anchors.lead_in_faces_camera);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveSettings {
    /// Ridge on every weight, in px² per unit² (the data term is in px²).
    pub ridge_px2: f64,
    /// Extra ridge on the weaker member of each confusable pair (`docs/faces.md` §3), so the pair
    /// shares weight smoothly instead of trading it.
    pub confusable_ridge_px2: f64,
    /// Lasso on every weight, px² per unit: keeps inactive shapes at zero under noise.
    pub lasso_px2: f64,
    /// Weight of jaw-line points 0–16 except the chin 8: 1 for anchored contours; lower when the
    /// detector slides them along the silhouette.
    pub jaw_outline_weight: f64,
    /// Gauss–Newton steps for a frame without a warm start.
    pub cold_steps: u32,
    /// Gauss–Newton steps for a warm-started frame.
    pub warm_steps: u32,
    /// Pose-only steps that align the neutral face before a frame without a warm start.
    pub rigid_steps: u32,
    /// A fit stops once an accepted step moves no weight (units) and no rotation (radians) by
    /// more than this.
    pub tolerance: f64,
    /// A warm-started frame is re-solved cold (and the better fit kept) when it does not converge
    /// in its steps, or when its weighted squared residual exceeds this multiple of the previous
    /// frame's plus [`SolveSettings::jump_floor_px2`].
    pub jump_ratio: f64,
    /// The weighted squared residual (px²) a warm frame may reach above `jump_ratio` times the
    /// previous frame's before it is re-solved cold.
    pub jump_floor_px2: f64,
    /// With a detector profile: how many of its correlated error modes the fit may use.
    pub error_modes: usize,
    /// With a detector profile: the ridge on a mode coefficient, px², divided by the mode's
    /// variance (IOD²).
    pub mode_ridge_px2: f64,
    /// Calibration takes the lead-in's head as turned straight to the camera and fits the face
    /// and its neutral offsets under that rotation, instead of estimating it. Through a detector
    /// one neutral view cannot tell a few degrees of pitch from the face's proportions and the
    /// detector's offsets, and every later frame inherits the lead-in's error; the seed measures
    /// head rotation against the lead-in's (§2.3), so the lead-in is the reference pose.
    pub lead_in_faces_camera: bool,
}

impl SolveSettings {
    /// The settings for a detector's points with its profile: the profile's error modes, the jaw
    /// line at a tenth of its weight (dlib slides those points along the outline) and a lasso,
    /// chosen by cross-validation on the fitting round trips (each fitting seed scored with a
    /// profile fitted on the others; see the README's "Through the detector"): the weakest
    /// lasso, in steps of 5 px², whose skill there is not below the all-zero predictor's.
    /// The lead-in is the reference pose ([`SolveSettings::lead_in_faces_camera`]). Five warm
    /// steps, not three: on dlib's points of a rendered sequence three left 57 % of the warm
    /// frames unconverged and re-solved cold, five none, with the same estimates and 1.6× the
    /// speed.
    #[must_use]
    pub fn detected() -> Self {
        Self {
            lasso_px2: 10.0,
            jaw_outline_weight: 0.1,
            error_modes: 40,
            warm_steps: 5,
            lead_in_faces_camera: true,
            ..Self::default()
        }
    }
}

impl Default for SolveSettings {
    fn default() -> Self {
        Self {
            ridge_px2: 0.05,
            lasso_px2: 12.0,
            confusable_ridge_px2: 1.0,
            jaw_outline_weight: 1.0,
            cold_steps: 10,
            warm_steps: 3,
            rigid_steps: 2,
            tolerance: 2e-4,
            jump_ratio: 2.0,
            jump_floor_px2: 5.0,
            error_modes: 12,
            mode_ridge_px2: 1.0,
            lead_in_faces_camera: false,
        }
    }
}
