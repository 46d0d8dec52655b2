//! Env throughput: env steps per second of each simulated env, stepped alone on one thread and
//! eight at a time through `run_episodes_parallel` (rayon pools of 1 and 2 threads), against
//! raw physics on the same model: `mj_step` on a clone of the env's own simulation (for the
//! native Acrobot, its RK4 step). Random actions, episodes reset at their horizon (reset costs
//! are included; they matter for Acrobot, whose reset simulates a swing-up).
//!
//! `cargo test --bench env_throughput [-- SECONDS]` (default 1 s per measurement; `cargo test`
//! builds it with the workspace's optimised dev profile, `cargo bench` would build a release one).
use std::time::Instant;

use landmark::env::acrobot::{self, Acrobot};
use landmark::env::fetch::{Fetch, FetchTask};
use landmark::env::maze_env::{AntMaze, MazeAgent as _, MazeTask, PointMaze};
use landmark::env::sim::{Assets, Sim};
use landmark::env::{Action, EnvConfig, GoalEnv, Mode};
use landmark::env::{ActionValue, random_action};
use landmark::rng::{Rng, rng};
use landmark::rollout::run_episodes_parallel;
use rand::Rng as _;

mod common;

/// Envs stepped together in the parallel measurement.
const BATCH: usize = 8;
/// Precomputed random actions, cycled through.
const BANK: usize = 1024;

/// Calls of `f` (each returning the steps it took) per second, over at least `secs`.
fn rate(secs: f64, mut f: impl FnMut() -> u64) -> f64 {
    f(); // warm-up
    let start = Instant::now();
    let mut steps = 0;
    while start.elapsed().as_secs_f64() < secs {
        steps += f();
    }
    steps as f64 / start.elapsed().as_secs_f64()
}

fn actions(env: &dyn GoalEnv, r: &mut Rng) -> Vec<ActionValue> {
    (0..BANK).map(|_| random_action(&env.spec().action, r)).collect()
}

/// Env steps per second of one env on this thread.
fn single(secs: f64, env: &mut dyn GoalEnv) -> f64 {
    let mut r = rng(0, 0);
    let bank = actions(env, &mut r);
    env.reset(Mode::Train, &mut r);
    let mut k = 0;
    rate(secs, || {
        for _ in 0..200 {
            k = (k + 1) % BANK;
            if env.step(bank[k].as_action()).truncated {
                env.reset(Mode::Train, &mut r);
            }
        }
        200
    })
}

/// Env steps per second of [`BATCH`] envs through `run_episodes_parallel` on `threads` threads.
fn parallel(secs: f64, threads: usize, make: &dyn Fn() -> Box<dyn GoalEnv>) -> f64 {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("rayon pool");
    let mut envs: Vec<Box<dyn GoalEnv>> = (0..BATCH).map(|_| make()).collect();
    let horizon = u64::from(envs[0].spec().horizon(Mode::Train));
    let bank = actions(envs[0].as_ref(), &mut rng(0, 1));
    let mut rngs: Vec<Rng> = (0..BATCH as u64).map(|i| rng(0, 10 + i)).collect();
    let ids: Vec<u64> = (0..BATCH as u64).collect();
    let mut k = 0;
    pool.install(|| {
        rate(secs, || {
            run_episodes_parallel(&mut envs, Mode::Train, &ids, &mut rngs, |obs, _| {
                k = (k + 1) % BANK;
                Ok((0..obs.len()).map(|i| bank[(k + i) % BANK].clone()).collect())
            })
            .expect("random policy");
            BATCH as u64 * horizon
        })
    })
}

/// Raw `mj_step`s per second on a clone of `sim`, controls held at random values.
fn raw(secs: f64, sim: &Sim) -> f64 {
    let mut data = sim.clone();
    let mut r = rng(0, 2);
    for c in data.ctrl_mut() {
        *c = r.random_range(-1.0..1.0);
    }
    rate(secs, || {
        for _ in 0..200 {
            data.step();
        }
        200
    })
}

struct Row {
    name: &'static str,
    /// Physics steps per env step.
    substeps: f64,
    raw: f64,
    single: f64,
    par1: f64,
    par2: f64,
}

fn main() {
    println!("{}", common::machine());
    let secs: f64 =
        std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(common::sized(1.0, 0.001));
    let config = &EnvConfig::default();
    let assets = &Assets::from_env().expect("assets (run `make setup`)");
    let point = || PointMaze::pointmaze(config).expect("pointmaze");
    let ant = |task: fn() -> MazeTask| move || AntMaze::with_assets(task(), assets, config).expect("antmaze");
    let fetch = |task: fn() -> FetchTask| move || Fetch::with_assets(task(), assets, config).expect("fetch");
    let mut rows = Vec::new();
    let mut measure =
        |name, substeps, raw_rate: f64, mut env: Box<dyn GoalEnv>, make: &dyn Fn() -> Box<dyn GoalEnv>| {
            let row = Row {
                name,
                substeps,
                raw: raw_rate,
                single: single(secs, env.as_mut()),
                par1: parallel(secs, 1, make),
                par2: parallel(secs, 2, make),
            };
            eprintln!("{name}: done");
            rows.push(row);
        };
    let p = point();
    measure("pointmaze", 1.0, raw(secs, p.agent().sim()), Box::new(p), &|| Box::new(point()));
    for (name, task) in [
        ("antmaze", MazeTask::antmaze as fn() -> MazeTask),
        ("antmaze-large", MazeTask::antmaze_large),
        ("antmaze-complex", MazeTask::antmaze_complex),
    ] {
        let make = ant(task);
        let a = make();
        let r = raw(secs, a.agent().sim());
        measure(name, 5.0, r, Box::new(a), &|| Box::new(make()));
    }
    for (name, task) in [
        ("fetch-reach-blocked", FetchTask::reach_blocked as fn() -> FetchTask),
        ("fetch-push", FetchTask::push),
    ] {
        let make = fetch(task);
        // One step anchors the mocap at the gripper, as every env step does (a reset leaves it
        // at the origin, where the weld would drag the arm).
        let mut f = make();
        f.reset(Mode::Train, &mut rng(0, 3));
        f.step(Action::Continuous(&[0.0; 4]));
        let r = raw(secs, f.sim());
        measure(name, 20.0, r, Box::new(f), &|| Box::new(make()));
    }
    let mut s = [0.0, 0.0, 0.0, 0.0];
    let rk4 = rate(secs, || {
        for _ in 0..1000 {
            s = acrobot::next_state(s, 0.5);
        }
        1000
    });
    let acro = || Acrobot::new(config);
    measure("acrobot", 1.0, rk4, Box::new(acro()), &|| Box::new(acro()));

    println!(
        "| env | raw physics steps/s | per env step | raw-equivalent env steps/s | env, 1 thread | ratio to raw | {BATCH} envs, 1 thread | {BATCH} envs, 2 threads | 2-thread speed-up |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for r in rows {
        let ideal = r.raw / r.substeps;
        println!(
            "| {} | {:.0} | {} | {:.0} | {:.0} | {:.2} | {:.0} | {:.0} | {:.2}× |",
            r.name,
            r.raw,
            r.substeps,
            ideal,
            r.single,
            r.single / ideal,
            r.par1,
            r.par2,
            r.par2 / r.par1
        );
    }
}
