//! Acrobot: the classic two-link pendulum actuated at the elbow, with gym's `Acrobot-v1`
//! dynamics ("book" variant: links of length 1 and mass 1, centres of mass at 0.5, moments of
//! inertia 1, g = 9.8, dt = 0.2 integrated by one RK4 step, angles wrapped into `[−π, π]`,
//! velocities bounded by 4π and 9π), but with a continuous torque in `[−1, 1]` and goals in
//! its own state space.
//!
//! State `(θ1, θ2, θ̇1, θ̇2)` (θ2 relative to the first link, 0 hanging down). Observation and
//! goal are the 6-vector `(cos θ1, sin θ1, cos θ2, sin θ2, θ̇1, θ̇2)`; the goal distance is
//! Euclidean in it. Goals are states with the tip above the line, `−cos θ1 − cos(θ1 + θ2) > 1`.
//!
//! Goal sets. A goal must be a state the acrobot can actually be in, velocities included, so
//! goals come from swing-ups: the energy-pumping controller `τ = −sign(θ̇1)` lifts the tip over
//! the line from rest within about 80–110 steps.
//! - Train: start uniform in `[−0.1, 0.1]⁴` (as gym); the goal is a state above the line drawn
//!   uniformly from a swing-up of the pumping controller with 20% uniform random torques, run
//!   from that very start for one horizon. In the rare case (about 1%) that this swing-up never
//!   crosses the line, start and swing-up are drawn afresh. So every goal is reached exactly by
//!   some action sequence from the episode's start within the horizon.
//! - Test: [`TEST_GOALS`] fixed pairs, drawn once from a fixed seed: a start as in train and the
//!   first state above the line of the noise-free swing-up from it (starts whose swing-up does
//!   not cross are skipped).
//!
//! δ = 0.5. Every goal is reachable at distance 0, so any δ leaves it reachable; 0.5 is well
//! under the goal-space distance the acrobot covers in one step near the line (about 1–2), so
//! success means hitting the goal state, not swinging through its neighbourhood, while still
//! tolerating a policy that is a little off in phase or velocity.
use std::f64::consts::PI;

use rand::Rng as _;

use super::sim::{Clock, clipped_action};
use super::{Action, ActionSpace, BoxSpace, EnvConfig, EnvSpec, GoalEnv, Mode, Observation, Step};
use crate::rng::{Rng, rng};

/// Integration step (seconds).
pub const DT: f64 = 0.2;
/// Length of the first link (the second's length only enters through its centre of mass).
pub const LINK_LENGTH_1: f64 = 1.0;
/// Mass of each link.
pub const LINK_MASS: f64 = 1.0;
/// Distance of each link's centre of mass from its joint.
pub const LINK_COM: f64 = 0.5;
/// Moment of inertia of each link.
pub const LINK_MOI: f64 = 1.0;
/// Gravity.
pub const GRAVITY: f64 = 9.8;
/// Bound on |θ̇1|.
pub const MAX_VEL_1: f64 = 4.0 * PI;
/// Bound on |θ̇2|.
pub const MAX_VEL_2: f64 = 9.0 * PI;
/// Goals have the tip above this height (link lengths 1; the pivot at 0, hanging tip at −2).
pub const LINE: f64 = 1.0;
/// Success threshold in the 6-d goal space.
pub const DELTA: f32 = 0.5;
/// Episode length in both modes.
pub const HORIZON: u32 = 200;
/// Number of fixed test pairs.
pub const TEST_GOALS: usize = 10;
/// Fraction of uniform random torques in the swing-ups that make train goals.
pub const GOAL_NOISE: f64 = 0.2;
/// Seed of the fixed test pairs.
const TEST_SEED: u64 = 0x0AC2_0B07;

/// `(θ1, θ2, θ̇1, θ̇2)`.
pub type State = [f64; 4];

