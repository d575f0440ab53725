//! The environment configuration: one flat serde table (docs/interfaces.md),
//! with a `validate()` that names the first bad field.
//!
//! Defaults are the paper's values or, where the paper is silent or garbled,
//! CrowdNav's; docs/design.md ("Config choices") lists the source of each.

use serde::{Deserialize, Serialize};

use crate::error::ConfigError;
use crate::Vec2;

/// Largest accepted `num_humans` (keeps scenario generation and buffers bounded).
pub const MAX_HUMANS: usize = 64;

// Magnitude bounds (ours). Finite is not enough: `circle_radius = 1e308` is
// finite, but squared distances overflow to inf and ORCA turns them into NaN.
// Within these bounds every derived quantity stays far from overflow: a body
// moves at most MAX_SPEED · MAX_TIME = 1e9 m in an episode, squared 1e18;
// ORCA's products with 1 / MIN_TIME stay below 1e45; a return is at most
// MAX_EPISODE_STEPS · MAX_REWARD · MAX_LENGTH · MAX_TIME = 1e30.
/// Largest accepted length, m: |coordinates|, radii, distances, widths.
pub const MAX_LENGTH: f64 = 1e6;
/// Largest accepted speed, m/s (`robot_v_pref`, `human_v_pref`, `random_v_pref_range`).
pub const MAX_SPEED: f64 = 1e3;
/// Shortest accepted `time_step` and ORCA time horizon, s (RVO2 divides by them).
pub const MIN_TIME: f64 = 1e-3;
/// Longest accepted time, s (`time_limit`, time horizons).
pub const MAX_TIME: f64 = 1e6;
/// Most steps an episode may take, (time_limit - timeout_margin) / time_step
/// (keeps the u32 step counter and callers' per-episode buffers bounded).
pub const MAX_EPISODE_STEPS: f64 = 1e6;
/// Largest accepted |reward constant| (`success_reward`, `collision_penalty`,
/// `discomfort_penalty_factor`).
pub const MAX_REWARD: f64 = 1e6;
/// Most obstacle vertices in all (RVO2's obstacle tree is built in quadratic time).
pub const MAX_OBSTACLE_VERTICES: usize = 1024;

/// How humans are placed at reset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Scenario {
    CircleCrossing,
    SquareCrossing,
    /// Per episode, circle crossing with probability `mixed_circle_probability`, else square.
    Mixed,
}

/// Which random stream draws the scenario of a seed (docs/design.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScenarioRng {
    /// `Pcg64::seed_from_u64(seed)` (ours): any u64 seed.
    Pcg64,
    /// numpy's legacy MT19937 after `np.random.seed(seed)`, CrowdNav's draws:
    /// seed s is CrowdNav's scene of seed s (seeds below 2^32).
    Crowdnav,
}

/// Robot kinematics.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kinematics {
    /// Commands are world-frame velocities `[vx, vy]`.
    Holonomic,
    /// Commands are `[v, rotation]`: heading += rotation, then move along it.
    Unicycle,
}

/// What the robot observes of each human.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Observability {
    /// `[px, py, theta, radius]`: no velocity (the paper's setting).
    Partial,
    /// `[px, py, vx, vy, radius]`: CrowdNav's observable state.
    Full,
}

impl Observability {
    /// Columns per human in the observation.
    pub fn human_dim(self) -> usize {
        match self {
            Observability::Partial => 4,
            Observability::Full => 5,
        }
    }
}

