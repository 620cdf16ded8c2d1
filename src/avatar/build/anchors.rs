//! The 68 landmark anchors (iBUG 300-W order, `docs/faces.md` §1), each on a vertex of the skin or
//! the brows, found from the geometry: lid and lip margins on the slits' edges, the jaw line on
//! the frontal outline, brows on their upper edge. Pairs are exact mirror images: the +X member
//! is found and its partner is the mirror vertex.

use glam::DVec3;

use super::brows;
use super::model::Model;
use super::mouth::{lower_lip_depth, upper_lip_height};
use super::sculpt::MOUTH_Y;
use super::skin::Margin;

/// Index of the skin and brows primitives in the mesh.
pub const SKIN: u32 = 0;
/// See [`SKIN`].
pub const BROWS: u32 = 1;

/// A landmark anchored on a primitive's triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anchor {
    /// Primitive index in the mesh.
    pub primitive: u32,
    /// Triangle of that primitive.
    pub triangle: u32,
    /// Barycentric weights of the triangle's vertices.
    pub barycentric: [f32; 3],
}

/// The iBUG mirror partner of landmark `i` (0-based).
#[must_use]
pub fn mirror_landmark(i: usize) -> usize {
    const PAIRS: [(usize, usize); 29] = [
        (17, 26),
        (18, 25),
        (19, 24),
        (20, 23),
        (21, 22),
        (31, 35),
        (32, 34),
        (36, 45),
        (37, 44),
        (38, 43),
        (39, 42),
        (40, 47),
        (41, 46),
        (48, 54),
        (49, 53),
        (50, 52),
        (55, 59),
        (56, 58),
        (60, 64),
        (61, 63),
        (65, 67),
        (0, 16),
        (1, 15),
        (2, 14),
        (3, 13),
        (4, 12),
        (5, 11),
        (6, 10),
        (7, 9), // jaw
    ];
    PAIRS
        .iter()
        .find_map(|&(a, b)| {
            if a == i {
                Some(b)
            } else if b == i {
                Some(a)
            } else {
                None
            }
        })
        .unwrap_or(i)
}

/// How far, as a barycentric weight, an anchor on the rim of an opening (the lid slit, the
/// parted lips, the brow strip's edge) is moved into a triangle beside its vertex: a ray aimed
/// at a vertex on a hole's rim may pass through the hole and report the surface behind (10–20 mm
/// behind at the lips); 3 % of an edge (≈ 0.05 mm) is safely inside and still on the margin.
const INSET: f32 = 0.03;

/// The 68 anchors of a model.
#[must_use]
pub fn anchors(model: &Model) -> Vec<Anchor> {
    let placed = place(model);
    let own: Vec<Option<Anchor>> =
        placed.iter().map(|found| found.map(|(primitive, v)| anchor_at(model, primitive, v))).collect();
    (0..68)
        .map(|i| {
            own[i].unwrap_or_else(|| {
                mirrored(model, own[mirror_landmark(i)].expect("every landmark or its partner is placed"))
            })
        })
        .collect()
}

fn triangles_of(model: &Model, primitive: u32) -> &[[u32; 3]] {
    if primitive == SKIN {
        &model.skin.part.triangles
    } else {
        &model.brows.part.triangles
    }
}

