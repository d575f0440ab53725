//! Agent neighbour search with RVO2's rules: agents strictly within
//! `neighbor_dist`, the `max_neighbors` closest, sorted by squared distance.
//!
//! RVO2 inserts candidates in kd-tree order with `insertAgentNeighbor`
//! (an insertion sort whose range shrinks to the farthest kept neighbour once
//! the list is full), so among exactly equal distances the first visited wins.
//! We order candidates by (distance², index), which is exactly what that
//! insertion gives when candidates are visited in index order (the brute
//! force); the grid visits them in another order but, with the same key,
//! returns the same list.

use super::AgentState;
use crate::Vec2;

/// Inserts candidate `j` at squared distance `dist_sq` into `out` (sorted by
/// (distance², index), at most `max_neighbors` long). `range_sq` is the
/// search range: the caller passes `neighbor_dist²`; once the list is full
/// only candidates ahead of the last one are taken.
#[inline]
fn insert(out: &mut Vec<(f64, usize)>, max_neighbors: usize, dist_sq: f64, j: usize) {
    if out.len() < max_neighbors {
        out.push((dist_sq, j));
    } else {
        let last = out[out.len() - 1];
        if !(dist_sq < last.0 || (dist_sq == last.0 && j < last.1)) {
            return;
        }
    }
    let mut i = out.len() - 1;
    while i != 0 {
        let prev = out[i - 1];
        if dist_sq < prev.0 || (dist_sq == prev.0 && j < prev.1) {
            out[i] = prev;
            i -= 1;
        } else {
            break;
        }
    }
    out[i] = (dist_sq, j);
}

#[inline]
fn consider(out: &mut Vec<(f64, usize)>, agent: &AgentState, range_sq: f64, other: Vec2, j: usize) {
    let dist_sq = (agent.position - other).norm_squared();
    if dist_sq < range_sq {
        insert(out, agent.max_neighbors, dist_sq, j);
    }
}

/// Neighbours of `agents[index]` by scanning every agent (fastest for small crowds).
pub fn agent_neighbors_brute(index: usize, agents: &[AgentState], out: &mut Vec<(f64, usize)>) {
    out.clear();
    let agent = &agents[index];
    if agent.max_neighbors == 0 {
        return;
    }
    let range_sq = agent.neighbor_dist * agent.neighbor_dist;
    for (j, other) in agents.iter().enumerate() {
        if j != index {
            consider(out, agent, range_sq, other.position, j);
        }
    }
}

/// A uniform grid over agent positions (rebuilt every step, buffers reused)
/// that gives the same neighbour lists as [`agent_neighbors_brute`].
#[derive(Clone, Debug, Default)]
pub struct AgentGrid {
    min: Vec2,
    inv_cell: f64,
    nx: usize,
    ny: usize,
    /// cell_start[c]..cell_start[c+1] indexes `sorted` for cell c.
    cell_start: Vec<usize>,
    /// (position, agent index), grouped by cell, index order within a cell.
    sorted: Vec<(Vec2, usize)>,
    cell_of: Vec<usize>,
    fill: Vec<usize>,
}

impl AgentGrid {
    /// An empty grid.
    pub fn new() -> Self {
        Self::default()
    }