/// The whole environment configuration (field names are the contract).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvConfig {
    pub scenario: Scenario,
    pub scenario_rng: ScenarioRng,
    pub num_humans: usize,
    pub circle_radius: f64,
    pub square_width: f64,
    /// Probability of circle crossing per episode in `Mixed` (ours).
    pub mixed_circle_probability: f64,
    pub time_step: f64,
    pub time_limit: f64,
    /// The episode times out when `time >= time_limit - timeout_margin`
    /// (time counted after the step). 0 = at the limit (the paper);
    /// 0.75 reproduces CrowdNav's `global_time >= time_limit - 1` before the step.
    pub timeout_margin: f64,
    pub robot_radius: f64,
    pub human_radius: f64,
    pub robot_v_pref: f64,
    pub human_v_pref: f64,
    pub robot_start: [f64; 2],
    pub robot_goal: [f64; 2],
    pub randomize_attributes: bool,
    /// Range of human v_pref when `randomize_attributes` (CrowdNav U(0.5, 1.5)).
    pub random_v_pref_range: [f64; 2],
    /// Range of human radius when `randomize_attributes` (CrowdNav U(0.3, 0.5)).
    pub random_radius_range: [f64; 2],
    pub robot_visible: bool,
    pub kinematics: Kinematics,
    pub rotation_limit: f64,
    pub observability: Observability,
    /// Show the humans in another row order at every observation (ours: the
    /// ablation of human identity, docs/design.md "A per-human belief"); the
    /// order is drawn from the episode seed and step (`observation::HumanOrder`).
    /// Written to JSON only when true, so the config of every run without it
    /// (and of runs from before the field) serialises as before.
    #[serde(skip_serializing_if = "is_false")]
    pub shuffle_humans: bool,
    pub success_reward: f64,
    pub collision_penalty: f64,
    pub discomfort_dist: f64,
    pub discomfort_penalty_factor: f64,
    pub discomfort_scale_by_time_step: bool,
    /// Discount of the recorded return: sum_t gamma^(t * time_step * robot_v_pref) * r_t.
    pub gamma: f64,
    pub human_neighbor_dist: f64,
    pub human_max_neighbors: usize,
    pub human_time_horizon: f64,
    pub human_time_horizon_obst: f64,
    pub human_safety_space: f64,
    /// Added to every ORCA radius (CrowdNav's `radius + 0.01 + safety_space`).
    pub orca_radius_padding: f64,
    /// Within this distance of its goal a human's preferred velocity is the
    /// full offset to the goal instead of a v_pref-long unit vector (CrowdNav: 1 m).
    pub goal_slowdown_dist: f64,
    /// Static obstacles: polygons as counter-clockwise vertex lists; two vertices = a segment.
    pub obstacles: Vec<Vec<[f64; 2]>>,
}

impl Default for EnvConfig {
    fn default() -> Self {
        EnvConfig {
            scenario: Scenario::CircleCrossing,
            scenario_rng: ScenarioRng::Pcg64,
            num_humans: 5,
            circle_radius: 4.0,
            square_width: 10.0,
            mixed_circle_probability: 0.5,
            time_step: 0.25,
            time_limit: 25.0,
            timeout_margin: 0.0,
            robot_radius: 0.3,
            human_radius: 0.3,
            robot_v_pref: 1.0,
            human_v_pref: 1.0,
            robot_start: [0.0, -4.0],
            robot_goal: [0.0, 4.0],
            randomize_attributes: false,
            random_v_pref_range: [0.5, 1.5],
            random_radius_range: [0.3, 0.5],
            robot_visible: false,
            kinematics: Kinematics::Holonomic,
            rotation_limit: std::f64::consts::FRAC_PI_4,
            observability: Observability::Partial,
            shuffle_humans: false,
            success_reward: 1.0,
            collision_penalty: -0.25,
            discomfort_dist: 0.2,
            discomfort_penalty_factor: 0.5,
            discomfort_scale_by_time_step: false,
            gamma: 0.9,
            human_neighbor_dist: 10.0,
            human_max_neighbors: 10,
            human_time_horizon: 5.0,
            human_time_horizon_obst: 5.0,
            human_safety_space: 0.0,
            orca_radius_padding: 0.01,
            goal_slowdown_dist: 1.0,
            obstacles: Vec::new(),
        }
    }
}

fn is_false(b: &bool) -> bool {
    !*b
}

