//! The skin mesh: a grid of rays (rows × azimuth columns) sampled on the sculpted surface, with
//! two slits cut along grid rows — the eyes and the mouth — opened by sliding the grid apart.
//!
//! Along a slit each column has two vertices: the grid's own (the upper margin) and an appended
//! copy (the lower margin). The lids and lips are therefore separate edges that targets can
//! move apart or together; at a slit's ends (eye corners, mouth corners) the copies stop.

use glam::DVec3;

use super::mesh::{reflect, Part};
use super::sculpt::{self, Ray, BAND_BOTTOM_Y, BAND_TOP_Y, EYE_CENTRE, MOUTH_HALF_WIDTH_M, MOUTH_Y};

/// Height of the eye slit (the rows' y there).
pub const EYE_Y: f64 = 0.0;
/// Half the eye's width, corner to eyeball centre, measured along x.
pub const EYE_HALF_WIDTH_M: f64 = 0.012;

/// Which margin of a slit a vertex is on, if any.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Margin {
    /// Not on a slit.
    None,
    /// The grid's own vertex on the eye row, inside an eye's span: the upper lid margin.
    UpperLid,
    /// The appended copy: the lower lid margin.
    LowerLid,
    /// The upper lip's edge.
    UpperLip,
    /// The lower lip's edge.
    LowerLip,
}

/// One grid row: a height inside the band, or an elevation in a fan.
#[derive(Clone, Copy, Debug)]
pub struct Row {
    /// Height of the ray origin on the axis.
    pub origin_y: f64,
    /// Elevation of the rays (0 in the band).
    pub elevation_rad: f64,
}

/// The skin: geometry plus what the targets need to know about each vertex.
#[derive(Clone, Debug)]
pub struct Skin {
    /// Topology, neutral positions and mirror map.
    pub part: Part,
    /// Positions before the eyes and mouth were opened (the closed grid).
    pub closed: Vec<DVec3>,
    /// Row of each vertex (`usize::MAX` for the two poles).
    pub row_of: Vec<usize>,
    /// Azimuth of each vertex's column (0 for the poles).
    pub azimuth_of: Vec<f64>,
    /// Slit margin of each vertex.
    pub margin: Vec<Margin>,
    /// The grid rows, top to bottom.
    pub rows: Vec<Row>,
    /// Column azimuths, 0 at the front, increasing towards +X, negative on the −X side.
    pub azimuths: Vec<f64>,
    /// The eye row's index.
    pub eye_row: usize,
    /// The mouth row's index.
    pub mouth_row: usize,
    /// +X eye: the inner and outer corner columns.
    pub eye_corner_cols: (usize, usize),
    /// +X mouth corner column.
    pub mouth_corner_col: usize,
}

const COLUMNS: usize = 112;

impl Skin {
    /// Index of the grid vertex at (row, column).
    #[must_use]
    pub fn grid(&self, row: usize, col: usize) -> u32 {
        (1 + row * self.azimuths.len() + col % self.azimuths.len()) as u32
    }

    /// The lower-margin copy on a slit row, if the column has one.
    #[must_use]
    pub fn lower_copy(&self, row: usize, col: usize) -> Option<u32> {
        let wanted = if row == self.eye_row { Margin::LowerLid } else { Margin::LowerLip };
        let first_copy = 2 + self.rows.len() * self.azimuths.len();
        (first_copy..self.margin.len())
            .find(|&v| self.margin[v] == wanted && self.row_of[v] == row && self.col_of(v) == col)
            .map(|v| v as u32)
    }

    fn col_of(&self, v: usize) -> usize {
        let az = self.azimuth_of[v];
        self.azimuths.iter().position(|&a| a == az).unwrap_or(0)
    }

    /// Position along the +X or −X eye, 0 at the inner corner and 1 at the outer, for a column
    /// strictly inside an eye's span.
    #[must_use]
    pub fn eye_span(&self, azimuth_rad: f64) -> Option<f64> {
        let (inner, outer) = self.eye_corner_cols;
        let (a, b) = (self.azimuths[inner], self.azimuths[outer]);
        let s = (azimuth_rad.abs() - a) / (b - a);
        (s > 0.0 && s < 1.0).then_some(s)
    }