/// The anchor for vertex `v`: on the vertex itself, or, on a slit row or a brow, just inside a
/// triangle on the vertex's own side of the opening (a midline vertex stays on the midline, on
/// the edge to its midline neighbour).
fn anchor_at(model: &Model, primitive: u32, v: u32) -> Anchor {
    let skin = &model.skin;
    let triangles = triangles_of(model, primitive);
    let containing = |t: &&[u32; 3]| t.contains(&v);
    let on_rim = primitive == BROWS || {
        let row = skin.row_of[v as usize];
        row == skin.eye_row || row == skin.mouth_row
    };
    let chosen = if !on_rim {
        None
    } else if primitive == BROWS {
        triangles.iter().find(containing)
    } else {
        let row = skin.row_of[v as usize];
        let lower = matches!(skin.margin[v as usize], Margin::LowerLid | Margin::LowerLip);
        let own_side = |w: u32| {
            let r = skin.row_of[w as usize];
            r != usize::MAX && if lower { r >= row } else { r <= row }
        };
        let on_midline = |w: u32| skin.part.mirror[w as usize] == w;
        triangles.iter().filter(containing).find(|t| {
            t.iter().all(|&w| own_side(w)) && (!on_midline(v) || t.iter().any(|&w| w != v && on_midline(w)))
        })
    };
    let Some(tri) = chosen else {
        let (t, tri) =
            triangles.iter().enumerate().find(|(_, t)| t.contains(&v)).expect("anchor vertex in use");
        let barycentric = tri.map(|w| if w == v { 1.0 } else { 0.0 });
        return Anchor { primitive, triangle: t as u32, barycentric };
    };
    let t = triangles.iter().position(|x| x == tri).unwrap_or(0) as u32;
    let midline = primitive == SKIN && skin.part.mirror[v as usize] == v;
    let barycentric = if midline {
        // The one other midline vertex takes the inset, the off-midline one nothing: x stays 0.
        tri.map(|w| {
            if w == v {
                1.0 - INSET
            } else if skin.part.mirror[w as usize] == w {
                INSET
            } else {
                0.0
            }
        })
    } else {
        tri.map(|w| if w == v { 1.0 - 2.0 * INSET } else { INSET })
    };
    Anchor { primitive, triangle: t, barycentric }
}

/// The mirror image of an anchor: the mirrored triangle (same vertex set, reflected) with each
/// weight carried to its vertex's partner.
fn mirrored(model: &Model, anchor: Anchor) -> Anchor {
    let triangles = triangles_of(model, anchor.primitive);
    let mirror = if anchor.primitive == SKIN { &model.skin.part.mirror } else { &model.brows.part.mirror };
    let want = triangles[anchor.triangle as usize].map(|w| mirror[w as usize]);
    let (t, tri) = triangles
        .iter()
        .enumerate()
        .find(|(_, t)| want.iter().all(|w| t.contains(w)))
        .expect("the mesh is mirror-symmetric triangle for triangle");
    let barycentric = tri.map(|w| want.iter().position(|&x| x == w).map_or(0.0, |k| anchor.barycentric[k]));
    Anchor { primitive: anchor.primitive, triangle: t as u32, barycentric }
}