/// The time derivative of `s` under elbow torque `torque` (gym's `_dsdt`, "book" variant).
pub fn derivatives(s: State, torque: f64) -> State {
    let [t1, t2, dt1, dt2] = s;
    let (m1, m2, l1, lc1, lc2, i1, i2, g) =
        (LINK_MASS, LINK_MASS, LINK_LENGTH_1, LINK_COM, LINK_COM, LINK_MOI, LINK_MOI, GRAVITY);
    let d1 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * t2.cos()) + i1 + i2;
    let d2 = m2 * (lc2 * lc2 + l1 * lc2 * t2.cos()) + i2;
    let phi2 = m2 * lc2 * g * (t1 + t2 - PI / 2.0).cos();
    let phi1 = -m2 * l1 * lc2 * dt2 * dt2 * t2.sin() - 2.0 * m2 * l1 * lc2 * dt2 * dt1 * t2.sin()
        + (m1 * lc1 + m2 * l1) * g * (t1 - PI / 2.0).cos()
        + phi2;
    let ddt2 = (torque + d2 / d1 * phi1 - m2 * l1 * lc2 * dt1 * dt1 * t2.sin() - phi2)
        / (m2 * lc2 * lc2 + i2 - d2 * d2 / d1);
    let ddt1 = -(d2 * ddt2 + phi1) / d1;
    [dt1, dt2, ddt1, ddt2]
}

/// One classic RK4 step of `y' = f(y)` with step `h` (gym's `rk4` over `[0, h]`).
pub fn rk4<const N: usize>(f: impl Fn(&[f64; N]) -> [f64; N], y: &[f64; N], h: f64) -> [f64; N] {
    let shifted = |k: &[f64; N], c: f64| std::array::from_fn(|i| y[i] + c * k[i]);
    let k1 = f(y);
    let k2 = f(&shifted(&k1, h / 2.0));
    let k3 = f(&shifted(&k2, h / 2.0));
    let k4 = f(&shifted(&k3, h));
    std::array::from_fn(|i| y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]))
}

/// gym's `wrap`: shift `x` by multiples of `2π` into `[−π, π]` (the ends stay as they are).
fn wrap(mut x: f64) -> f64 {
    while x > PI {
        x -= 2.0 * PI;
    }
    while x < -PI {
        x += 2.0 * PI;
    }
    x
}

/// The state after one env step with `torque` (held for [`DT`]): one RK4 step, angles wrapped,
/// velocities bounded.
pub fn next_state(s: State, torque: f64) -> State {
    let [t1, t2, dt1, dt2] = rk4(|y| derivatives(*y, torque), &s, DT);
    [wrap(t1), wrap(t2), dt1.clamp(-MAX_VEL_1, MAX_VEL_1), dt2.clamp(-MAX_VEL_2, MAX_VEL_2)]
}

/// Height of the tip above the pivot.
pub fn tip_height(s: State) -> f64 {
    -s[0].cos() - (s[0] + s[1]).cos()
}

/// Whether `s` is in the goal region (tip above [`LINE`]).
pub fn above_line(s: State) -> bool {
    tip_height(s) > LINE
}

/// The 6-d observation (and goal) of `s`.
pub fn features(s: State) -> [f32; 6] {
    let [t1, t2, dt1, dt2] = s;
    [t1.cos(), t1.sin(), t2.cos(), t2.sin(), dt1, dt2].map(|v| v as f32)
}

/// The energy-pumping swing-up controller: full torque against the first link's motion.
pub fn pump(s: State) -> f64 {
    if s[2] > 0.0 { -1.0 } else { 1.0 }
}

/// A goal from a swing-up out of `start` within one horizon. With `noise`, [`GOAL_NOISE`] of
/// the torques are uniform random and the goal is uniform over the states above the line
/// (reservoir sampling); without, the controller is noise-free and the goal is the first state
/// above the line. `None` if the tip never gets above the line.
fn swing_up_goal(start: State, mut noise: Option<&mut Rng>) -> Option<State> {
    let mut s = start;
    let (mut goal, mut seen) = (None, 0u32);
    for _ in 0..HORIZON {
        let random = match noise.as_deref_mut() {
            Some(r) => r.random_bool(GOAL_NOISE).then(|| r.random_range(-1.0..=1.0)),
            None => None,
        };
        let torque = random.unwrap_or_else(|| pump(s));
        s = next_state(s, torque);
        if above_line(s) {
            match noise.as_deref_mut() {
                None => return Some(s),
                Some(r) => {
                    seen += 1;
                    if r.random_range(0..seen) == 0 {
                        goal = Some(s);
                    }
                }
            }
        }
    }
    goal
}