    /// Position along the mouth, 0 at the −X corner and 1 at the +X corner, strictly inside.
    #[must_use]
    pub fn mouth_span(&self, azimuth_rad: f64) -> Option<f64> {
        let corner = self.azimuths[self.mouth_corner_col];
        (azimuth_rad.abs() < corner).then_some(0.5 + 0.5 * azimuth_rad / corner)
    }

    /// Signed height of vertex `v` above the eye slit in the closed grid (margins: ±0).
    #[must_use]
    pub fn side_of_slit(&self, v: usize, slit_row: usize) -> f64 {
        match self.margin[v] {
            Margin::UpperLid | Margin::UpperLip if self.row_of[v] == slit_row => 1e-12,
            Margin::LowerLid | Margin::LowerLip if self.row_of[v] == slit_row => -1e-12,
            _ if self.row_of[v] == usize::MAX => {
                if self.closed[v].y > 0.0 {
                    1.0
                } else {
                    -1.0
                }
            }
            _ => self.rows[self.row_of[v]].origin_y - self.rows[slit_row].origin_y,
        }
    }
}

/// Upper lid margin height above the slit at `s` along the eye (0 inner, 1 outer).
#[must_use]
pub fn upper_lid_opening(s: f64) -> f64 {
    0.0051 * (std::f64::consts::PI * s).sin().powf(0.8)
}

/// Lower lid margin depth below the slit.
#[must_use]
pub fn lower_lid_opening(s: f64) -> f64 {
    0.0038 * (std::f64::consts::PI * s).sin().powf(1.2)
}

/// How much of a lid margin's motion a row `distance_m` away from the slit shares.
#[must_use]
pub fn falloff(distance_m: f64, reach_m: f64) -> f64 {
    let u = (distance_m.abs() / reach_m).min(1.0);
    (1.0 - u) * (1.0 - u)
}

/// Reach of the upper and lower lid motion (rows beyond stay put).
pub const UPPER_LID_REACH_M: f64 = 0.014;
/// See [`UPPER_LID_REACH_M`].
pub const LOWER_LID_REACH_M: f64 = 0.010;
const LIP_PARTING_M: f64 = 0.0006;
const LIP_REACH_M: f64 = 0.005;

fn rows() -> (Vec<Row>, usize, usize) {
    let mut rows = Vec::new();
    let top_fan = 22;
    for k in 1..top_fan {
        let u = k as f64 / top_fan as f64;
        let e = std::f64::consts::FRAC_PI_2 * (1.0 - u) * (0.4 + 0.6 * (1.0 - u));
        rows.push(Row { origin_y: BAND_TOP_Y, elevation_rad: e });
    }
    let knots = [(BAND_TOP_Y, 0), (EYE_Y, 20), (MOUTH_Y, 58), (BAND_BOTTOM_Y, 70)];
    let (mut eye_row, mut mouth_row) = (0, 0);
    for pair in knots.windows(2) {
        let ((y0, k0), (y1, k1)) = (pair[0], pair[1]);
        let first = if k0 == 0 { 0 } else { 1 };
        for k in first..=(k1 - k0) {
            let y = if k == k1 - k0 { y1 } else { y0 + (y1 - y0) * k as f64 / (k1 - k0) as f64 };
            if y == EYE_Y {
                eye_row = rows.len();
            }
            if y == MOUTH_Y {
                mouth_row = rows.len();
            }
            rows.push(Row { origin_y: y, elevation_rad: 0.0 });
        }
    }
    let bottom_fan = 32;
    for k in 1..bottom_fan {
        let u = k as f64 / bottom_fan as f64;
        let e = -std::f64::consts::FRAC_PI_2 * u * (0.4 + 0.6 * u);
        rows.push(Row { origin_y: BAND_BOTTOM_Y, elevation_rad: e });
    }
    (rows, eye_row, mouth_row)
}