/// (primitive, vertex) of each +X or midline landmark; `None` for the −X partners.
fn place(model: &Model) -> [Option<(u32, u32)>; 68] {
    let skin = &model.skin;
    let n = skin.azimuths.len();
    let pos = |v: u32| skin.part.positions[v as usize];
    // The +X front column whose vertex on `row` is nearest `x`: the front only, since the
    // back of the head (z < 0) crosses every small x again.
    let column_near = |row: usize, x: f64| {
        (0..=n / 2).filter(|&j| pos(skin.grid(row, j)).z > 0.03).min_by(|&a, &b| {
            (pos(skin.grid(row, a)).x - x).abs().total_cmp(&(pos(skin.grid(row, b)).x - x).abs())
        })
    };
    let band_row_near = |y: f64| {
        (0..skin.rows.len())
            .filter(|&r| skin.rows[r].elevation_rad == 0.0)
            .min_by(|&a, &b| (skin.rows[a].origin_y - y).abs().total_cmp(&(skin.rows[b].origin_y - y).abs()))
            .unwrap_or(0)
    };
    let at = |row: usize, x: f64| skin.grid(row, column_near(row, x).unwrap_or(0));
    let mut right: [Option<(u32, u32)>; 68] = [None; 68];
    macro_rules! set {
        ($i:expr, $primitive:expr, $v:expr) => {
            right[$i] = Some(($primitive, $v))
        };
    }

    // Jaw 16..8 as iBUG 300-W annotates the outline (dlib's mean shape shows it): 16 on the
    // frontal outline level with the outer eye corner, 8 at the bottom of the chin, 15..9 evenly
    // spaced along the outline between them.
    let chin_row = (skin.mouth_row..skin.rows.len())
        .find(|&r| model.skin_normals[skin.grid(r, 0) as usize].z < 0.05)
        .unwrap_or(skin.mouth_row);
    let chin = skin.grid(chin_row, 0);
    set!(8, SKIN, chin);
    let outline = frontal_outline(model, pos(skin.grid(skin.eye_row, skin.eye_corner_cols.1)).y, chin);
    let projected: Vec<DVec3> = outline.iter().map(|&v| frontal_projection(pos(v))).collect();
    let mut along = vec![0.0];
    for pair in projected.windows(2) {
        along.push(along.last().copied().unwrap_or(0.0) + (pair[1] - pair[0]).length());
    }
    let total = along.last().copied().unwrap_or(0.0);
    for (k, slot) in right.iter_mut().enumerate().take(17).skip(9) {
        let wanted = total * (16 - k) as f64 / 8.0;
        let nearest = (0..outline.len())
            .min_by(|&a, &b| (along[a] - wanted).abs().total_cmp(&(along[b] - wanted).abs()))
            .unwrap_or(0);
        *slot = Some((SKIN, outline[nearest]));
    }
    // Brows 22..26 (inner to outer, +X) on the brow strip's upper edge.
    for (k, quarter) in [(22, 0), (23, 1), (24, 2), (25, 3)] {
        set!(k, BROWS, brows::upper_edge(quarter * brows::STEPS_ALONG / 4));
    }
    // 26, the outer end, on the tail's centre line: the tail is < 1 mm high, and its upper edge
    // hides behind the strip's raised middle wherever the temple turns away from the camera.
    set!(26, BROWS, brows::centre_line(brows::STEPS_ALONG));
    // Nose: 27 nasion .. 30 tip on the midline; 33 subnasale the deepest midline point between
    // tip and mouth; 34, 35 across the nostril base.
    let midline = |r: usize| skin.grid(r, 0);
    let band: Vec<usize> = (0..skin.rows.len()).filter(|&r| skin.rows[r].elevation_rad == 0.0).collect();
    let tip_row = band
        .iter()
        .copied()
        .filter(|&r| skin.rows[r].origin_y < 0.0 && skin.rows[r].origin_y > MOUTH_Y)
        .max_by(|&a, &b| pos(midline(a)).z.total_cmp(&pos(midline(b)).z))
        .unwrap_or(0);
    let nasion_row = band_row_near(0.004);
    set!(27, SKIN, midline(nasion_row));
    set!(28, SKIN, midline(nasion_row + (tip_row - nasion_row) / 3));
    set!(29, SKIN, midline(nasion_row + 2 * (tip_row - nasion_row) / 3));
    set!(30, SKIN, midline(tip_row));
    let subnasale_row = (tip_row..skin.mouth_row)
        .min_by(|&a, &b| pos(midline(a)).z.total_cmp(&pos(midline(b)).z))
        .unwrap_or(tip_row);
    set!(33, SKIN, midline(subnasale_row));
    set!(34, SKIN, at(subnasale_row, 0.0065));
    set!(35, SKIN, at(subnasale_row.saturating_sub(1), 0.0125));
    // Eye 42..47 (+X): corners, then the upper margin at a third and two thirds, and the lower
    // margin's copies in the same columns (so a blink brings 43, 44 onto 47, 46).
    let (inner, outer) = skin.eye_corner_cols;
    let third = |k: usize| inner + ((outer - inner) * k + 1) / 3;
    // 42 one column (≈ 1.5 mm) out from the slit's closed end, on the upper margin: the end
    // itself lies at the bottom of the socket's steep nasal wall, hidden from a camera a few
    // degrees to the other side.
    set!(42, SKIN, skin.grid(skin.eye_row, inner + 1));
    set!(45, SKIN, skin.grid(skin.eye_row, outer));
    set!(43, SKIN, skin.grid(skin.eye_row, third(1)));
    set!(44, SKIN, skin.grid(skin.eye_row, third(2)));
    set!(47, SKIN, skin.lower_copy(skin.eye_row, third(1)).unwrap_or(0));
    set!(46, SKIN, skin.lower_copy(skin.eye_row, third(2)).unwrap_or(0));
    // Lips: 54 the +X corner; outer 51..53 on the upper vermilion border, 55..57 on the lower;
    // inner 62..64 on the upper lip's edge, 65, 66 on the lower lip's edge copies.
    let corner = skin.mouth_corner_col;
    set!(54, SKIN, skin.grid(skin.mouth_row, corner));
    for (k, x) in [(51, 0.0), (52, 0.0075), (53, 0.019)] {
        set!(k, SKIN, at(band_row_near(MOUTH_Y + upper_lip_height(x)), x));
    }
    for (k, x) in [(57, 0.0), (56, 0.0085), (55, 0.019)] {
        set!(k, SKIN, at(band_row_near(MOUTH_Y - lower_lip_depth(x)), x));
    }
    // As in dlib's mean shape: the inner corners 7.7 % of the mouth's width in from the outer
    // ones, and 63, 65 straight below the upper lip's peak 52.
    let inner_col = |x: f64| column_near(skin.mouth_row, x).unwrap_or(0).min(corner - 1);
    let corner_x = pos(skin.grid(skin.mouth_row, corner)).x;
    set!(62, SKIN, skin.grid(skin.mouth_row, 0));
    set!(63, SKIN, skin.grid(skin.mouth_row, inner_col(0.0075)));
    set!(64, SKIN, skin.grid(skin.mouth_row, inner_col(corner_x * (1.0 - 2.0 * 0.077))));
    set!(66, SKIN, skin.lower_copy(skin.mouth_row, 0).unwrap_or(0));
    set!(65, SKIN, skin.lower_copy(skin.mouth_row, inner_col(0.0075)).unwrap_or(0));

    right
}