fn err(field: impl Into<String>, message: impl Into<String>) -> ConfigError {
    ConfigError {
        field: field.into(),
        message: message.into(),
    }
}

fn finite(field: &str, v: f64) -> Result<(), ConfigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(err(field, format!("must be finite, got {v}")))
    }
}

fn positive(field: &str, v: f64) -> Result<(), ConfigError> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(err(field, format!("must be > 0, got {v}")))
    }
}

fn non_negative(field: &str, v: f64) -> Result<(), ConfigError> {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(err(field, format!("must be >= 0, got {v}")))
    }
}

/// `|v| <= bound`; NaN passes here and is refused by the finiteness checks.
fn at_most(field: &str, v: f64, bound: f64, name: &str, unit: &str) -> Result<(), ConfigError> {
    if v.abs() > bound {
        Err(err(
            field,
            format!("must be at most {bound:e}{unit} in magnitude ({name}), got {v:e}"),
        ))
    } else {
        Ok(())
    }
}

fn point(field: &str, p: [f64; 2]) -> Result<(), ConfigError> {
    if p.iter().all(|c| c.is_finite()) {
        Ok(())
    } else {
        Err(err(field, format!("must be finite, got {p:?}")))
    }
}

fn range(field: &str, r: [f64; 2]) -> Result<(), ConfigError> {
    positive(field, r[0])?;
    positive(field, r[1])?;
    if r[0] <= r[1] {
        Ok(())
    } else {
        Err(err(
            field,
            format!("must be [low, high] with low <= high, got {r:?}"),
        ))
    }
}

/// Twice the signed area of a closed polygon (> 0 when counter-clockwise).
fn signed_area2(poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let a = poly[i];
            let b = poly[(i + 1) % n];
            a[0] * b[1] - a[1] * b[0]
        })
        .sum()
}