/// Column azimuths: dense (≈ 1.15°) across the face, |azimuth| < 0.65 rad, denser again over the
/// ears (≈ 76°), sparse (≈ 9°) round the back, with smooth changes of density; exactly
/// symmetric (`az[N − j] = −az[j]`).
fn azimuths() -> Vec<f64> {
    let density = |az: f64| {
        let t = ((0.75 - az) / 0.2).clamp(0.0, 1.0);
        let ear = 20.0 * (-((az - 1.33) / 0.2).powi(2)).exp();
        6.5 + (49.8 - 6.5) * t * t * (3.0 - 2.0 * t) + ear
    };
    let steps = 4000;
    let mut cumulative = vec![0.0; steps + 1];
    let h = std::f64::consts::PI / steps as f64;
    for i in 0..steps {
        let mid = (i as f64 + 0.5) * h;
        cumulative[i + 1] = cumulative[i] + density(mid) * h;
    }
    let half = COLUMNS / 2;
    let total = cumulative[steps];
    let mut az = vec![0.0; COLUMNS];
    for (j, slot) in az.iter_mut().enumerate().take(half + 1).skip(1) {
        let target = total * j as f64 / half as f64;
        let i = cumulative.partition_point(|&c| c < target).clamp(1, steps);
        let frac = (target - cumulative[i - 1]) / (cumulative[i] - cumulative[i - 1]);
        *slot = ((i - 1) as f64 + frac) * h;
    }
    az[half] = std::f64::consts::PI;
    for j in half + 1..COLUMNS {
        az[j] = -az[COLUMNS - j];
    }
    az
}

fn surface(row: Row, azimuth: f64, lift_m: f64) -> DVec3 {
    sculpt::surface_on_ray(Ray::from_row(row.origin_y + lift_m, row.elevation_rad, azimuth))
}

/// Builds the skin.
#[must_use]
pub fn build() -> Skin {
    let (rows, eye_row, mouth_row) = rows();
    let azimuths = azimuths();
    let n = azimuths.len();
    let half = n / 2;
    let x_at = |row: usize, col: usize| surface(rows[row], azimuths[col], 0.0).x;
    let nearest = |row: usize, x: f64| {
        (0..=half)
            .filter(|&j| surface(rows[row], azimuths[j], 0.0).z > 0.03)
            .min_by(|&a, &b| (x_at(row, a) - x).abs().total_cmp(&(x_at(row, b) - x).abs()))
            .unwrap_or(0)
    };
    let eye_corner_cols = (
        nearest(eye_row, EYE_CENTRE.x - EYE_HALF_WIDTH_M),
        nearest(eye_row, EYE_CENTRE.x + EYE_HALF_WIDTH_M),
    );
    let mouth_corner_col = nearest(mouth_row, MOUTH_HALF_WIDTH_M);

    let mut skin = Skin {
        part: Part::default(),
        closed: Vec::new(),
        row_of: Vec::new(),
        azimuth_of: Vec::new(),
        margin: Vec::new(),
        rows,
        azimuths,
        eye_row,
        mouth_row,
        eye_corner_cols,
        mouth_corner_col,
    };
    let mut meta = vec![(usize::MAX, 0.0, Margin::None)];
    for r in 0..skin.rows.len() {
        for j in 0..n {
            let az = skin.azimuths[j];
            let margin = if r == eye_row && skin.eye_span(az).is_some() {
                Margin::UpperLid
            } else if r == mouth_row && skin.mouth_span(az).is_some() {
                Margin::UpperLip
            } else {
                Margin::None
            };
            meta.push((r, az, margin));
        }
    }
    meta.push((usize::MAX, 0.0, Margin::None));
    for (r, kind) in [(eye_row, Margin::LowerLid), (mouth_row, Margin::LowerLip)] {
        for j in 0..n {
            let az = skin.azimuths[j];
            let inside = if kind == Margin::LowerLid {
                skin.eye_span(az).is_some()
            } else {
                skin.mouth_span(az).is_some()
            };
            if inside {
                meta.push((r, az, kind));
            }
        }
    }
    skin.row_of = meta.iter().map(|m| m.0).collect();
    skin.azimuth_of = meta.iter().map(|m| m.1).collect();
    skin.margin = meta.iter().map(|m| m.2).collect();
    skin.part.mirror = mirror_map(&skin);
    let count = meta.len();
    let top_pole =
        sculpt::surface_on_ray(Ray { origin: DVec3::new(0.0, BAND_TOP_Y, sculpt::AXIS_Z), dir: DVec3::Y });
    let bottom_pole = sculpt::surface_on_ray(Ray {
        origin: DVec3::new(0.0, BAND_BOTTOM_Y, sculpt::AXIS_Z),
        dir: DVec3::NEG_Y,
    });
    let mut closed = vec![DVec3::ZERO; count];
    let mut neutral = vec![DVec3::ZERO; count];
    for v in 0..count {
        let canonical = skin.azimuth_of[v] >= 0.0 || skin.azimuth_of[v] == std::f64::consts::PI;
        if !canonical {
            continue;
        }
        let (c, o) = match skin.row_of[v] {
            usize::MAX if v == 0 => (top_pole, top_pole),
            usize::MAX => (bottom_pole, bottom_pole),
            r => {
                let lift = opening_lift(&skin, v);
                let c = surface(skin.rows[r], skin.azimuth_of[v], 0.0);
                (c, if lift == 0.0 { c } else { surface(skin.rows[r], skin.azimuth_of[v], lift) })
            }
        };
        closed[v] = c;
        neutral[v] = o;
    }
    for v in 0..count {
        let m = skin.part.mirror[v] as usize;
        if skin.azimuth_of[v] < 0.0 && skin.azimuth_of[v] != std::f64::consts::PI {
            closed[v] = reflect(closed[m]);
            neutral[v] = reflect(neutral[m]);
        }
    }
    for v in 0..count {
        if skin.part.mirror[v] as usize == v {
            closed[v].x = 0.0;
            neutral[v].x = 0.0;
        }
    }
    skin.closed = closed;
    skin.part.positions = neutral;
    skin.part.triangles = triangles(&skin);
    skin
}