/// A start as gym draws it: every coordinate uniform in `[−0.1, 0.1]`.
fn random_start(rng: &mut Rng) -> State {
    std::array::from_fn(|_| rng.random_range(-0.1..0.1))
}

/// A train pair (start, goal), see the module docs.
fn train_pair(rng: &mut Rng) -> (State, State) {
    loop {
        let start = random_start(rng);
        if let Some(goal) = swing_up_goal(start, Some(rng)) {
            return (start, goal);
        }
    }
}

/// The Acrobot env (see the module docs).
#[derive(Clone, Debug)]
pub struct Acrobot {
    spec: EnvSpec,
    state: State,
    goal: [f32; 6],
    clock: Clock,
    test_pairs: Vec<(State, [f32; 6])>,
}

impl Acrobot {
    /// The env with `config`'s reward kind.
    pub fn new(config: &EnvConfig) -> Self {
        let (v1, v2) = (MAX_VEL_1 as f32, MAX_VEL_2 as f32);
        let space =
            BoxSpace { low: vec![-1.0, -1.0, -1.0, -1.0, -v1, -v2], high: vec![1.0, 1.0, 1.0, 1.0, v1, v2] };
        let spec = EnvSpec {
            name: "acrobot".to_string(),
            observation: space.clone(),
            goal: space,
            action: ActionSpace::Continuous(BoxSpace::uniform(1, -1.0, 1.0)),
            train_horizon: HORIZON,
            test_horizon: HORIZON,
            delta: DELTA,
            reward: config.reward,
        };
        let mut r = rng(TEST_SEED, 0);
        let test_pairs = std::iter::repeat_with(|| random_start(&mut r))
            .filter_map(|start| swing_up_goal(start, None).map(|goal| (start, features(goal))))
            .take(TEST_GOALS)
            .collect();
        Acrobot { spec, state: [0.0; 4], goal: [0.0; 6], clock: Clock::default(), test_pairs }
    }

    /// The state `(θ1, θ2, θ̇1, θ̇2)`.
    pub fn state(&self) -> State {
        self.state
    }

    /// The fixed test pairs (start state, goal).
    pub fn test_pairs(&self) -> &[(State, [f32; 6])] {
        &self.test_pairs
    }

    /// Start an episode in `mode` from `state` towards `goal` (any 6-vector).
    pub fn reset_to(&mut self, mode: Mode, state: State, goal: [f32; 6]) -> Observation {
        self.state = state;
        self.goal = goal;
        self.clock.start(mode);
        self.observe()
    }

    fn observe(&self) -> Observation {
        let f = features(self.state).to_vec();
        Observation { obs: f.clone(), achieved_goal: f, desired_goal: self.goal.to_vec() }
    }
}

impl GoalEnv for Acrobot {
    fn spec(&self) -> &EnvSpec {
        &self.spec
    }

    fn reset(&mut self, mode: Mode, rng: &mut Rng) -> Observation {
        let (start, goal) = match mode {
            Mode::Train => {
                let (start, goal) = train_pair(rng);
                (start, features(goal))
            }
            Mode::Test => self.test_pairs[rng.random_range(0..self.test_pairs.len())],
        };
        self.reset_to(mode, start, goal)
    }

