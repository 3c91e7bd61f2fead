//! Support polygon: convex hull of the active contact points, on the VHP (docs/theory.md §1).

use super::{ContactError, FootGeometry};
use crate::check::{finite, finite_vec};
use crate::types::{Feet, FootPose, SupportPhase, Vec3};

/// Capacity of a [`SupportPolygon`]: two flat feet give at most 8 hull vertices.
pub const MAX_POLYGON_VERTICES: usize = 8;

/// Points closer than this \[m\] are merged, and hull turns smaller than this (as a cross
/// product [m²]) are treated as straight.
const GEOMETRY_EPS: f64 = 1e-12;

/// Tolerance \[m\] of [`SupportPolygon::contains`] for points on an edge.
const CONTAINS_TOL: f64 = 1e-9;

/// Up to four contact points of one foot, world frame \[m\] (fixed capacity, no allocation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactPoints {
    points: [Vec3; 4],
    len: usize,
}

impl ContactPoints {
    /// Copies at most 4 points (extra points are ignored; callers in this module pass ≤ 4).
    pub(crate) fn from_slice(points: &[Vec3]) -> ContactPoints {
        let mut out = ContactPoints {
            points: [Vec3::zeros(); 4],
            len: 0,
        };
        for (slot, p) in out.points.iter_mut().zip(points) {
            *slot = *p;
            out.len += 1;
        }
        out
    }

    /// The points, world frame \[m\].
    pub fn as_slice(&self) -> &[Vec3] {
        self.points.get(..self.len).unwrap_or(&[])
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when the foot has no contact point (swing).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
}

/// A convex support polygon in a horizontal plane at `height` \[m\] (world frame), vertices
/// counter-clockwise seen from above. Fixed capacity ([`MAX_POLYGON_VERTICES`]): building one
/// does not allocate. A polygon of 1 or 2 vertices (a point or a line contact) has an empty
/// interior.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupportPolygon {
    vertices: [[f64; 2]; MAX_POLYGON_VERTICES],
    len: usize,
    height: f64,
}

