//! What the paper (Huang, Liu, Su, NeurIPS 2019) reports, for the report to set beside ours.
//!
//! The paper states numbers only in Table 1 (Large AntMaze); every other result is a figure.
//! For those, [`reference()`] gives the figure and the claim the text makes, never a number read
//! off a plot.

/// Env-step marks of the paper's Table 1.
pub const LARGE_ANTMAZE_MARKS: [f64; 7] = [0.5e6, 0.75e6, 1e6, 1.25e6, 1.5e6, 1.75e6, 2e6];

/// Table 1 of the paper: success rate on Large AntMaze at [`LARGE_ANTMAZE_MARKS`].
pub const LARGE_ANTMAZE: [(&str, [f64; 7]); 4] = [
    ("Ours Sparse", [0.0, 0.03, 0.3, 0.4, 0.45, 0.5, 0.5]),
    ("HIRO Sparse", [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    ("Ours Dense", [0.0, 0.09, 0.45, 0.5, 0.7, 0.8, 0.9]),
    ("HIRO Dense", [0.0, 0.0, 0.0, 0.1, 0.4, 0.6, 0.8]),
];

/// The paper's own statement on an experiment: its figure and the claim of the text
/// (qualitative unless the paper gives numbers).
pub fn reference(experiment: &str) -> Option<&'static str> {
    Some(match experiment.trim_end_matches("-her") {
        "fourroom" => {
            "Paper Fig. 2d (figure only, no numbers): success rate of the planner vs DQN+HER on FourRoom; the planner is better."
        }
        "fourroom-mde" => {
            "Paper Fig. 2b (figure only): \"Our method has a much lower MDE at the very beginning stage, which means that the estimated value is more accurate.\""
        }
        "fourroom-max-distance" => {
            "Paper Fig. 2c (figure only): \"the planning module have a larger output range than DQN\" (the network alone underestimates distances to distant goals)."
        }
        "reach2d" => {
            "Paper Fig. 4a (figure only): on 2DReach \"our method achieves better performance\" than HER."
        }
        "push2d" => {
            "Paper Fig. 4b (figure only): on 2DPush \"our method achieves better performance\" than HER."
        }
        "fetch-reach-blocked" => {
            "Paper Fig. 4c (figure only): better than HER on BlockedFetchReach, \"but the improvement is not so remarkable\" (horizon 50)."
        }
        "fetch-push" => {
            "Paper Fig. 4d (figure only): better than HER on FetchPush, \"but the improvement is not so remarkable\" (horizon 50)."
        }
        "pointmaze" => {
            "Paper Fig. 4e (figure only): on PointMaze (12×12, test goal on the far side within 500 steps) planning is \"significantly better and remains stable, while HER can hardly learn a reliable policy\"."
        }
        "antmaze" => {
            "Paper Fig. 4f (figure only): on AntMaze (12×12) planning is \"significantly better and remains stable, while HER can hardly learn a reliable policy\"."
        }
        "acrobot" => "Paper Fig. 4h (figure only): Acrobot, planner vs HER.",
        "antmaze-complex" => "Paper Fig. 4g (figure only): Complex AntMaze (56×56), planner vs HER.",
        "antmaze-large" | "antmaze-large-dense" => {
            "Paper Table 1 gives numbers; see the Large AntMaze table (ours sparse 0.5 and dense 0.9 at 2M env steps)."
        }
        "antmaze-levels" => {
            "Paper Fig. 5 (figure only): over 0–2.5M env steps, easier levels are mastered sooner and with fewer steps, and stay more stable."
        }
        "antmaze-fps" => {
            "Paper Fig. 6b (figure only): on fixed-start AntMaze \"FPS has much higher success rate than uniform sampling\"."
        }
        "reach2d-heatmap" => {
            "Paper Fig. 6a (figure only, AntMaze after 0.8M steps): \"our method is generally robust under different choices of hyper-parameters\"; too small τ or too few landmarks leave the graph disconnected."
        }
        "map" => {
            "Paper Fig. 6c (figure only): with FPS, \"landmarks expand gradually towards the goal\" over four training stages."
        }
        _ => return None,
    })
}

/// What the paper claims for one experiment, in the form the answer table judges it
/// ([`crate::answer`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Claim {
    /// A success figure where the text says the planner does better than HER alone.
    BeatsHer,
    /// A row of Table 1 (its index in [`LARGE_ANTMAZE`]).
    Table1(usize),
    /// Fig. 2b/2c: the map's estimate beats the network's on a FourRoom metric (`map`, `network`
    /// metric names; `lower` where lower is better), early (`first` evaluations) or late.
    MapBeatsNetwork {
        /// The map's metric.
        map: &'static str,
        /// The network's metric.
        network: &'static str,
        /// Whether lower is better.
        lower: bool,
        /// Whether the claim is about the first evaluations (else the last).
        first: bool,
    },
    /// A figure without a comparison a number decides; its section shows it.
    Figure,
}