    fn step(&mut self, action: Action<'_>) -> Step {
        let mut torque = [0.0f32];
        clipped_action(&self.spec, action, &mut torque);
        let truncated = self.clock.tick(&self.spec);
        self.state = next_state(self.state, f64::from(torque[0]));
        Step::scored(self, self.observe(), truncated)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{RewardKind, make};

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn derivative_by_hand_at_rest_and_horizontal() {
        // At rest, τ = 1: d1 = 0.25 + (1 + 0.25 + 1) + 2 = 4.5, d2 = 0.25 + 0.5 + 1 = 1.75, no
        // gravity terms (cos(−π/2) = 0), so θ̈2 = 1 / (1.25 − 1.75²/4.5) = 72/41 and
        // θ̈1 = −1.75·θ̈2 / 4.5 = −28/41.
        let d = derivatives([0.0; 4], 1.0);
        assert!(close(d[0], 0.0) && close(d[1], 0.0));
        assert!(close(d[2], -28.0 / 41.0), "{d:?}");
        assert!(close(d[3], 72.0 / 41.0), "{d:?}");
        // First link horizontal (θ1 = π/2), τ = 0: φ2 = 0.5·9.8 = 4.9, φ1 = 1.5·9.8 + 4.9 = 19.6,
        // θ̈2 = (1.75/4.5·19.6 − 4.9)·72/41 = 196/41, θ̈1 = −(1.75·196/41 + 19.6)/4.5.
        let d = derivatives([PI / 2.0, 0.0, 0.0, 0.0], 0.0);
        assert!(close(d[3], 196.0 / 41.0), "{d:?}");
        assert!(close(d[2], -(1.75 * 196.0 / 41.0 + 19.6) / 4.5), "{d:?}");
    }

    #[test]
    fn rk4_by_hand() {
        // y' = y, one step of h: 1 + h + h²/2 + h³/6 + h⁴/24 exactly.
        let h = 0.2;
        let y = rk4(|y: &[f64; 1]| [y[0]], &[1.0], h);
        assert!(close(y[0], 1.0 + h + h * h / 2.0 + h.powi(3) / 6.0 + h.powi(4) / 24.0));
        // y'' = −y (as (y, y')), from (1, 0): the same series of cos and −sin.
        let y = rk4(|y: &[f64; 2]| [y[1], -y[0]], &[1.0, 0.0], h);
        assert!(close(y[0], 1.0 - h * h / 2.0 + h.powi(4) / 24.0));
        assert!(close(y[1], -h + h.powi(3) / 6.0));
        // The acrobot step from rest under τ = 1, with the four stages written out.
        let f = |s: State| derivatives(s, 1.0);
        let s0 = [0.0; 4];
        let add = |a: State, k: State, c: f64| -> State { std::array::from_fn(|i| a[i] + c * k[i]) };
        let k1 = f(s0);
        let k2 = f(add(s0, k1, DT / 2.0));
        let k3 = f(add(s0, k2, DT / 2.0));
        let k4 = f(add(s0, k3, DT));
        let expected: State =
            std::array::from_fn(|i| s0[i] + DT / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        let got = next_state(s0, 1.0);
        for i in 0..4 {
            assert!(close(got[i], expected[i]), "{got:?} vs {expected:?}");
        }
        // The elbow swings positive, the shoulder back; a little over 0.5·θ̈·dt² to first order.
        assert!((got[1] - 0.5 * 72.0 / 41.0 * DT * DT).abs() < 0.01, "{got:?}");
        assert!(got[0] < 0.0 && got[3] > 0.0);
    }

    #[test]
    fn wrapping_and_velocity_bounds() {
        assert!(close(wrap(PI + 0.5), -PI + 0.5));
        assert!(close(wrap(-PI - 0.5), PI - 0.5));
        assert_eq!(wrap(PI), PI);
        assert!(close(wrap(7.0 * PI), PI));
        let s = next_state([0.0, 0.0, 100.0, -100.0], 0.0);
        assert_eq!((s[2].abs(), s[3].abs()), (MAX_VEL_1, MAX_VEL_2));
        assert!(s[0].abs() <= PI && s[1].abs() <= PI);
        assert!(close(tip_height([0.0; 4]), -2.0));
        assert!(close(tip_height([PI, 0.0, 0.0, 0.0]), 2.0));
        assert!(above_line([PI, 0.0, 0.0, 0.0]) && !above_line([PI / 2.0, 0.0, 0.0, 0.0]));
    }

    #[test]
    fn spec_and_registry() {
        let e = make("acrobot", &EnvConfig { reward: RewardKind::Dense, ..Default::default() }).unwrap();
        let s = e.spec();
        assert_eq!((s.obs_dim(), s.goal_dim(), s.action.dim()), (6, 6, 1));
        assert_eq!((s.train_horizon, s.test_horizon, s.delta, s.reward), (200, 200, 0.5, RewardKind::Dense));
        assert_eq!(s.action, ActionSpace::Continuous(BoxSpace::uniform(1, -1.0, 1.0)));
        assert!(e.oracle().is_none());
    }

    #[test]
    fn goals_are_above_the_line_and_reached_by_their_swing_up() {
        let mut env = Acrobot::new(&EnvConfig::default());
        let mut r = rng(11, 0);
        for i in 0..200 {
            let mode = if i % 4 == 0 { Mode::Test } else { Mode::Train };
            let o = env.reset(mode, &mut r);
            let g = &o.desired_goal;
            let (t1, t2) = ((g[1] as f64).atan2(g[0] as f64), (g[3] as f64).atan2(g[2] as f64));
            assert!(tip_height([t1, t2, 0.0, 0.0]) > LINE - 1e-5, "goal {g:?} is below the line");
            for v in &o.obs[..4] {
                assert!(v.abs() <= 1.0);
            }
            let s = env.state();
            assert!(s.iter().all(|v| v.abs() <= 0.1), "start {s:?}");
        }
        // Each test goal is exactly where the noise-free swing-up from its start first crosses.
        for (start, goal) in env.test_pairs().to_vec() {
            env.reset_to(Mode::Test, start, goal);
            let mut reached = false;
            for _ in 0..HORIZON {
                let s = env.step(Action::Continuous(&[pump(env.state()) as f32]));
                if s.is_success {
                    assert_eq!(s.observation.achieved_goal, goal.to_vec());
                    assert_eq!(s.reward, 0.0);
                    reached = true;
                    break;
                }
            }
            assert!(reached, "test goal {goal:?} not reached by its swing-up");
        }
        // From rest-like starts the swing-ups nearly always cross within the horizon.
        let crossed = (0..300).filter(|_| swing_up_goal(random_start(&mut r), None).is_some()).count();
        assert!(crossed > 270, "{crossed} of 300 noise-free swing-ups crossed");
        let crossed =
            (0..300).filter(|_| swing_up_goal(random_start(&mut r), Some(&mut r.clone())).is_some()).count();
        assert!(crossed > 270, "{crossed} of 300 noisy swing-ups crossed");
        assert_eq!(env.test_pairs().len(), TEST_GOALS);
    }

    #[test]
    fn delta_is_smaller_than_a_step_near_the_line() {
        let env = Acrobot::new(&EnvConfig::default());
        let mut moves = Vec::new();
        for &(start, _) in env.test_pairs() {
            let mut s = start;
            loop {
                let next = next_state(s, pump(s));
                if above_line(next) {
                    let (a, b) = (features(s), features(next));
                    moves.push(env.goal_distance(&a, &b));
                    break;
                }
                s = next;
            }
        }
        let mean = moves.iter().sum::<f32>() / moves.len() as f32;
        assert!(mean > 2.0 * DELTA, "steps near the line move {moves:?}");
    }

    #[test]
    fn deterministic_seeded_and_success_at_the_threshold() {
        let run = |seed: u64| {
            let mut env = Acrobot::new(&EnvConfig::default());
            let mut r = rng(seed, 1);
            let mut trace = vec![env.reset(Mode::Train, &mut r)];
            for _ in 0..50 {
                let a = [r.random_range(-1.0..=1.0f32)];
                trace.push(env.step(Action::Continuous(&a)).observation);
            }
            trace
        };
        assert_eq!(run(3), run(3));
        assert_ne!(run(3), run(4));
        let env = Acrobot::new(&EnvConfig::default());
        let a = [0.0f32; 6];
        let mut b = [0.0f32; 6];
        b[4] = 0.5;
        assert!(env.is_success(&a, &b));
        b[4] = 0.5001;
        assert!(!env.is_success(&a, &b));
        // Torque is clipped to [−1, 1]; the horizon truncates.
        let mut env = Acrobot::new(&EnvConfig::default());
        env.reset_to(Mode::Train, [0.0; 4], [0.0; 6]);
        let s = env.step(Action::Continuous(&[5.0]));
        assert_eq!(env.state(), next_state([0.0; 4], 1.0));
        assert!(!s.truncated);
        for i in 2..=HORIZON {
            assert_eq!(env.step(Action::Continuous(&[0.0])).truncated, i == HORIZON);
        }
    }
}