/// Distance of the viewpoint the frontal outline is seen from (on the +Z axis, metres): about
/// where the generator's camera puts the face.
const FRONTAL_VIEW_Z: f64 = 0.45;

/// The lowest horizontal row the outline is taken from (metres): below it the jaw turns under
/// towards the neck, and a row's furthest-out vertex would be the neck's.
const OUTLINE_ROWS_BOTTOM_Y: f64 = -0.082;

/// Where `p` appears to a camera on the +Z axis at [`FRONTAL_VIEW_Z`] (x and y over depth).
fn frontal_projection(p: DVec3) -> DVec3 {
    let depth = FRONTAL_VIEW_Z - p.z;
    DVec3::new(p.x / depth, p.y / depth, 0.0)
}

/// The +X frontal outline from height `top_y` down to the chin vertex, top first: in each horizontal row,
/// the vertex seen furthest out from the frontal viewpoint (in front of the ear); below the
/// horizontal rows, where the outline turns in under the jaw, the frontmost vertex near each
/// point of an elliptical arc from the lowest row's outline point to the chin.
fn frontal_outline(model: &Model, top_y: f64, chin: u32) -> Vec<u32> {
    let skin = &model.skin;
    let n = skin.azimuths.len();
    let pos = |v: u32| skin.part.positions[v as usize];
    let outward = |v: u32| frontal_projection(pos(v)).x;
    let mut outline: Vec<u32> = (0..skin.rows.len())
        .filter(|&r| skin.rows[r].elevation_rad == 0.0 && skin.rows[r].origin_y <= top_y)
        .filter(|&r| skin.rows[r].origin_y >= OUTLINE_ROWS_BOTTOM_Y)
        .filter_map(|r| {
            (0..=n / 2)
                .map(|j| skin.grid(r, j))
                .filter(|&v| pos(v).z > 0.0)
                .max_by(|&a, &b| outward(a).total_cmp(&outward(b)))
        })
        .collect();
    outline.sort_by(|&a, &b| pos(b).y.total_cmp(&pos(a).y));
    outline.dedup();
    let (start, end) = (pos(outline.last().copied().unwrap_or(chin)), pos(chin));
    for step in 1..32 {
        let (s, c) = (f64::from(step) / 32.0 * std::f64::consts::FRAC_PI_2).sin_cos();
        let target = DVec3::new(start.x * c, start.y + (end.y - start.y) * s, 0.0);
        let frontmost = (0..skin.closed.len() as u32)
            .filter(|&v| pos(v).x >= 0.0 && (pos(v) - target).truncate().length() < 0.0025)
            .max_by(|&a, &b| pos(a).z.total_cmp(&pos(b).z));
        if let Some(v) = frontmost {
            if outline.last() != Some(&v) {
                outline.push(v);
            }
        }
    }
    outline.push(chin);
    outline
}