impl EnvConfig {
    /// Parse a JSON object; unknown keys, wrong types and unknown enum names
    /// give a [`ConfigError`] naming the key. The result is validated.
    pub fn from_json(text: &str) -> Result<EnvConfig, ConfigError> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| err("<json>", format!("invalid JSON: {e}")))?;
        let map = match value {
            serde_json::Value::Object(map) => map,
            other => return Err(err("<json>", format!("expected an object, got {other}"))),
        };
        // Deserialise each key on its own first so that a bad value names its
        // field (serde_json's messages for wrong types / variants do not).
        for (key, v) in &map {
            let mut single = serde_json::Map::new();
            single.insert(key.clone(), v.clone());
            if let Err(e) = serde_json::from_value::<EnvConfig>(serde_json::Value::Object(single)) {
                return Err(err(key.as_str(), e.to_string()));
            }
        }
        let config: EnvConfig = serde_json::from_value(serde_json::Value::Object(map))
            .map_err(|e| err("<json>", e.to_string()))?;
        config.validate()?;
        Ok(config)
    }

    /// Serialise to JSON (round-trips through [`EnvConfig::from_json`]).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("EnvConfig always serialises")
    }

    /// Columns per human in the observation (4 partial, 5 full).
    pub fn human_dim(&self) -> usize {
        self.observability.human_dim()
    }

    pub fn robot_start_vec(&self) -> Vec2 {
        Vec2::new(self.robot_start[0], self.robot_start[1])
    }

    pub fn robot_goal_vec(&self) -> Vec2 {
        Vec2::new(self.robot_goal[0], self.robot_goal[1])
    }

    /// Check every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.num_humans == 0 {
            return Err(err(
                "num_humans",
                "must be >= 1 (every scenario is a crossing scenario that places humans)",
            ));
        }
        if self.num_humans > MAX_HUMANS {
            return Err(err(
                "num_humans",
                format!("must be <= {MAX_HUMANS}, got {}", self.num_humans),
            ));
        }
        positive("circle_radius", self.circle_radius)?;
        positive("square_width", self.square_width)?;
        finite("mixed_circle_probability", self.mixed_circle_probability)?;
        if !(0.0..=1.0).contains(&self.mixed_circle_probability) {
            return Err(err("mixed_circle_probability", "must lie in [0, 1]"));
        }
        // CrowdNav has no per-episode circle/square coin to reproduce.
        if self.scenario_rng == ScenarioRng::Crowdnav && self.scenario == Scenario::Mixed {
            return Err(err(
                "scenario_rng",
                "\"crowdnav\" reproduces circle_crossing and square_crossing only; \
                 scenario \"mixed\" is ours (use scenario_rng = \"pcg64\")",
            ));
        }
        positive("time_step", self.time_step)?;
        positive("time_limit", self.time_limit)?;
        non_negative("timeout_margin", self.timeout_margin)?;
        if self.time_limit - self.timeout_margin < self.time_step {
            return Err(err(
                "timeout_margin",
                "time_limit - timeout_margin must be at least one time_step",
            ));
        }
        positive("robot_radius", self.robot_radius)?;
        positive("human_radius", self.human_radius)?;
        positive("robot_v_pref", self.robot_v_pref)?;
        positive("human_v_pref", self.human_v_pref)?;
        point("robot_start", self.robot_start)?;
        point("robot_goal", self.robot_goal)?;
        range("random_v_pref_range", self.random_v_pref_range)?;
        range("random_radius_range", self.random_radius_range)?;
        finite("rotation_limit", self.rotation_limit)?;
        if !(self.rotation_limit > 0.0 && self.rotation_limit <= std::f64::consts::PI) {
            return Err(err("rotation_limit", "must lie in (0, pi]"));
        }
        finite("success_reward", self.success_reward)?;
        finite("collision_penalty", self.collision_penalty)?;
        non_negative("discomfort_dist", self.discomfort_dist)?;
        non_negative("discomfort_penalty_factor", self.discomfort_penalty_factor)?;
        positive("gamma", self.gamma)?;
        if self.gamma > 1.0 {
            return Err(err("gamma", "must lie in (0, 1]"));
        }
        positive("human_neighbor_dist", self.human_neighbor_dist)?;
        positive("human_time_horizon", self.human_time_horizon)?;
        positive("human_time_horizon_obst", self.human_time_horizon_obst)?;
        non_negative("human_safety_space", self.human_safety_space)?;
        non_negative("orca_radius_padding", self.orca_radius_padding)?;
        non_negative("goal_slowdown_dist", self.goal_slowdown_dist)?;
        // After the bounds, so that an absurd robot_radius is named as such.
        self.validate_bounds()?;
        if (self.robot_goal_vec() - self.robot_start_vec()).norm() <= self.robot_radius {
            return Err(err(
                "robot_goal",
                "must be farther than robot_radius from robot_start",
            ));
        }
        self.validate_obstacles()
    }

    /// The magnitude bounds (see `MAX_LENGTH` and the others for why).
    fn validate_bounds(&self) -> Result<(), ConfigError> {
        let length = |field: &str, v: f64| at_most(field, v, MAX_LENGTH, "MAX_LENGTH", " m");
        for (field, v) in [
            ("circle_radius", self.circle_radius),
            ("square_width", self.square_width),
            ("robot_radius", self.robot_radius),
            ("human_radius", self.human_radius),
            ("random_radius_range", self.random_radius_range[1]),
            ("discomfort_dist", self.discomfort_dist),
            ("human_neighbor_dist", self.human_neighbor_dist),
            ("human_safety_space", self.human_safety_space),
            ("orca_radius_padding", self.orca_radius_padding),
            ("goal_slowdown_dist", self.goal_slowdown_dist),
        ] {
            length(field, v)?;
        }
        for (field, p) in [
            ("robot_start", self.robot_start),
            ("robot_goal", self.robot_goal),
        ] {
            length(field, p[0])?;
            length(field, p[1])?;
        }
        for (field, v) in [
            ("robot_v_pref", self.robot_v_pref),
            ("human_v_pref", self.human_v_pref),
            ("random_v_pref_range", self.random_v_pref_range[1]),
        ] {
            at_most(field, v, MAX_SPEED, "MAX_SPEED", " m/s")?;
        }
        for (field, v) in [
            ("time_step", self.time_step),
            ("human_time_horizon", self.human_time_horizon),
            ("human_time_horizon_obst", self.human_time_horizon_obst),
        ] {
            if v < MIN_TIME {
                return Err(err(
                    field,
                    format!("must be at least {MIN_TIME:e} s (MIN_TIME), got {v:e}"),
                ));
            }
        }
        for (field, v) in [
            ("time_limit", self.time_limit),
            ("human_time_horizon", self.human_time_horizon),
            ("human_time_horizon_obst", self.human_time_horizon_obst),
        ] {
            at_most(field, v, MAX_TIME, "MAX_TIME", " s")?;
        }
        let steps = (self.time_limit - self.timeout_margin) / self.time_step;
        if steps > MAX_EPISODE_STEPS {
            return Err(err(
                "time_limit",
                format!(
                    "(time_limit - timeout_margin) / time_step = {steps:e} steps is more than \
                     {MAX_EPISODE_STEPS:e} (MAX_EPISODE_STEPS)"
                ),
            ));
        }
        for (field, v) in [
            ("success_reward", self.success_reward),
            ("collision_penalty", self.collision_penalty),
            ("discomfort_penalty_factor", self.discomfort_penalty_factor),
        ] {
            at_most(field, v, MAX_REWARD, "MAX_REWARD", "")?;
        }
        let vertices: usize = self.obstacles.iter().map(Vec::len).sum();
        if vertices > MAX_OBSTACLE_VERTICES {
            return Err(err(
                "obstacles",
                format!(
                    "{vertices} vertices in all is more than {MAX_OBSTACLE_VERTICES} \
                     (MAX_OBSTACLE_VERTICES)"
                ),
            ));
        }
        for (i, poly) in self.obstacles.iter().enumerate() {
            for (j, v) in poly.iter().enumerate() {
                let field = format!("obstacles[{i}][{j}]");
                length(&field, v[0])?;
                length(&field, v[1])?;
            }
        }
        Ok(())
    }

    fn validate_obstacles(&self) -> Result<(), ConfigError> {
        for (i, poly) in self.obstacles.iter().enumerate() {
            let field = format!("obstacles[{i}]");
            if poly.len() < 2 {
                return Err(err(field, "needs at least 2 vertices"));
            }
            for (j, v) in poly.iter().enumerate() {
                point(&format!("obstacles[{i}][{j}]"), *v)?;
            }
            for j in 0..poly.len() {
                let a = poly[j];
                let b = poly[(j + 1) % poly.len()];
                if a == b {
                    return Err(err(field, format!("vertices {j} and the next coincide")));
                }
                // (an edge whose squared length underflows cannot be normalised)
                if (b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2) == 0.0 {
                    return Err(err(
                        field,
                        format!("vertices {j} and the next are too close (edge length underflows)"),
                    ));
                }
            }
            if poly.len() >= 3 && signed_area2(poly) <= 0.0 {
                return Err(err(
                    field,
                    "polygons must be counter-clockwise (RVO2's convention)",
                ));
            }
        }
        let geometry = crate::collision::ObstacleGeometry::new(&self.obstacles);
        if geometry.clearance(self.robot_start_vec()) < self.robot_radius {
            return Err(err(
                "robot_start",
                "robot overlaps an obstacle at its start",
            ));
        }
        if geometry.clearance(self.robot_goal_vec()) < self.robot_radius {
            return Err(err("robot_goal", "robot goal overlaps an obstacle"));
        }
        Ok(())
    }

    /// Obstacles as vectors (for the ORCA layer).
    pub fn obstacle_polygons(&self) -> Vec<Vec<Vec2>> {
        self.obstacles
            .iter()
            .map(|p| p.iter().map(|v| Vec2::new(v[0], v[1])).collect())
            .collect()
    }
}
