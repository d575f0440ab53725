//! Obstacles as RVO2 stores them: a list of vertices, each linked to the next
//! and previous vertex of its polygon, plus RVO2's obstacle kd-tree (a BSP
//! tree over the edges that splits edges crossing a splitting line; the split
//! points become extra vertices, exactly as in RVO2's `processObstacles`).
//! The tree decides which edges an agent sees and in which order, so it is
//! kept for faithfulness rather than speed.

use super::{det, OrcaError, RVO_EPSILON};
use crate::Vec2;

/// One obstacle vertex; the edge from it to `next` is an obstacle edge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObstacleVertex {
    pub point: Vec2,
    /// Index of the next vertex of the polygon (counter-clockwise).
    pub next: usize,
    /// Index of the previous vertex.
    pub prev: usize,
    /// Unit direction of the edge to `next`.
    pub unit_dir: Vec2,
    /// Convex corner (left turn or straight); segments and split points are convex.
    pub is_convex: bool,
}

const NONE: usize = usize::MAX;

#[derive(Clone, Copy, Debug)]
struct TreeNode {
    vertex: usize,
    left: usize,
    right: usize,
}

/// A processed obstacle set (vertices + kd-tree). Obstacles added after the
/// last [`Obstacles::process`] have no effect until it is called again (as in RVO2).
#[derive(Clone, Debug, Default)]
pub struct Obstacles {
    vertices: Vec<ObstacleVertex>,
    nodes: Vec<TreeNode>,
    root: usize,
}

/// RVO2's `leftOf`: > 0 when `c` is left of the directed line a -> b.
#[inline]
pub(crate) fn left_of(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    det(a - c, b - a)
}

/// RVO2's `distSqPointLineSegment`: squared distance from `c` to segment a-b.
#[inline]
pub(crate) fn dist_sq_point_line_segment(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    let ab = b - a;
    let r = (c - a).dot(&ab) / ab.norm_squared();
    if r < 0.0 {
        (c - a).norm_squared()
    } else if r > 1.0 {
        (c - b).norm_squared()
    } else {
        (c - (a + r * ab)).norm_squared()
    }
}

impl Obstacles {
    /// No obstacles.
    pub fn new() -> Self {
        Obstacles {
            vertices: Vec::new(),
            nodes: Vec::new(),
            root: NONE,
        }
    }

    /// Adds every polygon (counter-clockwise vertex lists; two vertices = a
    /// segment) and processes them.
    pub fn from_polygons(polygons: &[Vec<Vec2>]) -> Result<Self, OrcaError> {
        let mut obstacles = Obstacles::new();
        for polygon in polygons {
            obstacles.add_polygon(polygon)?;
        }
        obstacles.process();
        Ok(obstacles)
    }

    /// True when no processed obstacle can affect an agent.
    pub fn is_empty(&self) -> bool {
        self.root == NONE
    }

    /// Number of vertices, split points included (RVO2's `getNumObstacleVertices`).
    pub fn num_vertices(&self) -> usize {
        self.vertices.len()
    }

    /// Vertex `id`, if it exists.
    pub fn vertex(&self, id: usize) -> Option<&ObstacleVertex> {
        self.vertices.get(id)
    }

    /// All vertices (index = vertex id).
    pub fn vertices(&self) -> &[ObstacleVertex] {
        &self.vertices
    }

    /// RVO2's `addObstacle`: appends a polygon (counter-clockwise; two vertices
    /// = a segment) and returns the id of its first vertex. Call
    /// [`Obstacles::process`] afterwards.
    pub fn add_polygon(&mut self, polygon: &[Vec2]) -> Result<usize, OrcaError> {
        let n = polygon.len();
        if n < 2 {
            return Err(OrcaError::InvalidObstacle(format!(
                "a polygon needs at least 2 vertices, got {n}"
            )));
        }
        for (i, p) in polygon.iter().enumerate() {
            if !(p.x.is_finite() && p.y.is_finite()) {
                return Err(OrcaError::InvalidObstacle(format!(
                    "vertex {i} is not finite: ({}, {})",
                    p.x, p.y
                )));
            }
            if *p == polygon[(i + 1) % n] {
                return Err(OrcaError::InvalidObstacle(format!(
                    "vertex {i} repeats the next vertex (zero-length edge)"
                )));
            }
            // RVO2 divides each edge by its length: one whose squared length
            // underflows to 0 (vertices about 1e-160 apart) gives NaN velocities.
            if (polygon[(i + 1) % n] - p).norm_squared() == 0.0 {
                return Err(OrcaError::InvalidObstacle(format!(
                    "vertex {i} is too close to the next vertex (its edge's length underflows)"
                )));
            }
        }
        let first = self.vertices.len();
        for i in 0..n {
            let next = (i + 1) % n;
            let prev = (i + n - 1) % n;
            let edge = polygon[next] - polygon[i];
            let is_convex = n == 2 || left_of(polygon[prev], polygon[i], polygon[next]) >= 0.0;
            self.vertices.push(ObstacleVertex {
                point: polygon[i],
                next: first + next,
                prev: first + prev,
                unit_dir: edge / edge.norm(),
                is_convex,
            });
        }
        Ok(first)
    }