/// The vertical slide that opens the eyes and parts the lips, for vertex `v` of the closed grid.
fn opening_lift(skin: &Skin, v: usize) -> f64 {
    let az = skin.azimuth_of[v];
    let mut lift = 0.0;
    if let Some(s) = skin.eye_span(az) {
        let dy = skin.side_of_slit(v, skin.eye_row);
        lift += if dy > 0.0 {
            upper_lid_opening(s) * falloff(dy, UPPER_LID_REACH_M)
        } else {
            -lower_lid_opening(s) * falloff(dy, LOWER_LID_REACH_M)
        };
    }
    if let Some(s) = skin.mouth_span(az) {
        let dy = skin.side_of_slit(v, skin.mouth_row);
        let h = LIP_PARTING_M * (std::f64::consts::PI * s).sin();
        lift += dy.signum() * h * falloff(dy, LIP_REACH_M);
    }
    lift
}

fn mirror_map(skin: &Skin) -> Vec<u32> {
    let n = skin.azimuths.len();
    let count = skin.margin.len();
    let mut mirror: Vec<u32> = (0..count as u32).collect();
    for r in 0..skin.rows.len() {
        for j in 0..n {
            mirror[skin.grid(r, j) as usize] = skin.grid(r, (n - j) % n);
        }
    }
    let first_copy = 2 + skin.rows.len() * n;
    for (v, slot) in mirror.iter_mut().enumerate().skip(first_copy) {
        let partner = (first_copy..count).find(|&w| {
            skin.margin[w] == skin.margin[v]
                && skin.row_of[w] == skin.row_of[v]
                && skin.azimuth_of[w] == -skin.azimuth_of[v]
        });
        *slot = partner.unwrap_or(v) as u32;
    }
    mirror
}

fn triangles(skin: &Skin) -> Vec<[u32; 3]> {
    let n = skin.azimuths.len();
    let rows = skin.rows.len();
    let bottom_pole = (1 + rows * n) as u32;
    let mut tris = Vec::new();
    for j in 0..n {
        tris.push([0, skin.grid(0, j), skin.grid(0, j + 1)]);
    }
    for r in 0..rows - 1 {
        for j in 0..n {
            let j1 = (j + 1) % n;
            let below_slit = |col: usize| {
                if r == skin.eye_row || r == skin.mouth_row {
                    skin.lower_copy(r, col)
                } else {
                    None
                }
            };
            let a = below_slit(j).unwrap_or(skin.grid(r, j));
            let b = below_slit(j1).unwrap_or(skin.grid(r, j1));
            let (c, d) = (skin.grid(r + 1, j1), skin.grid(r + 1, j));
            if j < n / 2 {
                tris.push([a, d, c]);
                tris.push([a, c, b]);
            } else {
                tris.push([a, d, b]);
                tris.push([b, d, c]);
            }
        }
    }
    for j in 0..n {
        tris.push([bottom_pole, skin.grid(rows - 1, j + 1), skin.grid(rows - 1, j)]);
    }
    tris
}