/// z-component of (a − o) × (b − o).
fn cross(o: &[f64; 2], a: &[f64; 2], b: &[f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Distance from p to the segment [a, b].
fn segment_distance(p: &[f64; 2], a: &[f64; 2], b: &[f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ap = [p[0] - a[0], p[1] - a[1]];
    let len2 = ab[0] * ab[0] + ab[1] * ab[1];
    let t = if len2 > 0.0 {
        ((ap[0] * ab[0] + ap[1] * ab[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let d = [ap[0] - t * ab[0], ap[1] - t * ab[1]];
    d[0].hypot(d[1])
}

impl SupportPolygon {
    /// The polygon of no contact point.
    pub const EMPTY: SupportPolygon = SupportPolygon {
        vertices: [[0.0; 2]; MAX_POLYGON_VERTICES],
        len: 0,
        height: 0.0,
    };

    /// Convex hull of the horizontal (x, y) coordinates of `points` \[m\], placed in the plane
    /// z = `height` \[m\]. The z coordinates of the points are ignored (use
    /// [`SupportPolygon::on_vhp`] for non-coplanar contacts).
    pub fn from_points(points: &[Vec3], height: f64) -> Result<SupportPolygon, ContactError> {
        if points.len() > MAX_POLYGON_VERTICES {
            return Err(ContactError::TooManyPoints {
                count: points.len(),
                capacity: MAX_POLYGON_VERTICES,
            });
        }
        finite("polygon.height", height)?;
        let mut pts = [[0.0; 2]; MAX_POLYGON_VERTICES];
        for (slot, p) in pts.iter_mut().zip(points) {
            finite_vec("polygon.point", p)?;
            *slot = [p.x, p.y];
        }
        let n = points.len();
        let pts = pts.get_mut(..n).unwrap_or(&mut []);
        pts.sort_unstable_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        // Andrew's monotone chain; the hull is at most n + 1 points long while building.
        let mut hull = [[0.0; 2]; MAX_POLYGON_VERTICES + 1];
        let mut k = 0usize;
        // Lower hull.
        for p in pts.iter() {
            while k >= 2 && cross(&hull[k - 2], &hull[k - 1], p) <= GEOMETRY_EPS {
                k -= 1;
            }
            if k >= 1 && segment_distance(p, &hull[k - 1], &hull[k - 1]) <= GEOMETRY_EPS {
                continue;
            }
            hull[k] = *p;
            k += 1;
        }
        // Upper hull.
        let lower = k + 1;
        for p in pts.iter().rev().skip(1) {
            while k >= lower && cross(&hull[k - 2], &hull[k - 1], p) <= GEOMETRY_EPS {
                k -= 1;
            }
            if segment_distance(p, &hull[k - 1], &hull[k - 1]) <= GEOMETRY_EPS {
                continue;
            }
            hull[k] = *p;
            k += 1;
        }
        // The last point equals the first one when the hull closed.
        if k > 1 && segment_distance(&hull[k - 1], &hull[0], &hull[0]) <= GEOMETRY_EPS {
            k -= 1;
        }
        let mut vertices = [[0.0; 2]; MAX_POLYGON_VERTICES];
        let len = k.min(MAX_POLYGON_VERTICES);
        vertices[..len].copy_from_slice(&hull[..len]);
        Ok(SupportPolygon {
            vertices,
            len,
            height,
        })
    }

    /// Support polygon on the Virtual Horizontal Plane z = `vhp_height` \[m\] (docs/theory.md
    /// §1): each contact point P_k is projected along the line from the CoM x_G,
    /// P'_k = x_G + (z_VHP − z_G)/(z_Pk − z_G) · (P_k − x_G), then the convex hull is taken.
    /// On flat ground with the VHP at ground height P'_k = P_k. The CoM must be above the VHP
    /// and above every contact point.
    pub fn on_vhp(
        points: &[Vec3],
        com_position: &Vec3,
        vhp_height: f64,
    ) -> Result<SupportPolygon, ContactError> {
        if points.len() > MAX_POLYGON_VERTICES {
            return Err(ContactError::TooManyPoints {
                count: points.len(),
                capacity: MAX_POLYGON_VERTICES,
            });
        }
        finite_vec("com_position", com_position)?;
        finite("vhp_height", vhp_height)?;
        if com_position.z <= vhp_height {
            return Err(ContactError::ComNotAbove {
                com_height: com_position.z,
                point_height: vhp_height,
            });
        }
        let mut projected = [Vec3::zeros(); MAX_POLYGON_VERTICES];
        for (slot, p) in projected.iter_mut().zip(points) {
            finite_vec("contact_point", p)?;
            if com_position.z <= p.z {
                return Err(ContactError::ComNotAbove {
                    com_height: com_position.z,
                    point_height: p.z,
                });
            }
            // VHP projection (docs/theory.md §1).
            let scale = (vhp_height - com_position.z) / (p.z - com_position.z);
            *slot = com_position + (p - com_position) * scale;
        }
        let n = points.len();
        SupportPolygon::from_points(projected.get(..n).unwrap_or(&[]), vhp_height)
    }

    /// Support polygon of the loaded feet of `phase` (Flat: 4 corners, Heel / Toe: 2 edge
    /// points, Swing: none), the soles at `feet` (sole centre \[m\] and yaw \[rad\], world
    /// frame) with the rectangles `geometry`, projected on the VHP z = `vhp_height` \[m\]
    /// through the CoM at `com_position` \[m\], world frame (see [`SupportPolygon::on_vhp`]).
    /// With no loaded foot the polygon is empty.
    pub fn of_contacts(
        phase: &SupportPhase,
        feet: &Feet<FootPose>,
        geometry: &Feet<FootGeometry>,
        com_position: &Vec3,
        vhp_height: f64,
    ) -> Result<SupportPolygon, ContactError> {
        let points =
            Feet::from_fn(|side| geometry[side].contact_points(&feet[side], phase.contact(side)));
        let (l, r) = (&points.left, &points.right);
        let mut all = [Vec3::zeros(); MAX_POLYGON_VERTICES];
        let n = l.len() + r.len();
        for (slot, p) in all.iter_mut().zip(l.as_slice().iter().chain(r.as_slice())) {
            *slot = *p;
        }
        SupportPolygon::on_vhp(all.get(..n).unwrap_or(&[]), com_position, vhp_height)
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when there is no vertex (no loaded foot).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Height of the polygon's plane \[m\], world frame.
    pub fn height(&self) -> f64 {
        self.height
    }

    /// Vertex `i` (counter-clockwise order) in the world frame \[m\], `None` past the end.
    pub fn vertex(&self, i: usize) -> Option<Vec3> {
        self.verts()
            .get(i)
            .map(|v| Vec3::new(v[0], v[1], self.height))
    }

    fn verts(&self) -> &[[f64; 2]] {
        self.vertices.get(..self.len).unwrap_or(&[])
    }

    /// Signed horizontal distance \[m\] of `point` (its x, y) to the polygon boundary: positive
    /// inside (the margin to the nearest edge), negative outside (minus the distance to the
    /// polygon), 0 on an edge. A 1- or 2-vertex polygon has no interior: the value is minus
    /// the distance to the point or segment. An empty polygon gives −∞.
    pub fn signed_distance(&self, point: &Vec3) -> f64 {
        let p = [point.x, point.y];
        let v = self.verts();
        match v {
            [] => f64::NEG_INFINITY,
            [a] => -segment_distance(&p, a, a),
            [a, b] => -segment_distance(&p, a, b),
            _ => {
                let mut inside = true;
                let mut edge_margin = f64::INFINITY;
                let mut outside_distance = f64::INFINITY;
                for (i, a) in v.iter().enumerate() {
                    let b = v.get(i + 1).unwrap_or(&v[0]);
                    let len = (b[0] - a[0]).hypot(b[1] - a[1]);
                    // Signed distance to the edge's line, positive on the left (inside).
                    let d = cross(a, b, &p) / len;
                    if d < 0.0 {
                        inside = false;
                    }
                    edge_margin = edge_margin.min(d);
                    outside_distance = outside_distance.min(segment_distance(&p, a, b));
                }
                if inside {
                    edge_margin
                } else {
                    -outside_distance
                }
            }
        }
    }

    /// The point of the polygon nearest to `point` horizontally, at the height of `point`:
    /// `point` itself when inside, else its projection on the nearest edge (or vertex).
    /// `None` for an empty polygon.
    pub fn closest_point(&self, point: &Vec3) -> Option<Vec3> {
        let v = self.verts();
        if v.is_empty() {
            return None;
        }
        if v.len() >= 3 && self.signed_distance(point) >= 0.0 {
            return Some(*point);
        }
        let p = [point.x, point.y];
        let mut best = (f64::INFINITY, v[0]);
        for (i, a) in v.iter().enumerate() {
            let b = v.get(i + 1).unwrap_or(&v[0]);
            let ab = [b[0] - a[0], b[1] - a[1]];
            let len2 = ab[0] * ab[0] + ab[1] * ab[1];
            let t = if len2 > 0.0 {
                (((p[0] - a[0]) * ab[0] + (p[1] - a[1]) * ab[1]) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let q = [a[0] + t * ab[0], a[1] + t * ab[1]];
            let d = (p[0] - q[0]).hypot(p[1] - q[1]);
            if d < best.0 {
                best = (d, q);
            }
        }
        Some(Vec3::new(best.1[0], best.1[1], point.z))
    }

    /// True when `point` (its x, y) lies in the polygon or on its boundary (within 1e-9 m).
    pub fn contains(&self, point: &Vec3) -> bool {
        self.signed_distance(point) >= -CONTAINS_TOL
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_point_is_the_point_inside_and_the_edge_projection_outside() {
        let square = SupportPolygon::from_points(
            &[
                Vec3::new(0.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(1.0, 1.0, 0.0),
                Vec3::new(0.0, 1.0, 0.0),
            ],
            0.0,
        )
        .unwrap();
        let inside = Vec3::new(0.3, 0.6, 0.2);
        assert_eq!(square.closest_point(&inside), Some(inside));
        assert_eq!(
            square.closest_point(&Vec3::new(1.5, 0.4, 0.2)),
            Some(Vec3::new(1.0, 0.4, 0.2))
        );
        assert_eq!(
            square.closest_point(&Vec3::new(-1.0, -2.0, 0.0)),
            Some(Vec3::new(0.0, 0.0, 0.0))
        );
        let empty = SupportPolygon::from_points(&[], 0.0).unwrap();
        assert_eq!(empty.closest_point(&inside), None);
    }
    use crate::types::FootContact;

    fn v(x: f64, y: f64) -> Vec3 {
        Vec3::new(x, y, 0.0)
    }

    #[test]
    fn hull_drops_interior_and_collinear_points() {
        let pts = [
            v(0.0, 0.0),
            v(1.0, 0.0),
            v(0.5, 0.0),
            v(1.0, 1.0),
            v(0.5, 0.5),
            v(0.0, 1.0),
            v(0.0, 1.0),
        ];
        let poly = SupportPolygon::from_points(&pts, 0.0).unwrap();
        assert_eq!(poly.len(), 4);
        // Counter-clockwise: positive area.
        let mut area = 0.0;
        for i in 0..4 {
            let a = poly.vertex(i).unwrap();
            let b = poly.vertex((i + 1) % 4).unwrap();
            area += 0.5 * (a.x * b.y - b.x * a.y);
        }
        assert!((area - 1.0).abs() < 1e-12);
    }

    #[test]
    fn signed_distance_hand_values() {
        let poly =
            SupportPolygon::from_points(&[v(0.0, 0.0), v(2.0, 0.0), v(2.0, 1.0), v(0.0, 1.0)], 0.0)
                .unwrap();
        assert!((poly.signed_distance(&v(1.0, 0.5)) - 0.5).abs() < 1e-12);
        assert!((poly.signed_distance(&v(1.8, 0.5)) - 0.2).abs() < 1e-12);
        assert!((poly.signed_distance(&v(3.0, 0.5)) + 1.0).abs() < 1e-12);
        // Outside near a corner: Euclidean distance to the corner (3-4-5).
        assert!((poly.signed_distance(&v(2.3, 1.4)) + 0.5).abs() < 1e-12);
        assert!(poly.signed_distance(&v(2.0, 0.3)).abs() < 1e-12);
        assert!(poly.contains(&v(2.0, 0.3)));
        assert!(!poly.contains(&v(2.001, 0.3)));
        // A segment (line contact) has no interior.
        let seg = SupportPolygon::from_points(&[v(0.0, 0.0), v(0.0, 1.0)], 0.0).unwrap();
        assert_eq!(seg.len(), 2);
        assert!((seg.signed_distance(&v(0.3, 0.5)) + 0.3).abs() < 1e-12);
        assert!(SupportPolygon::from_points(&[], 0.0)
            .unwrap()
            .signed_distance(&v(0.0, 0.0))
            .is_infinite());
    }

    #[test]
    fn double_support_polygon_of_two_flat_feet() {
        let g = FootGeometry::new(0.2, 0.1).unwrap();
        let feet = Feet::new(
            FootPose {
                position: Vec3::new(0.0, 0.1, 0.0),
                yaw: 0.0,
            },
            FootPose {
                position: Vec3::new(0.0, -0.1, 0.0),
                yaw: 0.0,
            },
        );
        let phase = SupportPhase {
            left: FootContact::Flat,
            right: FootContact::Flat,
            transfer: None,
        };
        let com = Vec3::new(0.0, 0.0, 0.8);
        let poly = SupportPolygon::of_contacts(&phase, &feet, &Feet::splat(g), &com, 0.0).unwrap();
        // Hull of both soles: the rectangle [−0.1, 0.1] × [−0.15, 0.15].
        assert_eq!(poly.len(), 4);
        assert!((poly.signed_distance(&v(0.0, 0.0)) - 0.1).abs() < 1e-12);
        assert!((poly.signed_distance(&v(0.0, 0.12)) - 0.03).abs() < 1e-12);
        // Heel of the left foot only: a segment at x = −0.1.
        let heel = SupportPhase {
            left: FootContact::Heel,
            right: FootContact::Swing,
            transfer: None,
        };
        let poly = SupportPolygon::of_contacts(&heel, &feet, &Feet::splat(g), &com, 0.0).unwrap();
        assert_eq!(poly.len(), 2);
        assert!((poly.vertex(0).unwrap().x + 0.1).abs() < 1e-12);
    }

    #[test]
    fn vhp_projection_hand_case() {
        // CoM at (0, 0, 1); a contact point at (0.2, 0, 0.5) projected on z = 0 along the line
        // from the CoM: scale (0 − 1)/(0.5 − 1) = 2, so P' = (0.4, 0, 0).
        let com = Vec3::new(0.0, 0.0, 1.0);
        let pts = [
            Vec3::new(0.2, 0.0, 0.5),
            Vec3::new(-0.1, 0.1, 0.0),
            Vec3::new(-0.1, -0.1, 0.0),
        ];
        let poly = SupportPolygon::on_vhp(&pts, &com, 0.0).unwrap();
        assert_eq!(poly.len(), 3);
        let has = |x: f64, y: f64| {
            (0..3).any(|i| {
                let p = poly.vertex(i).unwrap();
                (p.x - x).abs() < 1e-12 && (p.y - y).abs() < 1e-12 && p.z == 0.0
            })
        };
        assert!(has(0.4, 0.0) && has(-0.1, 0.1) && has(-0.1, -0.1));
        // A contact point above the CoM cannot be projected.
        let bad = [Vec3::new(0.0, 0.0, 1.2)];
        assert!(matches!(
            SupportPolygon::on_vhp(&bad, &com, 0.0),
            Err(ContactError::ComNotAbove { .. })
        ));
        assert!(matches!(
            SupportPolygon::from_points(&[v(0.0, 0.0); 9], 0.0),
            Err(ContactError::TooManyPoints { count: 9, .. })
        ));
    }
}
