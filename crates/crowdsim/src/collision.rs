//! Swept collision tests over one step.
//!
//! Robot-human: both move linearly during the step, so their relative motion
//! is a segment; the closest approach is the distance from the origin to that
//! segment (CrowdNav's `point_to_segment_dist`), minus both radii. The hot path
//! uses the closed form below; tests check it against parry2d's
//! `Segment::project_local_point`.
//!
//! Robot-obstacle: the robot's disc sweeps its motion segment; it collides
//! when that segment comes closer than its radius to an obstacle edge
//! (parry2d's exact segment-segment distance) or ends inside a polygon.

use parry2d_f64::math::{Isometry, Point};
use parry2d_f64::query::details::distance_segment_segment;
use parry2d_f64::shape::Segment;
use parry2d_f64::utils::point_in_poly2d;

use crate::Vec2;

/// Distance from point `p` to the segment `a`-`b` (exact closed form).
#[inline]
pub fn point_segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    let ab = b - a;
    let len2 = ab.norm_squared();
    if len2 == 0.0 {
        return (p - a).norm();
    }
    let u = ((p - a).dot(&ab) / len2).clamp(0.0, 1.0);
    (a + ab * u - p).norm()
}

/// Closest distance between the boundaries of two discs over a step in which
/// their offset (other minus self) moves linearly from `rel_start` to
/// `rel_end`. Negative means they overlapped at some instant of the step.
#[inline]
pub fn swept_separation(rel_start: Vec2, rel_end: Vec2, radius_sum: f64) -> f64 {
    point_segment_distance(Vec2::zeros(), rel_start, rel_end) - radius_sum
}

/// Obstacle edges and closed polygons, prepared once per config.
#[derive(Clone, Debug, Default)]
pub struct ObstacleGeometry {
    edges: Vec<Segment>,
    /// Polygons with at least 3 vertices (segments enclose nothing).
    polygons: Vec<Vec<Point<f64>>>,
}

impl ObstacleGeometry {
    /// From vertex lists (CCW polygons; 2 vertices = a segment).
    pub fn new(obstacles: &[Vec<[f64; 2]>]) -> ObstacleGeometry {
        let mut geometry = ObstacleGeometry::default();
        for poly in obstacles {
            let pts: Vec<Point<f64>> = poly.iter().map(|v| Point::new(v[0], v[1])).collect();
            match pts.len() {
                0 | 1 => {}
                2 => geometry.edges.push(Segment::new(pts[0], pts[1])),
                n => {
                    for i in 0..n {
                        geometry.edges.push(Segment::new(pts[i], pts[(i + 1) % n]));
                    }
                    geometry.polygons.push(pts);
                }
            }
        }
        geometry
    }

    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }

    fn inside(&self, p: Vec2) -> bool {
        let pt = Point::new(p.x, p.y);
        self.polygons.iter().any(|poly| point_in_poly2d(&pt, poly))
    }

    /// Distance from `p` to the nearest obstacle (0 inside a polygon,
    /// infinity without obstacles).
    pub fn clearance(&self, p: Vec2) -> f64 {
        if self.inside(p) {
            return 0.0;
        }
        self.edges
            .iter()
            .map(|e| point_segment_distance(p, e.a.coords, e.b.coords))
            .fold(f64::INFINITY, f64::min)
    }

    /// Does a disc of `radius` moving from `start` to `end` touch an obstacle?
    pub fn swept_collides(&self, start: Vec2, end: Vec2, radius: f64) -> bool {
        if self.edges.is_empty() {
            return false;
        }
        if self.inside(start) || self.inside(end) {
            return true;
        }
        let path = Segment::new(Point::from(start), Point::from(end));
        let identity = Isometry::identity();
        self.edges
            .iter()
            .any(|e| distance_segment_segment(&identity, &path, e) < radius)
    }
}