    /// Rebuilds the grid for `agents` (positions must be finite). The cell size
    /// is the largest finite neighbour distance, grown so that there are at
    /// most about four cells per agent.
    pub fn build(&mut self, agents: &[AgentState]) {
        let n = agents.len();
        let mut min = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut max = Vec2::new(f64::NEG_INFINITY, f64::NEG_INFINITY);
        let mut cell: f64 = 0.0;
        for a in agents {
            min = min.inf(&a.position);
            max = max.sup(&a.position);
            if a.neighbor_dist.is_finite() {
                cell = cell.max(a.neighbor_dist);
            }
        }
        if n == 0 {
            min = Vec2::zeros();
            max = Vec2::zeros();
        }
        let extent = max - min;
        let area = extent.x.max(1e-9) * extent.y.max(1e-9);
        // Bound the cell count (about 13 n at most) whatever the spread.
        let per_agent = 4.0 * n.max(1) as f64;
        cell = cell
            .max((area / per_agent).sqrt())
            .max(extent.x.max(extent.y) / per_agent)
            .max(1e-9);
        self.min = min;
        self.inv_cell = 1.0 / cell;
        self.nx = ((extent.x * self.inv_cell) as usize + 1).max(1);
        self.ny = ((extent.y * self.inv_cell) as usize + 1).max(1);
        let cells = self.nx * self.ny;

        // Counting sort of the agents into cells (stable: index order inside a cell).
        self.cell_start.clear();
        self.cell_start.resize(cells + 1, 0);
        self.cell_of.clear();
        for a in agents {
            let c = self.cell_index(a.position);
            self.cell_of.push(c);
            self.cell_start[c + 1] += 1;
        }
        for c in 0..cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.sorted.clear();
        self.sorted.resize(n, (Vec2::zeros(), 0));
        self.fill.clear();
        self.fill.extend_from_slice(&self.cell_start);
        for (j, a) in agents.iter().enumerate() {
            let c = self.cell_of[j];
            self.sorted[self.fill[c]] = (a.position, j);
            self.fill[c] += 1;
        }
    }

    #[inline]
    fn coord(&self, v: f64, min: f64, n: usize) -> usize {
        let c = ((v - min) * self.inv_cell).floor();
        if c <= 0.0 {
            0
        } else {
            (c as usize).min(n - 1)
        }
    }

    #[inline]
    fn cell_index(&self, p: Vec2) -> usize {
        self.coord(p.y, self.min.y, self.ny) * self.nx + self.coord(p.x, self.min.x, self.nx)
    }

    /// Neighbours of `agents[index]`; `agents` must be the slice the grid was built from.
    pub fn agent_neighbors(
        &self,
        index: usize,
        agents: &[AgentState],
        out: &mut Vec<(f64, usize)>,
    ) {
        out.clear();
        let agent = &agents[index];
        if agent.max_neighbors == 0 {
            return;
        }
        let range = agent.neighbor_dist;
        let range_sq = range * range;
        let p = agent.position;
        // Cells covering the square around the range disc (floor is monotone,
        // so every agent within range lies in one of them).
        let x0 = self.coord(p.x - range, self.min.x, self.nx);
        let x1 = self.coord(p.x + range, self.min.x, self.nx);
        let y0 = self.coord(p.y - range, self.min.y, self.ny);
        let y1 = self.coord(p.y + range, self.min.y, self.ny);
        for cy in y0..=y1 {
            let row = cy * self.nx;
            let start = self.cell_start[row + x0];
            let end = self.cell_start[row + x1 + 1];
            for &(q, j) in &self.sorted[start..end] {
                if j != index {
                    consider(out, agent, range_sq, q, j);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::insert;

    #[test]
    fn insert_keeps_rvo2_order_and_shrinks_to_the_farthest_kept() {
        let mut out = Vec::new();
        // Index order, as the brute force visits: equal distances keep
        // insertion order and a full list rejects an equal-distance newcomer.
        for (d, j) in [(4.0, 0), (1.0, 1), (4.0, 2), (2.0, 3), (4.0, 4), (0.5, 5)] {
            insert(&mut out, 3, d, j);
        }
        assert_eq!(out, vec![(0.5, 5), (1.0, 1), (2.0, 3)]);
        // Another visiting order gives the same list.
        let mut other = Vec::new();
        for (d, j) in [(0.5, 5), (4.0, 4), (2.0, 3), (4.0, 2), (1.0, 1), (4.0, 0)] {
            insert(&mut other, 3, d, j);
        }
        assert_eq!(out, other);
        let mut ties = Vec::new();
        for j in [3, 1, 2, 0] {
            insert(&mut ties, 2, 1.0, j);
        }
        assert_eq!(ties, vec![(1.0, 0), (1.0, 1)]);
    }
}