/// One paper experiment of the answer table.
#[derive(Clone, Copy, Debug)]
pub struct Experiment {
    /// The runs' experiment name (`<name>/seed-<n>`; `<name>-her` for HER alone).
    pub name: &'static str,
    /// The paper's experiment and where it is.
    pub label: &'static str,
    /// The paper's claim, short.
    pub claim_text: &'static str,
    /// How the claim is judged.
    pub claim: Claim,
}

const fn exp(name: &'static str, label: &'static str, claim_text: &'static str, claim: Claim) -> Experiment {
    Experiment { name, label, claim_text, claim }
}

/// Every experiment of the paper, in its order.
pub const EXPERIMENTS: &[Experiment] = &[
    exp(
        "fourroom",
        "FourRoom (Fig. 2b)",
        "the map's mean distance error is \"much lower at the very beginning\" than the network's",
        Claim::MapBeatsNetwork { map: "mde", network: "mde_network", lower: true, first: true },
    ),
    exp(
        "fourroom",
        "FourRoom (Fig. 2c)",
        "the map's distances have \"a larger output range\" than the network's",
        Claim::MapBeatsNetwork {
            map: "max_distance",
            network: "max_distance_network",
            lower: false,
            first: false,
        },
    ),
    exp("fourroom", "FourRoom (Fig. 2d)", "the planner above DQN+HER alone", Claim::BeatsHer),
    exp("reach2d", "2DReach (Fig. 4a)", "the planner above HER alone", Claim::BeatsHer),
    exp("push2d", "2DPush (Fig. 4b)", "the planner above HER alone", Claim::BeatsHer),
    exp(
        "fetch-reach-blocked",
        "BlockedFetchReach (Fig. 4c)",
        "above HER alone, \"not so remarkable\"",
        Claim::BeatsHer,
    ),
    exp("fetch-push", "FetchPush (Fig. 4d)", "above HER alone, \"not so remarkable\"", Claim::BeatsHer),
    exp(
        "pointmaze",
        "PointMaze (Fig. 4e)",
        "\"significantly better\"; HER \"can hardly learn\"",
        Claim::BeatsHer,
    ),
    exp(
        "antmaze",
        "AntMaze (Fig. 4f)",
        "\"significantly better\"; HER \"can hardly learn\"",
        Claim::BeatsHer,
    ),
    exp("antmaze-complex", "Complex AntMaze (Fig. 4g)", "the planner above HER alone", Claim::BeatsHer),
    exp("acrobot", "Acrobot (Fig. 4h)", "the planner above HER alone", Claim::BeatsHer),
    exp("antmaze-large", "Large AntMaze, sparse (Table 1)", "", Claim::Table1(0)),
    exp("antmaze-large-dense", "Large AntMaze, dense (Table 1)", "", Claim::Table1(2)),
    exp(
        "antmaze-levels",
        "Multi-level AntMaze (Fig. 5)",
        "easier levels mastered sooner, with fewer steps",
        Claim::Figure,
    ),
    exp("antmaze", "τ × landmarks (Fig. 6a)", "robust to τ and landmarks", Claim::Figure),
    exp("antmaze-fps", "FPS vs uniform (Fig. 6b)", "FPS \"much higher\" than uniform", Claim::Figure),
    exp("map", "Landmark maps (Fig. 6c)", "landmarks expand towards the goal", Claim::Figure),
];