    /// RVO2's `processObstacles`: (re)builds the obstacle kd-tree over every
    /// vertex added so far, splitting edges (split points are appended as new
    /// vertices).
    pub fn process(&mut self) {
        self.nodes.clear();
        let all: Vec<usize> = (0..self.vertices.len()).collect();
        self.root = self.build(&all);
    }

    fn build(&mut self, obstacles: &[usize]) -> usize {
        if obstacles.is_empty() {
            return NONE;
        }
        let n = obstacles.len();
        let mut optimal_split = 0;
        let mut min_left = n;
        let mut min_right = n;

        // Choose the edge whose line splits the rest most evenly.
        for i in 0..n {
            let mut left_size = 0;
            let mut right_size = 0;
            let i1 = self.vertices[obstacles[i]];
            let i2 = self.vertices[i1.next];
            for (j, &j1_id) in obstacles.iter().enumerate() {
                if i == j {
                    continue;
                }
                let j1 = self.vertices[j1_id];
                let j2 = self.vertices[j1.next];
                let j1_left = left_of(i1.point, i2.point, j1.point);
                let j2_left = left_of(i1.point, i2.point, j2.point);
                if j1_left >= -RVO_EPSILON && j2_left >= -RVO_EPSILON {
                    left_size += 1;
                } else if j1_left <= RVO_EPSILON && j2_left <= RVO_EPSILON {
                    right_size += 1;
                } else {
                    left_size += 1;
                    right_size += 1;
                }
                if (left_size.max(right_size), left_size.min(right_size))
                    >= (min_left.max(min_right), min_left.min(min_right))
                {
                    break;
                }
            }
            if (left_size.max(right_size), left_size.min(right_size))
                < (min_left.max(min_right), min_left.min(min_right))
            {
                min_left = left_size;
                min_right = right_size;
                optimal_split = i;
            }
        }

        let mut left_obstacles = Vec::with_capacity(min_left);
        let mut right_obstacles = Vec::with_capacity(min_right);
        let split_vertex = obstacles[optimal_split];
        let i1 = self.vertices[split_vertex].point;
        let i2 = self.vertices[self.vertices[split_vertex].next].point;

        for (j, &j1_id) in obstacles.iter().enumerate() {
            if j == optimal_split {
                continue;
            }
            let j1 = self.vertices[j1_id];
            let j2_id = j1.next;
            let j2 = self.vertices[j2_id];
            let j1_left = left_of(i1, i2, j1.point);
            let j2_left = left_of(i1, i2, j2.point);
            if j1_left >= -RVO_EPSILON && j2_left >= -RVO_EPSILON {
                left_obstacles.push(j1_id);
            } else if j1_left <= RVO_EPSILON && j2_left <= RVO_EPSILON {
                right_obstacles.push(j1_id);
            } else {
                // Split edge j at the splitting line.
                let t = det(i2 - i1, j1.point - i1) / det(i2 - i1, j1.point - j2.point);
                let split_point = j1.point + t * (j2.point - j1.point);
                let new_id = self.vertices.len();
                self.vertices.push(ObstacleVertex {
                    point: split_point,
                    next: j2_id,
                    prev: j1_id,
                    unit_dir: j1.unit_dir,
                    is_convex: true,
                });
                self.vertices[j1_id].next = new_id;
                self.vertices[j2_id].prev = new_id;
                if j1_left > 0.0 {
                    left_obstacles.push(j1_id);
                    right_obstacles.push(new_id);
                } else {
                    right_obstacles.push(j1_id);
                    left_obstacles.push(new_id);
                }
            }
        }

        let node = self.nodes.len();
        self.nodes.push(TreeNode {
            vertex: split_vertex,
            left: NONE,
            right: NONE,
        });
        let left = self.build(&left_obstacles);
        let right = self.build(&right_obstacles);
        self.nodes[node].left = left;
        self.nodes[node].right = right;
        node
    }

    /// RVO2's `computeObstacleNeighbors`: the edges (by first vertex id)
    /// within `sqrt(range_sq)` of `position` that face it, sorted by squared
    /// distance in RVO2's insertion order.
    pub fn neighbors(&self, position: Vec2, range_sq: f64, out: &mut Vec<(f64, usize)>) {
        out.clear();
        self.query(position, range_sq, self.root, out);
    }

    fn query(&self, position: Vec2, range_sq: f64, node: usize, out: &mut Vec<(f64, usize)>) {
        if node == NONE {
            return;
        }
        let TreeNode {
            vertex,
            left,
            right,
        } = self.nodes[node];
        let o1 = &self.vertices[vertex];
        let o2 = &self.vertices[o1.next];
        let agent_left_of_line = left_of(o1.point, o2.point, position);
        let (near, far) = if agent_left_of_line >= 0.0 {
            (left, right)
        } else {
            (right, left)
        };
        self.query(position, range_sq, near, out);

        let dist_sq_line =
            agent_left_of_line * agent_left_of_line / (o2.point - o1.point).norm_squared();
        if dist_sq_line < range_sq {
            if agent_left_of_line < 0.0 {
                // Only edges whose outside (right side) holds the agent.
                let dist_sq = dist_sq_point_line_segment(o1.point, o2.point, position);
                if dist_sq < range_sq {
                    out.push((dist_sq, vertex));
                    let mut i = out.len() - 1;
                    while i != 0 && dist_sq < out[i - 1].0 {
                        out[i] = out[i - 1];
                        i -= 1;
                    }
                    out[i] = (dist_sq, vertex);
                }
            }
            self.query(position, range_sq, far, out);
        }
    }

    /// RVO2's `queryVisibility`: true when a disc of `radius` can move from
    /// `q1` to `q2` without crossing a processed obstacle edge.
    pub fn query_visibility(&self, q1: Vec2, q2: Vec2, radius: f64) -> bool {
        self.visibility(q1, q2, radius, self.root)
    }

    fn visibility(&self, q1: Vec2, q2: Vec2, radius: f64, node: usize) -> bool {
        if node == NONE {
            return true;
        }
        let TreeNode {
            vertex,
            left,
            right,
        } = self.nodes[node];
        let o1 = self.vertices[vertex].point;
        let o2 = self.vertices[self.vertices[vertex].next].point;
        let q1_left = left_of(o1, o2, q1);
        let q2_left = left_of(o1, o2, q2);
        let inv_length_i = 1.0 / (o2 - o1).norm_squared();
        let r_sq = radius * radius;
        let both_clear =
            q1_left * q1_left * inv_length_i >= r_sq && q2_left * q2_left * inv_length_i >= r_sq;

        if q1_left >= 0.0 && q2_left >= 0.0 {
            self.visibility(q1, q2, radius, left)
                && (both_clear || self.visibility(q1, q2, radius, right))
        } else if q1_left <= 0.0 && q2_left <= 0.0 {
            self.visibility(q1, q2, radius, right)
                && (both_clear || self.visibility(q1, q2, radius, left))
        } else if q1_left >= 0.0 && q2_left <= 0.0 {
            // One can see through the edge from left to right.
            self.visibility(q1, q2, radius, left) && self.visibility(q1, q2, radius, right)
        } else {
            let point1_left_of_q = left_of(q1, q2, o1);
            let point2_left_of_q = left_of(q1, q2, o2);
            let inv_length_q = 1.0 / (q2 - q1).norm_squared();
            point1_left_of_q * point2_left_of_q >= 0.0
                && point1_left_of_q * point1_left_of_q * inv_length_q > r_sq
                && point2_left_of_q * point2_left_of_q * inv_length_q > r_sq
                && self.visibility(q1, q2, radius, left)
                && self.visibility(q1, q2, radius, right)
        }
    }
}
